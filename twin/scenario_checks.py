"""Validation of a loaded scenario: the checks its types cannot express, each problem reported through
`need(...)` as "FILE: key.path: problem"; the validators return them all (`twin check` prints every one).

Apart from the dataclasses (scenario.py) so that the data reads as a plain specification and the rules on its
values sit in one place; `load_scenario` calls `validate` or `validate3d` once, on every file it loads.
"""
from __future__ import annotations

import math

from .scenario import CameraSpec, OptimiserSpec, Scenario, Scenario3d, the_viewers, viewer_keys
from .typed_yaml import Checks


ALGORITHMS = ("cc", "glob", "dgc", "greedy")


SCENE_KEYS = ("environment", "fleet", "virtual_camera", "region", "viewers")  # what the geometry is built from


def in_scene(problem) -> bool:
    """Is the problem in a key the scene's geometry is built from?"""
    return problem.key.split(".")[0].split("[")[0] in SCENE_KEYS


def scene_sound(problems: list) -> bool:
    """Can the scene's geometry be built and checked (starts, region) despite the file's problems: none is in
    the keys it is built from (a bad value there would be checked at its default)?"""
    return not any(map(in_scene, problems))


def validate(s: Scenario, *, file, earlier=()) -> list:
    """The checks types cannot express; returns every problem found (with the loader's, `earlier`), each a
    ConfigError naming the key. A check that needs another's value to be sound runs only when that one passed."""
    from .placement.polygon2d import polygon_problems

    need = Checks(file, earlier)
    cam = s.sensors.camera
    need(cam.focal > 0, "sensors.camera.focal", f"must be > 0, got {cam.focal}")
    if need(len(cam.pixel_size) == 2, "sensors.camera.pixel_size", "must be [u, v]"):
        need(all(v > 0 for v in cam.pixel_size), "sensors.camera.pixel_size", f"must be > 0, got {cam.pixel_size}")
    if need(isinstance(cam.fov_deg, list) and len(cam.fov_deg) == 2, "sensors.camera.fov_deg", "must be [Θ, Φ]"):
        need(all(0 < v < 180 for v in cam.fov_deg), "sensors.camera.fov_deg",
             f"each angle must lie strictly between 0 and 180 degrees, got {cam.fov_deg}")
    need(len(cam.range) == 2 and 0 <= cam.range[0] < cam.range[1], "sensors.camera.range",
         f"must be [near, far] with 0 <= near < far, got {cam.range}")
    need(s.seed >= 0, "seed", f"must be >= 0, got {s.seed}")
    bad = next((j for j, v in enumerate(s.region.vertices) if len(v) != 2), None)
    if need(bad is None, f"region.vertices[{bad}]",
            f"must be [x, y], got {s.region.vertices[bad] if bad is not None else ''}"):
        problems = polygon_problems(s.region.vertices) if s.region.vertices else ["is missing"]
        need(not problems, "region.vertices", f"the polygon {problems[0] if problems else ''}")
    need(s.region.density >= 0, "region.density", f"must be >= 0 px/m², got {s.region.density}")
    need(s.region.samples > 0, "region.samples", f"must be > 0, got {s.region.samples}")
    zb, zi = s.sensors.z_bounds, s.sensors.z_init
    if need(len(zb) == 2 and 0 < zb[0] < zb[1], "sensors.z_bounds",
            f"must be [low, high] with 0 < low < high, got {zb}"):
        need(len(zi) == 2 and zb[0] <= zi[0] <= zi[1] <= zb[1], "sensors.z_init",
             f"must be [low, high] inside z_bounds {zb}, got {zi}")
    need(s.sensors.max_count >= 1, "sensors.max_count", "must be >= 1")
    o = s.optimiser
    need(o.algorithm in ALGORITHMS, "optimiser.algorithm", f"must be one of {', '.join(ALGORITHMS)}, got {o.algorithm!r}")
    optimiser_checks(o, need)
    return need.found


def optimiser_checks(o: OptimiserSpec, need) -> None:
    """The optimiser's checks that 2D and 3D scenarios share (each checks its own `algorithm`)."""
    need(o.n >= 1, "optimiser.n", f"must be >= 1, got {o.n}")
    need(len(o.sigma0) == 2 and all(0 < v < math.inf for v in o.sigma0), "optimiser.sigma0",
         f"must be [metres, degrees], both > 0, got {o.sigma0}")
    need(len(o.gamma) == 2 and all(0 < v < math.inf for v in o.gamma), "optimiser.gamma",
         f"must be [metres, degrees], both > 0 (the refinement starts from it), got {o.gamma}")
    need(o.floor in ("std", "variance"), "optimiser.floor", f"must be 'std' or 'variance', got {o.floor!r}")
    need(o.species_init in ("random", "aimed"), "optimiser.species_init", "must be 'random' or 'aimed'")
    need(o.offspring >= 1, "optimiser.offspring", "must be >= 1")
    need(0 <= o.contribution_factor <= 1, "optimiser.contribution_factor",
         f"must lie in [0, 1] (T_c = factor / n), got {o.contribution_factor}")
    need(o.patience >= 1, "optimiser.patience", "must be >= 1")
    need(o.restarts >= 0, "optimiser.restarts", f"must be >= 0, got {o.restarts}")
    need(o.combination in ("max", "pnorm"), "optimiser.combination", f"must be 'max' or 'pnorm', got {o.combination!r}")
    need(o.p >= 1, "optimiser.p", "must be >= 1")
    need(o.target_npde is None or 0 <= o.target_npde < 1, "optimiser.target_npde",
         f"must be null or lie in [0, 1), got {o.target_npde}")


# --- 3D scenarios (Sec. VI-B, VII) -----------------------------------------------------------------------------

ROBOT_TYPES = ("ground", "aerial")


def validate3d(s: Scenario3d, *, file, earlier=()) -> list:
    """The checks types cannot express, for a 3D scenario (files are checked when the diagram is built); returns
    every problem found, with the loader's (`earlier`), as `validate` does."""
    need = Checks(file, earlier)
    the_viewers(s)

    need(s.seed >= 0, "seed", f"must be >= 0, got {s.seed}")

    def camera_ok(cam: CameraSpec, key: str):
        need(cam.focal > 0, f"{key}.focal", f"must be > 0, got {cam.focal}")
        need(len(cam.pixel_size) == 2 and all(v > 0 for v in cam.pixel_size), f"{key}.pixel_size",
             f"must be [u, v] > 0, got {cam.pixel_size}")
        if not isinstance(cam.fov_deg, list):  # one horizontal angle: the loader derives the vertical one
            need(0 < cam.fov_deg < 180, f"{key}.fov_deg",
                 f"must lie strictly between 0 and 180 degrees, got {cam.fov_deg}")
            need(cam.resolution is not None and len(cam.resolution) == 2 and min(cam.resolution) >= 2,
                 f"{key}.fov_deg", "one angle is the horizontal field of view; the vertical one needs "
                 "`resolution: [width, height]` (or give both angles, [horizontal, vertical])")
        else:
            need(len(cam.fov_deg) == 2 and all(0 < v < 180 for v in cam.fov_deg), f"{key}.fov_deg",
                 f"must be [Θ, Φ] strictly between 0 and 180 degrees, got {cam.fov_deg}")
        need(len(cam.range) == 2 and 0 <= cam.range[0] < cam.range[1], f"{key}.range",
             f"must be [near, far] with 0 <= near < far, got {cam.range}")
        need(cam.resolution is None or (len(cam.resolution) == 2 and min(cam.resolution) >= 2),
             f"{key}.resolution", f"must be [width, height] >= 2 px, got {cam.resolution}")

    need(bool(s.environment.models or s.environment.boxes), "environment", "is empty: give models or boxes")
    for i, m in enumerate(s.environment.models):
        need(bool(m.file), f"environment.models[{i}].file", "is missing")
        need(len(m.xyz) == 3 and len(m.rpy_deg) == 3, f"environment.models[{i}]", "xyz and rpy_deg need 3 values")
        need(m.scale > 0, f"environment.models[{i}].scale", "must be > 0")
    for i, b in enumerate(s.environment.boxes):
        need(len(b.size) == 3 and all(v > 0 for v in b.size), f"environment.boxes[{i}].size",
             f"must be 3 positive lengths, got {b.size}")
    need(len(s.fleet) > 0 and sum(r.count for r in s.fleet) > 0, "fleet", "is empty: give at least one robot")
    for i, r in enumerate(s.fleet):
        key = f"fleet[{i}]"
        known = need(r.type in ROBOT_TYPES, f"{key}.type",
                     f"unknown robot type {r.type!r} (known: {', '.join(ROBOT_TYPES)})")
        need(r.count >= 0, f"{key}.count", "must be >= 0")
        camera_ok(r.camera, f"{key}.camera")
        need(len(r.z_bounds) == 2 and 0 < r.z_bounds[0] < r.z_bounds[1], f"{key}.z_bounds",
             f"must be [low, high] with 0 < low < high, got {r.z_bounds}")
        if isinstance(r.xy_bounds, str):
            need(r.xy_bounds == "auto", f"{key}.xy_bounds", f"must be [[xmin, ymin], [xmax, ymax]] or auto, got "
                 f"{r.xy_bounds!r}")
        else:
            need(not r.xy_bounds or (len(r.xy_bounds) == 2 and all(len(v) == 2 for v in r.xy_bounds) and
                                     r.xy_bounds[0][0] < r.xy_bounds[1][0] and r.xy_bounds[0][1] < r.xy_bounds[1][1]),
                 f"{key}.xy_bounds", "must be [[xmin, ymin], [xmax, ymax]] with min < max, or auto")
        dims = 3 if r.type == "ground" else 4
        if isinstance(r.starts, str):
            need(r.starts == "auto", f"{key}.starts", f"must be a list of [x, y, (z,) yaw_deg] or auto, got "
                 f"{r.starts!r}")
        elif known and need(not r.starts or len(r.starts) == r.count, f"{key}.starts",
                            f"needs one start per robot ({r.count})"):  # a start's length depends on the type
            for j, st in enumerate(r.starts):
                need(len(st) == dims, f"{key}.starts[{j}]", f"a {r.type} start is {dims} numbers")
    for k, v in enumerate(s.viewers):
        cam_key, region_key = viewer_keys(s, k)
        camera_ok(v.camera, f"{cam_key}.camera")
        p = v.pose
        need(len(p.xyz) == 3, f"{cam_key}.pose.xyz", "needs 3 values")
        need((p.look_at is None) != (p.rpy_deg is None), f"{cam_key}.pose", "give exactly one of look_at, rpy_deg")
        if p.look_at is not None:
            need(len(p.look_at) == 3 and any(a != b for a, b in zip(p.look_at, p.xyz)), f"{cam_key}.pose.look_at",
                 "needs 3 values, away from xyz")
        rg = v.region
        need(rg.density is None or rg.density >= 0, f"{region_key}.density", f"must be >= 0 px/m², got {rg.density}")
        need(rg.samples > 0, f"{region_key}.samples", "must be > 0")
        need(rg.box is None or (len(rg.box) == 6 and all(rg.box[k] < rg.box[k + 3] for k in range(3))),
             f"{region_key}.box", "must be [xmin, ymin, zmin, xmax, ymax, zmax] with min < max")
        need(not rg.all_surfaces or rg.box is not None, f"{region_key}.all_surfaces", f"needs {region_key}.box")
        need(v.weight > 0, f"viewers[{k}].weight", f"must be > 0, got {v.weight}")
    o = s.optimiser
    need(o.algorithm in ("cc", "glob"), "optimiser.algorithm", f"3D supports cc and glob, got {o.algorithm!r}")
    optimiser_checks(o, need)
    ms = s.mission
    for key in ("map_resolution", "cc_iterations", "max_rounds", "max_sim_time_s", "capture_period_s", "step_s",
                "ground_speed", "aerial_speed", "acceleration", "yaw_rate_deg"):
        need(getattr(ms, key) > 0, f"mission.{key}", f"must be > 0, got {getattr(ms, key)}")
    need(ms.robot_margin >= 0, "mission.robot_margin", f"must be >= 0, got {ms.robot_margin}")
    need(ms.map_density_margin >= 1.0, "mission.map_density_margin", f"must be >= 1, got {ms.map_density_margin}")
    need(ms.lidar_height is None or 0 < ms.lidar_height < 0.5, "mission.lidar_height",
         f"must be null or within the ground robot's body (0, 0.5) m, got {ms.lidar_height}")
    return need.found


def scenario_summary(s) -> str:
    """What a scenario holds, in one line (`twin check`'s and `twin init`'s)."""
    if isinstance(s, Scenario3d):
        fleet = ", ".join(f"{r.count} {r.type}" for r in s.fleet)
        if len(s.viewers) > 1:
            return (f"{s.name}: {len(s.environment.models)} models, {len(s.environment.boxes)} boxes, fleet {fleet}, "
                    f"{len(s.viewers)} viewers, {sum(v.region.samples for v in s.viewers)} samples")
        req = "the virtual camera's density" if s.region.density is None else f"{s.region.density / 1e6:g} Mpx/m²"
        return (f"{s.name}: {len(s.environment.models)} models, {len(s.environment.boxes)} boxes, fleet {fleet}, "
                f"{req}, {s.region.samples} samples")
    import shapely
    area = shapely.Polygon(s.region.vertices).area
    return (f"{s.name}: polygon of {len(s.region.vertices)} vertices, {area:.2f} m², "
            f"{s.region.density / 1e6:g} Mpx/m², {s.region.samples} samples, optimiser {s.optimiser.algorithm}")
