"""The command line: every scenario checks, bad input gives one line and exit 2, run/evaluate write files."""
import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from twin.cli import main

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = sorted((ROOT / "scenarios").glob("*.yaml"))
BASE = yaml.safe_load((ROOT / "scenarios" / "polygon2d.yaml").read_text())


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.name)
def test_every_scenario_checks(path, capsys):
    assert main(["check", str(path)]) == 0
    assert capsys.readouterr().out.startswith("ok: ")


def write(tmp_path, data, name="bad.yaml"):
    p = tmp_path / name
    p.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return p


def with_(path_keys, value):
    data = yaml.safe_load(yaml.safe_dump(BASE))
    node = data
    for k in path_keys[:-1]:
        node = node[k]
    node[path_keys[-1]] = value
    return data


BAD = {
    "yaml syntax": ("region: [1, 2\n", "YAML syntax error at line"),
    "unknown key": (with_(["region", "colour"], "red"), "region.colour: unknown key"),
    "wrong type": (with_(["sensors", "camera", "focal"], "ten"), "sensors.camera.focal: expected a number"),
    "self-intersecting polygon": (with_(["region", "vertices"], [[0, 0], [1, 1], [1, 0], [0, 1]]),
                                  "region.vertices: the polygon is self-intersecting"),
    "open polygon": (with_(["region", "vertices"], [[0, 0], [1, 0]]), "region.vertices: the polygon needs at least 3"),
    "fov zero": (with_(["sensors", "camera", "fov_deg"], [0, 70]), "sensors.camera.fov_deg: each angle"),
    "fov 180": (with_(["sensors", "camera", "fov_deg"], [40, 180]), "sensors.camera.fov_deg: each angle"),
    "focal zero": (with_(["sensors", "camera", "focal"], 0.0), "sensors.camera.focal: must be > 0"),
    "pixel size negative": (with_(["sensors", "camera", "pixel_size"], [1e-5, -1e-5]),
                            "sensors.camera.pixel_size: must be > 0"),
    "negative density": (with_(["region", "density"], -5.0), "region.density: must be >= 0"),
    "unknown algorithm": (with_(["optimiser", "algorithm"], "sgd"), "optimiser.algorithm: must be one of"),
    "contribution factor above 1": (with_(["optimiser", "contribution_factor"], 1.5),
                                    "optimiser.contribution_factor: must lie in [0, 1] (T_c = factor / n), got 1.5"),
    "refine not a yes or no": (with_(["optimiser", "refine"], "maybe"), "optimiser.refine: expected true or false"),
    "floor in one unit": (with_(["optimiser", "gamma"], [0.05]), "optimiser.gamma: must be [metres, degrees]"),
    # what issue 17's fuzzer found: an empty vertex, a negative seed, NaN
    "empty vertex": (with_(["region", "vertices"], [[0, 0], [], [1, 1], [0, 1]]),
                     "region.vertices[1]: must be [x, y], got []"),
    "negative seed": (with_(["seed"], -3), "seed: must be >= 0, got -3"),
    "not a number": (with_(["optimiser", "stagnation_window"], float("nan")),
                     "optimiser.stagnation_window: expected a number, got nan"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_scenario_is_one_line_naming_file_and_key_with_exit_2(case, tmp_path, capsys):
    data, expected = BAD[case]
    path = write(tmp_path, data)
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("earlier work")
    assert main(["run", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(path) in err and expected in err, err
    assert (out / "keep.txt").read_text() == "earlier work" and not (out / "result.json").exists()


def test_missing_file_is_one_line_and_no_traceback(tmp_path):
    missing = tmp_path / "nope.yaml"
    proc = subprocess.run([sys.executable, "-m", "twin", "check", str(missing)], capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip() == f"twin: error: {missing}: no such file"
    assert "Traceback" not in proc.stderr


def test_scenario_text_overrides_the_file(capsys):
    assert main(["check", str(ROOT / "scenarios/polygon2d.yaml"), "--scenario-text",
                 "{region: {density: 150000}}"]) == 0
    assert "0.15 Mpx/m²" in capsys.readouterr().out


def test_run_then_evaluate_its_layout_gives_the_same_npde(tmp_path, capsys):
    scenario = str(ROOT / "scenarios/polygon2d.yaml")
    fast = "{optimiser: {max_evaluations: 3000}, region: {samples: 800}}"
    assert main(["run", scenario, "--scenario-text", fast, "--out", str(tmp_path / "a"), "--seed", "3"]) == 0
    res = json.loads((tmp_path / "a" / "result.json").read_text())
    assert set(res) >= {"npde", "sensors", "evaluations", "wall_time_s", "history", "seed"}
    # what a user gets: the layout scored on 5x as many fresh samples, beside the in-sample figure
    assert res["samples_out_of_sample"] == 4000 and 0.0 <= res["npde_out_of_sample"] <= 1.0
    assert res["npde_out_of_sample"] != res["npde"]
    assert (f"cc: NPDE {res['npde']:.4f} (out of sample {res['npde_out_of_sample']:.4f}, 4000 fresh samples) with"
            in capsys.readouterr().out)
    assert res["seed"] == 3 and res["npde"] < 0.5 and (tmp_path / "a" / "layout.png").stat().st_size > 1000
    assert {"robot", "type", "xyz", "rpy_deg", "contribution"} <= set(res["sensors"][0])
    assert main(["evaluate", scenario, "--scenario-text", fast, "--layout", str(tmp_path / "a" / "result.json"),
                 "--out", str(tmp_path / "b"), "--seed", "3"]) == 0
    again = json.loads((tmp_path / "b" / "result.json").read_text())
    assert again["npde"] == pytest.approx(res["npde"], abs=1e-12)
    assert again["npde_out_of_sample"] == pytest.approx(res["npde_out_of_sample"], abs=1e-12)


def test_evaluate_a_hand_written_layout(tmp_path, capsys):
    layout = write(tmp_path, {"sensors": [{"x": 1.0, "y": 1.0, "z": 1.4, "theta_deg": 90}]}, "layout.yaml")
    assert main(["evaluate", str(ROOT / "scenarios/polygon2d.yaml"), "--layout", str(layout),
                 "--out", str(tmp_path / "e")]) == 0
    res = json.loads((tmp_path / "e" / "result.json").read_text())
    assert 0.5 < res["npde"] < 1.0 and res["sensors"][0]["rpy_deg"][2] == pytest.approx(90.0)
    bad = write(tmp_path, {"sensors": [{"x": 1.0, "y": 1.0}]}, "bad_layout.yaml")
    assert main(["evaluate", str(ROOT / "scenarios/polygon2d.yaml"), "--layout", str(bad),
                 "--out", str(tmp_path / "f")]) == 2
    assert "sensors[0].z: missing" in capsys.readouterr().err


def test_a_layout_that_falls_short_says_so_on_stderr_one_line_each(tmp_path, capsys):
    """The target missed (in-sample NPDE against optimiser.target_npde, both figures given) and a camera that
    adds nothing (it sees only what the other sees: contribution 0 < T_c = 0.25 / 2)."""
    layout = write(tmp_path, {"sensors": [{"x": 1.0, "y": 1.0, "z": 1.4, "theta_deg": 90},
                                          {"x": 1.0, "y": 1.0, "z": 0.7, "theta_deg": 90}]}, "layout.yaml")
    assert main(["evaluate", str(ROOT / "scenarios/polygon2d.yaml"), "--layout", str(layout), "--out",
                 str(tmp_path / "e"), "--scenario-text", "{optimiser: {target_npde: 0.01}}"]) == 0
    res = json.loads((tmp_path / "e" / "result.json").read_text())
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"twin: warning: NPDE {res['npde']:.4f} misses the target 0.01 (out of sample "
                   f"{res['npde_out_of_sample']:.4f})",
                   "twin: warning: camera_1 contributes 0 < T_c = 0.125 (eq. 6)"]


def test_every_command_documents_its_options():
    for cmd in (["--help"], ["run", "--help"], ["check", "--help"], ["evaluate", "--help"],
                ["experiment", "--help"]):
        proc = subprocess.run([sys.executable, "-m", "twin", *cmd], capture_output=True, text=True)
        assert proc.returncode == 0 and "usage: twin" in proc.stdout


def test_a_negative_seed_on_the_command_line_is_refused_with_exit_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as stop:
        main(["run", str(ROOT / "scenarios" / "polygon2d.yaml"), "--seed", "-3", "--out", str(tmp_path / "o")])
    assert stop.value.code == 2 and "--seed: must be >= 0, got -3" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_one_horizontal_field_of_view_gives_the_vertical_one_from_the_images_aspect(tmp_path):
    from twin.scenario import load_scenario, vertical_fov_deg
    from twin.typed_yaml import ConfigError
    assert vertical_fov_deg(62.0, [640, 480]) == pytest.approx(48.6, abs=0.1)  # the Kinect's data sheet
    assert vertical_fov_deg(90.0, [100, 100]) == pytest.approx(90.0)
    text = ("{fleet: [{type: aerial, count: 1, camera: {focal: 531.0, fov_deg: 62.0, resolution: [640, 480]}, "
            "starts: [[2.0, -1.8, 1.0, 90.0]]}]}")
    s = load_scenario(ROOT / "scenarios" / "single_picture.yaml", override_text=text)
    assert s.fleet[0].camera.fov_deg == pytest.approx([62.0, vertical_fov_deg(62.0, [640, 480])])
    # without an image size the aspect is unknown: one line naming the key and the way out
    with pytest.raises(ConfigError, match="virtual_camera.camera.fov_deg: one angle .* needs `resolution"):
        load_scenario(ROOT / "scenarios" / "single_picture.yaml",
                      override_text="{virtual_camera: {camera: {fov_deg: 20}}}")
