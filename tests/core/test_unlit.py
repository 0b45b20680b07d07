"""UnlitGeneric (core/unlit.py) against hand-computed values from the SDK 2013 shader
vertexlit_and_unlit_generic_ps2x.fxc without diffuse lighting: base (after detail) x $color,
alpha, self-illumination, envmap with tint, contrast and saturation; dispatched from
core.model.evaluate by the material's shader."""

from __future__ import annotations

from types import MappingProxyType, SimpleNamespace

import numpy as np
import pytest

from source_phong_addon.core.lights import Light
from source_phong_addon.core.model import GBuffer, evaluate, srgb_to_linear
from source_phong_addon.core.params import ROLE_COLOUR_SPACE, EnvMap, SelfIllum, SourceMaterial, TextureSlot
from source_phong_addon.core.texture import Texture

REL = 2 ** -22  # decoded texels are stored float32


def lin(v: float) -> float:
    return float(srgb_to_linear(np.array(v)))


def unlit(*roles: str, detail=None, **fields) -> SourceMaterial:
    slots = MappingProxyType({r: TextureSlot(r, f"test/{r}", ROLE_COLOUR_SPACE[r]) for r in roles})
    m = SourceMaterial(path="test.vmt", shader="unlitgeneric", profile="sdk2013-mp", phong=False, textures=slots,
                       **fields)
    if detail is not None:
        object.__setattr__(m, "detail", SimpleNamespace(**detail))  # the resolver's Detail, until it lands
    return m


def tex(role: str, rgba) -> Texture:
    return Texture(f"test/{role}", role, ROLE_COLOUR_SPACE[role], np.asarray(rgba, np.float32).reshape(1, 1, 1, 4))


def shade(m, textures=None, envmap=None, lights=()):
    g = GBuffer(position=np.zeros((1, 3)), uv=np.full((1, 2), 0.5), vertex_normal=np.array([[0.0, 0.0, 1.0]]),
                tangent=np.array([[1.0, 0.0, 0.0]]), binormal_sign=np.ones(1))
    r = evaluate(m, textures or {}, g, (0.0, 0.0, 10.0), list(lights), np.full((6, 3), 0.3), envmap=envmap,
                 terms=True)
    return r.rgb[0], float(r.alpha[0]), r


def test_base_times_colour_no_lighting():
    # albedo = base.rgb * $color; no ambient cube, no lights (they would change a lit material)
    m = unlit("base", color=(0.5, 1.0, 0.25))
    sun = Light("directional", (5.0, 5.0, 5.0), direction=(0.0, 0.0, -1.0))
    rgb, alpha, r = shade(m, {"base": tex("base", (0.5, 0.5, 0.5, 1))}, lights=[sun])
    assert rgb == pytest.approx([lin(0.5) * 0.5, lin(0.5), lin(0.5) * 0.25], rel=REL)
    assert alpha == 1.0  # opaque
    assert r.terms["specular"][0] == pytest.approx([0, 0, 0]) and r.terms["rim"][0] == pytest.approx([0, 0, 0])


def test_alpha_is_colour_alpha_times_base_alpha_when_blended():
    # alpha = $alpha * base.a; blended by $translucent with a translucent base (or $alpha < 1)
    m = unlit("base", alpha=0.8, translucent=True)
    assert shade(m, {"base": tex("base", (1, 1, 1, 0.5))})[1] == pytest.approx(0.4)
    m = unlit("base", alpha_test=True)  # alpha test against the default reference 0.7: 0.25 is discarded
    assert shade(m, {"base": tex("base", (1, 1, 1, 0.25))})[1] == 0.0


def test_detail_is_tinted_before_the_combine():
    # detailColor.rgb *= $detailtint, then TextureCombine mode 8 (multiply): lerp(base, base * d, f)
    d = {"scale": 1.0, "blend_mode": 8, "blend_factor": 0.5, "tint": (2.0, 2.0, 2.0)}
    m = unlit("base", "detail", detail=d)
    rgb, _, _ = shade(m, {"base": tex("base", (1, 1, 1, 1)), "detail": tex("detail", (0.5, 0.5, 0.5, 1))})
    dt = 2.0 * lin(0.5)  # mode 8 reads the detail sRGB (spec §2.14: raw only for mode 0)
    assert rgb == pytest.approx([1.0 + (dt - 1.0) * 0.5] * 3, rel=REL)


def test_detail_mode0_reads_raw_and_mode5_adds_after():
    d0 = {"scale": 1.0, "blend_mode": 0, "blend_factor": 1.0, "tint": (1.0, 1.0, 1.0)}
    rgb, _, _ = shade(unlit("base", "detail", detail=d0),
                      {"base": tex("base", (0.5, 0.5, 0.5, 1)), "detail": tex("detail", (0.75, 0.75, 0.75, 1))})
    assert rgb == pytest.approx([lin(0.5) * 1.5] * 3, rel=REL)  # mod2x: base * 2 * 0.75
    d5 = {"scale": 1.0, "blend_mode": 5, "blend_factor": 0.5, "tint": (1.0, 1.0, 1.0)}
    rgb, _, r = shade(unlit("base", "detail", detail=d5, color=(0.5, 0.5, 0.5)),
                      {"base": tex("base", (1, 1, 1, 1)), "detail": tex("detail", (1, 1, 1, 1))})
    assert rgb == pytest.approx([0.5 + 0.5] * 3, rel=REL)  # albedo 0.5, + f * detail after "lighting"


def test_selfillum_mask_lerps_to_tinted_albedo():
    m = unlit("base", "selfillummask", selfillum=SelfIllum(tint=(3.0, 3.0, 3.0)))
    rgb, alpha, _ = shade(m, {"base": tex("base", (1, 1, 1, 1)), "selfillummask": tex("selfillummask", (0.5, 0, 1, 1))})
    assert rgb == pytest.approx([1 + (3 - 1) * 0.5, 1.0, 3.0], rel=REL)
    assert alpha == 1.0


def test_envmap_tint_contrast_saturation():
    # env = cube(R) * tint = (0.5, 0.25, 1) * 0.5; contrast 1 -> env^2; saturation 0 -> grey
    cube = lambda d: np.tile([0.5, 0.25, 1.0], (d.shape[0], 1))  # noqa: E731
    m = unlit(envmap=EnvMap(tint=(0.5, 0.5, 0.5)))
    rgb, _, r = shade(m, envmap=cube)
    assert rgb == pytest.approx([1 + 0.25, 1 + 0.125, 1 + 0.5], rel=1e-12)  # no base: white albedo
    object.__setattr__(m.envmap, "contrast", 1.0)
    object.__setattr__(m.envmap, "saturation", 0.0)
    rgb, _, r = shade(m, envmap=cube)
    sq = np.array([0.25, 0.125, 0.5]) ** 2
    grey = 0.299 * sq[0] + 0.587 * sq[1] + 0.114 * sq[2]
    assert r.terms["envmap"][0] == pytest.approx([grey] * 3, rel=1e-12)


def test_envmap_reflects_about_the_vertex_normal():
    # R = 2 N (N·E) - E (N·N): N = +Z, E = (0, 0, 10) -> R = +Z: the cube is read straight up
    seen = []

    def cube(d):
        seen.append(d.copy())
        return np.ones_like(d)

    shade(unlit(envmap=EnvMap()), envmap=cube)
    assert seen[0][0] / np.linalg.norm(seen[0][0]) == pytest.approx([0.0, 0.0, 1.0])
