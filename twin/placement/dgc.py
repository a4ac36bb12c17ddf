"""DGC: the decentralised gradient controller of Schwager et al. 2011 ([10]), the 2D baseline of Sec. VI-A.

Each camera i hovers at (c_i, z_i) with yaw ψ_i looking straight down; its footprint B_i is the rectangle of
half-sides z_i tan θ1 (along its x axis) and z_i tan θ2. Area per pixel f_i(q) = a z_i² inside B_i (the b -> 0
form of [10]'s a(b - z)²; a = uv/f²); combination h(q) = (Σ_{i∈N_q} f_i⁻¹ + w⁻¹)⁻¹; cost H = ∫_Q h(q) dq.
The gradient is the boundary-plus-interior form of [10] (see `area_per_pixel_gradient`); the control law is
p_i <- p_i - k ∂H/∂p_i. Reference: Schwager, Julian, Angermann and Rus, "Eyes in the sky" (2011), [10].
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import shapely

from .stop import StopCriteria
from .cost import NPDEEvaluator
from .result import PlacedSensor, PlacementResult, score_layout
from .species import DownwardCamera2D


@dataclass(frozen=True)
class DGCModel:
    """[10]'s camera and cost constants: a = uv/f², prior w, half-angle tangents, gains k for (x, y, z, ψ)."""

    a: float = 1e-6
    w: float = 2.0**16
    tan1: float = math.tan(math.radians(20.0))
    tan2: float = math.tan(math.radians(35.0))
    gains: tuple[float, float, float, float] = (1e-6, 1e-6, 1e-7, 1e-15)

    @classmethod
    def for_camera(cls, camera, **kw) -> "DGCModel":
        """The paper's settings for a camera: a = uv/f², tan θ from its field of view."""
        u, v = camera.pixel_size
        t1, t2 = camera.tan_half_fov
        return cls(a=u * v / camera.focal**2, tan1=t1, tan2=t2, **kw)


def footprint_corners(x: float, y: float, z: float, psi: float, model: DGCModel) -> np.ndarray:
    """(4, 2) corners of B_i, counter-clockwise, starting at (+x, +y) in the camera's yawed axes."""
    e1 = np.array([math.cos(psi), math.sin(psi)])
    e2 = np.array([-math.sin(psi), math.cos(psi)])
    h1, h2 = z * model.tan1, z * model.tan2
    c = np.array([x, y])
    return np.array([c + h1 * e1 + h2 * e2, c - h1 * e1 + h2 * e2, c - h1 * e1 - h2 * e2, c + h1 * e1 - h2 * e2])


def _inside(params: np.ndarray, q: np.ndarray, model: DGCModel) -> np.ndarray:
    """(n, k) bool: is point q_k inside footprint B_i."""
    x, y, z, psi = params.T
    dx = q[None, :, 0] - x[:, None]
    dy = q[None, :, 1] - y[:, None]
    u = dx * np.cos(psi)[:, None] + dy * np.sin(psi)[:, None]
    v = -dx * np.sin(psi)[:, None] + dy * np.cos(psi)[:, None]
    return (np.abs(u) <= (z * model.tan1)[:, None]) & (np.abs(v) <= (z * model.tan2)[:, None])


def overlay(params: np.ndarray, Q: shapely.Polygon, model: DGCModel) -> list[tuple[float, frozenset]]:
    """The arrangement of the footprints inside Q: (area, set of cameras seeing it) for every cell."""
    cells = [(Q, frozenset())]
    for i, p in enumerate(params):
        B = shapely.Polygon(footprint_corners(*p, model))
        nxt = []
        for P, S in cells:
            inter = P.intersection(B)
            if inter.area > 0:
                nxt.append((inter, S | {i}))
            rest = P.difference(B)
            if rest.area > 0:
                nxt.append((rest, S))
        cells = nxt
    return [(P.area, S) for P, S in cells]


def cell_h(S: frozenset, params: np.ndarray, model: DGCModel) -> float:
    """h(q) = (Σ_{i∈S} 1/(a z_i²) + 1/w)⁻¹ for a cell seen by the cameras in S."""
    return 1.0 / (sum(1.0 / (model.a * params[i, 2] ** 2) for i in S) + 1.0 / model.w)


def area_per_pixel_cost(params, Q: shapely.Polygon, model: DGCModel) -> float:
    """H = ∫_Q h(q) dq of [10], exactly, from the footprints' arrangement (m⁴/px for q in metres)."""
    params = np.asarray(params, float).reshape(-1, 4)
    return float(sum(area * cell_h(S, params, model) for area, S in overlay(params, Q, model)))


def area_per_pixel_gradient(params, Q: shapely.Polygon, model: DGCModel, *, samples_per_edge: int = 200
                            ) -> np.ndarray:
    """∂H/∂(x, y, z, ψ) for every camera, (n, 4), as in [10]:

    ∂H/∂c_i = Σ_k ∫_{edge k ∩ Q} Δh n_k ds;  ∂H/∂z_i = Σ_k tan θ_(k) ∫_{edge k ∩ Q} Δh ds + ∫_{B_i∩Q} 2h²/(a z_i³);
    ∂H/∂ψ_i = Σ_k ∫_{edge k ∩ Q} Δh n_kᵀ R(π/2)(q - c_i) ds,
    with Δh = h with camera i - h without it (≤ 0), n_k the outward normal, tan θ_(k) the rate at which edge k
    moves out with z. Edge integrals use the midpoint rule with `samples_per_edge` points.
    """
    params = np.asarray(params, float).reshape(-1, 4)
    n = len(params)
    grad = np.zeros((n, 4))
    inv_f = 1.0 / (model.a * params[:, 2] ** 2)
    t = (np.arange(samples_per_edge) + 0.5) / samples_per_edge
    for i, (x, y, z, psi) in enumerate(params):
        corners = footprint_corners(x, y, z, psi, model)
        c = np.array([x, y])
        for k in range(4):
            p0, p1 = corners[k], corners[(k + 1) % 4]
            edge = p1 - p0
            length = float(np.hypot(*edge))
            normal = np.array([edge[1], -edge[0]]) / length  # outward for a counter-clockwise polygon
            q = p0 + t[:, None] * edge
            ok = shapely.contains_xy(Q, q[:, 0], q[:, 1])
            if not ok.any():
                continue
            q = q[ok]
            others = np.delete(np.arange(n), i)
            S = (_inside(params[others], q, model) * inv_f[others, None]).sum(axis=0) if len(others) else 0.0
            dh = 1.0 / (S + inv_f[i] + 1.0 / model.w) - 1.0 / (S + 1.0 / model.w)
            ds = length / samples_per_edge
            grad[i, :2] += normal * dh.sum() * ds
            # edges 0 and 2 run along e1, at distance z tan θ2 from the centre; edges 1 and 3 at z tan θ1
            grad[i, 2] += (model.tan2 if k % 2 == 0 else model.tan1) * dh.sum() * ds
            r = q - c
            grad[i, 3] += float(((normal[0] * -r[:, 1]) + (normal[1] * r[:, 0])) @ dh) * ds
    for area, S in overlay(params, Q, model):
        h = cell_h(S, params, model)
        for i in S:
            grad[i, 2] += area * 2.0 * h * h / (model.a * params[i, 2] ** 3)
    return grad


def run_dgc(evaluator: NPDEEvaluator, sensor_type: DownwardCamera2D, n: int, Q: shapely.Polygon, *, seed: int,
            model: DGCModel | None = None, stop: StopCriteria = StopCriteria(patience=50, max_iterations=3000),
            min_relative_improvement: float = 1e-4, initial_params=None) -> PlacementResult:
    """Integrate p_i <- p_i - k ∂H/∂p_i from CC's initial distribution, in the type's box, until H has not
    fallen by `min_relative_improvement` for `stop.patience` iterations (or `stop.max_iterations`); eq. (9)."""
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    model = model or DGCModel.for_camera(sensor_type.camera)
    params = np.array(initial_params if initial_params is not None else
                      [sensor_type.sample_initial(rng) for _ in range(n)], float)
    k = np.asarray(model.gains)
    best_H, best_p = area_per_pixel_cost(params, Q, model), params.copy()
    since, iteration, history, reason = 0, 0, [], ""
    while True:
        params = params - k * area_per_pixel_gradient(params, Q, model, samples_per_edge=100)
        params = np.clip(params, sensor_type.lower, np.where(sensor_type.periodic, np.inf, sensor_type.upper))
        params[:, 3] = np.mod(params[:, 3], 2 * math.pi)
        H = area_per_pixel_cost(params, Q, model)
        iteration += 1
        since += 1
        if H < best_H * (1.0 - min_relative_improvement):
            best_H, best_p, since = H, params.copy(), 0
        elif H < best_H:
            best_H, best_p = H, params.copy()
        history.append([iteration, H])
        reason = stop.reason(since_best=since, evaluations=0, best=math.inf, iteration=iteration)
        if reason:
            break
    sensors_ = [PlacedSensor(sensor_type, p) for p in best_p]
    return PlacementResult(algorithm="dgc", npde=score_layout(evaluator, sensors_), sensors=sensors_,
                           evaluations=iteration, iterations=iteration, wall_time_s=time.perf_counter() - t0,
                           seed=seed, history=history, stop_reason=reason)
