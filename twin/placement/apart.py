"""Beyond the paper: the keep-apart hook, two robots cannot share a place.

`apart(type_a, q_a, type_b, q_b) -> bool` says whether two sensors can stand there together. A hook may also
offer `mask(type_a, q_a, others) -> (N,) bool`, the same rule against many (type, params) pairs at once
(`pipeline3d.KeepApart` does: one vectorised distance per robot kind). `apart_mask` uses it when it is there,
so CC, the swap, the polish and Glob check a candidate against a fleet at numpy's speed.
"""
from __future__ import annotations

import numpy as np


def apart_mask(apart, type_a, q_a, others) -> np.ndarray:
    """(N,) bool: which (type, params) pairs of `others` the sensor (type_a, q_a) keeps apart from; all True
    without a hook."""
    others = list(others)
    if apart is None or not others:
        return np.ones(len(others), bool)
    mask = getattr(apart, "mask", None)
    if mask is not None:
        return np.asarray(mask(type_a, q_a, others), bool)
    return np.array([apart(type_a, q_a, t, q) for t, q in others], bool)


def apart_start(sensor_type, rng, others, apart, tries: int = 20):
    """A random start (`sample_initial`), drawn again up to `tries` times while it stands too close to `others`
    ((type, params) pairs), as CC's new species and Glob's sensors start."""
    q = sensor_type.sample_initial(rng)
    for _ in range(tries):
        if apart_mask(apart, sensor_type, q, others).all():
            break
        q = sensor_type.sample_initial(rng)
    return q


def close_pairs(types, params, apart) -> int:
    """How many pairs of the sensors (types[i], params[i]) break `apart`."""
    return sum(int((~apart_mask(apart, types[i], params[i], zip(types[i + 1:], params[i + 1:]))).sum())
               for i in range(len(params)))
