"""From a scenario to a placement: build the problem, run an algorithm, write the run folder.

One function per step, each called by the CLI and by the experiments (which run them as independent jobs).
"""
from __future__ import annotations

import functools
import json
import math
import os
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import shapely

from .placement.camera import Camera
from .placement.cc import CCConfig, CooperativeCMA
from .placement.stop import StopCriteria
from .placement.cost import Combination, NPDEEvaluator, Region, contribution_threshold
from .placement.dgc import DGCModel, area_per_pixel_cost, run_dgc
from .placement.glob import run_glob
from .placement.greedy import run_greedy
from .refinement import best_of_starts, refined
from .placement.polygon2d import CoverageLimit, polygon_region, sensor_lower_bound, single_camera_limit
from .placement.result import PlacedSensor, PlacementResult, score_layout
from .placement.species import DownwardCamera2D
from .scenario import Scenario, camera_from_spec
from .typed_yaml import ConfigError, read_yaml


@dataclass
class Problem2D:
    """Everything an algorithm needs for the 2D polygon: region samples, evaluator, sensor type, polygon."""

    scenario: Scenario
    polygon: shapely.Polygon
    region: Region
    evaluator: NPDEEvaluator
    sensor_type: DownwardCamera2D
    dgc_model: DGCModel
    seed: int = 0  # of the region's samples (the in-sample stream; the out-of-sample one is another)

    @property
    def camera(self) -> Camera:
        return self.sensor_type.camera


# The random streams of a run's seed s that draw samples: np.random.default_rng([s, IN_SAMPLE]) draws the
# region the optimiser sees (eq. 9), [s, OUT_OF_SAMPLE] the independent samples a layout is scored on afterwards,
# [s, VALIDATION] those on which CC checks that a layout meets the target (cc.CooperativeCMA, `validation`)
IN_SAMPLE, OUT_OF_SAMPLE, VALIDATION = 0, 1, 2
OUT_OF_SAMPLE_FACTOR = 5  # the fresh set is this many times as large as the optimiser's


def combination_of(scenario) -> Combination:
    """f_c of the scenario's optimiser: eq. (8) (`max`) or the p-norm of [9]."""
    o = scenario.optimiser
    return Combination(math.inf if o.combination == "max" else o.p)


@dataclass(frozen=True)
class OutOfSample:
    """A layout's NPDE (eq. 9) on samples the optimiser never saw (`npde_out_of_sample` in result.json)."""

    npde: float
    samples: int

    def to_json(self) -> dict:
        return {"npde_out_of_sample": float(self.npde), "samples_out_of_sample": int(self.samples)}


def npde_on(evaluator: NPDEEvaluator, sensors: list[PlacedSensor]) -> float:
    """Eq. (9) of a layout on another evaluator's samples, leaving the sensors' contributions as they are."""
    return evaluator.npde([s.as_sensor() for s in sensors])


def shortfall_warnings(rec: dict, optimiser) -> list[str]:
    """What a run's result.json record falls short of, one line each: the target `optimiser.target_npde` missed
    by the (in-sample) NPDE, and every robot contributing less than T_c = contribution_factor / n (eq. 6, with the
    eq. (11) contributions of the record's sensors) or nothing at all."""
    lines = []
    target = optimiser.target_npde
    if target is not None and rec["npde"] > target:
        oos = rec.get("npde_out_of_sample")
        lines.append(f"twin: warning: NPDE {rec['npde']:.4f} misses the target {target:g}"
                     + (f" (out of sample {oos:.4f})" if oos is not None else ""))
    sensors = rec["sensors"]
    t_c = contribution_threshold(optimiser.contribution_factor, len(sensors))
    for s in sensors:
        c = s["contribution"]
        if c < t_c:
            lines.append(f"twin: warning: {s['robot']} contributes {c:.3g} < T_c = {t_c:.3g} (eq. 6)")
        elif not c > 0:  # T_c = 0, or nan (never scored)
            lines.append(f"twin: warning: {s['robot']} contributes nothing (eq. 11)")
    return lines


def polygon_samples(scenario: Scenario, *, seed: int, stream: int, factor: int = 1) -> Region:
    """factor x `region.samples` samples uniform over the polygon, from the seed's `stream`."""
    return polygon_region(scenario.region.vertices, m=factor * scenario.region.samples,
                          density=scenario.region.density, rng=np.random.default_rng([seed, stream]))


def out_of_sample_npde(scenario: Scenario, sensors: list[PlacedSensor], *, seed: int,
                       factor: int = OUT_OF_SAMPLE_FACTOR) -> OutOfSample:
    """What a user gets (2D): the layout's NPDE on `factor` x as many fresh samples of the polygon as the
    optimiser had, drawn from the seed's OUT_OF_SAMPLE stream (the optimiser's are IN_SAMPLE), same f_c."""
    evaluator = resampled_evaluator(scenario, seed=seed, stream=OUT_OF_SAMPLE, factor=factor)
    return OutOfSample(npde_on(evaluator, sensors), evaluator.region.size)


def resampled_evaluator(scenario: Scenario, *, seed: int, stream: int, factor: int = 1) -> NPDEEvaluator:
    """Eq. (9) with the scenario's f_c on the polygon drawn again (`polygon_samples`)."""
    return NPDEEvaluator(polygon_samples(scenario, seed=seed, stream=stream, factor=factor),
                         combination=combination_of(scenario))


def build_problem(scenario: Scenario, *, seed: int) -> Problem2D:
    """Samples are drawn once per run from `seed` (eq. 9), so the same seed scores layouts identically."""
    region = polygon_samples(scenario, seed=seed, stream=IN_SAMPLE)
    combination = combination_of(scenario)
    polygon = shapely.Polygon(scenario.region.vertices)
    xmin, ymin, xmax, ymax = polygon.bounds
    mgn = scenario.sensors.xy_margin
    camera = camera_from_spec(scenario.sensors.camera)
    sensor_type = DownwardCamera2D(camera, ((xmin - mgn, ymin - mgn), (xmax + mgn, ymax + mgn)),
                                   tuple(scenario.sensors.z_bounds), tuple(scenario.sensors.z_init),
                                   [tuple(v) for v in scenario.region.vertices],
                                   max_count=scenario.sensors.max_count)
    return Problem2D(scenario, polygon, region, NPDEEvaluator(region, combination=combination), sensor_type,
                     DGCModel.for_camera(camera), seed)


def stop_criteria(scenario: Scenario, o=None) -> StopCriteria:
    """The stop rules of `o` (default: the scenario's optimiser)."""
    o = o or scenario.optimiser
    return StopCriteria(patience=o.patience, max_evaluations=o.max_evaluations, target_npde=o.target_npde)


def cc_config(scenario: Scenario, o=None) -> CCConfig:
    """CC's configuration from `o` (default: the scenario's optimiser)."""
    o = o or scenario.optimiser
    return CCConfig(sigma0=tuple(o.sigma0), gamma=tuple(o.gamma), floor=o.floor, lambda_=o.offspring, n_initial=o.n,
                    fixed_n=o.fixed_n, stagnation_improvement=o.stagnation_improvement,
                    stagnation_window=o.stagnation_window, contribution_factor=o.contribution_factor,
                    species_init=o.species_init, rest=o.rest, stop=stop_criteria(scenario, o))


def run_algorithm(problem: Problem2D, *, algorithm: str, seed: int, n: int | None = None,
                  on_iteration=None) -> PlacementResult:
    """Run one of cc | glob | dgc | greedy on the problem; `n` overrides the scenario's number of sensors."""
    s = problem.scenario
    n = n or s.optimiser.n
    stop = stop_criteria(s)
    validation = None if s.optimiser.target_npde is None or algorithm not in ("cc", "glob") else \
        resampled_evaluator(s, seed=problem.seed, stream=VALIDATION)  # the target's rule, CC's and Glob's
    if algorithm == "cc":
        def start(seed_k: int, o) -> PlacementResult:  # Alg. 1 and the refinement step
            cfg = replace(cc_config(s, o), n_initial=n)
            result = CooperativeCMA(problem.evaluator, [problem.sensor_type], cfg, seed=seed_k,
                                    on_iteration=on_iteration, validation=validation).run()
            return refined(problem.evaluator, result, o, seed=seed_k)
        return best_of_starts(start, s.optimiser, problem.evaluator, seed=seed, validation=validation)
    if algorithm == "glob":
        return run_glob(problem.evaluator, [problem.sensor_type] * n, seed=seed, sigma0=s.optimiser.sigma0,
                        stop=stop, validation=validation)
    if algorithm == "dgc":
        return run_dgc(problem.evaluator, problem.sensor_type, n, problem.polygon, seed=seed,
                       model=problem.dgc_model,
                       stop=replace(stop, max_iterations=min(3000, s.optimiser.max_evaluations or 3000)))
    if algorithm == "greedy":
        return run_greedy(problem.evaluator, [problem.sensor_type], seed=seed, sigma0=s.optimiser.sigma0,
                          contribution_factor=s.optimiser.contribution_factor,
                          target_npde=s.optimiser.target_npde, stop=stop)
    raise ValueError(f"unknown algorithm {algorithm!r}")


def coverage_limit(problem: Problem2D) -> tuple[CoverageLimit, int]:
    """A_1(d) and the lower bound ⌈A / A_1(d)⌉ on the number of sensors."""
    limit = _single_camera_limit(problem.camera, problem.scenario.region.density,
                                 tuple(problem.scenario.sensors.z_bounds))
    return limit, sensor_lower_bound(problem.polygon.area, limit)


@functools.lru_cache(maxsize=32)
def _single_camera_limit(camera: Camera, density: float, z_bounds: tuple[float, float]) -> CoverageLimit:
    return single_camera_limit(camera, density, z_bounds=z_bounds)


def area_per_pixel_of(problem: Problem2D, sensors: list[PlacedSensor]) -> float:
    """The area-per-pixel metric H of [10] for any layout (Fig. 3 bottom)."""
    if not sensors:
        return problem.polygon.area * problem.dgc_model.w
    return area_per_pixel_cost(np.array([s.params for s in sensors]), problem.polygon, problem.dgc_model)


def result_record(problem: Problem2D, result: PlacementResult) -> dict:
    """result.json's content: the issue's fields plus the out-of-sample NPDE (`npde` is the in-sample one), the
    area-per-pixel metric and the physical limit."""
    limit, lower = coverage_limit(problem)
    rec = result.to_json()
    rec.update(out_of_sample_npde(problem.scenario, result.sensors, seed=problem.seed).to_json())
    rec.update({"scenario": problem.scenario.name, "density": problem.scenario.region.density,
                "area_per_pixel": area_per_pixel_of(problem, result.sensors),
                "region_area_m2": problem.polygon.area,
                "single_camera_limit": {"area_m2": limit.area, "altitude_m": float(limit.z)},
                "lower_bound_sensors": lower})
    return rec


def write_json(path: Path, data) -> None:
    """Atomic write: a crash never leaves half a file where a finished one was."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + f".tmp{os.getpid()}")
    tmp.write_text(json.dumps(data, indent=1))
    os.replace(tmp, path)


def load_layout(problem: Problem2D, path) -> list[PlacedSensor]:
    """A layout file: `sensors: [{x, y, z, theta_deg | theta}, ...]`, or a result.json (its `params`)."""
    return [PlacedSensor(problem.sensor_type, params_from_entry(problem.sensor_type, entry, file=path,
                                                                key=f"sensors[{i}]"))
            for i, entry in enumerate(layout_entries(path))]


def layout_entries(path) -> list:
    """The `sensors` list of a layout file (a bare list, or a result.json, works too)."""
    data = read_yaml(path)
    if isinstance(data, list):
        data = {"sensors": data}
    if not isinstance(data, dict) or not isinstance(data.get("sensors"), list):
        raise ConfigError(path, "sensors", "expected a list of sensors")
    return data["sensors"]


def params_from_entry(sensor_type, entry, *, file, key: str, extra_keys=()) -> np.ndarray:
    """One layout entry as the type's physical parameters: each by its name, or `<name>_deg` for an angle;
    a result.json entry's `params` mapping is read instead when present."""
    if isinstance(entry, dict) and isinstance(entry.get("params"), dict):
        entry, extra_keys = entry["params"], ()
    if not isinstance(entry, dict):
        raise ConfigError(file, key, "expected a mapping of parameters")
    names = sensor_type.names
    values = []
    for name in names:
        if name in entry:
            v = entry[name]
        elif f"{name}_deg" in entry:
            v = entry[f"{name}_deg"]
            v = math.radians(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else v
        else:
            raise ConfigError(file, f"{key}.{name}", "missing (give it, or <name>_deg for an angle)")
        if not isinstance(v, (int, float)) or isinstance(v, bool):
            raise ConfigError(file, f"{key}.{name}", f"expected a number, got {v!r}")
        values.append(float(v))
    unknown = set(entry) - set(names) - {f"{n}_deg" for n in names} - set(extra_keys)
    if unknown:
        raise ConfigError(file, f"{key}.{sorted(unknown)[0]}", f"unknown key (known: {', '.join(names)})")
    return np.array(values)


def evaluate_layout(problem: Problem2D, sensors: list[PlacedSensor]) -> PlacementResult:
    value = score_layout(problem.evaluator, sensors)
    return PlacementResult(algorithm="evaluate", npde=value, sensors=sensors, evaluations=len(sensors),
                           iterations=0, wall_time_s=0.0, seed=-1, history=[])
