"""bench/compare_suites.py on two small suite folders whose counts are known."""
import json
import subprocess
import sys
from pathlib import Path

from twin.suite import SuiteJob

ROOT = Path(__file__).resolve().parents[1]


def write_suite(folder: Path, npde_by_seed: list[float], fail_above: float, overrides: str = "") -> None:
    """A suite folder of one scene: suite.json (failures counted against `fail_above`) and one record per seed,
    named as the suite names them."""
    (folder / "runs").mkdir(parents=True)
    for seed, v in enumerate(npde_by_seed):
        key = SuiteJob("", "cc", seed, overrides, scene="hall").key
        (folder / "runs" / f"{key}.json").write_text(json.dumps(
            {"npde_out_of_sample": v, "npde": v / 2, "evaluations": 1000 * (seed + 1)}))
    (folder / "suite.json").write_text(json.dumps({"algorithm": "cc", "overrides": overrides, "scenes": [
        {"scene": "hall", "seeds": len(npde_by_seed), "fail_above": fail_above,
         "failures": sum(v > fail_above for v in npde_by_seed)}]}))


def test_failures_by_each_limit_and_by_the_stricter_one_and_seeds_better_worse_same(tmp_path):
    # before: limit 0.030, seeds at 0.025 / 0.035 / 0.028; after (other overrides): limit 0.026, 0.020 / 0.035 / 0.027
    write_suite(tmp_path / "a", [0.025, 0.035, 0.028], 0.030)
    write_suite(tmp_path / "b", [0.020, 0.035, 0.027], 0.026, overrides="{optimiser: {restarts: 4}}")
    out = subprocess.run([sys.executable, str(ROOT / "bench" / "compare_suites.py"), str(tmp_path / "a"),
                          str(tmp_path / "b"), "--seeds"], capture_output=True, text=True, check=True).stdout
    hall = next(line for line in out.splitlines() if line.startswith("| hall |"))
    cells = [c.strip() for c in hall.strip("|").split("|")]
    assert cells[1] == "0.0280 → 0.0270"  # the medians
    assert cells[2] == "1 → 2"  # each against its own limit
    assert cells[3] == "2 → 2 (≤ 0.0260)"  # both against the stricter: 0.035 and 0.028 / 0.035 and 0.027
    assert cells[4] == "2 / 0 / 1"  # seeds 0 and 2 better, seed 1 the same
    assert cells[5] == "2.0k → 2.0k"
    assert "|   seed 1 | 0.0350 → 0.0350 | in sample 0.0175 → 0.0175 |" in out
    assert "| **all** | | **1 → 2** | **2 → 2** | | |" in out
