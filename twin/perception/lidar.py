"""The ground robots' planar laser range finder (the paper's robots carry one for mapping and planning: a Hokuyo
URG-04LX on the real Creates, Sec. VII), simulated by casting its beams against the true scene's triangles.

The URG-04LX: 240° field of view, 0.36° steps (683 beams), 5.6 m range (4 m guaranteed), ±1 cm to 1 m and 1 %
of the distance beyond (Hokuyo's data sheet). Here 1° steps are enough for a 0.1 m map at 4 m.
"""
from __future__ import annotations

import numpy as np

from ..placement.visibility import cast_rays


def planar_scan_W(scene, p_WL: np.ndarray, yaw: float, *, fov_deg: float = 240.0, step_deg: float = 1.0,
                  max_range: float = 4.0, rng: np.random.Generator | None = None) -> np.ndarray:
    """End points (K, 3) in W of a horizontal scan from p_WL (3,), centred on heading `yaw` (rad): one beam per
    `step_deg` over `fov_deg`, the first hit of each within `max_range` (beams that hit nothing are dropped);
    with `rng`, range noise of σ = max(0.01 m, 1 % of the range) along the beam."""
    half = np.radians(fov_deg) / 2
    a = yaw + np.arange(-half, half + 1e-9, np.radians(step_deg))
    d = np.column_stack([np.cos(a), np.sin(a), np.zeros(len(a))])
    o = np.broadcast_to(np.asarray(p_WL, float).reshape(3), d.shape)
    t, prim, _ = cast_rays(scene, o, d)
    hit = (prim >= 0) & (t <= max_range)
    r = t[hit]
    if rng is not None:
        r = r + rng.normal(0.0, 1.0, len(r)) * np.maximum(0.01, 0.01 * r)
    return o[hit] + r[:, None] * d[hit]
