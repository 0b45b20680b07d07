"""$detail in the lit model (core/detail.py): TextureCombine before lighting, modes 0-4, and
TextureCombinePostLighting after it, modes 5-6 (SDK 2013 common_ps_fxc.h; spec §2.9 names both,
§2.14 gives the colour space: raw for mode 0, sRGB otherwise), against hand-computed values.
One pixel, normal +Z, eye on +Z, no lights, a uniform ambient cube: rgb = albedo * cube."""

from __future__ import annotations

from dataclasses import replace
from types import MappingProxyType, SimpleNamespace

import numpy as np
import pytest

from source_phong_addon.core.model import GBuffer, evaluate, srgb_to_linear
from source_phong_addon.core.params import ROLE_COLOUR_SPACE, SourceMaterial, TextureSlot
from source_phong_addon.core.texture import Texture


def lin(v: float) -> float:
    return float(srgb_to_linear(np.array(v)))


def with_detail(material: SourceMaterial, mode: int, factor: float, scale: float = 1.0) -> SourceMaterial:
    # the resolver's Detail(scale, blend_mode, blend_factor, tint); set as an attribute until it lands
    detail = SimpleNamespace(scale=scale, blend_mode=mode, blend_factor=factor, tint=(1.0, 1.0, 1.0))
    if "detail" in {f for f in SourceMaterial.__dataclass_fields__}:
        return replace(material, detail=detail)
    object.__setattr__(material, "detail", detail)
    return material


def material(mode: int, factor: float, scale: float = 1.0, **fields) -> SourceMaterial:
    slots = MappingProxyType({r: TextureSlot(r, f"test/{r}", ROLE_COLOUR_SPACE[r]) for r in ("base", "detail")})
    m = SourceMaterial(path="test.vmt", shader="vertexlitgeneric", profile="sdk2013-mp", phong=True,
                       textures=slots, **fields)
    return with_detail(m, mode, factor, scale)


def tex(role: str, pixels) -> Texture:
    px = np.asarray(pixels, dtype=np.float32)
    px = px.reshape((1, 1, 1, 4)) if px.ndim == 1 else px[None]
    return Texture(f"test/{role}", role, ROLE_COLOUR_SPACE[role], px)


def shade(m: SourceMaterial, base, detail, cube: float = 1.0, uv=(0.5, 0.5)):
    g = GBuffer(position=np.zeros((1, 3)), uv=np.array([uv]), normal=np.array([[0.0, 0.0, 1.0]]))
    r = evaluate(m, {"base": tex("base", base), "detail": tex("detail", detail)}, g, (0.0, 0.0, 10.0), [],
                 np.full((6, 3), cube), terms=True)
    return r.rgb[0], float(r.alpha[0]), r


B = 0.5  # the base texel, sRGB-encoded; linear lin(0.5) = 0.214
REL = 2 ** -22  # texels are stored float32 after their sRGB decode (half an ulp each, a few products)


def test_mode0_mod2x_reads_the_detail_raw():
    # mode 0: base.rgb *= lerp(1, 2 detail.rgb, f); the detail is NOT sRGB-decoded (spec §2.14)
    rgb, _, _ = shade(material(0, 0.5), (B, B, B, 1), (0.75, 0.75, 0.75, 1))
    assert rgb == pytest.approx([lin(B) * (1 + (2 * 0.75 - 1) * 0.5)] * 3, rel=REL)


def test_mode1_additive_reads_the_detail_srgb():
    # mode 1: base.rgb += f * detail.rgb, detail decoded: 0.214 + 0.5 * 0.214
    rgb, _, _ = shade(material(1, 0.5), (B, B, B, 1), (0.5, 0.5, 0.5, 1))
    assert rgb == pytest.approx([lin(B) * 1.5] * 3, rel=REL)


def test_mode2_detail_over_base_by_detail_alpha():
    # mode 2: lerp(base.rgb, detail.rgb, f * detail.a): detail white, a = 0.5, f = 1
    rgb, _, _ = shade(material(2, 1.0), (B, B, B, 1), (1, 1, 1, 0.5))
    assert rgb == pytest.approx([lin(B) + (1 - lin(B)) * 0.5] * 3, rel=REL)


def test_mode3_fade_includes_alpha():
    # mode 3: lerp(base, detail, f) on RGBA; with $translucent the alpha is base.a * M.a
    m = material(3, 0.25, translucent=True)
    rgb, alpha, _ = shade(m, (B, B, B, 0.2), (1, 1, 1, 1.0))
    assert rgb == pytest.approx([lin(B) + (1 - lin(B)) * 0.25] * 3, rel=REL)
    assert alpha == pytest.approx(0.2 + 0.8 * 0.25, rel=REL)


def test_mode4_base_over_detail_takes_the_detail_alpha():
    # mode 4: lerp(base.rgb, detail.rgb, f (1 - base.a)); alpha = detail.a
    m = material(4, 1.0, translucent=True)
    rgb, alpha, _ = shade(m, (B, B, B, 0.25), (1, 1, 1, 0.6))
    assert rgb == pytest.approx([lin(B) + (1 - lin(B)) * 0.75] * 3, rel=REL)
    assert alpha == pytest.approx(0.6, rel=REL)


def test_mode5_adds_the_detail_after_lighting():
    # mode 5: lit diffuse += f detail.rgb, after lighting: cube 0.5 -> 0.5 base + 0.5 detail
    # (before lighting it would be 0.5 (base + 0.5 detail)); counted in the selfillum term
    rgb, _, r = shade(material(5, 0.5), (B, B, B, 1), (1, 1, 1, 1), cube=0.5)
    assert rgb == pytest.approx([0.5 * lin(B) + 0.5] * 3, rel=REL)
    assert r.terms["selfillum"][0] == pytest.approx([0.5] * 3, rel=REL)
    assert r.terms["diffuse"][0] == pytest.approx([0.5 * lin(B)] * 3, rel=REL)


@pytest.mark.parametrize(("factor", "added"), [
    (1.0, 0.6),  # f >= 0.5: m = 1/f = 1, a = 1 - m = 0: saturate(d)
    (0.25, 0.1),  # f < 0.5: m = 4 f = 1, a = -m/2 = -0.5: saturate(d - 0.5)
    (0.5, 0.2),  # f = 0.5: m = 2, a = -1: saturate(2 d - 1)
    (0.1, 0.4 * 0.6 - 0.2),  # m = 4 f = 0.4, a = -0.2: 0.04
])
def test_mode6_threshold_fade(factor, added):
    # mode 6: lit += saturate(m detail.rgb + a); detail sRGB-encoded so that it decodes to 0.6
    encoded = 1.055 * 0.6 ** (1 / 2.4) - 0.055
    rgb, _, _ = shade(material(6, factor), (0, 0, 0, 1), (encoded, encoded, encoded, 1))
    assert rgb == pytest.approx([added] * 3, abs=1e-6)  # the decoded 0.6 is float32 (6e-8)


def test_detail_uv_is_scaled_in_the_engines_v_down_coordinates():
    # $detailscale 1.5 at Blender v = 0.9: engine v = 0.1 -> 0.15, i.e. y = 0.15 * 2 - 0.5 = -0.2
    # on a 2-row detail: 0.8 row 0 + 0.2 row 1 (wrapped). Scaling Blender's v instead (1.35 ->
    # engine 0.65, y = 0.8) would give 0.2 row 0 + 0.8 row 1. Mode 1 on a black base, f = 1.
    rows = np.array([[[0.0, 0.0, 0.0, 1.0]], [[1.0, 1.0, 1.0, 1.0]]])  # sRGB 0 and 1 decode to 0 and 1
    rgb, _, _ = shade(material(1, 1.0, scale=1.5), (0, 0, 0, 1), rows, uv=(0.5, 0.9))
    assert rgb == pytest.approx([0.2] * 3, abs=1e-6)


def test_unsupported_mode_is_ignored_with_a_warning():
    m = material(9, 1.0)
    rgb, _, r = shade(m, (B, B, B, 1), (0, 0, 0, 1))
    assert rgb == pytest.approx([lin(B)] * 3, rel=REL)
    assert any("$detailblendmode 9" in w for w in r.warnings)
