"""The model's inputs and outputs: the G-buffer (per-pixel world-space inputs of a render, or
built in code) and the shaded result (docs/formats.md §3)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class GBuffer:
    """Per-pixel inputs, arrays of any leading shape (H, W) or (n,), world space, float.

    Either ``normal`` (the final, normalised shading normal the render's node group used) or
    ``vertex_normal`` + ``tangent`` + ``binormal_sign`` (interpolated per-vertex vectors, *not*
    renormalised, spec §2.1; the model applies the normal map itself, spec §2.2). ``binormal``
    may be given instead of the sign (then used as is). ``uv`` follows Blender (v = 0 at the
    bottom). ``coverage`` > 0.5 marks pixels to shade; others get rgb 0, alpha 0.
    """

    position: np.ndarray
    uv: np.ndarray
    normal: np.ndarray | None = None
    vertex_normal: np.ndarray | None = None
    tangent: np.ndarray | None = None
    binormal_sign: np.ndarray | float | None = None
    binormal: np.ndarray | None = None
    coverage: np.ndarray | None = None

    def __post_init__(self) -> None:
        pos = np.asarray(self.position, dtype=np.float64)
        if pos.ndim < 1 or pos.shape[-1] != 3:
            raise ValueError(f"G-buffer position: expected (..., 3), got {pos.shape}")
        shape = pos.shape[:-1]
        object.__setattr__(self, "position", pos)

        def check(name: str, last: int | None) -> None:
            value = getattr(self, name)
            if value is None:
                return
            arr = np.asarray(value, dtype=np.float64)
            want = shape + ((last,) if last else ())
            if last is None and arr.ndim == 0:
                arr = np.full(shape, float(arr))
            if arr.shape != want:
                raise ValueError(f"G-buffer {name}: expected shape {want}, got {arr.shape}")
            object.__setattr__(self, name, arr)

        check("uv", 2)
        for name in ("normal", "vertex_normal", "tangent", "binormal"):
            check(name, 3)
        check("binormal_sign", None)
        check("coverage", None)
        if self.normal is None and self.vertex_normal is None:
            raise ValueError("G-buffer: needs either normal or vertex_normal (+ tangent, binormal_sign)")

    @property
    def shape(self) -> tuple[int, ...]:
        return self.position.shape[:-1]


@dataclass(frozen=True, eq=False)
class ModelResult:
    """The shaded pixels. ``alpha`` is the framebuffer's: 1 for an opaque material, the shader's
    alpha where the engine blends with it, 0 where the alpha test discards. ``additive``
    ($additive): the pixel is rgb · alpha added to what is behind (nothing of it is hidden);
    otherwise rgb · alpha + behind · (1 - alpha)."""

    rgb: np.ndarray  # (..., 3) linear float64, before LINEAR_LIGHT_SCALE, fog and the LDR clamp
    alpha: np.ndarray  # (...)
    terms: Mapping[str, np.ndarray] | None = None  # TERMS, each (..., 3); they sum to rgb
    normal: np.ndarray | None = None  # (..., 3) the shading normal N used (spec §7 step 3)
    coverage: np.ndarray | None = None  # (...) bool: pixels that were shaded
    warnings: tuple[str, ...] = ()
    additive: bool = False





def flatten(gbuffer: GBuffer) -> dict[str, np.ndarray]:
    """The given inputs as (count, k) rows, by field name; a binormal sign of +1 where a tangent
    comes without binormal or sign."""
    count = int(np.prod(gbuffer.shape, dtype=np.int64))
    names = ("position", "uv", "normal", "vertex_normal", "tangent", "binormal", "binormal_sign")
    flat = {k: getattr(gbuffer, k).reshape(count, -1) for k in names if getattr(gbuffer, k) is not None}
    if "tangent" in flat and "binormal" not in flat and "binormal_sign" not in flat:
        flat["binormal_sign"] = np.ones((count, 1))
    return flat


def covered_pixels(gbuffer: GBuffer, flat: Mapping[str, np.ndarray], warnings: list[str]) -> np.ndarray:
    """The pixels to shade (flat bool): coverage > 0.5 and every input finite."""
    count = flat["position"].shape[0]
    covered = np.ones(count, dtype=bool) if gbuffer.coverage is None else gbuffer.coverage.reshape(count) > 0.5
    for arr in flat.values():
        if not np.isfinite(np.sum(arr)):  # non-finite if any value is (or if the sum overflows); then per pixel
            good = np.isfinite(arr).all(axis=1)
            if (covered & ~good).any():
                warnings.append(f"{int((covered & ~good).sum())} G-buffer pixels have non-finite inputs; left out")
            covered &= good
    return covered
