"""$detail: the detail texture combined with the base before lighting (TextureCombine) or with
the lit diffuse after it (TextureCombinePostLighting), as SDK 2013 common_ps_fxc.h writes them;
spec §2.9 names both and leaves them unexpanded, §2.14 gives the detail's colour space (raw for
mode 0, sRGB otherwise). Shared by the lit model (core/model.py) and UnlitGeneric (core/unlit.py)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

DETAIL_MODES = range(7)  # skin_ps20b.fxc: STATIC "DETAIL_BLEND_MODE" "0..6"
UNLIT_DETAIL_MODES = range(10)  # vertexlit_and_unlit_generic_ps2x.fxc: "DETAIL_BLEND_MODE" "0..9"


@dataclass(frozen=True)
class DetailConstants:
    """$detail: TextureCombine / TextureCombinePostLighting (SDK 2013 common_ps_fxc.h)."""

    scale: float  # $detailscale: detail UV = base UV * scale (D3D coordinates, v down)
    blend_mode: int  # $detailblendmode 0..6
    blend_factor: float  # $detailblendfactor


def detail_uv(uv: np.ndarray, scale: float) -> np.ndarray:
    """The detail texture's UV: the base UV times $detailscale, in the engine's coordinates (v
    down, SetVertexShaderTextureScaledTransform): Blender u' = s u, v' = 1 - s (1 - v)."""
    out = np.empty_like(uv)
    out[:, 0] = uv[:, 0] * scale
    out[:, 1] = 1.0 - scale * (1.0 - uv[:, 1])
    return out


def detail_combine(d: DetailConstants, base4: np.ndarray, detail: np.ndarray) -> np.ndarray:
    """TextureCombine (SDK 2013 common_ps_fxc.h) on the linear base RGBA, blend factor f:
    0 mod2x rgb * lerp(1, 2 detail.rgb, f); 1 rgb + f detail.rgb; 2 lerp(rgb, detail.rgb,
    f detail.a); 3 lerp(rgba, detail.rgba, f); 4 lerp(rgb, detail.rgb, f (1 - a)), a = detail.a;
    7 mod2x of lerp(detail.r, detail.a, base.a); 8 lerp(rgba, rgba * detail, f); 9 a = lerp(a,
    a detail.a, f) (7-9: UnlitGeneric / VertexLitGeneric only, the skin shader stops at 6).
    Modes 5 and 6 act after lighting (:func:`detail_post_lighting`). A new array."""
    f, mode = d.blend_factor, d.blend_mode
    out = base4.copy()
    rgb, drgb = base4[:3], detail[:3]
    if mode == 0:
        out[:3] = rgb * (1.0 + (2.0 * drgb - 1.0) * f)
    elif mode == 1:
        out[:3] = rgb + f * drgb
    elif mode == 2:
        out[:3] = rgb + (drgb - rgb) * (f * detail[3])
    elif mode == 3:
        out = base4 + (detail - base4) * f
    elif mode == 4:
        out[:3] = rgb + (drgb - rgb) * (f * (1.0 - base4[3]))
        out[3] = detail[3]
    elif mode == 7:  # mod2x of one of two patterns: detail.r or detail.a, chosen by base.a
        pattern = detail[0] + (detail[3] - detail[0]) * base4[3]
        out[:3] = rgb * (1.0 + (2.0 * pattern - 1.0) * f)
    elif mode == 8:
        out = base4 + (base4 * detail - base4) * f
    elif mode == 9:
        out[3] = base4[3] + (base4[3] * detail[3] - base4[3]) * f
    return out


def detail_post_lighting(d: DetailConstants, lit: np.ndarray, detail: np.ndarray) -> np.ndarray:
    """TextureCombinePostLighting (common_ps_fxc.h) on the lit diffuse, after self-illumination:
    mode 5 adds f detail.rgb; mode 6 adds saturate(m detail.rgb + a), m = 1/f, a = 1 - m for
    f >= 0.5, else m = 4 f, a = -m/2 (a band of the detail remapped to 0..1). Others: unchanged."""
    f = d.blend_factor
    if d.blend_mode == 5:
        return lit + f * detail[:3]
    if d.blend_mode == 6:
        mult = 1.0 / f if f >= 0.5 else 4.0 * f
        add = 1.0 - mult if f >= 0.5 else -0.5 * mult
        return lit + np.clip(mult * np.asarray(detail[:3], dtype=np.float64) + add, 0.0, 1.0)
    return lit
