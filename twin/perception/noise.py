"""Kinect depth noise: axial Gaussian noise (Nguyen et al. 2012) and disparity quantisation (Khoshelham 2012).

Depth is in metres along the optical axis (Drake's convention). Images keep Drake's markers: inf for nothing hit
or beyond the far limit, 0 for closer than the near limit; those pixels pass through untouched.

References
- C. V. Nguyen, S. Izadi, D. Lovell, "Modeling Kinect sensor noise for improved 3D reconstruction and tracking",
  3DIMPVT 2012, eq. for sigma_z(z, theta) (fit on a Kinect v1, 0.5-3 m, measured on its quantised output).
- K. Khoshelham, S. O. Elberink, "Accuracy and resolution of Kinect depth data for indoor mapping applications",
  Sensors 12(2), 2012: depth from disparity z = f b / d, disparity in 1/8 px steps (f ~ 580 px, b ~ 7.5 cm).
"""
from __future__ import annotations

import numpy as np

# Khoshelham & Elberink (2012): IR camera focal length (px), IR emitter-camera baseline (m), disparity step (px).
FOCAL_PX = 580.0
BASELINE_M = 0.075
STEP_PX = 1.0 / 8.0


def kinect_axial_sigma(z, theta=None):
    """Axial (depth) noise std sigma_z (m) at depth z (m), Nguyen, Izadi & Lovell (2012):

        sigma_z(z)        = 0.0012 + 0.0019 (z - 0.4)^2                          (theta below ~10 deg)
        sigma_z(z, theta) = sigma_z(z) + 0.0001 / sqrt(z) * theta^2 / (pi/2 - theta)^2

    `theta` (rad, optional, same shape as z or broadcastable) is the angle between the surface normal and the
    camera ray; the paper fits it for 10-60 deg, and it grows without bound towards 90 deg, so theta is clipped
    at 80 deg here. Shapes: z (...) -> (...).
    """
    z = np.asarray(z, float)
    sigma = 0.0012 + 0.0019 * (z - 0.4) ** 2
    if theta is None:
        return sigma
    theta = np.clip(np.abs(np.asarray(theta, float)), 0.0, np.radians(80.0))
    return sigma + 0.0001 / np.sqrt(z) * theta**2 / (np.pi / 2 - theta) ** 2


def disparity_step_depth(z, *, focal_px=FOCAL_PX, baseline_m=BASELINE_M, step_px=STEP_PX):
    """Depth resolution (m) at depth z (m): dz = z^2 * step / (f b), the derivative of z = f b / d times one
    disparity step (Khoshelham & Elberink 2012)."""
    z = np.asarray(z, float)
    return z**2 * step_px / (focal_px * baseline_m)


def kinect_disparity_quantise(z, *, focal_px=FOCAL_PX, baseline_m=BASELINE_M, step_px=STEP_PX):
    """Depth as a Kinect reports it (Khoshelham & Elberink 2012): disparity d = f b / z rounded to a multiple of
    `step_px`, then z = f b / d. Non-finite or non-positive z are returned unchanged. Shapes: (...) -> (...)."""
    z = np.asarray(z, float)
    out = z.copy()
    ok = np.isfinite(z) & (z > 0)
    out[ok] = _quantise(z[ok], focal_px * baseline_m, step_px)
    return out


def _quantise(z: np.ndarray, fb: float, step_px: float) -> np.ndarray:
    """z = f b / d with d = f b / z rounded to steps, for finite z > 0 (at least one step: no division by 0)."""
    return fb / (np.maximum(np.round(fb / (z * step_px)), 1.0) * step_px)


def kinect_depth_noise(depth, rng: np.random.Generator, *, theta=None, range_m=None, focal_px=FOCAL_PX,
                       baseline_m=BASELINE_M, step_px=STEP_PX) -> np.ndarray:
    """A noisy Kinect depth image from a perfect one (H, W) in metres: Gaussian axial noise, then disparity
    quantisation.

    Nguyen's sigma_z was measured on the Kinect's quantised output, so the Gaussian part gets the variance
    sigma_z^2 - dz^2/12 (Sheppard's correction for a quantiser of step dz, `disparity_step_depth`) and the total
    std stays sigma_z(z). `theta` (H, W) optional incidence angles (rad), see `kinect_axial_sigma`. Pixels that
    are inf, nan or <= 0 stay as they are. `range_m=(near, far)`: afterwards, pixels closer than near become 0
    and farther than far become inf, as Drake marks them. Returns a new array of depth's dtype.
    """
    depth = np.asarray(depth)
    z = depth.astype(float)
    ok = np.isfinite(z) & (z > 0)
    zk = z[ok]
    sigma = kinect_axial_sigma(zk, None if theta is None else np.asarray(theta, float)[ok])
    step = disparity_step_depth(zk, focal_px=focal_px, baseline_m=baseline_m, step_px=step_px)
    sigma_gauss = np.sqrt(np.maximum(sigma**2 - step**2 / 12.0, 0.0))
    noisy = zk + sigma_gauss * rng.standard_normal(zk.shape)
    z[ok] = _quantise(np.maximum(noisy, 1e-3), focal_px * baseline_m, step_px)
    if range_m is not None:
        z = clip_to_range(z, range_m)
    return z.astype(depth.dtype, copy=False)


def clip_to_range(depth, range_m) -> np.ndarray:
    """Depth (H, W) as a sensor of range (near, far) reports it, with Drake's markers: finite depths below near
    become 0, above far inf; 0, inf and nan stay. Returns a new array."""
    near, far = range_m
    z = np.array(depth, copy=True)
    z[np.isfinite(z) & (z > 0) & (z < near)] = 0.0
    z[np.isfinite(z) & (z > far)] = np.inf
    return z
