"""Integer voxel keys and their packed int64 codes: voxel sets as sorted arrays, looked up by `searchsorted`.

Voxel keys are integers k = floor(p_W / resolution) (per axis), the voxel of key k spans [k, k+1) * resolution and
its centre is (k + 0.5) * resolution; this is OctoMap's own key minus 2^15. Apart from the map, because its
surface and the judging of its quality look voxels up by the same codes.
"""
from __future__ import annotations

import numpy as np

# Integer keys are packed into one int64 (21 bits per axis, offset to be non-negative) for sorted-array lookups.
_BITS = 21
_OFFSET = 1 << (_BITS - 1)


def pack_keys(k) -> np.ndarray:
    """(N, 3) int voxel keys -> (N,) int64 codes, unique per key, for |k| < 2^20."""
    k = np.asarray(k, np.int64) + _OFFSET
    return (k[:, 0] << (2 * _BITS)) | (k[:, 1] << _BITS) | k[:, 2]


def unpack_codes(codes) -> np.ndarray:
    """Inverse of `pack_keys`: (N,) int64 codes -> (N, 3) int64 keys."""
    codes = np.asarray(codes, np.int64)
    mask = (1 << _BITS) - 1
    return np.column_stack([codes >> (2 * _BITS), (codes >> _BITS) & mask, codes & mask]) - _OFFSET


def contains(sorted_codes: np.ndarray, codes: np.ndarray) -> np.ndarray:
    """(N,) bool: which of `codes` occur in the sorted array `sorted_codes`."""
    if len(sorted_codes) == 0:
        return np.zeros(len(codes), bool)
    i = np.minimum(np.searchsorted(sorted_codes, codes), len(sorted_codes) - 1)
    return sorted_codes[i] == codes
