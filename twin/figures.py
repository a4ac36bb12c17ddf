"""PNG figures: layouts on the polygon (like the paper's Fig. 2 and 4), result distributions (Fig. 3) and
convergence (NPDE against evaluations, in single-sensor densities) of CC and Glob."""
from __future__ import annotations

import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless: files only
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .placement.dgc import footprint_corners  # noqa: E402

GREEN, YELLOW, RED = "#2ca02c", "#e6c300", "#d62728"


def coverage_classes(required: np.ndarray, combined: np.ndarray) -> np.ndarray:
    """Fig. 6's legend per sample: 2 = required density reached, 1 = seen at a lower density, 0 = unseen."""
    return np.where(combined >= required, 2, np.where(combined > 0, 1, 0))


def draw_layout(ax, problem, sensors, *, title: str = "") -> None:
    """The polygon, every sample coloured by coverage, and every camera's field-of-view footprint."""
    region = problem.region
    densities = [problem.evaluator.density(s.as_sensor()) for s in sensors]
    combined = problem.evaluator.combined(densities) if densities else np.zeros(region.size)
    cls = coverage_classes(region.required, combined)
    p = region.points_W
    for k, colour in ((0, RED), (1, YELLOW), (2, GREEN)):
        sel = cls == k
        ax.scatter(p[sel, 0], p[sel, 1], s=2, c=colour, linewidths=0)
    xs, ys = problem.polygon.exterior.xy
    ax.plot(xs, ys, "k-", lw=1.5)
    for i, s in enumerate(sensors):
        c = footprint_corners(*s.params, problem.dgc_model)
        c = np.vstack([c, c[:1]])
        ax.plot(c[:, 0], c[:, 1], "-", lw=1, color=f"C{i % 10}")
        ax.plot(s.params[0], s.params[1], "x", color=f"C{i % 10}")
        ax.annotate(f"{s.params[2]:.2f} m", (s.params[0], s.params[1]), fontsize=6)
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=8)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def layout_png(path: Path, problem, sensors, *, title: str = "") -> None:
    fig, ax = plt.subplots(figsize=(5, 5))
    draw_layout(ax, problem, sensors, title=title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def layouts_png(path: Path, panels) -> None:
    """Several layouts side by side; panels = [(problem, sensors, title), ...]."""
    fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 4.4), squeeze=False)
    for ax, (problem, sensors, title) in zip(axes[0], panels):
        draw_layout(ax, problem, sensors, title=title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def distributions_png(path: Path, data: dict[str, dict[str, list[float]]], *, title: str = "") -> None:
    """Fig. 3: one box plot per metric (rows of `data`: metric -> algorithm -> values)."""
    fig, axes = plt.subplots(len(data), 1, figsize=(5, 3 * len(data)), squeeze=False)
    for ax, (metric, by_algo) in zip(axes[:, 0], data.items()):
        names = list(by_algo)
        ax.boxplot([by_algo[n] for n in names], tick_labels=[n.upper() for n in names])
        ax.set_ylabel(metric)
        if metric.startswith("area"):
            ax.set_yscale("log")
        ax.grid(alpha=0.3)
    axes[0, 0].set_title(title, fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def best_so_far(history, grid: np.ndarray) -> np.ndarray:
    """A run's `history` ([[evaluations, best NPDE], ...]) read at each of `grid`'s evaluations: the best NPDE
    of the last entry at or before it (nan before the first; the last value after the run stopped)."""
    h = np.asarray(history, float).reshape(-1, 2)
    k = np.searchsorted(h[:, 0], grid, side="right") - 1
    return np.where(k >= 0, h[np.clip(k, 0, None), 1], np.nan) if len(h) else np.full(len(grid), np.nan)


def draw_convergence(ax, runs_by_algorithm: dict[str, list[dict]], *, floor: float = 1e-4, points: int = 400,
                     title: str = "") -> dict[str, dict]:
    """NPDE against evaluations (single-sensor densities, CC's unit, which Glob counts too): for each algorithm
    the median over its runs (seeds) of the best in-sample NPDE so far, and the band from the best to the worst
    run; every run's end is marked with its out-of-sample NPDE (`npde_out_of_sample`, when the record has it).
    Log axes, NPDE clipped below at `floor`. `runs_by_algorithm`: algorithm -> run records (each with
    `history`). Returns, per algorithm, the figures the plot shows at the end: the median final in-sample and
    out-of-sample NPDE and the median, min and max evaluations."""
    summary = {}
    for i, (name, runs) in enumerate(runs_by_algorithm.items()):
        runs = [r for r in runs if r.get("history")]
        if not runs:
            continue
        colour = f"C{i % 10}"
        end = max(max(r["history"][-1][0], r.get("evaluations", 0)) for r in runs)
        start = max(1.0, min(r["history"][0][0] for r in runs))
        grid = np.unique(np.geomspace(start, end, points)) if end > start else np.array([start])
        ys = np.array([best_so_far(r["history"], grid) for r in runs])
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # all-nan columns before a run's first entry
            med, lo, hi = (np.maximum(fn(ys, axis=0), floor) for fn in (np.nanmedian, np.nanmin, np.nanmax))
        ax.fill_between(grid, lo, hi, color=colour, alpha=0.2, lw=0)
        ax.plot(grid, med, "-", color=colour, lw=1.8,
                label=f"{name.upper()}: median of {len(runs)} runs (band: best to worst), in sample")
        evals = [r.get("evaluations", r["history"][-1][0]) for r in runs]
        oos = [(e, r["npde_out_of_sample"]) for e, r in zip(evals, runs) if r.get("npde_out_of_sample") is not None]
        if oos:
            e, f = np.array(oos, float).T
            ax.plot(e, np.maximum(f, floor), "x", color=colour, ms=7, mew=1.5,
                    label=f"{name.upper()}: each run's end, out of sample")
        summary[name] = {"npde_median": float(np.median([r["history"][-1][1] for r in runs])),
                         "npde_out_of_sample_median": float(np.median([f for _, f in oos])) if oos else None,
                         "evaluations_median": float(np.median(evals)), "evaluations_min": float(min(evals)),
                         "evaluations_max": float(max(evals)), "runs": len(runs)}
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("evaluations [single-sensor densities]")
    ax.set_ylabel(f"best NPDE so far, eq. (9) [-] (floor {floor:g})")
    ax.grid(alpha=0.3, which="both")
    if summary:  # below the axes, where no curve is
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, frameon=False)
    ax.set_title(title, fontsize=9)
    return summary


def convergence_png(path: Path, runs_by_algorithm: dict[str, list[dict]], *, title: str = "",
                    floor: float = 1e-4) -> dict[str, dict]:
    """One convergence plot (`draw_convergence`) of CC, Glob, ... runs; returns its end figures."""
    return convergence_panels_png(path, {title: runs_by_algorithm}, floor=floor)[title]


def convergence_panels_png(path: Path, panels: dict[str, dict[str, list[dict]]], *,
                           floor: float = 1e-4) -> dict[str, dict[str, dict]]:
    """Convergence plots side by side, one per panel title (e.g. a required density of Table I)."""
    fig, axes = plt.subplots(1, len(panels), figsize=(6.4 * len(panels), 4.8), squeeze=False)
    out = {title: draw_convergence(ax, runs, floor=floor, title=title)
           for ax, (title, runs) in zip(axes[0], panels.items())}
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120, bbox_inches="tight")  # the legends below the axes included
    plt.close(fig)
    return out
