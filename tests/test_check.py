"""`twin check` (issue 17, item 2): every problem at once, each with its way out, and what a run can expect."""
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from twin.checks import region_seen_fraction
from twin.cli import main
from twin.free_space import floor_height, free_space_grid, nearest_free
from twin.placement.camera import Camera
from twin.placement.visibility import ray_scene

ROOT = Path(__file__).resolve().parents[1]


def box_mesh(lo, hi):
    """The 12 triangles of an axis-aligned box."""
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    V = np.array([[x, y, z] for x in (x0, x1) for y in (y0, y1) for z in (z0, z1)], float)
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    return V, np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))])


def mesh(*boxes):
    Vs, Fs, n = [], [], 0
    for lo, hi in boxes:
        v, f = box_mesh(lo, hi)
        Vs.append(v)
        Fs.append(f + n)
        n += len(v)
    V, F = np.vstack(Vs), np.vstack(Fs)
    return ray_scene(V, F), V, F


def write(tmp_path, data, name="s.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return path


def test_the_floor_is_the_lowest_large_level_with_room_above_it_raised_or_not():
    room = [((-3, -3, -0.1), (3, 3, 0.0)), ((-3, -3, 3.0), (3, 3, 3.1))]  # floor slab and ceiling slab
    table = ((0, 0, 0.7), (0.8, 0.6, 0.75))
    assert floor_height(*mesh(*room, table)) == pytest.approx(0.0)  # not the slab's underside, not the table
    raised = [((-3, -3, 0.0), (3, 3, 0.3)), ((-3, -3, 3.0), (3, 3, 3.1))]  # a garage's slab, 0.3 m up
    assert floor_height(*mesh(*raised, table)) == pytest.approx(0.3)
    assert floor_height(*mesh(((-1, -1, 1.0), (1, 1, 1.1))), below=0.5) is None  # nothing under 0.5 m


def test_a_scanned_floor_spread_over_several_centimetres_is_one_level():
    """A floor whose 0.2 m tiles lie at heights spread uniformly over ±2.4 cm (a scan's noise): in 1 cm bins
    no bin holds a quarter of the ceiling's area, so without merging neighbours the roof would be the floor."""
    rng = np.random.default_rng(0)
    Vs, Fs = [], []
    for i, x in enumerate(np.arange(-3, 3, 0.2)):
        for j, y in enumerate(np.arange(-3, 3, 0.2)):
            z = rng.uniform(-0.024, 0.024)
            Vs.append([[x, y, z], [x + 0.2, y, z], [x + 0.2, y + 0.2, z], [x, y + 0.2, z]])
            n = 4 * (len(Vs) - 1)
            Fs += [[n, n + 1, n + 2], [n, n + 2, n + 3]]
    cv, cf = box_mesh((-3, -3, 3.0), (3, 3, 3.1))  # the ceiling slab: its top is as large as the floor
    V = np.vstack([np.concatenate(Vs), cv])
    F = np.vstack([np.array(Fs), cf + 4 * len(Vs)])
    assert floor_height(ray_scene(V, F), V, F) == pytest.approx(0.0, abs=0.02)


def test_the_share_of_a_region_box_the_virtual_camera_sees():
    # a wall 4 m ahead, its face the plane y = 4; a partition 1 m in front of its left half
    scene, V, F = mesh(((-1, 4, 0), (1, 4.1, 2)), ((-1.5, 2.9, -1), (0, 3.0, 3)))
    cam = Camera(focal=500, pixel_size=(1, 1), fov_deg=(90, 90), range=(0.1, 20))
    X_WV = np.eye(4)
    X_WV[:3, :3] = [[1, 0, 0], [0, 0, 1], [0, -1, 0]]  # columns: x_V = x, y_V down, z_V along +y
    X_WV[:3, 3] = [0, 0, 1]
    box = [-1, 3.99, 0, 1, 4.01, 2]  # the wall's face only
    assert region_seen_fraction(scene, V, F, cam, X_WV, box) == pytest.approx(0.5, abs=0.05)
    narrow = Camera(focal=500, pixel_size=(1, 1), fov_deg=(2 * math.degrees(math.atan(0.5 / 4)), 90), range=(0.1, 20))
    # the right half is free; a narrow camera sees x in [-0.5, 0.5] of it, the part right of the partition
    assert region_seen_fraction(scene, V, F, narrow, X_WV, box) == pytest.approx(0.25, abs=0.05)


def test_the_nearest_free_position_and_the_free_space_grid_use_the_exact_check():
    inside = lambda kind, q: not (abs(q[0]) < 1.0 and abs(q[1]) < 1.0)  # a 2 m square obstacle
    q = nearest_free(inside, "ground", [0.2, 0.0, 0.5], step=0.1)
    assert q is not None and inside("ground", q) and q[2] == 0.5 and 0.8 - 1e-9 <= math.hypot(*q[:2]) <= 1.2
    assert nearest_free(lambda kind, q: False, "ground", [0, 0, 0], reach=0.5) is None
    xs, ys, mask = free_space_grid(inside, "ground", [-2, -2], [2, 2], step=0.5)
    assert mask.shape == (9, 9) and not mask[4, 4] and mask[0, 0] and mask.sum() == 81 - 9


def test_check_lists_every_problem_of_a_file_and_run_names_the_first(tmp_path, capsys):
    data = yaml.safe_load((ROOT / "scenarios/museum.yaml").read_text())
    data["seed"] = -1
    data["region"]["samples"] = 0
    data["optimiser"]["colour"] = "red"
    data["fleet"][0]["camera"]["focal"] = "ten"
    data["fleet"][1]["camera"]["pixel_size"] = [1.0, math.inf]
    data["mission"] = {"step_s": math.nan}
    path = write(tmp_path, data)
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert "is checked once" in err.pop(0)  # bad fleet and region values: the scene waits for them
    keys = ["fleet[0].camera.focal", "optimiser.colour", "mission.step_s", "fleet[1].camera.pixel_size[1]",
            "seed", "region.samples"]
    assert len(err) == len(keys) and all(line.startswith(f"twin: error: {path}: ") for line in err)
    assert sorted(line.split(": ")[3] for line in err) == sorted(keys)
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "fleet[0].camera.focal: expected a number" in line and f"(and {len(keys) - 1} more problems" in line


def test_check_names_every_start_inside_an_obstacle_with_the_floor_and_the_nearest_free_position(tmp_path, capsys):
    data = yaml.safe_load((ROOT / "scenarios/raised_floor.yaml").read_text())
    data["environment"]["models"][0]["file"] = str(ROOT / "models/raised_floor/raised_floor.sdf")
    data["fleet"].append({**data["fleet"][0], "type": "ground", "count": 2, "camera_height": 0.45,
                          "starts": [[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]]})
    data["fleet"][1].pop("z_bounds")
    path = write(tmp_path, data)
    assert main(["check", str(path), "--no-bound"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "fleet[1].starts[0]" in err[0] and "fleet[1].starts[1]" in err[1]
    assert all("the scene's floor is at z = 0.300" in line and "move the model by -0.300 m in z" in line
               for line in err)
    # lowered by what the message says, the same starts are free: the check is happy
    data["environment"]["models"][0]["xyz"] = [0.0, 0.0, -0.3]
    data["virtual_camera"]["pose"] = {"xyz": [0.0, -1.2, 0.3], "look_at": [0.0, 1.3, 0.3]}
    data["region"]["box"] = [-0.31, 1.28, 0.01, 0.31, 1.31, 0.61]
    assert main(["check", write(tmp_path, data, "lowered.yaml").as_posix(), "--no-bound"]) == 0
    out = capsys.readouterr().out
    assert "floor: z = 0.000" in out and "the virtual camera sees" in out


def test_check_lists_the_files_and_the_scenes_problems_in_one_pass(tmp_path, capsys):
    """A bad optimiser value, a start inside the slab and a region box holding no surface: three lines at once.
    A bad value in the fleet leaves the scene unchecked (it would be checked at the value's default), and says so."""
    data = yaml.safe_load((ROOT / "scenarios/raised_floor.yaml").read_text())
    data["environment"]["models"][0]["file"] = str(ROOT / "models/raised_floor/raised_floor.sdf")
    data["optimiser"]["patience"] = 0
    data["fleet"][0]["starts"][1] = [0.0, -1.8, 0.2, 90.0]  # in the slab (its top at z = 0.3)
    data["region"]["box"] = [-0.31, 1.28, 2.95, 0.31, 1.31, 2.99]  # under the ceiling, in front of no surface
    path = write(tmp_path, data)
    assert main(["check", str(path), "--no-bound"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert sorted(line.split(": ")[3] for line in err) == ["fleet[0].starts[1]", "optimiser.patience", "region.box"]
    data["fleet"][0]["count"] = "three"
    assert main(["check", write(tmp_path, data, "fleet.yaml").as_posix(), "--no-bound"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert [line.split(": ")[3] for line in err if line.startswith("twin: error")] == ["fleet[0].count",
                                                                                      "optimiser.patience"]
    assert any("is checked once" in line for line in err)


def test_check_gives_the_candidates_bound_and_says_when_the_target_lies_under_it(tmp_path, capsys):
    data = yaml.safe_load((ROOT / "scenarios/single_picture.yaml").read_text())
    data["environment"]["models"][0]["file"] = str(ROOT / "models/single_picture/single_picture.sdf")
    data["region"]["samples"] = 300
    png = tmp_path / "free.png"
    assert main(["check", str(write(tmp_path, data)), "--bound-candidates", "100", "--free-space", str(png)]) == 0
    out = capsys.readouterr().out
    assert "per robot type gets below NPDE 0.0000" in out and "lies under" not in out
    assert png.stat().st_size > 10_000
    data["region"]["density"] = 5e6  # 5 Mpx/m²: a Kinect gives that only nearer than its 0.5 m minimum range
    assert main(["check", str(write(tmp_path, data)), "--bound-candidates", "100"]) == 0
    out = capsys.readouterr().out
    bound = float(out.split("gets below NPDE ")[1].split()[0])
    assert bound > 0.9 and "the target 0.01 lies under this bound" in out  # no pose within 0.5 m gives it
