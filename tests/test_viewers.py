"""Several viewers (issue 18, item 2): one fleet serves several virtual cameras, each with its own region,
density and weight, through eq. (9)'s weighted samples."""
import json
from pathlib import Path

import numpy as np
import yaml

from twin.cli import main
from twin.pipeline3d import build_problem3d
from twin.placement.region3d import in_box
from twin.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
TWO = ROOT / "scenarios" / "warehouse_two_views.yaml"


def test_each_viewer_has_its_own_samples_in_its_own_box_and_the_same_share():
    p = build_problem3d(load_scenario(TWO), seed=0)
    assert [v.name for v in p.viewers] == ["pallet_stack", "pallet_jack"]
    r = p.region
    for k, v in enumerate(p.viewers):
        mine = r.viewer == k
        assert mine.sum() == v.region.samples and in_box(r.points_W[mine], v.region.box).all()
        assert np.isclose(r.weights[mine].sum(), 1.0)  # weight 1 each, whatever the number of samples
        assert (r.required[mine] > 0).mean() > 0.9  # each viewer's own density (eq. 2) asks for something
    assert p.virtual_camera is p.viewers[0].camera  # what needs one camera takes the first


def test_bad_viewers_are_named_by_their_key(tmp_path, capsys):
    data = yaml.safe_load(TWO.read_text())
    cases = [({"region": {"samples": 10}}, "viewers: give either viewers or virtual_camera and region"),
             ({"viewers": [data["viewers"][0], {**data["viewers"][1], "weight": 0}]}, "viewers[1].weight: must be > 0"),
             ({"viewers": [data["viewers"][0], {**data["viewers"][1], "region": {"box": [20, 20, 20, 21, 21, 21]}}]},
              "viewers[1].region.box: the virtual camera sees no surface inside region.box")]
    for k, (change, said) in enumerate(cases):
        f = tmp_path / f"bad{k}.yaml"
        f.write_text(yaml.safe_dump({**data, **change}))
        assert main(["check", str(f), "--no-bound"]) == 2
        err = capsys.readouterr().err
        assert said in err and "Traceback" not in err, err


def test_one_fleet_serves_two_viewers_13_m_apart(tmp_path):
    """The pallet stack and the pallet jack are 13 m apart, farther than a Kinect's 5 m range: a layout that
    serves both must send robots to each; each viewer's own error is low, not just their mean."""
    out = tmp_path / "run"
    assert main(["run", str(TWO), "--map", "known", "--no-meshcat", "--quiet", "--out", str(out),
                 "--scenario-text", "{optimiser: {max_evaluations: 12000}}"]) == 0
    rec = json.loads((out / "result.json").read_text())
    p = build_problem3d(load_scenario(TWO), seed=0)
    centres = [np.mean(np.reshape(v.region.box, (2, 3)), axis=0) for v in p.viewers]
    near = [sum(np.linalg.norm(np.array(s["xyz"][:2]) - c[:2]) < 5.0 for s in rec["sensors"]) for c in centres]
    assert min(near) >= 1, near
    assert rec["npde"] < 0.2 and rec["npde_out_of_sample"] < 0.25
    assert (out / "coverage.png").stat().st_size > 10_000


def test_the_closed_loops_map_region_has_each_viewers_samples_with_its_weight():
    """On a map of what each viewer's own camera sees (the true scene's first hits, inserted as depth clouds),
    the loop's region (`map_region`) has both viewers' samples, labelled, near their boxes, weighing 1 each."""
    from twin.mission.placement_round import map_region
    from twin.perception.octomap_map import OccupancyMap
    from twin.placement.region3d import pixel_rays
    from twin.placement.visibility import cast_rays
    p = build_problem3d(load_scenario(TWO), seed=0)
    occ, rng = OccupancyMap(0.1, max_range=8.0), np.random.default_rng(0)
    for v in p.viewers:
        o, d = pixel_rays(v.camera, v.X_WV, 20000, rng)
        t, prim, _ = cast_rays(p.scene, o, d)
        hit = (prim >= 0) & (t < 7.5)
        occ.insert_cloud(o[hit] + t[hit, None] * d[hit], v.X_WV[:3, 3])
    region, _, faces = map_region(occ, p, np.random.default_rng(1))
    assert len(faces) == region.size and list(np.unique(region.viewer)) == [0, 1]
    for k, v in enumerate(p.viewers):
        mine = region.viewer == k
        assert mine.sum() > 0.8 * v.region.samples and np.isclose(region.weights[mine].sum(), 1.0)
        lo, hi = np.reshape(v.region.box, (2, 3))
        assert in_box(region.points_W[mine], np.concatenate([lo - 0.1, hi + 0.1])).all()


def test_the_closed_loop_maps_and_serves_two_viewers_13_m_apart(tmp_path):
    """Unknown map, end to end: the explorer maps each viewer's region in turn (13 m apart, beyond a Kinect's
    5 m), and the fleet ends with robots at both, without a collision."""
    data = yaml.safe_load(TWO.read_text())
    for v in data["viewers"]:
        v["region"]["samples"] = 200
    data["mission"] = {"max_rounds": 4}
    f = tmp_path / "two.yaml"
    f.write_text(yaml.safe_dump(data))
    out = tmp_path / "loop"
    assert main(["run", str(f), "--no-meshcat", "--quiet", "--out", str(out)]) == 0
    rec = json.loads((out / "result.json").read_text())
    assert rec["complete"] and rec["collisions"] == {"robot_environment": 0, "robot_robot": 0}
    p = build_problem3d(load_scenario(f), seed=0)
    centres = [np.mean(np.reshape(v.region.box, (2, 3)), axis=0) for v in p.viewers]
    near = [sum(np.linalg.norm(np.array(s["xyz"][:2]) - c[:2]) < 5.0 for s in rec["sensors"]) for c in centres]
    assert min(near) >= 1, near
    explored = {e["viewer"] for e in rec["events"] if e["event"] == "explore"}
    assert explored == {"pallet_stack", "pallet_jack"}
    # each viewer weighs half of eq. (9): a fleet that served one viewer only would be at 0.5 or more
    assert rec["npde_out_of_sample"] < 0.4
