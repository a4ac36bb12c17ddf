"""`twin init`: a checked scenario from a user's meshes and a view (issue 17).

    twin init MESH... --view-from X Y Z --view-at X Y Z [--hfov DEG] [--fleet PRESET] --out FILE.yaml

From the meshes alone it finds the floor (a raised one too) and moves the scene so that it lies at z = 0, where
the ground robots stand; it takes the region from what the virtual camera sees, the robots' xy bounds from
the free space and their starts from free places behind the virtual camera (`free_space.py`). The file it writes
says what each value is and where it came from; it is then loaded and built as `twin check` does.
"""
from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from .typed_yaml import ConfigError, load_typed, raise_problems

KINECT = {"focal": 531.0, "pixel_size": [1.0, 1.0], "fov_deg": [62.0, 48.0], "range": [0.5, 5.0],
          "resolution": [640, 480]}  # the paper's robots' camera (Sec. VI-B)
# the paper's fleets (Sec. VI-B, and the car-door room of issue 3): (type, count, camera tilt in degrees)
PRESETS = {"museum": [("ground", 4, 0.0), ("aerial", 4, 0.0)],
           "building": [("ground", 4, 0.0), ("aerial", 4, 0.0)],
           "car_door": [("ground", 2, 0.0), ("ground", 2, 30.0)]}
SUBJECT_DEPTH_FACTOR = 1.25  # the region: what s_v sees up to this times the distance to what it looks at
AERIAL_CEILING_GAP = 0.5  # m: drones stay this far under the top of the scene
AERIAL_Z_MAX = 3.0  # m: and no higher (the paper's drones fly up to 3 m)


def _relative(path: Path, to: Path) -> str:
    return os.path.relpath(path.resolve(), to.resolve())


def draft(meshes, view_from, view_at, *, hfov: float, resolution, fleet: str, out: Path, shift: float = 0.0,
          bounds=None, starts=None, z_max: float = AERIAL_Z_MAX) -> dict:
    """The scenario as plain data: the meshes moved up by `shift` (m; minus the floor's height), the virtual
    camera at view_from looking at view_at (given in the meshes' frame), the preset's fleet with `bounds` and
    `starts` per entry ("auto" where not given)."""
    up = np.array([0.0, 0.0, shift])
    p_from, p_at = np.asarray(view_from, float) + up, np.asarray(view_at, float) + up
    w, h = resolution
    focal = 0.5 * w / math.tan(math.radians(hfov) / 2)
    depth = float(np.linalg.norm(p_at - p_from))
    fleet_data = []
    for k, (kind, count, tilt) in enumerate(PRESETS[fleet]):
        entry = {"type": kind, "count": count, "camera": dict(KINECT),
                 "camera_height": 0.45 if kind == "ground" else 0.1, "camera_tilt_deg": tilt, "clearance": 0.1,
                 "xy_bounds": bounds[k] if bounds else "auto", "starts": starts[k] if starts else "auto"}
        if kind == "aerial":
            entry["z_bounds"] = [0.5, round(z_max, 2)]
        fleet_data.append(entry)
    return {
        "name": out.stem, "description": f"twin init from {', '.join(Path(m).name for m in meshes)}", "seed": 0,
        "environment": {"models": [{"file": _relative(Path(m), out.parent), "xyz": [0.0, 0.0, round(shift, 4)]}
                                   for m in meshes]},
        "virtual_camera": {"camera": {"focal": round(focal, 1), "pixel_size": [1.0, 1.0], "fov_deg": hfov,
                                      "range": [0.1, round(SUBJECT_DEPTH_FACTOR * depth, 3)],
                                      "resolution": [int(w), int(h)]},
                           "pose": {"xyz": [round(float(v), 4) for v in p_from],
                                    "look_at": [round(float(v), 4) for v in p_at]}},
        "region": {"density": None, "samples": 2000},
        "fleet": fleet_data,
        "optimiser": {"algorithm": "cc", "target_npde": 0.01},
    }


def _geometry(data: dict, out: Path):
    from .pipeline3d import scene_geometry
    from .scenario import Scenario3d
    scenario = load_typed(Scenario3d, data, file=out)
    scenario.source_path = str(out.resolve())
    return scenario, scene_geometry(scenario, file=out)


def init_scenario(meshes, view_from, view_at, *, out, hfov: float = 60.0, resolution=(1280, 960),
                  fleet: str = "museum") -> tuple[str, dict]:
    """(YAML text, facts): the scenario for `meshes` seen from view_from towards view_at, with its comments.
    Raises ConfigError for a missing mesh or a fleet that does not fit."""
    from .free_space import FLOOR_MOVE_M, resolve_auto, scene_floor
    from .pipeline3d import virtual_camera_pose
    out = Path(out)
    for m in meshes:
        if not Path(m).is_file():
            raise ConfigError(m, "MESH", "no such file (give the scene's OBJ, glTF, SDF or URDF files)")
    if fleet not in PRESETS:
        raise ConfigError("--fleet", "", f"unknown preset {fleet!r} (known: {', '.join(PRESETS)})")
    if not 0 < hfov < 180:
        raise ConfigError("--hfov", "", f"must lie strictly between 0 and 180 degrees, got {hfov}")
    if np.allclose(view_from, view_at):
        raise ConfigError("--view-at", "", "must differ from --view-from (the point the view looks at)")
    data = draft(meshes, view_from, view_at, hfov=hfov, resolution=resolution, fleet=fleet, out=out)
    _, (_, _, V, F, scene) = _geometry(data, out)
    floor = scene_floor(scene, V, F)
    shift = 0.0 if floor is None or abs(floor) <= FLOOR_MOVE_M else -floor
    top = float(V[:, 2].max()) + shift
    z_max = max(1.0, min(AERIAL_Z_MAX, top - AERIAL_CEILING_GAP))
    data = draft(meshes, view_from, view_at, hfov=hfov, resolution=resolution, fleet=fleet, out=out, shift=shift,
                 z_max=z_max)
    scenario, (_, checker, V, F, scene) = _geometry(data, out)
    X_WV = virtual_camera_pose(scenario.virtual_camera)
    raise_problems(resolve_auto(scenario, checker.free, V, X_WV, file=out))
    data = draft(meshes, view_from, view_at, hfov=hfov, resolution=resolution, fleet=fleet, out=out, shift=shift,
                 z_max=z_max, bounds=[r.xy_bounds for r in scenario.fleet], starts=[r.starts for r in scenario.fleet])
    facts = {"floor": floor, "shift": shift, "top": top, "triangles": len(F)}
    return render(data, facts, fleet), facts


def write_scenario(meshes, view_from, view_at, *, out: Path, hfov: float, resolution, fleet: str,
                   force: bool = False) -> list[str]:
    """`twin init`: write the scenario (`init_scenario`) to `out`, then load and build it as `twin check` does;
    the lines to print. An existing `out` is kept unless `force`."""
    from .pipeline3d import build_problem3d
    from .scenario import load_scenario
    from .scenario_checks import scenario_summary
    if out.exists() and not force:
        raise ConfigError(out, "--out", "exists already; give another file or --force to replace it")
    out.parent.mkdir(parents=True, exist_ok=True)  # the meshes' paths are written relative to it
    text, facts = init_scenario(meshes, view_from, view_at, out=out, hfov=hfov, resolution=resolution,
                                fleet=fleet)
    out.write_text(text)
    lines = []
    if facts["shift"]:
        lines.append(f"floor: z = {facts['floor']:.3f} in the mesh; the scene is moved by {facts['shift']:+.3f} m in z")
    elif facts["floor"] is None:
        lines.append("floor: none found (no large horizontal surface with room above it; a mesh in other units or "
                     "with y up has none at z): the scene is left where it is")
    scenario = load_scenario(out)
    problem = build_problem3d(scenario, seed=scenario.seed, file=out)
    lines.append(f"wrote {out}: {scenario_summary(scenario)}; checked: {len(problem.F)} triangles, "
                 f"{problem.region.size} samples, every start free. Next: twin check {out} (the bound), "
                 f"twin run {out} --out DIR")
    return lines


def _flow(value) -> str:
    """A value in YAML's flow style, on one line (a string as JSON, which YAML reads alike)."""
    import json

    import yaml
    if isinstance(value, str):
        return json.dumps(value)
    class Plain(yaml.SafeDumper):  # a value repeated is written again, never as an anchor and alias
        def ignore_aliases(self, data):
            return True

    return yaml.dump(value, Dumper=Plain, default_flow_style=True, width=10_000).strip()


def render(data: dict, facts: dict, fleet: str) -> str:
    """The scenario as commented YAML: each value with what it is and where it came from."""
    vc, floor = data["virtual_camera"], facts["floor"]
    floor_note = ("no horizontal floor found: the scene is left where it is" if floor is None else
                  f"the floor found at z = {floor:.3f} in the mesh" + (", so the scene is moved to put it at z = 0 "
                                                                       "(ground robots stand there)"
                                                                       if facts["shift"] else ""))
    lines = [f"# Written by `twin init` from {len(data['environment']['models'])} mesh(es), "
             f"{facts['triangles']} triangles. Check it with `twin check`; run it with `twin run`.",
             f"name: {_flow(data['name'])}", f"description: {_flow(data['description'])}",
             "seed: 0  # the runs' seed (`twin run --seed N` overrides it)",
             "environment:", f"  models:  # {floor_note}"]
    for m in data["environment"]["models"]:
        lines += [f"    - file: {_flow(m['file'])}  # relative to this file", f"      xyz: {_flow(m['xyz'])}"]
    cam = vc["camera"]
    lines += ["virtual_camera:  # where the user wants to see from (--view-from, --view-at, moved with the scene)",
              f"  camera:  # --hfov {cam['fov_deg']} deg over {cam['resolution'][0]} px: f = (w/2) / tan(hfov/2); "
              "the vertical angle follows from the image's aspect",
              f"    {{focal: {cam['focal']}, pixel_size: {_flow(cam['pixel_size'])}, fov_deg: {cam['fov_deg']}, "
              f"range: {_flow(cam['range'])}, resolution: {_flow(cam['resolution'])}}}",
              f"    # range: the region is what it sees up to {SUBJECT_DEPTH_FACTOR} x the distance to --view-at",
              f"  pose: {{xyz: {_flow(vc['pose']['xyz'])}, look_at: {_flow(vc['pose']['look_at'])}}}",
              "region:  # what the virtual camera sees (eq. 9's samples); add `box: [xmin, ymin, zmin, xmax, ymax, "
              "zmax]` to keep part of it",
              "  density: null  # the virtual camera's own density (eq. 2): as sharp as its image; or px/m²",
              f"  samples: {data['region']['samples']}  # m of eq. (9)",
              f"fleet:  # preset `{fleet}` (twin init --fleet: {', '.join(PRESETS)}): the paper's Kinects"]
    for r in data["fleet"]:
        what = "a Create-like base" if r["type"] == "ground" else "a quadrotor"
        lines += [f"  - type: {r['type']}  # {what}", f"    count: {r['count']}",
                  f"    camera: {_flow(r['camera'])}",
                  f"    camera_height: {r['camera_height']}  # m: " +
                  ("optical centre above the floor" if r["type"] == "ground" else "below the body's centre"),
                  f"    camera_tilt_deg: {r['camera_tilt_deg']}", f"    clearance: {r['clearance']}  # m beyond its body"]
        if "z_bounds" in r:
            lines.append(f"    z_bounds: {_flow(r['z_bounds'])}  # m: up to {AERIAL_Z_MAX} m and "
                         f"{AERIAL_CEILING_GAP} m under the scene's top (z = {facts['top']:.2f})")
        lines += [f"    xy_bounds: {_flow(r['xy_bounds'])}  # where it fits in the scene (free space; `auto` "
                  "derives it again)",
                  f"    starts: {_flow(r['starts'])}  # free, apart, behind the virtual camera and facing it "
                  "(`auto` derives them again)"]
    lines += ["optimiser:  # the 3D defaults (patience 100, the refinement step on); the target below",
              f"  algorithm: {data['optimiser']['algorithm']}",
              f"  target_npde: {data['optimiser']['target_npde']}  # paper, 3D: stop below 1 %", ""]
    return "\n".join(lines)
