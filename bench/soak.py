"""The soak and fault bench (issue 16, `make soak`): closed-loop runs counted with the exact check.

Closed-loop runs (unknown map, simulated fleet) across the museum, the car-door room, the warehouse and the
building, then runs in which one robot and two robots fail. Every run's record is kept in OUT/runs (an
interrupted soak resumes). It prints, per scene and over all runs: collisions (by the exact check on the
simulated state, `plant/clearance.py`), emergency stops, the distribution of each robot's least clearance to
the true geometry, the worst tracking error, and for the fault runs whether they completed and the NPDE.

    python bench/soak.py [--out runs/soak] [--jobs 2] [--quick] [--scenes museum car_door_room ...]
"""
from __future__ import annotations

import argparse
import hashlib
import json
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from twin.executor import LocalExecutor  # noqa: E402
from twin.experiments import run_jobs  # noqa: E402
from twin.experiments3d import Job3D  # noqa: E402

# 30 runs without faults, the building's fewest (each takes longest), and 10 with faults
SOAK = {"museum": 9, "car_door_room": 8, "warehouse": 8, "building": 5}
FAULTS = [("museum", ("aerial_0@40",)), ("museum", ("aerial_0@40", "ground_0@60")),
          ("car_door_room", ("ground_0@60",)), ("car_door_room", ("ground_0@60", "ground_2@80")),
          ("warehouse", ("aerial_0@40",))]


@dataclass(frozen=True)
class SoakJob(Job3D):
    """A closed-loop run of one scene, with robot failures (`ROBOT@SECONDS`, as `twin run --fail`)."""

    failures: tuple = ()

    @property
    def key(self) -> str:
        tag = f"_f{hashlib.sha1(','.join(self.failures).encode()).hexdigest()[:6]}" if self.failures else ""
        return f"{Path(self.scenario).stem}_s{self.seed}{tag}"


def run_soak_job(job: SoakJob) -> dict:
    """One closed-loop run; its record (module level, so a process pool can send it)."""
    from twin.mission import Mission, parse_failures
    from twin.pipeline3d import build_problem3d
    from twin.scenario import load_scenario
    problem = build_problem3d(load_scenario(job.scenario), seed=job.seed)
    mission = Mission(problem, seed=job.seed, failures=parse_failures(job.failures))
    rec = mission.run()
    return {"scene": Path(job.scenario).stem, "seed": job.seed, "failures": list(job.failures), "job_key": job.key,
            "npde": rec["npde"], "npde_out_of_sample": rec["npde_out_of_sample"], "complete": rec["complete"],
            "stop_reason": rec["stop_reason"], "collisions": rec["collisions"],
            "emergency_stops": rec["emergency_stops"], "min_clearance_m": rec["min_clearance_m"],
            "tracking_error_m": rec["tracking_error_m"], "failed_robots": rec["failed_robots"],
            "rounds": [[r["sim_time_s"], r["npde_true"]] for r in rec["rounds"]], "events": [e for e in rec["events"] if e["event"] in ("fault", "collision")],
            "wall_time_s": rec["wall_time_s"], "sim_time_s": rec["sim_time_s"]}


def summary(records: list[dict]) -> list[str]:
    lines = ["| scene | runs | collisions | emergency stops | least clearance min / 5 % / median (m) | worst "
             "tracking (m) | NPDE oos median | wall s median |", "|---|---|---|---|---|---|---|---|"]
    by_scene: dict[str, list] = {}
    for r in records:
        by_scene.setdefault(r["scene"], []).append(r)
    for scene, rs in sorted(by_scene.items()) + [("all", records)]:
        clear = np.array([c for r in rs for c in r["min_clearance_m"].values()])
        lines.append(
            f"| {scene} | {len(rs)} | {sum(sum(r['collisions'].values()) for r in rs)} | "
            f"{sum(r['emergency_stops'] for r in rs)} | {clear.min():.3f} / {np.quantile(clear, 0.05):.3f} / "
            f"{np.median(clear):.3f} | {max(e['max_m'] for r in rs for e in r['tracking_error_m'].values()):.4f} | "
            f"{np.median([r['npde_out_of_sample'] for r in rs]):.4f} | {np.median([r['wall_time_s'] for r in rs]):.0f} |")
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "runs" / "soak"))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--quick", action="store_true", help="one run per scene and one fault run (a smoke test)")
    ap.add_argument("--scenes", nargs="*", default=list(SOAK), help=f"a subset of {', '.join(SOAK)}")
    a = ap.parse_args()
    out = Path(a.out)
    soak = {k: 1 if a.quick else n for k, n in SOAK.items() if k in a.scenes}
    faults = [f for f in FAULTS if f[0] in a.scenes][:1 if a.quick else None]
    jobs = [SoakJob(str(ROOT / "scenarios" / f"{scene}.yaml"), "unknown", s) for scene, n in soak.items()
            for s in range(n)]
    fault_jobs = [SoakJob(str(ROOT / "scenarios" / f"{scene}.yaml"), "unknown", s, failures=f)
                  for scene, f in faults for s in range(1 if a.quick else 2)]
    records = run_jobs(jobs + fault_jobs, out, executor=LocalExecutor(a.jobs), quiet=False, desc="soak",
                       fn=run_soak_job)
    plain = [records[j.key] for j in jobs]
    failing = [records[j.key] for j in fault_jobs]
    lines = ["# Soak: closed loop, unknown map, simulated fleet; collisions by the exact check", ""]
    lines += summary(plain)
    lines += ["", "## With failures", "", "| scene | failures | seed | complete | stop | NPDE oos | NPDE before "
              "the first failure | collisions |", "|---|---|---|---|---|---|---|---|"]
    for r in failing:
        t_fail = min(float(f.split("@")[1]) for f in r["failures"])
        before = [npde for t, npde in r["rounds"] if t <= t_fail]  # the layout's NPDE on the truth
        lines.append(f"| {r['scene']} | {', '.join(r['failures'])} | {r['seed']} | {r['complete']} | "
                     f"{r['stop_reason']} | {r['npde_out_of_sample']:.4f} | "
                     f"{before[-1] if before else 1.0:.4f} | {sum(r['collisions'].values())} |")
    lines += ["", f"Completed with failures: {sum(r['complete'] for r in failing)} of {len(failing)}"]
    (out / "soak.md").write_text("\n".join(lines) + "\n")
    (out / "soak.json").write_text(json.dumps({"runs": plain, "fault_runs": failing}, indent=1))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
