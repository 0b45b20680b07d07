"""Vectors as component arrays (structure of arrays, for speed): x, y, z each (n,). The helpers
the model's equations are written with; in-place where the caller owns the temporaries."""

from __future__ import annotations

import numpy as np

Vec = tuple[np.ndarray, np.ndarray, np.ndarray]  # x, y, z components, each (n,)
ZERO_LENGTH = 1e-12  # a vector shorter than this has no direction (numerics, not engine)


def normalize(v: Vec, in_place: bool = False) -> tuple[Vec, np.ndarray]:
    """Unit vector and a mask of the vectors too short to have a direction (returned as 0);
    ``in_place`` scales the components themselves (temporaries of the caller)."""
    x, y, z = v
    length = x * x
    length += y * y
    length += z * z
    np.sqrt(length, out=length)
    bad = ~(length > ZERO_LENGTH)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = np.divide(1.0, length, out=length)
    if bad.any():
        inv[bad] = 0.0
    if in_place:
        x *= inv
        y *= inv
        z *= inv
        return (x, y, z), bad
    return (x * inv, y * inv, z * inv), bad


def dot(a: Vec, b: Vec) -> np.ndarray:
    out = a[0] * b[0]
    out += a[1] * b[1]
    out += a[2] * b[2]
    return out


def select(mask: np.ndarray, a: Vec, b: Vec) -> Vec:
    return np.where(mask, a[0], b[0]), np.where(mask, a[1], b[1]), np.where(mask, a[2], b[2])


def saturate(x: np.ndarray) -> np.ndarray:
    """saturate(x) in place: np.clip's values, with the SIMD maximum/minimum loops."""
    np.maximum(x, 0.0, out=x)
    return np.minimum(x, 1.0, out=x)


def accumulate(total: np.ndarray | None, part: np.ndarray) -> np.ndarray:
    """total + part, the first part itself (a sum over lights)."""
    if total is None:
        return part
    total += part
    return total
