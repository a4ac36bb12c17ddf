"""The refinement stages on and off across the whole suite (issue 15, item 4): one `twin experiment suite` per
configuration, then one table of every scene's median / worst out-of-sample NPDE, failures and densities.

    python bench/ablation.py --seeds 3 --jobs 2 --out runs/ablation [--configs plain,polish,...]

Each configuration is YAML merged on top of every scenario (as `--scenario-text`), so it sets every stage key.
A configuration's suite resumes where it stopped, like every experiment.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from twin.executor import LocalExecutor  # noqa: E402
from twin.suite import experiment_suite  # noqa: E402

CONFIGS = {
    "plain": "refine: false, restarts: 0",  # Alg. 1 alone (this project's bookkeeping)
    "one_start": "restarts: 0",  # Alg. 1 and the refinement step, once (before session 22)
    "refine": "refine: true",  # the default: Alg. 1 and the refinement, restarted while the target is missed
    "small_tc": "contribution_factor: 0.02",  # T_c = 0.02 / n instead of the paper's 1 / (4n) (session 11)
    "no_rest": "rest: false",  # every species every iteration, as Alg. 1 is printed (before session 15)
}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--folder", default=str(ROOT / "scenarios"))
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default=str(ROOT / "runs" / "ablation"))
    ap.add_argument("--configs", default=",".join(CONFIGS))
    args = ap.parse_args()
    out = Path(args.out)
    suites = {}
    names = args.configs.split(",")
    for name in names:
        suites[name] = experiment_suite(args.folder, seeds=args.seeds, out=out / name,
                                        executor=LocalExecutor(args.jobs), overrides="{optimiser: {%s}}" % CONFIGS[name])
        (out / "ablation.md").write_text(ablation_markdown(suites, args.seeds))
    print((out / "ablation.md").read_text())
    return 0


def ablation_markdown(suites: dict, seeds: int) -> str:
    names = list(suites)
    scenes = [r["scene"] for r in next(iter(suites.values()))["scenes"]]
    lines = [f"# Ablation: {seeds} seeds per scene, known map, NPDE out of sample: median / worst (failures)", "",
             "| scene | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for scene in scenes:
        cells = []
        for n in names:
            r = next(r for r in suites[n]["scenes"] if r["scene"] == scene)
            cells.append(f"{r['npde_out_of_sample_median']:.4f} / {r['npde_out_of_sample_worst']:.4f} "
                         f"({r['failures']}), {r['evaluations_median'] / 1000:.0f}k, {r['wall_time_s_median']:.0f} s")
        lines.append(f"| {scene} | " + " | ".join(cells) + " |")
    lines.append("| **failures** | " + " | ".join(str(suites[n]["failures"]) for n in names) + " |")
    lines += ["", "Each cell: median / worst NPDE (failures), median densities evaluated and wall time per run. "
              "Configurations: "]
    lines += [f"- `{n}`: `{{optimiser: {{{CONFIGS[n]}}}}}`" for n in names]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    raise SystemExit(main())
