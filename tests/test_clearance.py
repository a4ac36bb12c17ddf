"""Exact collision checks (plant/clearance.py): the robots' own bodies against boxes and meshes, analytic cases."""
import json
from pathlib import Path

import numpy as np
import pytest

from twin.plant.bodies import BODIES
from twin.plant.clearance import FLOOR_TOLERANCE, ClearanceChecker
from twin.plant.diagram import build_twin
from twin.plant.geometry import box_triangles
from twin.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
R = BODIES["ground"].radius  # 0.2 m


def write_obj(path: Path, boxes) -> str:
    """One OBJ of several boxes ((centre, size) pairs): a non-convex mesh when they stand apart."""
    lines, n = [], 0
    for centre, size in boxes:
        V, F = box_triangles(size)
        lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in V + np.asarray(centre)]
        lines += [f"f {a + 1 + n} {b + 1 + n} {c + 1 + n}" for a, b, c in F]
        n += len(V)
    path.write_text("\n".join(lines) + "\n")
    return str(path)


def checker_with(boxes=(), meshes=(), clearance=0.1):
    """The single-picture room (wall faces at |x| = 3, |y| = 2.5) plus `boxes` (centre, size) and OBJ `meshes`."""
    text = {"environment": {
        "models": [{"file": "package://twin_models/single_picture/single_picture.sdf"}]
        + [{"file": m, "name": f"mesh{i}"} for i, m in enumerate(meshes)],
        "boxes": [{"name": f"b{i}", "size": list(s), "xyz": list(c)} for i, (c, s) in enumerate(boxes)]},
        "fleet": [{"type": "ground", "count": 1, "clearance": clearance, "starts": [[-2.0, -1.8, 90.0]]},
                  {"type": "aerial", "count": 1, "clearance": clearance, "starts": [[2.0, -1.8, 1.0, 90.0]]}]}
    scenario = load_scenario(ROOT / "scenarios/single_picture.yaml", override_text=json.dumps(text))
    return ClearanceChecker(build_twin(scenario), {"ground": clearance, "aerial": clearance})


def gap_is(c, kind, params, gap, tol=1e-4):
    """The body grown by gap - tol is free and by gap + tol is not: the checker sees the gap to 0.1 mm."""
    r = BODIES[kind].radius
    return c.free(kind, params, need=r + gap - tol) and not c.free(kind, params, need=r + gap + tol)


@pytest.mark.parametrize("height", [0.08, 0.10, 0.12])
def test_a_low_brick_under_the_robots_body_is_an_obstacle(height):
    # issue 16: a 0.2 x 0.2 m brick, the robot's centre 0.25 m from the brick's: the body overlaps it by 5 cm
    c = checker_with(boxes=[((0.0, 0.0, height / 2), (0.2, 0.2, height))])
    assert not c.free("ground", [0.25, 0.0, 0.0], need=R)  # contact
    assert not c.free("ground", [0.25, 0.0, 0.0])  # with the clearance
    # 0.35 m: 5 cm apart; free as a body, not with 10 cm of clearance; 0.45 m: free with it
    assert c.free("ground", [0.35, 0.0, 0.0], need=R) and not c.free("ground", [0.35, 0.0, 0.0])
    assert c.free("ground", [0.45, 0.0, 0.0])
    assert gap_is(c, "ground", [0.35, 0.0, 0.0], 0.05)
    assert c.clearance("ground", [0.35, 0.0, 0.0]) == pytest.approx(0.05, abs=0.002)
    assert c.clearance("ground", [0.25, 0.0, 0.0]) == 0.0 and c.clearance("ground", [1.5, -1.0, 0.0]) == 0.5


def test_nothing_under_the_floor_tolerance_is_an_obstacle():
    below, above = FLOOR_TOLERANCE - 0.005, FLOOR_TOLERANCE + 0.005  # a mat, then a kerb just over it
    c = checker_with(boxes=[((0.0, 0.0, below / 2), (1.0, 1.0, below)), ((0.0, 1.5, above / 2), (1.0, 0.5, above))])
    assert c.free("ground", [0.0, 0.0, 0.0])  # standing on the mat
    assert not c.free("ground", [0.0, 1.5, 0.0], need=R)  # on the kerb


def test_meshes_are_checked_exactly_not_as_their_convex_hull(tmp_path):
    # two bricks 1 m apart in one OBJ (perception geometry only): their hull would fill the gap between them
    obj = write_obj(tmp_path / "pair.obj", [((-0.6, 0.0, 0.04), (0.2, 0.2, 0.08)), ((0.6, 0.0, 0.04), (0.2, 0.2, 0.08))])
    c = checker_with(meshes=[obj])
    assert c.free("ground", [0.0, 0.0, 0.0])  # 0.3 m from each brick's face
    assert gap_is(c, "ground", [0.0, 0.0, 0.0], 0.3)
    assert not c.free("ground", [0.35, 0.0, 0.0], need=R)  # 5 cm into the right brick
    assert gap_is(c, "ground", [0.2, 0.0, 0.0], 0.1)


def test_an_aerial_robots_sphere_keeps_its_clearance_from_walls_and_meshes(tmp_path):
    obj = write_obj(tmp_path / "block.obj", [((0.0, 0.0, 1.0), (0.4, 0.4, 0.4))])
    c = checker_with(meshes=[obj])
    r = BODIES["aerial"].radius
    gap = 0.2 + r  # the block's face at x = 0.2
    assert c.free("aerial", [gap + 0.01, 0.0, 1.0, 0.0], need=r)
    assert not c.free("aerial", [gap - 0.01, 0.0, 1.0, 0.0], need=r)
    assert not c.free("aerial", [gap + 0.05, 0.0, 1.0, 0.0])  # 5 cm < its 10 cm clearance
    assert gap_is(c, "aerial", [gap + 0.05, 0.0, 1.0, 0.0], 0.05)
    # the room's east wall (a box, its face at x = 3.0)
    assert c.free("aerial", [2.99 - r, 0.0, 1.0, 0.0], need=r) and not c.free("aerial", [3.01 - r, 0.0, 1.0, 0.0], need=r)


def test_a_move_past_a_brick_is_caught_between_two_free_poses():
    c = checker_with(boxes=[((0.0, 0.0, 0.04), (0.2, 0.2, 0.08))])
    a, b = [-0.5, 0.0, 0.0], [0.5, 0.0, 0.0]  # both ends 0.2 m clear of the brick; the way between runs over it
    assert c.free("ground", a, need=R) and c.free("ground", b, need=R)
    assert not c.swept_free("ground", a, b, need=R)
    # a move beside it, 5 cm clear all the way: free when the move is short, refused (early) when long
    assert all(c.swept_free("ground", [x, 0.35, 0.0], [x + 0.04, 0.35, 0.0], need=R) for x in np.arange(-1, 1, 0.04))
    assert not c.swept_free("ground", [-1.0, 0.35, 0.0], [1.0, 0.35, 0.0], need=R)


def test_a_convex_shape_is_a_solid_and_a_mesh_a_surface(tmp_path):
    # Drake's Convex is the hull of its mesh, a solid: a body wholly inside it collides. A Mesh is checked as its
    # triangles (the stated limit): the same body inside a closed mesh larger than itself touches nothing.
    import coal
    from pydrake.geometry import Convex, Mesh
    from twin.plant.clearance import coal_geometry
    obj = write_obj(tmp_path / "cube.obj", [((0.0, 0.0, 0.0), (2.0, 2.0, 2.0))])
    ball = coal.Sphere(0.2)

    def hits(shape, p):
        res = coal.CollisionResult()
        return coal.collide(coal_geometry(shape), coal.Transform3s(), ball,
                            coal.Transform3s(np.eye(3), np.asarray(p, float)), coal.CollisionRequest(), res) > 0

    assert hits(Convex(obj), [0, 0, 0]) and hits(Convex(obj), [1.1, 0, 0]) and not hits(Convex(obj), [1.3, 0, 0])
    assert not hits(Mesh(obj), [0, 0, 0]) and hits(Mesh(obj), [1.1, 0, 0])
