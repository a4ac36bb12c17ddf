"""Sweeps on Ray (issue 18, item 4): the same seeds give the same table as the local executor, and a job carries
its scenario's files, so a worker needs no shared disk."""
import json
import shutil
from pathlib import Path

import numpy as np

from twin.cli import main
from twin.experiments import Shipped, run_shipped
from twin.experiments3d import Job3D, run_job3d
from twin.shipping import pack_scenario

from test_init import SLAB, raised_room

ROOT = Path(__file__).resolve().parents[1]
SMALL = "{optimiser: {max_evaluations: 600}, region: {samples: 300}}"


def test_a_shipped_job_runs_from_its_own_files_after_the_originals_are_gone(tmp_path, capsys):
    """A user's scene (a mesh beside the scenario, named by a relative path) is packed with the job; the job
    then runs on a 'worker' whose disk has neither the scenario nor the mesh, and gives the local result."""
    mesh = tmp_path / "scan" / "room.obj"
    mesh.parent.mkdir()
    raised_room(mesh)
    scenario = tmp_path / "scenarios" / "room.yaml"
    view = ["--view-from", "0", "-0.5", str(SLAB + 1.5), "--view-at", "0", "1.98", str(SLAB + 1.5)]
    assert main(["init", str(mesh), *view, "--hfov", "20", "--resolution", "320", "240", "--out",
                 str(scenario)]) == 0
    job = Job3D(str(scenario), "cc", 0, SMALL)
    local = run_job3d(job)
    shipped = Shipped(job, pack_scenario(scenario))
    assert set(shipped.files) == {"scenario.yaml", "models_0/room.obj"}
    shutil.rmtree(tmp_path / "scan")
    shutil.rmtree(tmp_path / "scenarios")
    remote = run_shipped(run_job3d, shipped)
    assert remote["npde"] == local["npde"] and remote["sensors"] == local["sensors"]


def table(out: Path) -> list[dict]:
    rows = json.loads((out / "museum_table.json").read_text())["rows"]
    return [{k: v for k, v in r.items() if "wall_time" not in k} for r in rows]


def test_table3_on_a_local_two_worker_ray_equals_the_local_pool(tmp_path, capsys):
    common = ["experiment", "table3", "--repeats", "2", "--glob-repeats", "1", "--bound-candidates", "50",
              "--quiet", "--scenario-text", SMALL, "--jobs", "2"]
    assert main(common + ["--out", str(tmp_path / "local")]) == 0
    assert main(common + ["--executor", "ray", "--out", str(tmp_path / "ray")]) == 0
    local, ray = table(tmp_path / "local"), table(tmp_path / "ray")
    assert [r["algorithm"] for r in ray] == ["cc", "glob"] and ray == local
    assert np.isfinite([r["npde_out_of_sample_mean"] for r in ray]).all()
    # an interrupted sweep resumes: a lost run is run again (on Ray), the others are read back
    lost = tmp_path / "ray" / "runs" / "cc_s1.json"
    kept = json.loads((tmp_path / "ray" / "runs" / "cc_s0.json").read_text())
    lost.unlink()
    assert main(common + ["--executor", "ray", "--out", str(tmp_path / "ray")]) == 0
    assert lost.exists() and table(tmp_path / "ray") == local
    assert json.loads((tmp_path / "ray" / "runs" / "cc_s0.json").read_text()) == kept
