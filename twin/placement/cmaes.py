"""The elitist (1+λ)-CMA-ES of one species (Igel, Hansen, Roth 2007), with Alg. 1's anti-contraction floor.

In the species' normalised box [0, 1]^N (σ and γ per coordinate, from metres and degrees: `species.unit_steps`).
The update rules are DEAP's `StrategyOnePlusLambda`, which the paper used; `ask()` gives λ candidates, `tell()`
takes their fitnesses (lower is better).
"""
from __future__ import annotations

import math

import numpy as np


def success_target(lambda_: int) -> float:
    """The success rate the step size is steered to, p_target = 1 / (5 + sqrt(λ) / 2) (Igel et al., 2007)."""
    return 1.0 / (5.0 + math.sqrt(lambda_) / 2.0)


class OnePlusLambdaCMA:
    """One species: parent h from x0 (N,) in [0, 1]^N, step σ, covariance C, path p_c, smoothed success p_succ.
    `sigma0` and `gamma` (Alg. 1 lines 12-13's floor; 0: none) are numbers or (N,): σ starts at sigma0's largest
    entry, C at diag((sigma0 / σ)²); γ bounds every σ√C_ii (`floor="std"`) or, as printed, σ²C's diagonal
    ("variance"; BUILD_NOTES.md, "CC (Alg. 1)"). `periodic` (N,) dimensions wrap instead of being clipped."""

    def __init__(self, x0, *, sigma0: float = 0.3, lambda_: int = 1, gamma: float = 0.0, floor: str = "std",
                 periodic=None, rng: np.random.Generator):
        self.x = np.asarray(x0, dtype=float).copy()
        n = self.dim = len(self.x)
        self.lambda_ = int(lambda_)
        steps = np.broadcast_to(np.asarray(sigma0, float), (n,))
        self.sigma = float(steps.max())
        self.C = np.diag((steps / self.sigma) ** 2)
        self.A = np.diag(steps / self.sigma)
        self.pc = np.zeros(n)
        self.gamma = np.broadcast_to(np.asarray(gamma, float), (n,)).copy()
        if floor not in ("std", "variance"):
            raise ValueError(f"floor must be 'std' or 'variance', got {floor!r}")
        self.floor = floor
        self.periodic = np.zeros(n, bool) if periodic is None else np.asarray(periodic, bool)
        self.rng = rng
        lam = self.lambda_
        self.d = 1.0 + n / (2.0 * lam)
        self.p_target = success_target(lam)
        self.p_succ = self.p_target
        self.c_p = self.p_target * lam / (2.0 + self.p_target * lam)
        self.c_c = 2.0 / (n + 2.0)
        self.c_cov = 2.0 / (n**2 + 6.0)
        self.p_thresh = 0.44
        self.f = math.inf  # parent fitness; re-evaluated by the caller when the other species change
        self.pinned = False  # the last update was refused by the floor γ (lines 12-13): the search cannot contract
        self._raw: np.ndarray | None = None

    def repair(self, raw: np.ndarray) -> np.ndarray:
        """Into the box: periodic dimensions wrap, the others are clipped."""
        out = np.clip(raw, 0.0, 1.0)
        out[..., self.periodic] = np.mod(raw[..., self.periodic], 1.0)
        return out

    def ask(self) -> np.ndarray:
        """Eq. (10) / Alg. 1 line 5: λ candidates s_j = h + σ A z_j, z_j ~ N(0, I), repaired into the box."""
        z = self.rng.standard_normal((self.lambda_, self.dim))
        raw = self.x + self.sigma * z @ self.A.T
        # Bounded dimensions move only as far as the box allows; periodic ones keep the unwrapped step.
        self._raw = np.where(self.periodic, raw, np.clip(raw, 0.0, 1.0))
        return self.repair(raw)

    def tell(self, candidates: np.ndarray, fitnesses) -> bool:
        """Alg. 1 lines 7-13 for the candidates of the last `ask`; returns True if the parent was replaced."""
        fitnesses = np.asarray(fitnesses, dtype=float)
        sigma_new, C_new, pc_new = self.sigma, self.C.copy(), self.pc.copy()  # line 7: σ' <- σ, C' <- C
        # line 8: the step size from the smoothed success rate
        success = float(np.mean(fitnesses <= self.f))
        self.p_succ = (1.0 - self.c_p) * self.p_succ + self.c_p * success
        sigma_new *= math.exp((self.p_succ - self.p_target) / (self.d * (1.0 - self.p_target)))
        replaced = False
        best = int(np.argmin(fitnesses))
        if fitnesses[best] <= self.f:  # line 9
            step = (self._raw[best] - self.x) / self.sigma
            self.x = candidates[best].copy()  # line 10
            self.f = float(fitnesses[best])
            replaced = True
            # line 11: the covariance update
            if self.p_succ < self.p_thresh:
                pc_new = (1.0 - self.c_c) * pc_new + math.sqrt(self.c_c * (2.0 - self.c_c)) * step
                C_new = (1.0 - self.c_cov) * C_new + self.c_cov * np.outer(pc_new, pc_new)
            else:
                pc_new = (1.0 - self.c_c) * pc_new
                C_new = (1.0 - self.c_cov) * C_new + self.c_cov * (
                    np.outer(pc_new, pc_new) + self.c_c * (2.0 - self.c_c) * C_new)
        # lines 12-13: keep σ', C' only while the distribution stays wider than γ in every coordinate
        variance = sigma_new**2 * np.diag(C_new)
        self.pinned = not np.all((np.sqrt(variance) if self.floor == "std" else variance) > self.gamma)
        if not self.pinned:
            self.sigma, self.C, self.pc = sigma_new, C_new, pc_new
            self.A = np.linalg.cholesky(self.C)
        return replaced

    def double_step(self) -> None:
        """Alg. 1 line 19: σ <- 2σ, diversification after the species set changed."""
        self.sigma *= 2.0
