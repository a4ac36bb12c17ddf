"""3D run pictures: each virtual camera's view with Fig. 6's sample colours, and each robot's RGB view (Fig. 9)."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from pydrake.math import RigidTransform, RotationMatrix  # noqa: E402

from .figures import GREEN, RED, YELLOW, coverage_classes  # noqa: E402
from .plant.diagram import pose_robots, render_cameras  # noqa: E402


PAGE_BACK_M = 2.0  # the saved pages' camera stands up to this far behind the virtual camera
PAGE_RISE_M = 0.6  # and this much higher, to see over the robots before it
PAGE_GAP_M = 0.3  # and no nearer than this to anything behind or above it


def page_camera(problem) -> tuple[np.ndarray, np.ndarray]:
    """(p_WE, p_WT): where scene.html and replay.html open, and what they look at. The eye stands behind the
    virtual camera s_v along its horizontal axis and a little above it, stopping short of any wall or ceiling
    (rays on the true geometry), and looks at the region's centre: the region and the robots before it are in
    view, and the walls behind s_v are behind the eye."""
    from .placement.visibility import cast_rays
    p_WV, z_V = problem.X_WV[:3, 3], problem.X_WV[:3, 2]
    back = -np.array([z_V[0], z_V[1], 0.0])
    back = back / np.linalg.norm(back) if np.linalg.norm(back) > 1e-6 else np.zeros(3)
    up = np.array([0.0, 0.0, 1.0])
    reach = cast_rays(problem.scene, np.array([p_WV, p_WV]), np.array([back if back.any() else up, up]))[0]
    eye = p_WV + (np.clip(reach[0] - PAGE_GAP_M, 0.0, PAGE_BACK_M) if back.any() else 0.0) * back
    eye = eye + np.clip(reach[1] - PAGE_GAP_M, 0.0, PAGE_RISE_M) * up
    return eye, problem.region.points_W.mean(axis=0)


def _posed_context(problem, poses: dict):
    ctx = problem.twin.diagram.CreateDefaultContext()
    pose_robots(problem.twin, ctx, poses)
    return ctx


def coverage_png(path: Path, problem, sensors, *, poses: dict | None = None) -> None:
    """Each virtual camera's rendered view (one panel per viewer), its samples drawn at their pixels: green =
    required density reached, yellow = seen at a lower density, red = not seen (Fig. 6)."""
    twin = problem.twin
    ctx = _posed_context(problem, poses or {})
    query = twin.scene_graph.get_query_output_port().Eval(twin.scene_graph.GetMyContextFromRoot(ctx))
    ev = problem.evaluator
    densities = [ev.density(s.as_sensor()) for s in sensors]
    combined = ev.combined(densities) if densities else np.zeros(ev.region.size)
    cls = coverage_classes(ev.region.required, combined)
    viewers = problem.viewers
    color_cams = [render_cameras(v.camera, max_width=800 if len(viewers) == 1 else 560)[0] for v in viewers]
    images = [np.asarray(query.RenderColorImage(cam, twin.scene_graph.world_frame_id(),
                                                RigidTransform(RotationMatrix(v.X_WV[:3, :3]), v.X_WV[:3, 3])
                                                ).data)[:, :, :3] for cam, v in zip(color_cams, viewers)]
    h, w = images[0].shape[:2]
    fig, axes = plt.subplots(1, len(viewers), figsize=(8 * len(viewers) ** 0.5, 8 * h / w / len(viewers) ** 0.5 + 0.4),
                             squeeze=False)
    for k, (ax, v, cam, image) in enumerate(zip(axes[0], viewers, color_cams, images)):
        mine = np.ones(ev.region.size, bool) if ev.region.viewer is None else ev.region.viewer == k
        intr = cam.core().intrinsics()
        p_V = (ev.region.points_W[mine] - v.X_WV[:3, 3]) @ v.X_WV[:3, :3]
        u = intr.focal_x() * p_V[:, 0] / p_V[:, 2] + intr.center_x()
        vv = intr.focal_y() * p_V[:, 1] / p_V[:, 2] + intr.center_y()
        ax.imshow(image)
        for c, colour, label in ((0, RED, "not seen"), (1, YELLOW, "lower density"), (2, GREEN, "required density")):
            sel = cls[mine] == c
            ax.scatter(u[sel], vv[sel], s=4, c=colour, linewidths=0, label=f"{label} ({sel.mean():.0%})")
        ax.set_xlim(0, image.shape[1])
        ax.set_ylim(image.shape[0], 0)
        ax.axis("off")
        ax.legend(loc="lower right", fontsize=7)
        if len(viewers) > 1:
            ax.set_title(v.name, fontsize=9)
    fig.suptitle(f"{problem.scenario.name}: NPDE {ev.npde_of_densities(densities):.4f}, {len(sensors)} robots",
                 fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def robot_views(folder: Path, problem, poses: dict, *, only=None) -> list[Path]:
    """RGB images from the robots' RgbdSensors at the given poses, one PNG per robot (Fig. 9)."""
    ctx = _posed_context(problem, poses)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for r in problem.twin.robots:
        if only is not None and r.name not in only:
            continue
        img = problem.twin.diagram.GetOutputPort(f"{r.name}_rgb").Eval(ctx)
        path = folder / f"{r.name}.png"
        plt.imsave(path, np.asarray(img.data)[:, :, :3])
        written.append(path)
    return written
