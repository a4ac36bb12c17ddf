"""`twin init` (issue 17, item 1): from a mesh and a view to a checked scenario, and on to a run, with no edits."""
import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from twin.cli import main

SLAB = 0.228  # m: a garage's floor slab stands this high in its scan


def write_obj(path: Path, boxes) -> None:
    """Axis-aligned boxes as one OBJ (metres, z up), no normals."""
    lines, n = [], 0
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    for lo, hi in boxes:
        for x in (lo[0], hi[0]):
            for y in (lo[1], hi[1]):
                for z in (lo[2], hi[2]):
                    lines.append(f"v {x} {y} {z}")
        lines += [f"f {n + a + 1} {n + b + 1} {n + c + 1} {n + d + 1}" for a, b, c, d in quads]
        n += 8
    path.write_text("\n".join(lines) + "\n")


def raised_room(path: Path) -> None:
    """A 5 m x 4 m room on a slab whose top is at z = SLAB, walls 2.5 m tall on it, a 0.6 m x 0.4 m picture on
    the north wall 1.5 m over the slab."""
    s = SLAB
    write_obj(path, [((-2.6, -2.1, 0.0), (2.6, 2.1, s)),  # the slab
                     ((-2.6, 2.0, s), (2.6, 2.1, s + 2.5)), ((-2.6, -2.1, s), (2.6, -2.0, s + 2.5)),
                     ((2.5, -2.0, s), (2.6, 2.0, s + 2.5)), ((-2.6, -2.0, s), (-2.5, 2.0, s + 2.5)),
                     ((-2.6, -2.1, s + 2.5), (2.6, 2.1, s + 2.6)),  # the ceiling
                     ((-0.3, 1.98, s + 1.3), (0.3, 2.0, s + 1.7))])  # the picture


def test_init_finds_a_raised_floor_and_writes_a_scenario_that_runs_unedited(tmp_path, capsys):
    mesh = tmp_path / "scan" / "room.obj"
    mesh.parent.mkdir()
    raised_room(mesh)
    out = tmp_path / "scenarios" / "room.yaml"
    view = ["--view-from", "0", "-0.5", str(SLAB + 1.5), "--view-at", "0", "1.98", str(SLAB + 1.5)]
    assert main(["init", str(mesh), *view, "--hfov", "20", "--resolution", "320", "240", "--out", str(out)]) == 0
    said = capsys.readouterr().out
    assert f"floor: z = {SLAB:.3f} in the mesh; the scene is moved by {-SLAB:+.3f} m" in said
    text = out.read_text()
    data = yaml.safe_load(text)
    assert data["environment"]["models"][0] == {"file": "../scan/room.obj", "xyz": [0.0, 0.0, -SLAB]}
    assert data["virtual_camera"]["pose"]["xyz"] == pytest.approx([0.0, -0.5, 1.5])  # moved with the scene
    assert sum(line.count("#") for line in text.splitlines()) >= 20  # each value says where it came from
    for entry in data["fleet"]:
        (x0, y0), (x1, y1) = entry["xy_bounds"]
        assert -2.5 < x0 < x1 < 2.5 and -2.0 < y0 < y1 < 2.0  # inside the walls, from the free space
        assert len(entry["starts"]) == entry["count"]
    # a second init does not overwrite what the first wrote
    assert main(["init", str(mesh), *view, "--out", str(out)]) == 2
    assert "exists already" in capsys.readouterr().err and out.read_text() == text
    # and the scenario runs as written: one drone covers the picture
    run = tmp_path / "run"
    assert main(["run", str(out), "--map", "known", "--no-meshcat", "--quiet", "--out", str(run),
                 "--scenario-text", "{region: {samples: 500}}"]) == 0
    rec = json.loads((run / "result.json").read_text())
    assert rec["npde"] <= 0.01 and rec["npde_out_of_sample"] <= 0.02


def test_starts_and_bounds_auto_in_any_scenario_are_free_apart_and_in_the_room(tmp_path):
    from twin.pipeline3d import build_problem3d
    from twin.scenario import load_scenario
    root = Path(__file__).resolve().parents[1]
    s = load_scenario(root / "scenarios/museum.yaml", override_text="{region: {samples: 100}, fleet: ["
                      "{type: ground, count: 4, xy_bounds: auto, starts: auto}, "
                      "{type: aerial, count: 4, xy_bounds: auto, starts: auto}]}")
    p = build_problem3d(s, seed=0)
    starts = [(t.kind, np.array(list(st[:-1]) + [np.radians(st[-1])])) for t in p.types for st in t.spec.starts]
    assert len(starts) == 8 and all(p.checker.free(k, q) for k, q in starts)
    from twin.motion.deconflict import robot_distance
    gaps = [robot_distance(a[0], a[1], b[0], b[1]) for i, a in enumerate(starts) for b in starts[i + 1:]]
    assert min(gaps) >= s.mission.robot_margin + 0.1 - 1e-9  # the margin and the clearance apart
    for t in p.types:  # the museum's room is 8 m x 6 m inside its walls: the bounds are inside them, and reach
        # them but for the body and its clearance (0.3-0.4 m) and a grid step
        assert -4.0 < t.lower[0] < -3.4 and 3.4 < t.upper[0] < 4.0 and -3.0 < t.lower[1] < -2.4 < 2.4 < t.upper[1] < 3.0


def test_auto_starts_for_no_robots_take_no_room_and_init_refuses_a_bad_view_in_one_line(tmp_path, capsys):
    from twin.free_space import auto_starts
    free = lambda kind, q: True
    taken = []
    assert auto_starts(free, "ground", 0, [-2, -2], [2, 2], np.eye(4), taken, 0.25) == [] and taken == []
    assert len(auto_starts(free, "ground", 2, [-2, -2], [2, 2], np.eye(4), taken, 0.25)) == 2 and len(taken) == 2
    mesh = tmp_path / "room.obj"
    raised_room(mesh)
    for argv, expected in ((["--hfov", "0"], "--hfov: must lie strictly between 0 and 180"),
                           (["--view-at", "0", "-0.5", "1.7"], "--view-at: must differ from --view-from")):
        assert main(["init", str(mesh), "--view-from", "0", "-0.5", "1.7", "--view-at", "0", "1.9", "1.7", *argv,
                     "--out", str(tmp_path / "s.yaml")]) == 2
        (line,) = capsys.readouterr().err.strip().splitlines()
        assert expected in line
    assert not (tmp_path / "s.yaml").exists()


def test_render_writes_what_the_draft_holds_and_no_yaml_aliases():
    from twin.init import draft, render
    d = draft(["scan/room.obj"], [0, 0, 1], [1, 1, 1], hfov=40, resolution=(640, 480), fleet="museum",
              out=Path("scenarios/room.yaml"), bounds=[[[0, 0], [1, 1]]] * 2,
              starts=[[[0.5, 0.5, 0.0]] * 4, [[0.5, 0.5, 1.0, 0.0]] * 4])
    d["region"]["samples"], d["optimiser"]["target_npde"] = 750, 0.02
    text = render(d, {"floor": 0.0, "shift": 0.0, "top": 3.0, "triangles": 12}, "museum")
    data = yaml.safe_load(text)
    assert "&id" not in text and "*id" not in text  # a repeated start is written out, not aliased
    assert data["region"]["samples"] == 750 and data["optimiser"]["target_npde"] == 0.02
    assert data["fleet"][1]["starts"] == [[0.5, 0.5, 1.0, 0.0]] * 4
