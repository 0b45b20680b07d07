"""$detail as nodes: the detail lookup (material side) and TextureCombine /
TextureCombinePostLighting (group side), as core/detail.py, the reference, from SDK 2013
common_ps_fxc.h (skin_ps20b.fxc DETAIL_BLEND_MODE 0..6; spec §2.9 names both combines, §2.14
the detail's colour space: raw for mode 0, sRGB otherwise).

Built: modes 0 (mod2x), 1 (additive), 2 (translucent detail: lerp by f x detail.a) before the
lighting, 5 (additive) and 6 (additive threshold fade) after it; for UnlitGeneric also 7 (mod2x of
detail.r or detail.a, chosen by base alpha), 8 (multiply, alpha too) and 9 (alpha only). Modes 3
and 4 (which replace the base alpha, so the lit group's Phong and envmap masks, fed by the
material, would have to follow it) are not built, and occur in none of the corpus materials: a
material with them renders without its detail (``mode`` returns NONE).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from ...core.params import SourceMaterial
from ...core.texture import Texture
from .graph import Graph, Value

NONE = -1  # no detail nodes
PRE_LIGHTING = (0, 1, 2)  # TextureCombine, on the base before the lighting
POST_LIGHTING = (5, 6)  # TextureCombinePostLighting, on the lit diffuse
BUILT = PRE_LIGHTING + POST_LIGHTING
UNLIT_BUILT = BUILT + (7, 8, 9)  # vertexlit_and_unlit_generic_ps2x.fxc DETAIL_BLEND_MODE 0..9
INPUTS = (("Detail", "NodeSocketColor", (1.0, 1.0, 1.0, 1.0)), ("Detail Alpha", "NodeSocketFloat", 1.0),
          ("Detail Blend Factor", "NodeSocketFloat", 1.0))  # $detailblendfactor


def mode(m: SourceMaterial, has_texture: bool, built: tuple[int, ...] = BUILT) -> int:
    """The DETAIL_BLEND_MODE combo the group is built with; NONE without a detail texture (no
    DETAILTEXTURE combo) or for a mode not in ``built``."""
    d = getattr(m, "detail", None)
    if d is None or not has_texture or int(d.blend_mode) not in built:
        return NONE
    return int(d.blend_mode)


def detail_uv(g: Graph, uv: Value, scale: float) -> Value:
    """core.detail.detail_uv: the base UV times $detailscale in the engine's v-down coordinates
    (SetVertexShaderTextureScaledTransform): u' = s u, v' = 1 - s (1 - v)."""
    u, v, _ = g.separate(uv)
    return g.combine(g.mul(u, scale), g.sub(1.0, g.mul(g.sub(1.0, v), scale)), 0.0)


def lookup(g: Graph, m: SourceMaterial, texture: Texture, uv: Value, native: bool,
           tint: tuple[float, float, float] = (1.0, 1.0, 1.0)) -> tuple[Value, Value]:
    """(rgb x ``tint``, alpha) of the detail texture at the detail UV, decoded by the mode (spec
    §2.14: raw for mod2x, sRGB otherwise, per texel: spec Q5)."""
    from .material import _image_lookup

    d = m.detail
    assert d is not None
    space = "raw" if int(d.blend_mode) == 0 else "sRGB"
    rgb, a = _image_lookup(g, replace(texture, colour_space=space), detail_uv(g, uv, float(d.scale)), native)
    return (rgb if tuple(tint) == (1.0, 1.0, 1.0) else g.vmul(rgb, tuple(float(t) for t in tint))), a


def feed(g: Graph, node: Any, m: SourceMaterial, textures: dict[str, Texture], uv: Value, native: bool,
         tint: tuple[float, float, float] = (1.0, 1.0, 1.0)) -> None:
    """Wire the detail lookup and $detailblendfactor into the group node when it has the inputs."""
    if "Detail" not in node.inputs:
        return
    rgb, a = lookup(g, m, textures["detail"], uv, native, tint)
    g.feed(node.inputs["Detail"], rgb)
    g.feed(node.inputs["Detail Alpha"], a)
    assert m.detail is not None
    node.inputs["Detail Blend Factor"].default_value = float(m.detail.blend_factor)


def combine(g: Graph, mode_: int, base: Value, d_rgb: Value, d_a: Value, f: Value) -> Value:
    """TextureCombine (common_ps_fxc.h) of the linear base rgb, modes 0..2; others unchanged."""
    if mode_ == 0:  # mod2x: rgb * lerp(1, 2 detail, f)
        return g.vmul(base, g.vlerp((1.0, 1.0, 1.0), g.vscale(d_rgb, 2.0), f))
    if mode_ == 1:  # additive: rgb + f detail
        return g.vadd(base, g.vscale(d_rgb, f))
    if mode_ == 2:  # translucent detail: lerp(rgb, detail, f detail.a)
        return g.vlerp(base, d_rgb, g.mul(f, d_a))
    return base


def combine_rgba(g: Graph, mode_: int, base: Value, base_a: Value, d_rgb: Value, d_a: Value,
                 f: Value) -> tuple[Value, Value]:
    """TextureCombine of the base rgb and alpha as UnlitGeneric's shader has it (modes 0..2 and
    7..9; core.detail.detail_combine)."""
    if mode_ == 7:  # mod2x of lerp(detail.r, detail.a, base.a)
        pattern = g.lerp(g.separate(d_rgb)[0], d_a, base_a)
        return g.vscale(base, g.lerp(1.0, g.mul(pattern, 2.0), f)), base_a
    if mode_ in (8, 9):  # 8: lerp(rgba, rgba x detail, f); 9: the alpha only
        a = g.lerp(base_a, g.mul(base_a, d_a), f)
        return (g.vlerp(base, g.vmul(base, d_rgb), f) if mode_ == 8 else base), a
    return combine(g, mode_, base, d_rgb, d_a, f), base_a


def post_lighting(g: Graph, mode_: int, lit: Value, d_rgb: Value, d_a: Value, f: Value) -> Value:
    """TextureCombinePostLighting (common_ps_fxc.h) of the lit diffuse, modes 5 and 6 (``d_a``
    unused: the same signature as :func:`combine`)."""
    if mode_ == 5:  # additive: lit + f detail
        return g.vadd(lit, g.vscale(d_rgb, f))
    if mode_ == 6:  # additive threshold fade: lit + saturate(m detail + a)
        wide = g.sub(1.0, g.math("LESS_THAN", f, 0.5))  # f >= 0.5: m = 1/f, a = 1 - m
        mult = g.lerp(g.mul(f, 4.0), g.math("DIVIDE", 1.0, f), wide)  # else m = 4 f, a = -m/2
        add = g.lerp(g.mul(mult, -0.5), g.sub(1.0, mult), wide)
        t = g.vadd(g.vscale(d_rgb, mult), g.combine(add, add, add))
        return g.vadd(lit, g.vmath("MINIMUM", g.vmath("MAXIMUM", t, (0.0, 0.0, 0.0)), (1.0, 1.0, 1.0)))
    return lit
