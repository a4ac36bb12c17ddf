"""What `twin check` tells a user beyond a valid file: how much of the region the virtual camera sees, the
best NPDE the fleet can reach (its bound), and where each robot kind fits (a picture of the free space)."""
from __future__ import annotations

import numpy as np

from .placement.camera import as_matrix, in_field_of_view
from .placement.region3d import sample_surfaces_in_box
from .placement.visibility import cast_rays

def report(problem, *, bound_candidates: int = 500, free_space=None) -> list[str]:
    """`twin check`'s lines on a built problem: what it is, how much of `region.box` the virtual camera sees,
    the floor, the fleet's bound (over `bound_candidates` poses per robot type; 0: skipped) against the target,
    and the free-space PNG when `free_space` names one."""
    from .free_space import floor_advice, scene_floor
    from .bounds3d import fleet_bound
    from .scenario import viewer_keys
    from .scenario_checks import scenario_summary
    p, scenario = problem, problem.scenario
    lines = [f"ok: {scenario_summary(scenario)}; diagram built, {len(p.F)} triangles, {p.region.size} samples"]
    for k, v in enumerate(p.viewers):
        rg, (who, key) = v.region, viewer_keys(scenario, k)
        if rg.box is not None and not rg.all_surfaces:
            seen = region_seen_fraction(p.scene, p.V, p.F, v.camera, v.X_WV, rg.box)
            lines.append(f"region: {'the virtual camera' if who == 'virtual_camera' else f'{v.name} ({who})'} sees {seen:.0%} of "
                         f"the surface inside {key}.box" + ("" if seen >= 0.99 else
                         f"; the samples lie on that part only ({key}.all_surfaces: true requires all of it)"))
    floor = scene_floor(p.scene, p.V, p.F)
    if any(t.kind == "ground" for t in p.types):
        lines.append("floor: none found (no large horizontal surface with room above it): ground robots stand on "
                     "z = 0; add a floor box if the scene has none" if floor is None else
                     f"floor: z = {0.0 if abs(floor) < 5e-4 else floor:.3f}" +  # never "-0.000"
                     (f" ({floor_advice(floor)})" if floor_advice(floor) else ""))
    if bound_candidates:
        b = fleet_bound(p, candidates=bound_candidates, time_limit=60.0)
        target = scenario.optimiser.target_npde
        lines.append(f"bound: no layout made of {bound_candidates} candidate poses per robot type gets below NPDE "
                     f"{b['bound_npde']:.4f} on these samples (the best of them {b['layout_npde']:.4f}); the "
                     "optimiser is not held to these poses and may do better" +
                     ("" if target is None or b["bound_npde"] <= target else
                      f"; the target {target} lies under this bound: if more candidates (--bound-candidates) do "
                      "not lower it, add robots or lower region.density"))
    if free_space:
        draw_free_space(p, free_space)
        lines.append(f"free space: {free_space}")
    return lines


def region_seen_fraction(scene, V, F, camera, X_WV, box, *, m: int = 2000, seed: int = 0) -> float:
    """The share of the surface inside `box` (m points uniform by area) that the virtual camera sees: inside its
    field of view and depth range, and nothing in between. A region whose box the camera sees a small part of
    is likely a box drawn wider than meant, or a camera pointed past it."""
    p_W, _ = sample_surfaces_in_box(V, F, box, m, np.random.default_rng([seed, 21]))
    M = as_matrix(X_WV)
    p_WV = M[:3, 3]
    p_VQ = (p_W - p_WV) @ M[:3, :3]  # in the camera's frame
    seen = in_field_of_view(camera, p_VQ.T)
    d = p_W[seen] - p_WV
    dist = np.linalg.norm(d, axis=1)
    t, prim, _ = cast_rays(scene, np.broadcast_to(p_WV, d.shape), d / dist[:, None])
    seen[np.flatnonzero(seen)] = (prim < 0) | (t >= dist - 5e-3)  # the first hit is the point itself
    return float(seen.mean())


def draw_free_space(problem, path) -> None:
    """A PNG of each robot type's free space over the scene's extent (white: it fits; grey: it does not), with
    its xy_bounds, the starts, the virtual camera and the region's samples, seen from above."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from .free_space import free_space_grid, start_params
    types = problem.types
    fig, axes = plt.subplots(1, len(types), figsize=(5.5 * len(types), 5), squeeze=False)
    for ax, t in zip(axes[0], types):
        z = None if t.kind == "ground" else 0.5 * (t.lower[2] + t.upper[2])
        lo, hi = problem.V.min(axis=0), problem.V.max(axis=0)  # the whole scene, its walls included
        xs, ys, mask = free_space_grid(problem.checker.free, t.kind, lo, hi, z)
        ax.imshow(mask, origin="lower", cmap="gray", vmin=-0.6, vmax=1, interpolation="nearest",
                  extent=[xs[0], xs[-1], ys[0], ys[-1]])
        ax.add_patch(plt.Rectangle(t.lower[:2], *(t.upper[:2] - t.lower[:2]), fill=False, ls="--",
                                   color="tab:green", label="xy_bounds"))
        starts = np.array([start_params(t.spec, j)[:2] for j in range(len(t.spec.starts))]).reshape(-1, 2)
        ax.plot(*starts.T, "o", color="tab:blue", label="starts")
        ax.plot(*problem.region.points_W[:, :2].T, ".", ms=1, color="tab:red", label="region")
        for k, v in enumerate(problem.viewers):
            ax.plot(*v.X_WV[:2, 3], "*", ms=12, color="tab:orange", label="virtual camera" if k == 0 else None)
        where = "on the floor" if z is None else f"at z = {z:.2f} m"
        ax.set_title(f"{t.name}: free space {where}")
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
