"""The engine's ambient light cube: six linear colours, blended by the squared normal (spec §2.4).

Order is the register order A[0..5] = +X, -X, +Y, -Y, +Z, -Z (Source worlds are Z-up). The cube
is sampled with N for diffuse and with V for the rim (spec §2.10); it never feeds the Phong lobe.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .params import vec3

FACES = ("+X", "-X", "+Y", "-Y", "+Z", "-Z")


@dataclass(frozen=True)
class AmbientCube:
    colors: tuple[tuple[float, float, float], ...]  # 6 linear rgb, in FACES order

    def __post_init__(self) -> None:
        arr = np.asarray(self.colors, dtype=np.float64)
        if arr.shape != (6, 3) or not np.isfinite(arr).all():
            raise ValueError(f"ambient cube: expected 6 finite rgb colours (+X,-X,+Y,-Y,+Z,-Z), got {arr.shape}")
        object.__setattr__(self, "colors", tuple(vec3(row) for row in arr))

    @classmethod
    def uniform(cls, rgb: Sequence[float]) -> AmbientCube:
        return cls(tuple(vec3(rgb) for _ in range(6)))

    @classmethod
    def black(cls) -> AmbientCube:
        return cls.uniform((0.0, 0.0, 0.0))

    def as_array(self) -> np.ndarray:
        return np.asarray(self.colors, dtype=np.float64)


def as_cube_array(cube: AmbientCube | np.ndarray | Sequence[Sequence[float]]) -> np.ndarray:
    """(6, 3) float64 from an AmbientCube or anything array-like of that shape."""
    if isinstance(cube, AmbientCube):
        return cube.as_array()
    return AmbientCube(tuple(tuple(row) for row in np.asarray(cube, dtype=np.float64))).as_array()


def sample_components(cube: np.ndarray, nx: np.ndarray, ny: np.ndarray, nz: np.ndarray) -> np.ndarray:
    """spec §2.4 AmbientCube(n) for unit vectors given as components; returns (3, n).

    The face weights are written as six non-negative squares (n_i^2 on the face the sign of n_i
    picks, 0 on the other), so the cube becomes one (3, 6) @ (6, n) product.
    """
    shape = np.shape(nx)
    w = np.empty((6,) + shape, dtype=np.float64)
    for axis, comp in enumerate((nx, ny, nz)):
        np.square(np.maximum(comp, 0.0, out=w[2 * axis, ...]), out=w[2 * axis, ...])
        np.square(np.minimum(comp, 0.0, out=w[2 * axis + 1, ...]), out=w[2 * axis + 1, ...])
    # An exact 0 component lands on the + face in the engine (n >= 0); its weight is 0 either way.
    return np.dot(cube.T, w)


def sample_ambient_cube(cube: AmbientCube | np.ndarray, n: np.ndarray) -> np.ndarray:
    """spec §2.4: A(n) = sum over axes of n_i^2 * (face picked by the sign of n_i); (..., 3)."""
    arr = as_cube_array(cube)
    n = np.asarray(n, dtype=np.float64)
    return np.moveaxis(sample_components(arr, n[..., 0], n[..., 1], n[..., 2]), 0, -1)


