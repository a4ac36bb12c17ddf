"""The closed loop of Sec. VI-B (`twin run --map unknown`): `loop.Mission` runs it, `world.World` is the
simulated world it runs in."""
from .faults import parse_failures
from .loop import Mission
from .placement_round import MissionError, useful_poses
from .record import write_mission_outputs
from .world import FleetRobot, World, self_filter

__all__ = ["FleetRobot", "Mission", "MissionError", "World", "parse_failures", "self_filter", "useful_poses",
           "write_mission_outputs"]
