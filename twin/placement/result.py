"""What every placement algorithm returns: the layout, its score and how it got there."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .cost import Sensor
from .species import SensorType


@dataclass
class PlacedSensor:
    """One sensor of a final layout: its type, physical parameters and relative contribution (eq. 11)."""

    sensor_type: SensorType
    params: np.ndarray
    contribution: float = float("nan")

    @property
    def X_WC(self) -> np.ndarray:
        return self.sensor_type.X_WC(self.params)

    def as_sensor(self) -> Sensor:
        return Sensor(self.sensor_type.camera, self.X_WC)

    def to_json(self, robot: str) -> dict:
        xyz, rpy = self.sensor_type.xyz_rpy_deg(self.params)
        return {"robot": robot, "type": self.sensor_type.kind, "sensor_type": self.sensor_type.name,
                "params": {k: float(v) for k, v in zip(self.sensor_type.names, self.params)},
                "xyz": xyz, "rpy_deg": rpy, "contribution": float(self.contribution)}


def score_layout(evaluator, sensors: list[PlacedSensor]) -> float:
    """Eq. (9) for a layout; sets every sensor's contribution (eq. 11) on the way."""
    densities = [evaluator.density(s.as_sensor()) for s in sensors]
    for s, c in zip(sensors, evaluator.contributions(densities) if sensors else []):
        s.contribution = c
    return evaluator.npde_of_densities(densities)


@dataclass
class PlacementResult:
    """A finished optimisation. `history` is [[evaluations, npde of the incumbent], ...]."""

    algorithm: str
    npde: float
    sensors: list[PlacedSensor]
    evaluations: int
    iterations: int
    wall_time_s: float
    seed: int
    history: list[list[float]] = field(default_factory=list)
    stop_reason: str = ""
    events: list = field(default_factory=list)  # (iteration, add | remove | trial | best | step, sensors, NPDE)
    lowest: tuple = ()  # CC: (NPDE, layout) of its lowest-NPDE network, met (6) or not

    def to_json(self) -> dict:
        return {"algorithm": self.algorithm, "npde": float(self.npde),
                "sensors": [s.to_json(f"{s.sensor_type.name}_{i}") for i, s in enumerate(self.sensors)],
                "evaluations": int(self.evaluations), "iterations": int(self.iterations),
                "wall_time_s": float(self.wall_time_s), "history": [[int(e), float(f)] for e, f in self.history],
                "seed": int(self.seed) if self.seed is not None else None, "stop_reason": self.stop_reason,
                "events": [[int(i), what, int(n), float(f)] for i, what, n, f in self.events]}
