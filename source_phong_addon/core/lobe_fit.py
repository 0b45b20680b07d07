"""The engine's Phong lobe expressed with Blender's GGX BSDF: the fitted exponent -> roughness
table and the intensity compensation (Blender-lit mode, docs/blender_lit.md).

The engine's specular from one light is (spec §2.7, §2.8)

    S = W(N·V) * pow(saturate(R·L), k) * saturate(N·L) * Cl          W = mask * F * boost * T

with a peak of 1 whatever k (not energy-normalised). Blender's Glossy BSDF (GGX, alpha =
roughness², Smith height-correlated G, no Fresnel) gives, under a light whose Lambert-equivalent
engine colour is Cl (core.lights: a Blender light of irradiance E maps to Cl = E / pi),

    S_b = c * pi * f_ggx(V, L; alpha) * N·L * Cl                     c = the BSDF colour.

At the mirror direction (L = R, H = N, N·L = N·V = n) f_ggx = G2(n) / (4 pi alpha² n²) with
G2(n) = n / sqrt(n² + alpha² (1 - n²)), so the colour that makes the *peaks* equal is

    c_peak(n, alpha) = 4 alpha² n sqrt(n² + alpha² (1 - n²))         (peak_compensation)

It depends on the view only, so the material multiplies it into the BSDF colour with W. The
lobe *shapes* still differ (a Phong lobe is round around R; GGX is round around H and stretches
at grazing angles), so per exponent we fit three numbers against the model on a sphere under a
point light (tools/fit_lobe.py): the roughness, a scale s and a power p of N·V,

    c(n) = s * n^p * c_peak(n, roughness²)                            (compensation)

minimising the specular RMSE relative to the engine's specular peak. The tables below are that
fit; between rows the three numbers are interpolated linearly in log k; above the last row the
roughness follows the small-angle asymptote of both lobes (pow(cos 2θh, k) ≈ exp(-2 k θh²), the
GGX/Beckmann core exp(-θh²/alpha²): alpha² = 1/(2k), roughness ∝ k^-1/4); below the first row
the first row is used (k < 1 only arises from $phongexponentfactor or FASTPATH; GGX cannot get
broader than roughness 1).

The Cycles OSL lobe needs no fit: Cycles' ``phong_ramp`` closure evaluates
``colour * (k + 2) / (2 pi) * pow(R·L, k) * N·L``, so a weight of 2 / (k + 2) makes it the engine's
lobe exactly (``osl_normalisation``).

The importers' formulas the report compares against (anchors.md): SourceIO
roughness = sqrt(2 / (k + 2)); Plumber roughness = 0.66 (150 - k) / 150 (clamped to [0, 1]
by Blender).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np


@dataclass(frozen=True)
class LobeTable:
    """One fit: rows of (k, roughness, scale, nv_power), k increasing."""

    name: str
    source: str  # how it was obtained (tool, scene, engine, resolution, samples, date)
    k: tuple[float, ...]
    roughness: tuple[float, ...]
    scale: tuple[float, ...]
    nv_power: tuple[float, ...]
    rel_rmse: tuple[float, ...] = ()  # the fit's own residual per row (specular RMSE / peak)

    def __post_init__(self) -> None:
        n = len(self.k)
        if n < 2 or any(len(getattr(self, f)) != n for f in ("roughness", "scale", "nv_power")):
            raise ValueError(f"lobe table {self.name}: columns of different lengths")
        if any(b <= a for a, b in zip(self.k, self.k[1:], strict=False)):
            raise ValueError(f"lobe table {self.name}: k must increase")


# --- the fitted tables (written by tools/fit_lobe.py; do not edit by hand) -----------------------
# BEGIN FITTED TABLES
TABLES: Mapping[str, LobeTable] = MappingProxyType({
    'formula-ggx': LobeTable(
        name='formula-ggx',
        source=('provisional: numpy GGX formula on the canonical sphere, 64 px (tools/fit_lobe.py --method '
                'formula)'),
        k=(1.0, 2.0, 5.0, 10.0, 50.0, 150.0),
        roughness=(0.707, 0.643, 0.547, 0.477, 0.331, 0.26),
        scale=(1.093, 1.078, 1.065, 1.05, 1.033, 0.952),
        nv_power=(-0.8, -0.9, -1.0, -1.0, -1.0, -0.85),
        rel_rmse=(),
    ),
    'cycles-ggx': LobeTable(
        name='cycles-ggx',
        source=('tools/fit_lobe.py: cycles render, canonical sphere, point light, 96 px, 1 sample, 40 rough'
                'ness values, Blender 5.0.1, 2026-12-13'),
        k=(1.0, 1.5, 2.0, 3.0, 5.0, 8.0, 12.0, 20.0, 35.0, 60.0, 100.0, 150.0, 250.0),
        roughness=(0.6918, 0.6918, 0.6492, 0.6093, 0.5367, 0.5037, 0.4727, 0.4164, 0.3668, 0.3231, 0.2846, 0.2507,
            0.2208),
        scale=(1.0856, 1.0161, 1.0501, 1.0427, 1.0866, 1.0279, 0.9872, 0.9976, 0.9867, 0.9796, 0.9721, 1.0245,
            1.0186),
        nv_power=(-1.2, -0.9, -1.0, -1.0, -1.2, -1.1, -1.0, -1.1, -1.1, -1.1, -1.2, -1.2, -1.2),
        rel_rmse=(0.0818, 0.0702, 0.0611, 0.0505, 0.04, 0.0299, 0.0245, 0.0181, 0.0135, 0.0103, 0.0079, 0.0066,
            0.0053),
    ),
    'cycles-multi_ggx': LobeTable(
        name='cycles-multi_ggx',
        source=('tools/fit_lobe.py: cycles render, canonical sphere, point light, 96 px, 1 sample, 40 rough'
                'ness values, Blender 5.0.1, 2026-12-13'),
        k=(1.0, 1.5, 2.0, 3.0, 5.0, 8.0, 12.0, 20.0, 35.0, 60.0, 100.0, 150.0, 250.0),
        roughness=(0.6918, 0.6918, 0.6492, 0.6093, 0.5367, 0.5037, 0.4727, 0.4164, 0.3668, 0.3231, 0.2846, 0.2507,
            0.2208),
        scale=(0.8586, 0.7611, 0.8801, 0.9406, 1.0518, 0.9953, 0.9757, 0.9935, 0.9852, 0.9792, 0.972, 1.0244,
            1.0185),
        nv_power=(-1.2, -1.2, -1.2, -1.1, -1.2, -1.2, -1.0, -1.1, -1.1, -1.1, -1.2, -1.2, -1.2),
        rel_rmse=(0.0862, 0.0726, 0.062, 0.0508, 0.04, 0.0299, 0.0245, 0.0181, 0.0135, 0.0103, 0.0079, 0.0066,
            0.0053),
    ),
    'eevee-ggx': LobeTable(
        name='eevee-ggx',
        source=('tools/fit_lobe.py: eevee render, canonical sphere, point light, 96 px, 1 sample, 40 roughn'
                'ess values, Blender 5.0.1, 2026-12-13'),
        k=(1.0, 1.5, 2.0, 3.0, 5.0, 8.0, 12.0, 20.0, 35.0, 60.0, 100.0, 150.0, 250.0),
        roughness=(0.7371, 0.6918, 0.6492, 0.6093, 0.5719, 0.5037, 0.4727, 0.4164, 0.3668, 0.3231, 0.2846, 0.2507,
            0.2208),
        scale=(0.9777, 0.973, 1.0259, 1.0207, 0.9544, 1.0207, 0.9683, 0.9909, 0.9872, 0.9794, 0.9981, 1.0776,
            1.1001),
        nv_power=(-1.0, -1.2, -1.2, -1.2, -1.2, -1.2, -1.2, -1.2, -1.2, -1.2, -1.2, -1.2, -1.2),
        rel_rmse=(0.0592, 0.0511, 0.0477, 0.0409, 0.0334, 0.0269, 0.0227, 0.0175, 0.0133, 0.0102, 0.0079, 0.0064,
            0.0052),
    ),
})
# END FITTED TABLES

# Which table each (engine, distribution) uses; falls back to the formula fit.
DEFAULT_TABLE = "formula-ggx"


def table_for(engine: str = "cycles", distribution: str = "GGX") -> LobeTable:
    """The fit for ``engine`` (cycles / eevee) and Blender ``distribution`` (GGX, MULTI_GGX)."""
    key = f"{engine.lower()}-{distribution.lower()}"
    return TABLES.get(key) or TABLES.get(f"{engine.lower()}-ggx") or TABLES[DEFAULT_TABLE]


def lobe_parameters(k: float, table: LobeTable | None = None) -> tuple[float, float, float]:
    """(roughness, scale, nv_power) for exponent ``k`` (module docstring)."""
    t = table or TABLES[DEFAULT_TABLE]
    k = float(k)
    if not math.isfinite(k):
        k = t.k[-1] if k > 0 else t.k[0]
    if k >= t.k[-1]:
        # small-angle asymptote: roughness ∝ k^-1/4 (alpha² = 1/(2k))
        r = t.roughness[-1] * (k / t.k[-1]) ** -0.25
        return max(r, MIN_ROUGHNESS), t.scale[-1], t.nv_power[-1]
    if k <= t.k[0]:
        return t.roughness[0], t.scale[0], t.nv_power[0]
    x = math.log(k)
    xs = np.log(np.asarray(t.k))
    return (float(np.interp(x, xs, t.roughness)), float(np.interp(x, xs, t.scale)),
            float(np.interp(x, xs, t.nv_power)))


# Blender clamps GGX roughness internally (alpha >= 1e-4 in Cycles); below ~0.01 the lobe is a
# mirror for any resolution we render, so we stop there (k ≈ 1e7).
MIN_ROUGHNESS = 0.01
# N·V below this is treated as this in n^p (p < 0): the compensation stays finite at the horizon.
MIN_NV = 1e-3


def peak_compensation(n_dot_v: np.ndarray | float, alpha: float) -> np.ndarray:
    """c_peak(n, alpha) = 4 alpha² n sqrt(n² + alpha² (1 - n²)), 0 for n <= 0 (module docstring)."""
    n = np.clip(np.asarray(n_dot_v, dtype=np.float64), 0.0, 1.0)
    a2 = alpha * alpha
    return 4.0 * a2 * n * np.sqrt(n * n + a2 * (1.0 - n * n))


def compensation(n_dot_v: np.ndarray | float, roughness: float, scale: float, nv_power: float) -> np.ndarray:
    """c(n) = scale * n^p * c_peak(n, roughness²): the BSDF colour per unit engine weight W."""
    n = np.clip(np.asarray(n_dot_v, dtype=np.float64), 0.0, 1.0)
    return scale * np.maximum(n, MIN_NV) ** nv_power * peak_compensation(n, roughness * roughness)


def osl_normalisation(k: np.ndarray | float) -> np.ndarray:
    """Weight that turns Cycles' phong_ramp ((k+2)/(2 pi) pow(R·L, k)) into the engine lobe."""
    return 2.0 / (np.maximum(np.asarray(k, dtype=np.float64), 0.0) + 2.0)


# --- the anchors: other importers' exponent -> roughness (anchors.md §1, §3) ----------------------


def sourceio_roughness(k: float) -> float:
    """SourceIO ``phong_exponent_to_roughness``: sqrt(2 / (k + 2))."""
    return math.sqrt(2.0 / (max(float(k), 0.0) + 2.0))


def plumber_roughness(k: float) -> float:
    """Plumber ``phong_exponent_to_roughness``: 0.66 (150 - k) / 150, as Blender clamps it."""
    return min(max(0.66 * (150.0 - float(k)) / 150.0, 0.0), 1.0)


ANCHORS = MappingProxyType({"sourceio": sourceio_roughness, "plumber": plumber_roughness})
