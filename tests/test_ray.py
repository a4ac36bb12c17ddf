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


def test_a_sweep_joins_a_running_cluster_by_its_address_and_a_bad_token_is_one_line(tmp_path):
    """`ray start --head` as a user would start a cluster (Ray 2.61: with token authentication): the sweep given
    its address gives the local pool's table; with a wrong token it stops with one line naming --address."""
    import os
    import secrets
    import signal
    import socket
    import subprocess
    import sys
    import tempfile
    import time
    from contextlib import suppress
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    token = secrets.token_hex(16)
    ray_cli = Path(sys.executable).with_name("ray")
    log = tmp_path / "head.log"
    temp = tempfile.mkdtemp(prefix="ray", dir="/tmp")  # its sockets' paths must fit in 107 bytes
    with log.open("w") as out:  # its own session: the head and every process it starts share one group
        head = subprocess.Popen([str(ray_cli), "start", "--head", "--port", str(port), "--num-cpus", "2", "--block",
                                 "--temp-dir", temp, "--disable-usage-stats", "--include-dashboard",
                                 "false"], env={**os.environ, "RAY_AUTH_TOKEN": token}, start_new_session=True,
                                stdout=out, stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 120
        while "will now block" not in log.read_text() and head.poll() is None and time.monotonic() < deadline:
            time.sleep(0.2)  # the head is up when it says it blocks
        assert head.poll() is None and "will now block" in log.read_text(), log.read_text()
        common = ["experiment", "table3", "--repeats", "2", "--glob-repeats", "0", "--bound-candidates", "50",
                  "--quiet", "--scenario-text", SMALL]
        assert main(common + ["--jobs", "2", "--out", str(tmp_path / "local")]) == 0
        def sweep(out, token):  # a process of its own, as a user's: Ray keeps the first token a process read
            return subprocess.run([sys.executable, "-m", "twin.cli", *common, "--executor", "ray", "--address",
                                   f"127.0.0.1:{port}", "--out", str(tmp_path / out)], cwd=ROOT,
                                  env={**os.environ, "RAY_AUTH_TOKEN": token}, capture_output=True, text=True,
                                  timeout=300)

        joined = sweep("cluster", token)
        assert joined.returncode == 0, joined.stderr
        assert table(tmp_path / "cluster") == table(tmp_path / "local")
        refused = sweep("refused", "not-" + token)
        (line,) = [x for x in refused.stderr.splitlines() if x.startswith("twin:")]
        assert refused.returncode == 2 and "Traceback" not in refused.stderr
        assert line.startswith(f"twin: error: --address: 127.0.0.1:{port}: cannot join Ray") and "token" in line
    finally:  # `ray stop` would stop every Ray on the machine; SIGTERM alone can take longer than the test
        with suppress(ProcessLookupError):
            os.killpg(head.pid, signal.SIGTERM)
        with suppress(subprocess.TimeoutExpired):
            head.wait(5)
        with suppress(ProcessLookupError):
            os.killpg(head.pid, signal.SIGKILL)
        head.wait()
        shutil.rmtree(temp, ignore_errors=True)
