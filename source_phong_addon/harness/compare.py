"""Render vs model, in the units the target is stated in: sRGB-encoded 8-bit levels.

The model is evaluated on the render's own G-buffer (world position, UV and the interpolated
per-vertex frame — vertex normal, tangent, binormal sign — from which the model applies the normal
map itself; never the group's own shading normal or alpha) with the scene's camera, lights and
ambient cube, so a node group that departs from the engine's rules shows as a difference.
Opacity is the engine's (spec §1.1): an opaque material is compared opaque (alpha 1, whatever the
base alpha), an alpha-tested one drawn where the model's alpha passes the test, a translucent
one blended by the model's alpha. Both sides are clamped to
[0, 1] (LDR write, spec §2.12), sRGB-encoded and scaled to 0..255. Pixels on the silhouette
(a 3 × 3 neighbourhood touching the background) are left out: there, one pixel centre sample
of a curved surface is not comparable to anything.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..core.errors import SourcePhongError
from ..core.model import linear_to_srgb
from ..core.params import SourceMaterial
from ..core.texture import Texture

BOUND = 2.0  # Source-exact's promise (docs/report.md): within 2/255 per channel on every non-silhouette pixel


@dataclass(frozen=True)
class Metrics:
    pixels: int  # compared (interior) pixels
    max: tuple[float, float, float]  # per channel, 8-bit sRGB levels
    rmse: tuple[float, float, float]
    p99: tuple[float, float, float]
    worst_pixel: tuple[int, int]  # (row, col), row 0 at the top

    @property
    def max_all(self) -> float:
        return float(max(self.max))

    def passes(self, bound: float = BOUND) -> bool:
        return self.pixels > 0 and self.max_all <= bound

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["max_all"] = self.max_all
        return d

    def summary(self) -> str:
        if self.pixels == 0:
            return "no pixels compared (none covered away from the silhouette)"
        return (f"max {self.max_all:.3f}/255 (R {self.max[0]:.3f} G {self.max[1]:.3f} B {self.max[2]:.3f}), "
                f"rmse {max(self.rmse):.3f}, p99 {max(self.p99):.3f} on {self.pixels} px")


def interior(coverage: np.ndarray) -> np.ndarray:
    """Covered pixels whose 3 × 3 neighbourhood is fully covered (not on a silhouette)."""
    cov = np.asarray(coverage) > 0.5
    pad = np.pad(cov, 1, constant_values=False)
    out = cov.copy()
    h, w = cov.shape
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            out &= pad[1 + dy : 1 + dy + h, 1 + dx : 1 + dx + w]
    return out


def to_8bit(linear_rgb: np.ndarray) -> np.ndarray:
    """Clamp, sRGB-encode, 0..255 (float; no rounding, so errors below a level stay visible)."""
    return linear_to_srgb(np.clip(np.asarray(linear_rgb, dtype=np.float64), 0.0, 1.0)) * 255.0


def metrics(rendered: np.ndarray, expected: np.ndarray, mask: np.ndarray) -> Metrics:
    """Per-channel max / RMSE / p99 of |rendered − expected| in 8-bit sRGB levels over ``mask``."""
    diff = np.abs(to_8bit(rendered[..., :3]) - to_8bit(expected[..., :3]))
    sel = diff[mask]
    if sel.size == 0:
        return Metrics(0, (0.0,) * 3, (0.0,) * 3, (0.0,) * 3, (0, 0))
    worst = np.unravel_index(int(np.argmax(np.where(mask, diff.max(axis=-1), -1.0))), mask.shape)
    return Metrics(
        int(mask.sum()),
        tuple(float(v) for v in sel.max(axis=0)),
        tuple(float(v) for v in np.sqrt((sel**2).mean(axis=0))),
        tuple(float(v) for v in np.percentile(sel, 99, axis=0)),
        (int(worst[0]), int(worst[1])),
    )


def metrics_text(m: Mapping[str, Any]) -> str:
    """One line for a Metrics.as_dict(): a max only where pixels were compared."""
    if not m["pixels"]:
        return "no pixels compared"
    return (f"max {m['max_all']:.3f}/255 (R {m['max'][0]:.3f} G {m['max'][1]:.3f} B {m['max'][2]:.3f}), "
            f"rmse {max(m['rmse']):.3f}, p99 {max(m['p99']):.3f} on {m['pixels']} px")


def opacity(material: SourceMaterial) -> str:
    """How the engine draws ``material`` (spec §1.1): "blend" ($translucent, or $additive, whose
    output is added: compared as the premultiplied colour it adds), "alpha_test" ($alphatest:
    drawn where alpha >= $alphatestreference), else "opaque" (alpha 1)."""
    if material.translucent or getattr(material, "additive", False):
        return "blend"
    return "alpha_test" if material.alpha_test else "opaque"


def expected_premultiplied(rgb: np.ndarray, alpha: np.ndarray, mode: str,
                           reference: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """(the render's expected premultiplied colour, pixels whose opacity is decided) for an
    opacity ``mode`` (:func:`opacity`); an alpha-tested pixel within 1e-4 of the reference could
    go either way in float32 and is left out, like a silhouette."""
    rgb = np.clip(rgb, 0.0, 1.0)
    decided = np.ones(alpha.shape, dtype=bool)
    if mode == "opaque":
        return rgb, decided
    if mode == "alpha_test":
        drawn = alpha >= reference
        return rgb * drawn[..., None], np.abs(alpha - reference) > 1e-4
    return rgb * alpha[..., None], decided


def compare_files(render_exr: str | Path, scene_json: str | Path, reference_exr: str | Path,
                  material: SourceMaterial | None = None) -> Metrics:
    """Metrics of a render (its G-buffer EXR + scene file) against a reference EXR written by
    ``source-phong reference`` (docs/formats.md §4: Reference.RGBA, straight alpha). With
    ``material``, its opacity is the engine's (:func:`opacity`); without, the reference's alpha
    blends."""
    from ..core.scene import read_exr, read_gbuffer, read_scene

    scene = read_scene(scene_json)
    gbuffer, beauty = read_gbuffer(render_exr, scene.gbuffer)
    if beauty is None:
        raise SourcePhongError("the scene's layout names no beauty layer to compare", str(render_exr))
    ref = read_exr(reference_exr)
    try:
        rgb = np.stack([ref[f"Reference.{c}"] for c in "RGB"], axis=-1).astype(np.float64)
        alpha = ref["Reference.A"].astype(np.float64)
    except KeyError as exc:
        raise SourcePhongError(f"no channel {exc} (expected Reference.R/G/B/A)", str(reference_exr)) from None
    mode = opacity(material) if material is not None else "blend"
    reference = float(getattr(material, "alpha_test_reference", 0.5)) if material is not None else 0.5
    # the render's beauty is premultiplied (transparent film)
    premultiplied, decided = expected_premultiplied(rgb, alpha, mode, reference)
    coverage = gbuffer.coverage if gbuffer.coverage is not None else beauty[..., 3]
    return metrics(beauty[..., :3], premultiplied, interior(coverage) & decided)


def compare_render(
    material: SourceMaterial,
    textures: Mapping[str, Texture],
    render_exr: str | Path,
    scene_json: str | Path,
    reference_exr: str | Path | None = None,
) -> Metrics:
    """The ``reference`` command's path on a render, then :func:`compare_files`: the model is
    evaluated on the render's own G-buffer, written to ``reference_exr`` (default: beside the
    render, ``<name>.ref.exr``) and compared with the beauty."""
    from ..core.reference import reference

    render_exr = Path(render_exr)
    ref = Path(reference_exr) if reference_exr else render_exr.with_name(render_exr.stem + ".ref.exr")
    reference(material.path, scene_json, render_exr, ref, material=material, textures=textures)
    return compare_files(render_exr, scene_json, ref, material)
