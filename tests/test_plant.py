"""The 3D twin on Drake: diagrams build and render, visibility backends agree, walls occlude, poses are free."""
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from twin.cli import main
from twin.pipeline3d import build_problem3d, look_at, run_placement3d
from twin.placement.camera import Camera
from twin.placement.cost import Sensor
from twin.placement.visibility import DepthImageVisibility, EmbreeVisibility
from twin.plant.diagram import build_twin
from twin.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS_3D = [p for p in sorted((ROOT / "scenarios").glob("*.yaml")) if "environment" in p.read_text()]
KINECT = Camera(531.0, (1.0, 1.0), (62.0, 48.0), (0.5, 5.0))


@pytest.fixture(scope="module")
def museum():
    return build_problem3d(load_scenario(ROOT / "scenarios/museum.yaml"), seed=0)


@pytest.mark.parametrize("path", SCENARIOS_3D, ids=lambda p: p.name)
def test_every_3d_scenario_builds_and_every_robot_renders(path):
    scenario = load_scenario(path)
    twin = build_twin(scenario, sensor_max_width=160)
    ctx = twin.diagram.CreateDefaultContext()
    assert len(twin.robots) == sum(r.count for r in scenario.fleet)
    for r in twin.robots:
        rgb = np.asarray(twin.diagram.GetOutputPort(f"{r.name}_rgb").Eval(ctx).data)
        depth = np.asarray(twin.diagram.GetOutputPort(f"{r.name}_depth").Eval(ctx).data)
        assert rgb.shape[2] == 4 and rgb[:, :, :3].std() > 0
        assert depth.shape[:2] == rgb.shape[:2]


# the robustness suite's awkward scenes (issue 15), the two real scenes and the building's portrait variant
SUITE_3D = ("single_picture", "picture_partition", "edge_of_reach", "raised_floor", "two_parts",
            "collapsed_industrial", "warehouse", "building_portrait")


def test_the_suite_is_smoke_tested_and_every_scene_file_is_in_the_repository():
    """The smoke tests above cover every suite scene; no scenario needs a file outside the checkout (the real
    scenes once came from ../shared), and each mesh not generated here keeps its LICENSE.txt beside it."""
    assert set(SUITE_3D) <= {p.stem for p in SCENARIOS_3D}
    for path in SCENARIOS_3D:
        for m in load_scenario(path).environment.models:
            package = "package://twin_models/"
            f = (ROOT / "models" / m.file[len(package):] if m.file.startswith(package) else path.parent / m.file)
            f = f.resolve()
            assert f.is_file() and ROOT in f.parents, f"{path.name}: {m.file}"
            if f.suffix == ".obj":
                assert (f.parent / "LICENSE.txt").is_file(), f"{path.name}: {m.file} has no LICENSE.txt"


def random_free_poses(problem, n, rng):
    poses = []
    while len(poses) < n:
        t = problem.types[rng.integers(len(problem.types))]
        p = t.sample_initial(rng)
        # aim roughly at the region so that the comparison covers samples in view
        target = problem.region.points_W[rng.integers(problem.region.size)]
        p[-1] = math.atan2(target[1] - p[1], target[0] - p[0])
        poses.append((t, p))
    return poses


def off_depth_edges(render_depth, camera, X_WC, points_W, tolerance: float = 0.05) -> np.ndarray:
    """(N,) bool: the samples whose pixel and its 8 neighbours in the rendered depth image lie within
    `tolerance` m of one another. At a depth edge a pixel's one depth stands for surfaces metres apart, so
    there the image backend may judge a sample differently from an exact ray: the comparison leaves them out."""
    depth, fx, fy, cx, cy = render_depth(camera, X_WC)
    d = np.where(np.isfinite(depth), depth, 1e3)
    p_C = (points_W - X_WC[:3, 3]) @ X_WC[:3, :3]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.floor(fx * p_C[:, 0] / p_C[:, 2] + cx + 0.5).astype(np.int64)
        v = np.floor(fy * p_C[:, 1] / p_C[:, 2] + cy + 0.5).astype(np.int64)
    h, w = d.shape
    u, v = np.clip(u, 1, w - 2), np.clip(v, 1, h - 2)
    patch = np.stack([d[v + dv, u + du] for dv in (-1, 0, 1) for du in (-1, 0, 1)])
    return patch.max(axis=0) - patch.min(axis=0) <= tolerance


@pytest.mark.parametrize("path", SCENARIOS_3D, ids=lambda p: p.name)
def test_embree_and_rendered_depth_agree_on_99_percent_of_samples(path):
    """Off the depth image's edges (`off_depth_edges`), the two visibility backends agree on 99 % of the
    samples in view, over 12 poses aimed at the region or more, until over 1000 such samples are compared."""
    from twin.pipeline3d import DrakeDepthRenderer
    from twin.placement.camera import pixel_density
    p = build_problem3d(load_scenario(path), seed=0)
    render = DrakeDepthRenderer(p.twin, p.checker.query)
    reference = DepthImageVisibility(render, p.region.points_W, p.region.normals_W)
    fast = EmbreeVisibility(p.V, p.F, p.region.points_W, p.region.normals_W)
    rng = np.random.default_rng(0)
    agree, total, poses = 0, 0, 0
    while (total <= 1000 or poses < 12) and poses < 96:  # 12 poses at least, more until 1000 compared
        (t, params), = random_free_poses(p, 1, rng)
        X_WC, poses = t.X_WC(params), poses + 1
        compared = (pixel_density(t.camera, X_WC, p.region.points_W, p.region.normals_W) > 0) & \
            off_depth_edges(render, t.camera, X_WC, p.region.points_W + 2e-3 * p.region.normals_W)
        a, b = fast(t.camera, X_WC)[compared], reference(t.camera, X_WC)[compared]
        agree += int((a == b).sum())
        total += int(compared.sum())
    assert total > 1000
    assert agree / total >= 0.99


@pytest.mark.parametrize("backend", ["embree", "render"])
def test_culled_and_batched_densities_equal_the_full_product(backend):
    """Issue 18: `densities` asks v only where d > 0 and batches the poses; eq. (2) must not change by one
    bit against d(s, p) * v(s, p) over every sample, for either backend, one pose or many, mixed cameras."""
    from twin.placement.camera import pixel_density
    p = build_problem3d(load_scenario(ROOT / "scenarios" / "museum.yaml"), seed=0, backend=backend)
    ev = p.evaluator
    narrow = dataclasses.replace(p.types[0].camera, fov_deg=(40.0, 30.0))  # a second camera, every third pose
    sensors = [Sensor(narrow if k % 3 == 0 else t.camera, t.X_WC(q))
               for k, (t, q) in enumerate(random_free_poses(p, 10, np.random.default_rng(3)))]
    full = np.array([np.where(ev.visibility(s.camera, s.X_WC), pixel_density(s.camera, s.X_WC, p.region.points_W,
                                                                             p.region.normals_W), 0.0)
                     for s in sensors])
    assert (full > 0).any(axis=1).sum() >= 5  # most poses see part of the region: the test compares something
    batched = ev.densities(sensors)
    assert np.array_equal(batched, full)
    assert np.array_equal(np.array([ev.density(s) for s in sensors]), full)
    assert ev.densities([]).shape == (0, p.region.size)


def wall_scene(tmp_path, wall_as: str = "box"):
    """A floor patch seen from above, and a 1.7 m wall standing on it at x = -0.2: a box, or a user's glTF
    mesh (y-up, as glTF files are: its 1.7 m along y)."""
    env = {"boxes": [{"name": "floor", "size": [6, 6, 0.1], "xyz": [0, 0, -0.05]}]}
    if wall_as == "box":
        env["boxes"].append({"name": "wall", "size": [0.05, 3, 1.7], "xyz": [-0.2, 0, 0.85]})
    else:
        import trimesh
        trimesh.creation.box(extents=(0.05, 1.7, 3.0)).export(tmp_path / "wall.glb")
        env["models"] = [{"file": "wall.glb", "xyz": [-0.2, 0, 0.85]}]
    data = {"name": "wall", "environment": env,
        "virtual_camera": {"camera": {"focal": 500.0, "pixel_size": [1, 1], "fov_deg": [50, 40]},
                           "pose": {"xyz": [0, 0, 2.5], "look_at": [0, 0, 0]}},
        "region": {"density": 1000.0, "samples": 400},
        "fleet": [{"type": "aerial", "count": 1, "starts": [[2.0, 2.0, 1.0, 0.0]]}]}
    path = tmp_path / "wall.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize("wall_as", ["box", "gltf"])
@pytest.mark.parametrize("backend", ["embree", "render"])
def test_a_wall_between_sensor_and_region_hides_the_samples_behind_it(tmp_path, backend, wall_as):
    problem = build_problem3d(load_scenario(wall_scene(tmp_path, wall_as)), seed=0, backend=backend)
    X_WC = look_at([-2.5, 0.0, 2.2], [0.3, 0.0, 0.0])
    seen = problem.evaluator.visibility(KINECT, X_WC)
    x, y, z = problem.region.points_W.T
    from twin.placement.camera import pixel_density
    in_view = pixel_density(KINECT, X_WC, problem.region.points_W, problem.region.normals_W) > 0
    floor = (z < 0.01) & in_view  # outside the field of view visibility is moot (eq. 2 gives 0 there)
    # a ray from the camera to the floor at x in (-0.2, 7.6) passes the wall's plane below its 1.7 m top
    hidden = floor & (x > -0.15) & (np.abs(y) < 1.4)
    in_front = floor & (x < -0.25)
    assert hidden.sum() > 50 and in_front.sum() > 20
    assert not seen[hidden].any()
    assert seen[in_front].all()
    X_clear = look_at([1.5, 0.0, 2.2], [0.0, 0.0, 0.0])  # from the other side the patch is in plain view
    in_view = pixel_density(KINECT, X_clear, problem.region.points_W, problem.region.normals_W) > 0
    assert problem.evaluator.visibility(KINECT, X_clear)[(z < 0.01) & in_view & (x > 0)].all()


def test_cc_places_the_museum_fleet_collision_free_with_a_small_npde(museum):
    r = run_placement3d(museum, algorithm="cc", seed=2)
    assert r.npde < 0.05
    for s in r.sensors:
        assert museum.checker.free(s.sensor_type.kind, s.params)
    assert sum(1 for s in r.sensors if s.sensor_type.kind == "aerial") <= 4


def test_out_of_sample_npde3d_draws_the_region_again_with_the_same_backend(museum):
    """The museum's region drawn afresh (5x the samples, another stream of the seed), scored with the problem's
    visibility backend built on them: seeded, a blind layout scores 1, an unfitted layout about its in-sample
    NPDE, and the render backend about what Embree gives."""
    import dataclasses
    from twin.pipeline import OUT_OF_SAMPLE
    from twin.pipeline3d import out_of_sample_npde3d, region_samples3d
    from twin.placement.result import PlacedSensor, score_layout
    aerial = next(t for t in museum.types if t.kind == "aerial")
    layout = [PlacedSensor(aerial, np.array([0.5, 1.7, 1.5, math.radians(90)]))]  # sees part of the painting
    fresh = out_of_sample_npde3d(museum, layout)
    assert fresh.samples == 5 * museum.region.size and fresh == out_of_sample_npde3d(museum, layout, seed=0)
    assert out_of_sample_npde3d(museum, layout, seed=1).npde != fresh.npde
    assert out_of_sample_npde3d(museum, []).npde == 1.0
    in_sample = score_layout(museum.evaluator, layout)
    assert 0.1 < in_sample < 0.95 and fresh.npde != in_sample and abs(fresh.npde - in_sample) < 0.05
    points = region_samples3d(museum.scenario, museum.scene, museum.V, museum.F, museum.viewers,
                              seed=0, stream=OUT_OF_SAMPLE, factor=5).points_W
    assert not {tuple(p) for p in points} & {tuple(p) for p in museum.region.points_W}
    rendered = out_of_sample_npde3d(dataclasses.replace(museum, backend="render"), layout)
    assert rendered.samples == fresh.samples and abs(rendered.npde - fresh.npde) < 0.02


def test_run_writes_result_coverage_views_and_scene_html(tmp_path):
    out = tmp_path / "run"
    assert main(["run", str(ROOT / "scenarios/museum.yaml"), "--map", "known", "--out", str(out), "--seed", "3",
                 "--quiet", "--scenario-text", "{optimiser: {max_evaluations: 1500}, region: {samples: 600}}"]) == 0
    import json
    rec = json.loads((out / "result.json").read_text())
    assert {"npde", "sensors", "evaluations", "wall_time_s", "history", "seed"} <= set(rec)
    assert rec["samples_out_of_sample"] == 5 * 600 and 0.0 <= rec["npde_out_of_sample"] <= 1.0
    assert rec["sensors"] and all(s["type"] in ("ground", "aerial") for s in rec["sensors"])
    for s in rec["sensors"]:
        assert (out / "views" / f"{s['robot']}.png").stat().st_size > 1000
    assert (out / "coverage.png").stat().st_size > 5000
    assert (out / "scene.html").read_text().startswith("<")


def test_meshcat_serves_its_page_on_loopback():
    import urllib.request
    from twin.plant.view import connection_help, start_meshcat
    meshcat = start_meshcat(0)
    assert meshcat.web_url().startswith("http://localhost:")
    assert f"ssh -L {meshcat.port()}:localhost:{meshcat.port()}" in connection_help(meshcat)
    with urllib.request.urlopen(meshcat.web_url(), timeout=10) as page:
        assert page.status == 200 and b"meshcat" in page.read().lower()


BASE = yaml.safe_load((ROOT / "scenarios/museum.yaml").read_text())


def museum_with(tmp_path, edit):
    data = yaml.safe_load(yaml.safe_dump(BASE))
    edit(data)
    path = tmp_path / "bad3d.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


BAD_3D = {
    "missing model file": (lambda d: d["environment"]["models"].append({"file": "nope/room.sdf"}),
                           "environment.models[1].file: no such file"),
    "unknown robot type": (lambda d: d["fleet"][0].update(type="boat"), "fleet[0].type: unknown robot type"),
    "empty fleet": (lambda d: d.update(fleet=[]), "fleet: is empty"),
    "virtual camera sees nothing": (lambda d: d["virtual_camera"]["pose"].update(look_at=[0.5, 0.36, 9.0]),
                                    "virtual_camera: the virtual camera sees no surface"),
    "box holds no surface": (lambda d: d["region"].update(box=[10, 10, 10, 11, 11, 11]),
                             "region.box: the virtual camera sees no surface inside region.box"),
    "start inside an obstacle": (lambda d: d["fleet"][0]["starts"].__setitem__(0, [0.5, 1.2, 0.0]),
                                 "fleet[0].starts[0]: [0.5, 1.2, 0.0] is inside an obstacle"),
    "two starts too close": (lambda d: d["fleet"][0]["starts"].__setitem__(1, [-2.55, -2.3, 0.0]),
                             "fleet[0].starts[1]: is 0.05 m from fleet[0].starts[0] (bodies)"),
    "mission step not positive": (lambda d: d.update(mission={"step_s": 0}), "mission.step_s: must be > 0"),
    # the optimiser's keys are checked in 3D as in 2D (optimiser_checks)
    "an old stage key": (lambda d: d["optimiser"].update(polish_reseat=["ground"]),
                         "optimiser.polish_reseat: unknown key"),
    "initial step not positive": (lambda d: d["optimiser"].update(sigma0=[-1.0, 45.0]),
                                  "optimiser.sigma0: must be [metres, degrees], both > 0"),
}


@pytest.mark.parametrize("case", sorted(BAD_3D))
def test_bad_3d_scenario_is_one_line_with_exit_2(case, tmp_path, capsys):
    edit, expected = BAD_3D[case]
    path = museum_with(tmp_path, edit)
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(path) in err and expected in err, err


def test_evaluate_scores_an_existing_installation_as_the_run_did(tmp_path, capsys):
    import json
    scenario = str(ROOT / "scenarios/museum.yaml")
    small = "{optimiser: {max_evaluations: 1500}, region: {samples: 500}}"
    assert main(["run", scenario, "--map", "known", "--out", str(tmp_path / "r"), "--seed", "5", "--quiet",
                 "--scenario-text", small]) == 0
    ran = json.loads((tmp_path / "r" / "result.json").read_text())
    assert main(["evaluate", scenario, "--layout", str(tmp_path / "r" / "result.json"), "--out",
                 str(tmp_path / "e"), "--seed", "5", "--scenario-text", small]) == 0
    scored = json.loads((tmp_path / "e" / "result.json").read_text())
    assert scored["npde"] == pytest.approx(ran["npde"], abs=1e-12)
    assert scored["npde_out_of_sample"] == pytest.approx(ran["npde_out_of_sample"], abs=1e-12)
    assert all(scored["collision_free"].values())
    hand = tmp_path / "hand.yaml"
    hand.write_text(yaml.safe_dump({"sensors": [{"robot": "aerial_2", "x": 0.5, "y": 1.7, "z": 1.5,
                                                 "yaw_deg": 90.0}]}))
    assert main(["evaluate", scenario, "--layout", str(hand), "--out", str(tmp_path / "h"),
                 "--scenario-text", small]) == 0
    one = json.loads((tmp_path / "h" / "result.json").read_text())
    assert 0.0 < one["npde"] < 0.9 and (tmp_path / "h" / "views" / "aerial_2.png").exists()
    hand.write_text(yaml.safe_dump({"sensors": [{"robot": "boat_0", "x": 0.5}]}))
    assert main(["evaluate", scenario, "--layout", str(hand), "--out", str(tmp_path / "x")]) == 2
    assert "sensors[0].robot: must name a robot" in capsys.readouterr().err


def test_table3_experiment_writes_cc_and_glob_rows(tmp_path):
    import json
    out = tmp_path / "t3"
    assert main(["experiment", "table3", "--repeats", "1", "--out", str(out), "--quiet", "--scenario-text",
                 "{optimiser: {max_evaluations: 1200}, region: {samples: 400}}"]) == 0
    table = json.loads((out / "museum_table.json").read_text())
    rows = {r["algorithm"]: r for r in table["rows"]}
    assert set(rows) == {"cc", "glob"} and rows["glob"]["robots_mean"] == 8
    assert rows["cc"]["paper"]["npde_mean"] == 0.0077 and "aerial_only" in rows["cc"]
    limit = table["physical_limit"]
    assert 0.0 <= limit["limit_npde"] <= 1.0
    # one aerial robot sees far more of the painting than a ground robot whose Kinect is level at 0.45 m
    assert limit["single_robot_coverage"]["aerial"] > 2 * limit["single_robot_coverage"]["ground"]
    # the bound over real footprints has CC's own layout among its candidates (same seed, same samples), so it
    # cannot be above CC's NPDE; its LP relaxation is weaker still
    bound = limit["no_overlap_bound"]
    assert bound["lp_bound_npde"] <= bound["bound_npde"] + 1e-9 <= rows["cc"]["npde_mean"] + 1e-9
    assert bound["candidates"] >= 2 * 1000 and bound["layout_npde"] >= bound["bound_npde"] - 1e-9


def test_all_surfaces_option_samples_every_face_of_the_column_not_only_the_seen_ones():
    scenario = load_scenario(ROOT / "scenarios/building.yaml",
                             override_text="{region: {all_surfaces: true, samples: 800}}")
    seen_only = build_problem3d(load_scenario(ROOT / "scenarios/building.yaml",
                                              override_text="{region: {samples: 800}}"), seed=0)
    every = build_problem3d(scenario, seed=0)

    def directions(problem):
        n = problem.region.normals_W
        return {tuple(np.round(n[k, :2]).astype(int)) for k in range(len(n)) if abs(n[k, 2]) < 0.5}

    # the virtual camera stands across the (-x, -y) corner: it sees two side faces; by area there are four
    sides = {(-1, 0), (1, 0), (0, -1), (0, 1)}
    assert directions(seen_only) & sides == {(-1, 0), (0, -1)}
    assert directions(every) >= sides
    box = np.array(scenario.region.box)
    assert ((every.region.points_W >= box[:3] - 1e-9) & (every.region.points_W <= box[3:] + 1e-9)).all()


def test_live_meshcat_run_prints_where_to_connect_and_finishes(tmp_path, capsys):
    assert main(["run", str(ROOT / "scenarios/museum.yaml"), "--map", "known", "--meshcat", "--meshcat-port", "0", "--out",
                 str(tmp_path / "live"), "--scenario-text",
                 "{optimiser: {max_evaluations: 800}, region: {samples: 300}}"]) == 0
    out = capsys.readouterr().out
    assert "Meshcat: http://localhost:" in out and "ssh -L " in out
    assert (tmp_path / "live" / "scene.html").stat().st_size > 10000


def test_robot_bodies_everyone_uses_are_the_models_collision_shapes(museum):
    from pydrake.geometry import Cylinder, Role, Sphere
    from twin.plant.bodies import BODIES
    twin = museum.twin
    inspector = twin.scene_graph.model_inspector()
    seen = {}
    for r in twin.robots:
        kind = r.spec.type
        for frame in {twin.plant.GetBodyFrameIdOrThrow(twin.plant.get_body(i).index())
                      for i in twin.plant.GetBodyIndices(twin.plant.GetModelInstanceByName(r.name))}:
            for g in inspector.GetGeometries(frame, Role.kProximity):
                seen.setdefault(kind, []).append(inspector.GetShape(g))
    ground, aerial = seen["ground"], seen["aerial"]
    assert len(ground) == 4 and all(isinstance(s, Cylinder) for s in ground)
    assert all(s.radius() == BODIES["ground"].radius and s.length() == BODIES["ground"].height for s in ground)
    assert len(aerial) == 4 and all(isinstance(s, Sphere) and s.radius() == BODIES["aerial"].radius for s in aerial)


def test_the_building_polish_improves_cc_and_keeps_robots_free_and_apart():
    from twin.pipeline3d import KeepApart
    # the building as committed (refinement on), at a reduced budget: 400 samples, patience 15,
    # then the swap and the polish in what is left of 12,000 evaluations
    scenario = load_scenario(ROOT / "scenarios/building.yaml", override_text=(
        "{region: {samples: 400}, optimiser: {max_evaluations: 12000, "
        "patience: 15}}"))
    problem = build_problem3d(scenario, seed=0)
    r = run_placement3d(problem, algorithm="cc", seed=0)
    steps = [e[1] for e in r.events if e[1] in ("swap", "polish", "mend", "grow")]
    extra = len(steps) - 2  # the mend (Alg. 1's lowest network broke (6)), the grow (a type has room)
    assert steps[:2] == ["swap", "polish"] and steps[2:] in [[], ["mend"], ["grow"], ["mend", "grow"]]
    before = [e for e in r.events if e[1] == "best"][-1][3]  # CC's incumbent
    assert r.npde <= before  # never worse (with Alg. 1's finer floor, CC leaves it little here: 0.3903 both)
    assert r.evaluations == r.history[-1][0] and r.history[-1][1] == r.npde
    cc_spent = r.history[r.iterations - 1][0]  # Alg. 1's own evaluations, its last iteration's entry
    # the budget is shared (checked once per generation): the swap and the polish spend at most twice as much
    # again as Alg. 1 did, and the mend and the grow as much again each, the grow's candidates within the cap
    assert cc_spent < r.evaluations <= min(12000, (3 + extra) * cc_spent) + (1 + extra) * 13 * 8
    from twin.placement.result import PlacedSensor, score_layout
    assert score_layout(problem.evaluator, r.sensors) == pytest.approx(r.npde)
    from twin.placement.apart import close_pairs
    assert all(problem.checker.free(s.sensor_type.kind, s.params) for s in r.sensors)
    assert close_pairs([s.sensor_type for s in r.sensors], [s.params for s in r.sensors], KeepApart(scenario)) == 0
    # the no-overlap bound, with this layout among its candidates, is positive here (the museum's is 0) and
    # below both this layout and the programme's own choice
    from twin.bounds3d import fleet_bound
    b = fleet_bound(problem, candidates=200, seed=0, layouts=[r.sensors], time_limit=30)
    assert 0.05 < b["lp_bound_npde"] <= b["bound_npde"] + 1e-9 <= r.npde + 1e-9
    assert b["bound_npde"] == max(b["no_overlap_bound_npde"], b["max_fusion_bound_npde"])  # f_c = max: both
    assert b["bound_npde"] <= b["layout_npde"] + 1e-9
    # the programme has no (6); whether its layout meets it, from its robots' contributions (eq. 11)
    by_name = {t.name: t for t in problem.types}
    chosen = [PlacedSensor(by_name[name], np.array(q)) for name, q in b["layout"]]
    score_layout(problem.evaluator, chosen)
    assert b["layout_meets_6"] == all(s.contribution >= 0.25 / len(chosen) for s in chosen)
    # the swap (swap.swapped_result): CC used 5 robots here; without its weakest, 4 are left and there is
    # room for 4 more; robots are added or moved, free of the debris and apart from the others, within each
    # type's count, and (6) holds
    import dataclasses
    from twin.placement.swap import swapped_result
    weakest = min(r.sensors, key=lambda s: s.contribution)
    fewer = [s for s in r.sensors if s is not weakest]
    short = dataclasses.replace(r, sensors=fewer, npde=score_layout(problem.evaluator, fewer))
    f = swapped_result(problem.evaluator, short, problem.types, per_type=100, apart=KeepApart(scenario), seed=0)
    assert f.events[-1][:2] == (r.iterations, "swap")
    assert f.npde < short.npde - 0.05
    assert all(sum(s.sensor_type is t for s in f.sensors) <= t.max_count for t in problem.types)
    assert all(problem.checker.free(s.sensor_type.kind, s.params) for s in f.sensors)
    assert close_pairs([s.sensor_type for s in f.sensors], [s.params for s in f.sensors], KeepApart(scenario)) == 0
    assert min(s.contribution for s in f.sensors) >= 0.25 / len(f.sensors)
    assert f.npde == pytest.approx(score_layout(problem.evaluator, f.sensors))




def test_the_lowest_network_that_broke_constraint_6_is_polished_until_it_meets_it():
    # The warehouse, seed 1: every 3-robot network Alg. 1 scores has a third robot under T_c = 1/12 (with two
    # robots at 0.07 no third can remove 1/12 of the error by itself), so the incumbent stays the pair. The
    # refinement polishes Alg. 1's lowest network too, with (6)'s shortfall as a penalty, and keeps it only once
    # every robot meets (6).
    from twin.placement.cost import contribution_threshold
    from twin.placement.result import score_layout
    scenario = load_scenario(ROOT / "scenarios/warehouse.yaml")
    problem = build_problem3d(scenario, seed=1)
    r = run_placement3d(problem, algorithm="cc", seed=1)
    pair = [e for e in r.events if e[1] == "best"][-1]  # CC's incumbent
    mended = next(e for e in r.events if e[1] == "mend")
    assert pair[2] < mended[2] == len(r.sensors)  # more robots than the incumbent: the lowest network's
    assert r.npde <= mended[3] < pair[3] - 0.01  # at least a point of NPDE better (the grow after it may add)
    assert score_layout(problem.evaluator, r.sensors) == pytest.approx(r.npde)
    t_c = contribution_threshold(scenario.optimiser.contribution_factor, len(r.sensors))
    assert all(s.contribution >= t_c for s in r.sensors)


def test_the_polish_with_twice_alg1s_densities_leaves_the_basin_of_a_full_fleet():
    # The car-door room, seed 1: Alg. 1 ends with the whole fleet (four ground robots) and the swap keeps it at
    # 0.0375. No type has room, so there is no grow; the polish alone must bring it under 0.02, the floor of
    # the suite's failure rule (with Alg. 1's budget alone it stopped at 0.0225; BUILD_NOTES.md, "The polish's
    # budget"), keeping every robot free, apart and over T_c.
    from twin.placement.apart import close_pairs
    from twin.pipeline3d import KeepApart
    from twin.placement.cost import contribution_threshold
    from twin.placement.result import score_layout
    scenario = load_scenario(ROOT / "scenarios/car_door_room.yaml")
    problem = build_problem3d(scenario, seed=1)
    r = run_placement3d(problem, algorithm="cc", seed=1)
    steps = [e for e in r.events if e[1] in ("swap", "polish", "mend", "grow")]
    assert [e[1] for e in steps] == ["swap", "polish"]
    assert len(r.sensors) == steps[0][2] == sum(t.max_count for t in problem.types) == 4  # no room
    assert r.npde == steps[1][3] <= min(0.02, 0.5 * steps[0][3])
    assert score_layout(problem.evaluator, r.sensors) == pytest.approx(r.npde)
    t_c = contribution_threshold(scenario.optimiser.contribution_factor, len(r.sensors))
    assert all(s.contribution >= t_c for s in r.sensors)
    assert all(problem.checker.free(s.sensor_type.kind, s.params) for s in r.sensors)
    assert close_pairs([s.sensor_type for s in r.sensors], [s.params for s in r.sensors], KeepApart(scenario)) == 0


def test_a_layout_one_robot_short_of_the_fleet_grows_by_its_best_candidate_until_it_meets_constraint_6():
    # The two-view warehouse, seed 3: Alg. 1, the swap, the polish and the mend end with five robots of six. A
    # sixth can remove T_c = 1/24 of the error only if the others make room for it, a joint move no species
    # makes. The refinement polishes the layout plus the candidate that lowers eq. (9) most ("grow"), with (6)'s
    # shortfall as a penalty, and keeps it only if it is lower and every robot meets (6).
    from twin.placement.cost import contribution_threshold
    from twin.placement.result import score_layout
    scenario = load_scenario(ROOT / "scenarios/warehouse_two_views.yaml")
    problem = build_problem3d(scenario, seed=3)
    r = run_placement3d(problem, algorithm="cc", seed=3)
    k = next(i for i, e in enumerate(r.events) if e[1] == "grow")
    before, grown = r.events[k - 1], r.events[k]
    assert before[1] == "mend" and grown[1] == "grow"
    assert grown[2] == before[2] + 1 == len(r.sensors) == sum(t.max_count for t in problem.types)
    assert r.npde == grown[3] < before[3]
    assert score_layout(problem.evaluator, r.sensors) == pytest.approx(r.npde)
    t_c = contribution_threshold(scenario.optimiser.contribution_factor, len(r.sensors))
    assert all(s.contribution >= t_c for s in r.sensors)
    checker = problem.checker
    assert all(checker.free(s.sensor_type.kind, s.params) for s in r.sensors)  # the exact check on the geometry
