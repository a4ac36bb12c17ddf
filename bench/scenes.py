"""Scenes for the speed benches, assembled from the real ones in `models/` (issue 18).

`assembled(target)`: the warehouse scenario's triangles (its OBJ and boxes, as twin builds them) with the
collapsed industrial building's OBJ set down beside it, both split by midpoint subdivision (each pass x4, on the
same surfaces, so what a camera in the warehouse sees does not change) until there are at least `target`
triangles. Cheap to make (a few seconds for 1M), and nothing is written to disk.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

ROOT = Path(__file__).resolve().parents[1]


def subdivided(V: np.ndarray, F: np.ndarray, passes: int) -> tuple[np.ndarray, np.ndarray]:
    for _ in range(passes):
        V, F = trimesh.remesh.subdivide(V, F)
    return V, F


def assembled(V: np.ndarray, F: np.ndarray, target: int) -> tuple[np.ndarray, np.ndarray]:
    """(V, F) of the warehouse's triangles (V, F) plus the collapsed industrial building 5 m east of them,
    subdivided until len(F) >= target."""
    other = trimesh.load(ROOT / "models" / "collapsed_industrial" / "env.obj", force="mesh")
    V2 = np.asarray(other.vertices, float) + [V[:, 0].max() + 5.0 - other.vertices[:, 0].min(), 0.0, 0.0]
    F2 = np.asarray(other.faces)
    passes = 0
    while (len(F) + len(F2)) * 4 ** passes < target:
        passes += 1
    Va, Fa = subdivided(V, F, passes)
    Vb, Fb = subdivided(V2, F2, passes)
    return np.vstack([Va, Vb]), np.vstack([Fa, Fb + len(Va)])
