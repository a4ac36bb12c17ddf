"""What a 3D known-map run shows and writes on top of its problem: which robot takes which pose (least travel),
result.json, the pictures and Meshcat pages, the live view during CC; and layouts read back (`twin evaluate`'s
installation file, a record's sensors). Apart from `pipeline3d` so that the problem and its run read alone.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.optimize import linear_sum_assignment

from .pipeline import layout_entries, params_from_entry, write_json
from .pipeline3d import Problem3D, out_of_sample_npde3d, robot_start, robots_of
from .placement.result import PlacedSensor, PlacementResult, score_layout
from .typed_yaml import ConfigError


def assign_robots(problem: Problem3D, sensors: list[PlacedSensor]) -> list[tuple[str, PlacedSensor]]:
    """Which robot takes which pose: within each type, the assignment of least total travel from the starts
    (scipy's linear_sum_assignment; robots without a start count as being at their type's box centre)."""
    out = []
    for t in problem.types:
        robots = robots_of(problem, t)
        poses = [s for s in sensors if s.sensor_type is t]
        if not poses:
            continue
        centre = (t.lower + t.upper)[:2] / 2
        starts = [robot_start(problem, r) for r in robots]
        cost = np.array([[np.linalg.norm((st[:2] if st is not None else centre) - p.params[:2]) for p in poses]
                         for st in starts])
        rows, cols = linear_sum_assignment(cost)
        out += [(robots[i].name, poses[j]) for i, j in zip(rows, cols)]
    return out


def robot_poses(problem: Problem3D, assigned: dict) -> dict:
    """Every robot's parameters: its placed pose, or its start (robots the layout does not use stay there)."""
    return {r.name: assigned[r.name].params if r.name in assigned else robot_start(problem, r)
            for r in problem.twin.robots}


def result_record3d(problem: Problem3D, result: PlacementResult) -> dict:
    """A known-map run's result.json record: the result, its robots by name, the out-of-sample NPDE (`npde` is
    the in-sample one) and the region's figures."""
    rec = result.to_json()
    assigned = dict(assign_robots(problem, result.sensors))
    rec["sensors"] = [s.to_json(name) for name, s in sorted(assigned.items())]
    rec.update(out_of_sample_npde3d(problem, result.sensors).to_json())
    rec.update({"scenario": problem.scenario.name, "map": "known", "visibility": problem.backend,
                "samples": problem.region.size, "required_density_mean": float(np.mean(problem.region.required))})
    return rec


def write_outputs3d(problem: Problem3D, result: PlacementResult, out: Path, *, view=None) -> dict:
    """result.json, coverage.png (Fig. 6 colours on the virtual camera's view), views/<robot>.png (Fig. 9),
    and, given a TwinView, scene.html (Meshcat's static page of the final state)."""
    rec = result_record3d(problem, result)
    assigned = dict(assign_robots(problem, result.sensors))
    write_json(out / "result.json", rec)
    write_pictures(problem, result.sensors, assigned, result.npde, out, view=view, robots_in_coverage=False)
    return rec


def write_pictures(problem: Problem3D, sensors, assigned: dict, npde_value: float, out: Path, *, view,
                    robots_in_coverage: bool, poses: dict | None = None) -> None:
    """coverage.png, views/<robot>.png for the robots in `assigned` and, given a TwinView, scene.html.
    `poses`: every robot's parameters (default: the assigned pose, else the start)."""
    from .figures3d import coverage_png, page_camera, robot_views
    poses = poses or robot_poses(problem, assigned)
    coverage_png(out / "coverage.png", problem, sensors, poses=poses if robots_in_coverage else None)
    robot_views(out / "views", problem, poses, only=set(assigned))
    if view is not None:
        view.update(poses, sensors, npde=npde_value)
        view.meshcat.SetCameraPose(*page_camera(problem))  # the saved pages open on the region and the fleet
        (out / "scene.html").write_text(view.meshcat.StaticHtml())


def live_updates(problem: Problem3D, view, *, every: int = 5):
    """An on_iteration callback for CC that redraws the representatives in Meshcat every `every` iterations."""
    def on_iteration(cc):
        if cc.iteration % every:
            return
        sensors = [PlacedSensor(sp.type, sp.representative) for sp in cc.population]
        assigned = dict(assign_robots(problem, sensors))
        view.update(robot_poses(problem, assigned), sensors, npde=cc.network_npde())
    return on_iteration


def load_layout3d(problem: Problem3D, path) -> list[PlacedSensor]:
    """A 3D layout: `sensors: [{robot: aerial_0, x, y, z, yaw_deg}, ...]` (ground robots: x, y, yaw), or a
    result.json (its `robot` and `params`). Each robot may appear once."""
    by_name = {r.name: r for r in problem.twin.robots}
    out, used = [], set()
    for i, entry in enumerate(layout_entries(path)):
        key = f"sensors[{i}]"
        if not isinstance(entry, dict) or entry.get("robot") not in by_name:
            raise ConfigError(path, f"{key}.robot", f"must name a robot of the fleet ({', '.join(by_name)})")
        robot = by_name[entry["robot"]]
        if robot.name in used:
            raise ConfigError(path, f"{key}.robot", f"{robot.name} appears twice")
        used.add(robot.name)
        t = next(t for t in problem.types if t.spec is robot.spec)
        placed = PlacedSensor(t, params_from_entry(t, entry, file=path, key=key, extra_keys=("robot",)))
        placed.robot = robot.name
        out.append(placed)
    return out


def evaluate_layout3d(problem: Problem3D, sensors: list[PlacedSensor], out: Path, *, view=None) -> dict:
    """NPDE, contributions and the run pictures for a given installation (`twin evaluate`)."""
    npde_value = score_layout(problem.evaluator, sensors)
    assigned = {s.robot: s for s in sensors}
    rec = {"npde": npde_value, "sensors": [s.to_json(s.robot) for s in sensors], "evaluations": len(sensors),
           "wall_time_s": 0.0, "history": [], "seed": None, "scenario": problem.scenario.name, "map": "known",
           "visibility": problem.backend, "samples": problem.region.size,
           **out_of_sample_npde3d(problem, sensors).to_json(),
           "collision_free": {s.robot: bool(s.sensor_type.feasible(s.params)) for s in sensors}}
    write_json(out / "result.json", rec)
    write_pictures(problem, sensors, assigned, npde_value, out, view=view, robots_in_coverage=True)
    return rec


def layout_from_record(problem: Problem3D, record: dict) -> list[PlacedSensor]:
    """The sensors of a result.json record (`sensor_type` and `params` of each) as PlacedSensors."""
    by_name = {t.name: t for t in problem.types}
    return [PlacedSensor(by_name[s["sensor_type"]], np.array(list(s["params"].values()), float))
            for s in record["sensors"]]
