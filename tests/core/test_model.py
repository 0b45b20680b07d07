"""The analytic engine model (core/model.py) against hand-computed values, one test per line of
spec §7 and more, plus hypothesis properties over the extreme ranges of spec §4 (numerical edge cases).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import replace
from types import MappingProxyType

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from source_phong_addon.core.ambient_cube import AmbientCube, sample_ambient_cube
from source_phong_addon.core.lights import Light
from source_phong_addon.core.model import (
    FLT_MAX,
    GBuffer,
    cube_face_coordinates,
    evaluate,
    exponent_from_texel,
    fresnel4,
    fresnel_ranges,
    linear_to_srgb,
    phong_pow,
    sample_cube,
    srgb_to_linear,
    to_display,
)
from source_phong_addon.core.params import (
    ROLE_COLOUR_SPACE,
    EnvMap,
    Exponent,
    Rim,
    SelfIllum,
    SourceMaterial,
    TextureSlot,
)
from source_phong_addon.core.texture import Texture

BLACK_CUBE = np.zeros((6, 3))


def material(*roles: str, **fields) -> SourceMaterial:
    slots = MappingProxyType({r: TextureSlot(r, f"test/{r}", ROLE_COLOUR_SPACE[r]) for r in roles})
    base = SourceMaterial(path="test.vmt", shader="vertexlitgeneric", profile="sdk2013-mp", phong=True,
                          textures=slots)
    return replace(base, **fields)


def texture(role: str, pixels, clamp: bool = False) -> Texture:
    px = np.asarray(pixels, dtype=np.float32)
    if px.ndim == 1:
        px = px.reshape(1, 1, 1, 4)
    elif px.ndim == 3:
        px = px[None]
    return Texture(f"test/{role}", role, ROLE_COLOUR_SPACE[role], px, clamp_s=clamp, clamp_t=clamp)


def view_at(n_dot_v: float, distance: float = 10.0) -> tuple[float, float, float]:
    """An eye position seeing the origin (normal +Z) with the given N·V, in the XZ plane."""
    s = math.sqrt(max(0.0, 1.0 - n_dot_v * n_dot_v))
    return (distance * s, 0.0, distance * n_dot_v)


def reflect_dir(n_dot_v: float) -> np.ndarray:
    """R = 2N(N·V) - V for N = +Z and V from :func:`view_at`."""
    v = np.array(view_at(n_dot_v, 1.0))
    return 2.0 * np.array([0.0, 0.0, 1.0]) * n_dot_v - v


def sun_from(direction_to_light, color=(1.0, 1.0, 1.0)) -> Light:
    d = -np.asarray(direction_to_light, dtype=np.float64)
    return Light("directional", tuple(color), direction=tuple(d))


def pixel(normal=(0.0, 0.0, 1.0), **kw) -> GBuffer:
    return GBuffer(position=np.zeros((1, 3)), uv=np.full((1, 2), 0.5),
                   normal=None if normal is None else np.array([normal], dtype=np.float64), **kw)


def frame_pixel(vertex_normal=(0.0, 0.0, 1.0), tangent=(1.0, 0.0, 0.0), sign=1.0) -> GBuffer:
    return GBuffer(position=np.zeros((1, 3)), uv=np.full((1, 2), 0.5),
                   vertex_normal=np.array([vertex_normal], dtype=np.float64),
                   tangent=np.array([tangent], dtype=np.float64), binormal_sign=np.array([sign]))


def shade(mat, textures=None, gbuffer=None, eye=(0.0, 0.0, 10.0), lights=(), cube=BLACK_CUBE, envmap=None):
    """Evaluate one pixel; returns (rgb (3,), alpha, terms dict of (3,), result)."""
    r = evaluate(mat, textures or {}, gbuffer or pixel(), eye, list(lights), cube, envmap=envmap, terms=True)
    terms = {k: v.reshape(-1, 3)[0] for k, v in r.terms.items()}
    return r.rgb.reshape(-1, 3)[0], float(r.alpha.reshape(-1)[0]), terms, r


# ================================================================================================
# The tests. Geometry used throughout unless a test says otherwise: one pixel at the origin with
# normal +Z; eye at (0, 0, 10), so V = N and N·V = 1; black ambient cube; no lights.

UP = (0.0, 0.0, 1.0)
F1 = (1.0, 1.0, 1.0)  # $phongfresnelranges [1 1 1]: F ≡ 1, isolates the lobe
FACE_COLOURS = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0], [0, 1, 1], [1, 0, 1]], dtype=np.float64)


def unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v)


# --- §7 step 1 ------------------------------------------------------------------------------------


def test_step1_base_is_srgb_decoded():
    # §7 step 1: base = srgb_to_linear(tex_base.rgb); sRGB 0.5 -> ((0.5 + 0.055)/1.055)^2.4
    expected = ((0.5 + 0.055) / 1.055) ** 2.4
    rgb, alpha, _, _ = shade(material("base", translucent=True), {"base": texture("base", (0.5, 0.5, 0.5, 0.25))},
                             cube=np.ones((6, 3)))
    assert expected == pytest.approx(0.214041, abs=1e-6)
    assert rgb == pytest.approx([expected] * 3, rel=2 ** -24)  # the decoded texel is stored float32
    assert alpha == pytest.approx(0.25)  # §7 step 11: base_a * M.a ($translucent: blended with it)


def test_step1_srgb_texels_are_decoded_before_filtering():
    # spec Q5 (decided) and §2.14: each texel decoded to linear, then the bilinear blend. A 2x2
    # black/white checker seen at its centre blends the four texels equally: linear
    # (0 + 1 + 1 + 0) / 4 = 0.5, where filtering the encoded values first gives
    # srgb_to_linear(0.5) = 0.214 (0.5 is 188/255 on screen, 0.214 is 128/255).
    checker = np.array([[[0, 0, 0, 1], [1, 1, 1, 1]], [[1, 1, 1, 1], [0, 0, 0, 1]]], dtype=np.float64)
    rgb, alpha, _, _ = shade(material("base"), {"base": texture("base", checker)}, cube=np.ones((6, 3)))
    assert rgb == pytest.approx([0.5] * 3, abs=1e-7)  # float32 texel tables: 0.5 exactly, the blend rounds
    assert alpha == 1.0
    # a texel between: sRGB 0.5 decoded alone, filtered with itself, is exactly the decoded value
    half = np.full((2, 2, 4), 0.5)
    rgb, alpha, _, _ = shade(material("base", translucent=True), {"base": texture("base", half)},
                             cube=np.ones((6, 3)))
    assert rgb == pytest.approx([((0.5 + 0.055) / 1.055) ** 2.4] * 3, rel=1e-7)  # float32 storage of the texel
    assert alpha == pytest.approx(0.5)  # alpha is never decoded


def test_step1_no_base_texture_is_white():
    # §7 step 1: white (1,1,1,1) if no base texture; unit N on a uniform cube gives the cube colour
    rgb, alpha, _, _ = shade(material(), cube=np.full((6, 3), 0.25))
    assert rgb == pytest.approx([0.25] * 3, abs=1e-15)
    assert alpha == 1.0


# --- §7 step 2 ------------------------------------------------------------------------------------


def test_step2_fastpath_flat_normal_and_base_alpha_mask():
    # §7 step 2 (fast): n_ts = (0,0,1); mask = base_a. Light along R = N: LR = NL = 1, s = 1, F ≡ 1
    m = material("base", fastpath=True, exponent=Exponent("fastpath", 10.0), fresnel_ranges=F1)
    _, _, t, r = shade(m, {"base": texture("base", (1, 1, 1, 0.25))}, gbuffer=frame_pixel(),
                       lights=[sun_from(UP)])
    assert r.normal[0] == pytest.approx(UP, abs=1e-15)  # not even the flat bump's tilt
    assert t["specular"] == pytest.approx([0.25] * 3, abs=1e-12)


def test_step2_bump_alpha_is_the_mask():
    # §7 step 2: n_ts = 2*bump.rgb - 1 = (0,0,1) for (0.5, 0.5, 1); mask = bump.a = 0.4
    m = material("bump", fresnel_ranges=F1)
    _, _, t, r = shade(m, {"bump": texture("bump", (0.5, 0.5, 1.0, 0.4))}, gbuffer=frame_pixel(),
                       lights=[sun_from(UP)])
    assert r.normal[0] == pytest.approx(UP, abs=1e-15)
    assert t["specular"] == pytest.approx([np.float32(0.4)] * 3, rel=1e-12)  # k = 150 at LR = 1
    assert t["diffuse"] == pytest.approx([1.0] * 3, abs=1e-12)  # h = 1, h² = 1


def test_step2_basemapalphaphongmask_uses_base_alpha_and_drops_the_bump():
    # §7 step 2: lerp(2*bump-1, (0,0,1), bamask=1) is flat; mask = lerp(bump.a, base_a, 1) = base_a
    m = material("base", "bump", basemap_alpha_phong_mask=True, fresnel_ranges=F1)
    tex = {"base": texture("base", (1, 1, 1, 0.6)), "bump": texture("bump", (1.0, 0.5, 0.5, 0.4))}
    _, alpha, t, r = shade(m, tex, gbuffer=frame_pixel(), lights=[sun_from(UP)])
    assert r.normal[0] == pytest.approx(UP, abs=1e-15)
    assert t["specular"] == pytest.approx([np.float32(0.6)] * 3, rel=1e-12)
    assert alpha == 1.0  # §7 step 11: lerp(base_a*M.a, M.a, bamask=1) = M.a


def test_step2_missing_bump_is_the_flat_normal_127_127_255():
    # §7 step 2 note: no bump -> (127,127,255)/255, a = 1 -> n_ts = (-1/255, -1/255, 1)
    _, _, _, r = shade(material(), gbuffer=frame_pixel())
    d = 2.0 * 127.0 / 255.0 - 1.0
    assert d == pytest.approx(-0.0039216, abs=1e-7)
    assert r.normal[0] == pytest.approx(unit((d, d, 1.0)), abs=1e-7)


@pytest.mark.parametrize("slot", [False, True])
def test_step2_skin_path_without_bump_uses_the_flat_textures_tilt_and_alpha(slot):
    # spec §1.1 ($bumpmap absent: TEXTURE_NORMALMAP_FLAT, R=127 G=127 B=255, alpha reads 1) and
    # §7 step 2: n_ts = (d, d, 1), d = 2*127/255 - 1, mask = 1. With the vertex frame S = +X,
    # T = cross(N, S) = +Y, N = +Z: N' = normalize(d, d, 1). V = +Z and one light along +Z:
    # R = 2 N'(N'.V) - V, L.R = 2 Nz^2 - 1, N.L = Nz; with k = 1, F = 1, boost 1 the specular is
    # (2 Nz^2 - 1) * Nz * mask (a $bumpmap slot whose file is missing binds the same texture).
    d = 2.0 * 127.0 / 255.0 - 1.0
    nz = 1.0 / math.sqrt(1.0 + 2.0 * d * d)
    m = material(*(("bump",) if slot else ()), exponent=Exponent("constant", 1.0), fresnel_ranges=F1)
    _, _, t, r = shade(m, gbuffer=frame_pixel(), lights=[sun_from(UP)])
    assert r.normal[0] == pytest.approx([d * nz, d * nz, nz], abs=1e-15)
    assert nz < 1.0 - 1e-5  # the tilt is there: 1 - Nz = 1.5e-5
    assert t["specular"] == pytest.approx([(2.0 * nz * nz - 1.0) * nz] * 3, abs=1e-15)


# --- §7 step 3 ------------------------------------------------------------------------------------


def test_step3_normal_map_uses_the_unrenormalised_interpolated_frame():
    # §7 step 3: N = normalize(S*n.x + T*n.y + Nv*n.z); Nv shortened to 0.5 by interpolation.
    # bump (0.8, 0.5, 0.9) -> n_ts = (0.6, 0, 0.8) -> S*0.6 + Nv*0.8 = (0.6, 0, 0.4)
    m = material("bump")
    _, _, _, r = shade(m, {"bump": texture("bump", (0.8, 0.5, 0.9, 1.0))},
                       gbuffer=frame_pixel(vertex_normal=(0, 0, 0.5)))
    assert r.normal[0] == pytest.approx([0.6 / math.hypot(0.6, 0.4), 0.0, 0.4 / math.hypot(0.6, 0.4)],
                                        abs=1e-6)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_step3_binormal_is_cross_n_s_times_sign(sign):
    # spec §2.1: T = cross(N, S) * tangent.w = (0,1,0) * w for N = +Z, S = +X; bump green 1 -> n_ts.y = 1
    m = material("bump")
    _, _, _, r = shade(m, {"bump": texture("bump", (0.5, 1.0, 0.5, 1.0))}, gbuffer=frame_pixel(sign=sign))
    assert r.normal[0] == pytest.approx([0.0, sign, 0.0], abs=1e-12)


def test_step3_zero_length_normal_falls_back_to_the_vertex_normal():
    # A bump texel (0.5, 0.5, 0.5) decodes to n_ts = 0: the engine normalises 0 (NaN); the
    # documented fallback is normalize(Nv).
    m = material("bump")
    _, _, _, r = shade(m, {"bump": texture("bump", (0.5, 0.5, 0.5, 1.0))},
                       gbuffer=frame_pixel(vertex_normal=(0, 0.6, 0.8)))
    assert r.normal[0] == pytest.approx([0.0, 0.6, 0.8], abs=1e-12)
    assert np.isfinite(r.rgb).all()


def test_step3_zero_length_everything_falls_back_to_v():
    g = GBuffer(position=np.zeros((1, 3)), uv=np.zeros((1, 2)), normal=np.zeros((1, 3)))
    _, _, _, r = shade(material(), gbuffer=g, eye=(0.0, 3.0, 4.0))
    assert r.normal[0] == pytest.approx([0.0, 0.6, 0.8], abs=1e-12)


# --- §7 step 4 and 5: V, N·V, Fresnel ranges, F4, R ------------------------------------------------


def test_step4_5_view_dependence_through_fresnel_lower_segment():
    # §7 step 4: V = normalize(eye - P), N·V = 0.5. step 5: f = 0.5, f² = 0.25 < 0.5:
    # F = lerp(x, y, 2f²) = 0.2 + 0.4*0.5 = 0.4 (ranges 0.2 0.6 1). Light along R: LR = 1, NL = R·N = 0.5
    m = material(fresnel_ranges=(0.2, 0.6, 1.0))
    _, _, t, _ = shade(m, gbuffer=pixel(), eye=view_at(0.5), lights=[sun_from(reflect_dir(0.5))])
    assert t["specular"] == pytest.approx([0.5 * 0.4] * 3, abs=1e-12)


def test_step5_fresnel_upper_segment():
    # §7 step 5: N·V = 0.1: f² = 0.81 >= 0.5 -> F = lerp(y, z, 2f² - 1) = 0.6 + 0.62*0.4 = 0.848
    assert fresnel_ranges(0.1, (0.2, 0.6, 1.0)) == pytest.approx(0.848, abs=1e-12)
    m = material(fresnel_ranges=(0.2, 0.6, 1.0))
    _, _, t, _ = shade(m, eye=view_at(0.1), lights=[sun_from(reflect_dir(0.1))])
    assert t["specular"] == pytest.approx([0.1 * 0.848] * 3, abs=1e-12)


def test_step5_fresnel_is_unclamped_and_switches_at_73_degrees():
    # §7 step 5: no clamp: ranges (-100, 0, 100) reach ±100; the switch f² = 0.5 is at N·V = 1 - sqrt(0.5)
    assert fresnel_ranges(1.0, (-100, 0, 100)) == pytest.approx(-100.0)
    assert fresnel_ranges(0.0, (-100, 0, 100)) == pytest.approx(100.0)
    assert fresnel_ranges(-0.7, (-100, 0, 100)) == pytest.approx(100.0)  # spec §4.7: N·V < 0 -> z
    switch = 1.0 - math.sqrt(0.5)
    assert math.degrees(math.acos(switch)) == pytest.approx(72.97, abs=0.01)
    assert fresnel_ranges(switch, (0.2, 0.6, 1.0)) == pytest.approx(0.6, abs=1e-12)


def test_step5_fresnel4_and_default_ranges_are_f_squared():
    # §7 step 5: F4 = (f²)²; default (0, 0.5, 1) gives F = f² (spec §2.3)
    assert fresnel4(0.5) == pytest.approx(0.0625)
    ndv = np.linspace(-1, 1, 2001)
    f = np.clip(1 - ndv, 0, 1)
    assert np.abs(fresnel_ranges(ndv, (0.0, 0.5, 1.0)) - f * f).max() < 1e-15


def test_step5_reflected_eye_vector_feeds_the_envmap():
    # §7 step 5: R = 2N(N·V) - V; the envmap cube is sampled along R (step 7)
    seen = []

    def cube(d):
        seen.append(np.array(d))
        return np.ones_like(d)

    m = material(envmap=EnvMap())
    shade(m, eye=view_at(0.5), envmap=cube)
    assert seen[0][0] == pytest.approx(reflect_dir(0.5), abs=1e-12)
    assert reflect_dir(0.5) == pytest.approx([-math.sqrt(0.75), 0.0, 0.5])


# --- §7 step 5b: exponent and tint ------------------------------------------------------------------

COS = 0.9  # light at acos(0.9) from N, eye along N: LR = NL = 0.9
OFF_PEAK = (math.sqrt(1 - COS * COS), 0.0, COS)


def lobe(m, textures=None, **kw):
    """Specular of one light at LR = NL = COS, F ≡ 1 (ranges [1 1 1]) unless the material says."""
    return shade(m, textures, lights=[sun_from(OFF_PEAK)], **kw)[2]["specular"][0]


@pytest.mark.parametrize(("texel", "k"), [(0, 1.0), (128, 1 + 149 * 128 / 255), (255, 150.0)])
def test_step5b_exponent_texture_red(texel, k):
    # §7 step 5b: k = 1 + 149*e.r; 8-bit texel 0 -> 1, 128 -> 75.79, 255 -> 150 (spec §2.5)
    assert exponent_from_texel(texel / 255) == pytest.approx(k)
    m = material("exponent", fresnel_ranges=F1)
    e = texture("exponent", (texel / 255, 0, 0, 1))
    assert lobe(m, {"exponent": e}) == pytest.approx(COS ** k * COS, rel=1e-6)


def test_step5b_missing_exponent_texture_is_white_150():
    # §7 step 5b: e = (1,1,1,1) without a texture -> k = 150
    assert lobe(material(fresnel_ranges=F1)) == pytest.approx(COS ** 150 * COS, rel=1e-12)


def test_step5b_constant_exponent_ignores_texture_red():
    # §7 step 5b: kc > 0 -> k = kc whatever e.r is
    m = material("exponent", exponent=Exponent("constant", 20.0), fresnel_ranges=F1)
    assert lobe(m, {"exponent": texture("exponent", (0.1, 0, 0, 1))}) == pytest.approx(COS ** 21, rel=1e-12)


def test_step5b_exponent_factor_mp():
    # §7 step 5b (MP): kfac != 0 -> k = 1 + kfac*e.r = 1 + 10*0.5 = 6
    m = material("exponent", exponent=Exponent("factor", float("nan"), factor=10.0), fresnel_ranges=F1)
    assert lobe(m, {"exponent": texture("exponent", (0.5, 0, 0, 1))}) == pytest.approx(COS ** 7, rel=1e-12)


def test_step5b_fastpath_exponent_is_max_c_0():
    # §7 step 5b: fast -> k = max(kc, 0); kc = 30 -> 30 ...
    m = material(fastpath=True, exponent=Exponent("fastpath", 30.0), fresnel_ranges=F1)
    assert lobe(m) == pytest.approx(COS ** 31, rel=1e-12)


def test_step5b_fastpath_without_exponent_uses_pow_0_0_equals_1():
    # ... and kc = -1 (no $phongexponent) -> k = 0: pow(LR, 0) = 1, also where LR = 0 exactly
    # (spec §4.1 undefined; the model's documented choice is 1). Here R·L < 0, so LR = 0, N·L > 0.
    light_dir = unit((0.9, 0.0, 0.1))
    assert float(np.dot(reflect_dir(0.5), light_dir)) < 0
    m = material(fastpath=True, exponent=Exponent("fastpath", 0.0), fresnel_ranges=F1)
    _, _, t, _ = shade(m, eye=view_at(0.5), lights=[sun_from(light_dir)])
    assert t["specular"] == pytest.approx([light_dir[2]] * 3, abs=1e-12)  # s = 1, times NL


def test_step5b_constant_tint():
    # §7 step 5b: Tn = tint when tint.r >= 0; step 11: S*Tn
    m = material(tint=(0.5, 0.25, 2.0), fresnel_ranges=F1)
    assert shade(m, lights=[sun_from(UP)])[2]["specular"] == pytest.approx([0.5, 0.25, 2.0], abs=1e-12)


def test_step5b_albedo_tint_lerps_to_linear_base_by_exponent_green():
    # §7 step 5b: Tn = lerp(1, base, e.g), base linear and before $color. base sRGB 0.735357 -> 0.5
    srgb_half = 1.055 * 0.5 ** (1 / 2.4) - 0.055
    m = material("base", "exponent", tint=None, fresnel_ranges=F1, color=(0.1, 0.1, 0.1))
    tex = {"base": texture("base", (srgb_half, srgb_half, srgb_half, 1)),
           "exponent": texture("exponent", (1.0, 0.5, 0, 1))}
    spec = shade(m, tex, lights=[sun_from(UP)])[2]["specular"]
    assert spec == pytest.approx([0.75] * 3, rel=1e-6)  # 1 + (0.5 - 1)*0.5


def test_step5b_negative_tint_red_selects_the_albedo_tint():
    # spec §2.6: the shader tests c26.r >= 0; r < 0 takes lerp(1, base, e.g) (here e.g = 0 -> 1)
    m = material("exponent", tint=(-1.0, 5.0, 5.0), fresnel_ranges=F1)
    tex = {"exponent": texture("exponent", (1.0, 0.0, 0, 1))}
    assert shade(m, tex, lights=[sun_from(UP)])[2]["specular"] == pytest.approx([1.0] * 3)


def test_step5b_fastpath_ignores_the_tint():
    # §7 step 5b: fast -> Tn = (1,1,1)
    m = material(fastpath=True, exponent=Exponent("fastpath", 5.0), tint=(3.0, 3.0, 3.0), fresnel_ranges=F1)
    assert shade(m, lights=[sun_from(UP)])[2]["specular"] == pytest.approx([1.0] * 3, abs=1e-12)


# --- §7 step 6: ambient cube and local lights ----------------------------------------------------------


def test_step6_ambient_cube_weights_by_squared_normal():
    # §7 step 6: D = ambient_cube(N) = 0.36*A[+X] + 0.64*A[+Z] for N = (0.6, 0, 0.8)
    expected = 0.36 * FACE_COLOURS[0] + 0.64 * FACE_COLOURS[4]
    assert sample_ambient_cube(FACE_COLOURS, np.array([0.6, 0.0, 0.8])) == pytest.approx(expected)
    below = 0.36 * FACE_COLOURS[1] + 0.64 * FACE_COLOURS[5]
    assert sample_ambient_cube(AmbientCube(tuple(map(tuple, FACE_COLOURS))), np.array([-0.6, 0, -0.8])) == \
        pytest.approx(below)
    rgb, _, _, _ = shade(material(), gbuffer=pixel((0.6, 0.0, 0.8)), cube=FACE_COLOURS)
    assert rgb == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize(("n_dot_l", "w"), [(1.0, 1.0), (0.5, 0.5625), (0.0, 0.25), (-0.5, 0.0625), (-1.0, 0.0)])
def test_step6_half_lambert_squared(n_dot_l, w):
    # §7 step 6: h = clip(0.5*N·L + 0.5, 0, 1), D += Cl*h². Point light colour 4 at d = 2: Cl = 4/4 = 1
    s = math.sqrt(1 - n_dot_l**2)
    light = Light("point", (4.0, 4.0, 4.0), position=(2 * s, 0.0, 2 * n_dot_l))
    _, _, t, _ = shade(material(boost=0.0), lights=[light])
    assert t["diffuse"] == pytest.approx([w] * 3, abs=1e-12)


def test_step6_light_attenuation_multiplies_colour():
    # §7 step 6: Cl = C*att, att = 1/(a0 + a1 d + a2 d²) = 1/(1 + 0.5*2 + 0.25*4) = 1/3 (spec §3)
    light = Light("point", (3.0, 6.0, 9.0), position=(0.0, 0.0, 2.0), attenuation=(1.0, 0.5, 0.25))
    _, _, t, _ = shade(material(boost=0.0), lights=[light])
    assert t["diffuse"] == pytest.approx([1.0, 2.0, 3.0], abs=1e-12)


def test_step6_lightwarp_is_doubled_unsquared_and_skips_the_ambient_cube():
    # §7 step 6: D += Cl * 2*lightwarp(h); h = 0.75 at N·L = 0.5. A ramp whose texel centres hold
    # their own u makes lightwarp(h) = h. Ambient 0.1 is added unwarped.
    ramp = np.array([[[(i + 0.5) / 4, (i + 0.5) / 4, (i + 0.5) / 4, 1] for i in range(4)]])
    m = material("lightwarp", boost=0.0)
    _, _, t, _ = shade(m, {"lightwarp": texture("lightwarp", ramp, clamp=True)},
                       lights=[sun_from((math.sqrt(0.75), 0.0, 0.5))], cube=np.full((6, 3), 0.1))
    assert t["diffuse"] == pytest.approx([0.1 + 2 * 0.75] * 3, abs=1e-6)


def test_step6_lights_add_up():
    # §7 step 6: S and D sum over the lights
    m = material(fresnel_ranges=F1)
    _, _, one, _ = shade(m, lights=[sun_from(OFF_PEAK)])
    _, _, two, _ = shade(m, lights=[sun_from(OFF_PEAK), sun_from(OFF_PEAK, (2.0, 2.0, 2.0))])
    assert two["specular"] == pytest.approx(3 * one["specular"], rel=1e-12)
    assert two["diffuse"] == pytest.approx(3 * one["diffuse"], rel=1e-12)


def test_step6_phongwarp_lookup_at_s_and_f_replaces_the_fresnel_mask():
    # §7 step 6: s3 = s * phongwarp(u = s, v = F); step 8: no mask*F with a phong warp. Default ranges
    # at N·V = 1 give F = 0 (no specular without a warp); with it, (u, v) = (1, 0): the top-right texel.
    warp = np.array([[[0.0, 0, 0, 1], [0.5, 1.0, 2.0, 1]], [[9.0, 9, 9, 1], [7.0, 7, 7, 1]]])
    m = material("phongwarp")
    _, _, t, _ = shade(m, {"phongwarp": texture("phongwarp", warp, clamp=True)}, lights=[sun_from(UP)])
    assert t["specular"] == pytest.approx([0.5, 1.0, 2.0], abs=1e-12)
    assert shade(material(), lights=[sun_from(UP)])[2]["specular"] == pytest.approx([0, 0, 0], abs=1e-15)


# --- §7 step 7: envmap ---------------------------------------------------------------------------------

ENV = (0.2, 0.4, 0.8)


def const_cube(d):
    return np.broadcast_to(np.asarray(ENV), d.shape)


def test_step7_envmap_masked_by_base_alpha_and_tinted():
    # §7 step 7: em = base_a (no nmae flag); env = scale * 1 * em * cube(R) * envtint
    m = material("base", envmap=EnvMap(tint=(1.0, 2.0, 0.5), scale=1.0))
    _, _, t, _ = shade(m, {"base": texture("base", (0, 0, 0, 0.25))}, envmap=const_cube)
    assert t["envmap"] == pytest.approx([0.25 * 0.2, 0.25 * 0.8, 0.25 * 0.4], rel=1e-6)


def test_step7_invertphongmask_inverts_only_the_envmap_mask():
    # §7 step 7: em = lerp(em, 1 - em, invert) = 0.75; the specular mask is not inverted (spec §5)
    m = material("base", envmap=EnvMap(), invert_phong_mask=True, basemap_alpha_phong_mask=True,
                 fresnel_ranges=F1)
    _, _, t, _ = shade(m, {"base": texture("base", (1, 1, 1, 0.25))}, envmap=const_cube, lights=[sun_from(UP)])
    assert t["envmap"] == pytest.approx([0.75 * c for c in ENV], rel=1e-6)
    assert t["specular"] == pytest.approx([0.25] * 3, rel=1e-6)


def test_step7_normalmapalphaenvmapmask_uses_the_mask_before_fresnel():
    # §7 step 7: em = lerp(base_a, mask, 1) = bump.a = 0.4 (F = 0 at N·V = 1 does not touch it)
    m = material("bump", envmap=EnvMap(normalmap_alpha_mask=True))
    _, _, t, _ = shade(m, {"bump": texture("bump", (0.5, 0.5, 1.0, 0.4))}, gbuffer=frame_pixel(),
                       envmap=const_cube)
    assert t["envmap"] == pytest.approx([0.4 * c for c in ENV], rel=1e-6)


def test_step7_envmapfresnel_and_scale():
    # §7 step 7: lerp(1, F, envFres): N·V = 0.5, default ranges F = f² = 0.25; envFres 0.5 -> 0.625; scale 16
    m = material(envmap=EnvMap(fresnel=0.5, scale=16.0))
    _, _, t, _ = shade(m, eye=view_at(0.5), envmap=const_cube)
    assert t["envmap"] == pytest.approx([16 * 0.625 * c for c in ENV], rel=1e-12)


def test_step7_selfillumfresnel_with_nmae_masks_the_envmap_fully():
    # §7 step 7 (selfillumfresnel variant): em = lerp(base_a, invert = 0, nmae = 1) = 0 (spec §2.11)
    m = material(envmap=EnvMap(normalmap_alpha_mask=True), selfillum=SelfIllum(fresnel=True))
    assert shade(m, envmap=const_cube)[2]["envmap"] == pytest.approx([0, 0, 0], abs=1e-15)


def test_step7_cube_faces_follow_the_d3d_convention():
    # Documented orientation: +X,-X,+Y,-Y,+Z,-Z faces; D3D sc/tc per face, v down, row 0 on top.
    faces = [np.broadcast_to(np.append(c, 1.0), (2, 2, 4)) for c in FACE_COLOURS]
    for axis, face in ((0, 0), (1, 2), (2, 4)):
        d = np.zeros((3, 1))
        d[axis] = 1.0
        assert sample_cube(faces, *d)[:, 0] == pytest.approx(FACE_COLOURS[face])
        assert sample_cube(faces, *(-d))[:, 0] == pytest.approx(FACE_COLOURS[face + 1])
    # +Z face: sc = +x, tc = -y: the direction (0.5, 0.5, 1) lands right (u > 0.5) and up (v < 0.5)
    face, u, v = cube_face_coordinates(np.array([0.5]), np.array([0.5]), np.array([1.0]))
    assert (int(face[0]), float(u[0]), float(v[0])) == (4, 0.75, 0.25)
    face, u, v = cube_face_coordinates(np.array([1.0]), np.array([0.0]), np.array([0.5]))
    assert (int(face[0]), float(u[0]), float(v[0])) == (0, 0.25, 0.5)  # +X: sc = -z


# --- §7 step 8: Fresnel mask and boost -------------------------------------------------------------------


@pytest.mark.parametrize("boost", [3.0, -2.0, 0.0, 1000.0])
def test_step8_boost_is_unclamped_and_may_be_negative(boost):
    # §7 step 8: S *= mask*boost; boost passes unclamped (spec §4.5: negative subtracts)
    m = material(boost=boost, fresnel_ranges=F1)
    _, _, t, _ = shade(m, lights=[sun_from(UP)])
    assert t["specular"] == pytest.approx([boost] * 3, abs=1e-12)


def test_step8_mask_times_fresnel():
    # §7 step 8: mask *= F; bump alpha 0.5, ranges (0.3, 0.3, 0.3) -> F = 0.3 -> S = 0.15
    m = material("bump", fresnel_ranges=(0.3, 0.3, 0.3))
    _, _, t, _ = shade(m, {"bump": texture("bump", (0.5, 0.5, 1.0, 0.5))}, gbuffer=frame_pixel(),
                       lights=[sun_from(UP)])
    assert t["specular"] == pytest.approx([0.15] * 3, rel=1e-6)


# --- §7 step 9: albedo, diffuse, self-illumination --------------------------------------------------------


def test_step9_color_multiplies_the_albedo_not_the_specular():
    # §7 step 9: albedo = base*M.rgb; Dc = albedo*D
    m = material(color=(0.5, 1.0, 2.0), fresnel_ranges=F1)
    _, _, t, _ = shade(m, lights=[sun_from(UP)])
    assert t["diffuse"] == pytest.approx([0.5, 1.0, 2.0], abs=1e-12)
    assert t["specular"] == pytest.approx([1.0] * 3, abs=1e-12)


def test_step9_blendtintbybasealpha():
    # spec §2.8: albedo = lerp(base, lerp(base*M, M, over), base_a); base 1 (white), a = 0.5, M = 0.2, over 0.5
    m = material("base", blend_tint_by_base_alpha=True, blend_tint_color_over_base=0.5, color=(0.2, 0.2, 0.2))
    rgb, alpha, _, _ = shade(m, {"base": texture("base", (1, 1, 1, 0.5))}, cube=np.ones((6, 3)))
    inner = 0.2 + (0.2 - 0.2) * 0.5  # lerp(base*M, M, 0.5) with base = 1
    assert rgb == pytest.approx([1.0 + (inner - 1.0) * 0.5] * 3, abs=1e-12)
    assert alpha == 1.0  # §7 step 11: M.a with blendtint


def test_step9_selfillum_wins_over_blendtintbybasealpha():
    # skin_dx9_helper.cpp: bBlendTintByBaseAlpha = $blendtintbybasealpha && !$selfillum. Base
    # white a = 0.5, $color 0.5, cube 0.1: albedo = base * M = 0.5 (not the blend-tint lerp 0.75),
    # Dc = lerp(0.05, 1 * 0.5, 0.5) = 0.275
    m = material("base", color=(0.5, 0.5, 0.5), blend_tint_by_base_alpha=True, blend_tint_color_over_base=1.0,
                 selfillum=SelfIllum())
    rgb, _, _, _ = shade(m, {"base": texture("base", (1, 1, 1, 0.5))}, cube=np.full((6, 3), 0.1))
    assert rgb == pytest.approx([0.275] * 3, abs=1e-12)


def test_step9_selfillum_by_base_alpha():
    # spec §2.9: Dc = lerp(Dc, tint*albedo, base.a); ambient 0.1, base white a = 0.5, tint 2 -> 0.1 + 1.9*0.5
    m = material("base", selfillum=SelfIllum(tint=(2.0, 2.0, 2.0)))
    rgb, alpha, t, _ = shade(m, {"base": texture("base", (1, 1, 1, 0.5))}, cube=np.full((6, 3), 0.1))
    assert rgb == pytest.approx([1.05] * 3, abs=1e-12)
    assert t["diffuse"] == pytest.approx([0.1] * 3) and t["selfillum"] == pytest.approx([0.95] * 3)
    assert alpha == 1.0  # §7 step 11: M.a with selfillum


def test_step9_selfillum_mask_texture_per_channel():
    # spec §2.9: m = selfillummask.rgb (raw, per channel)
    m = material("selfillummask", selfillum=SelfIllum(tint=(1.0, 1.0, 1.0)))
    tex = {"selfillummask": texture("selfillummask", (1.0, 0.5, 0.0, 1.0))}
    rgb, _, _, _ = shade(m, tex)
    assert rgb == pytest.approx([1.0, 0.5, 0.0], abs=1e-12)


def test_step9_selfillumfresnel():
    # spec §2.9: s = pow(sat(Nv·V), exp)*scale + bias, bias = min/max = 0.25, scale 0.75, brightness = max = 2.
    # N·V = 0.5, exp 2: s = 0.25*0.75 + 0.25 = 0.4375; Dc = lerp(0, 2*albedo, base.a*s) = 0.875
    m = material(selfillum=SelfIllum(fresnel=True, fresnel_min_max_exp=(0.5, 2.0, 2.0)))
    rgb, _, _, _ = shade(m, gbuffer=frame_pixel(), eye=view_at(0.5))
    assert rgb == pytest.approx([0.875] * 3, abs=1e-12)


def test_step9_selfillumfresnel_uses_the_vertex_normal_not_the_bumped_one():
    # spec §2.9: Nv = normalize(vertex normal). Vertex normal +Z, eye on +Z: Nv·V = 1 -> s = 1
    # (min 0, max 1, exp 2: bias 0, scale 1). A bump texel tilting N by 45° would give
    # (N·V)^2 = 0.5. Black cube, no lights: Dc = lerp(0, tint * albedo * max, base.a * s) with
    # albedo = base * $color = 0.5 -> 0.5 (0.25 with the bumped normal).
    r2 = math.sqrt(0.5)
    bump = texture("bump", ((r2 + 1) / 2, 0.5, (r2 + 1) / 2, 1.0))
    m = material("bump", color=(0.5, 0.5, 0.5), selfillum=SelfIllum(fresnel=True, fresnel_min_max_exp=(0.0, 1.0, 2.0)))
    rgb, _, t, r = shade(m, {"bump": bump}, gbuffer=frame_pixel())
    assert r.normal[0] == pytest.approx([r2, 0.0, r2], abs=1e-6)  # the bump is applied to N
    assert rgb == pytest.approx([0.5] * 3, abs=1e-12)
    assert t["selfillum"] == pytest.approx([0.5] * 3, abs=1e-12)


def test_step9_selfillum_clamps_the_diffuse_at_zero():
    # spec §2.9: Dc = max(0, Dc) after self-illumination (only then)
    cube = np.full((6, 3), -1.0)
    assert shade(material(), cube=cube)[0] == pytest.approx([-1.0] * 3)
    m = material("base", selfillum=SelfIllum())
    assert shade(m, {"base": texture("base", (1, 1, 1, 0.0))}, cube=cube)[0] == pytest.approx([0.0] * 3)


# --- §7 step 10: rim ---------------------------------------------------------------------------------------
# N·V = 0.5: f = 0.5, f² = 0.25 (default F), F4 = 0.0625. Light along R: LR = 1, NL = 0.5.


def rim_material(*roles, mask=0.0, **kw):
    return material(*roles, rim=Rim(enabled=True, exponent=4.0, boost=2.0, mask=mask), **kw)


def test_step10_rim_max_with_specular_plus_ambient_along_v():
    # S = 1*0.5*F = 0.125; Rm*rmul = 0.5*0.0625 = 0.03125; max = 0.125; + A(V)*2*sat(0.0625*N.z) = 0.0625
    _, _, t, _ = shade(rim_material(), eye=view_at(0.5), lights=[sun_from(reflect_dir(0.5))],
                       cube=np.full((6, 3), 0.5))
    assert t["specular"] == pytest.approx([0.125] * 3, abs=1e-12)
    assert t["rim"] == pytest.approx([0.0625] * 3, abs=1e-12)


def test_step10_rim_shows_where_the_specular_is_smaller():
    # boost 0: S = 0 -> max(0, 0.03125) + 0.0625; the rim is not boosted or masked (spec §2.10)
    _, _, t, _ = shade(rim_material(boost=0.0), eye=view_at(0.5), lights=[sun_from(reflect_dir(0.5))],
                       cube=np.full((6, 3), 0.5))
    assert t["specular"] == pytest.approx([0.0] * 3, abs=1e-15)
    assert t["rim"] == pytest.approx([0.03125 + 0.0625] * 3, abs=1e-12)


def test_step10_rim_mask_from_exponent_alpha_and_tinted():
    # rmul = lerp(1, e.a, rimCtl=1) * F4 = 0.5*0.0625; no ambient; rim tinted by Tn (step 11)
    m = rim_material("exponent", boost=0.0, mask=1.0, tint=(2.0, 2.0, 2.0))
    _, _, t, _ = shade(m, {"exponent": texture("exponent", (1, 0, 0, 0.5))}, eye=view_at(0.5),
                       lights=[sun_from(reflect_dir(0.5))])
    assert t["rim"] == pytest.approx([2.0 * 0.5 * 0.5 * 0.0625] * 3, abs=1e-12)


def test_step10_rim_ambient_gated_by_world_up():
    # clip(rmul*N.z, 0, 1) = 0 for a downward normal: no ambient rim
    g = pixel((0.0, 0.0, -1.0))
    _, _, t, _ = shade(rim_material(boost=0.0), gbuffer=g, eye=(0.0, 8.0, -6.0), cube=np.full((6, 3), 0.5))
    assert t["rim"] == pytest.approx([0.0] * 3, abs=1e-15)
    _, _, t, _ = shade(rim_material(boost=0.0), gbuffer=pixel(), eye=(0.0, 8.0, 6.0), cube=np.full((6, 3), 0.5))
    f4 = (1 - 0.6) ** 4
    assert t["rim"] == pytest.approx([0.5 * 2.0 * f4] * 3, abs=1e-12)


# --- §7 step 11 and 12 ---------------------------------------------------------------------------------------


def test_step11_terms_sum_to_the_colour():
    # §7 step 11: color = S*Tn + env + Dc; the terms split it without remainder
    m = rim_material("base", "exponent", tint=(1.5, 1.0, 0.5), envmap=EnvMap(), selfillum=SelfIllum())
    tex = {"base": texture("base", (0.7, 0.5, 0.3, 0.6)), "exponent": texture("exponent", (0.3, 0.2, 0, 0.7))}
    rgb, _, t, _ = shade(m, tex, eye=view_at(0.4), lights=[sun_from(reflect_dir(0.4)), sun_from(UP)],
                         cube=FACE_COLOURS, envmap=const_cube)
    assert sum(t.values()) == pytest.approx(rgb, abs=1e-12)
    assert all(np.abs(v).max() > 0 for v in t.values())


def test_step11_alpha_rules():
    # §7 step 11: alpha = lerp(base_a*M.a, M.a, bamask); M.a with selfillum or blendtint
    base = {"base": texture("base", (1, 1, 1, 0.5))}
    assert shade(material("base", alpha=0.8), base)[1] == pytest.approx(0.4)
    assert shade(material("base", alpha=0.8, basemap_alpha_phong_mask=True), base)[1] == pytest.approx(0.8)
    assert shade(material("base", alpha=0.8, selfillum=SelfIllum()), base)[1] == pytest.approx(0.8)


def vtf_base(alpha: float, flags: int) -> Texture:
    px = np.array([1.0, 1.0, 1.0, alpha], dtype=np.float32).reshape(1, 1, 1, 4)
    return Texture("test/base", "base", "sRGB", px, source_file="materials/test/base.vtf", format="DXT5", flags=flags)


@pytest.mark.parametrize(("fields", "base_alpha", "flags", "expected"), [
    # opaque (no $translucent, $alphatest, $alpha < 1, $vertexalpha): DisableAlphaBlending, alpha 1
    ({}, 0.25, 0x2000, 1.0),
    # $translucent with a base VTF flagged EIGHTBITALPHA / ONEBITALPHA: blended with base.a * M.a
    ({"translucent": True}, 0.25, 0x2000, 0.25),
    ({"translucent": True}, 0.25, 0x1000, 0.25),
    # $translucent but the VTF has no alpha flag: TextureIsTranslucent is false, opaque
    ({"translucent": True}, 0.25, 0x0004, 1.0),
    # $alpha 0.5 (IsAlphaModulating): blended with the shader's alpha 0.25 * 0.5, even when opaque
    ({"alpha": 0.5}, 0.25, 0x0000, 0.125),
    # $vertexalpha: blended with the shader's alpha (which never reads the vertex alpha, spec §1.1)
    ({"vertex_alpha": True}, 0.25, 0x2000, 0.25),
    # $selfillum: the base alpha is the glow mask, not opacity (TextureIsTranslucent false)
    ({"translucent": True, "selfillum": SelfIllum()}, 0.25, 0x2000, 1.0),
    # $alphatest, reference 0.5: 0.25 is discarded, 0.75 drawn opaque (not blended)
    ({"alpha_test": True, "alpha_test_reference": 0.5}, 0.25, 0x2000, 0.0),
    ({"alpha_test": True, "alpha_test_reference": 0.5}, 0.75, 0x2000, 1.0),
    ({"alpha_test": True, "alpha_test_reference": 0.8}, 0.75, 0x2000, 0.0),
    # $alphatest with $alpha 0.5: the test on 0.75 * 0.5 = 0.375 against 0.3 passes, then blended
    ({"alpha_test": True, "alpha_test_reference": 0.3, "alpha": 0.5}, 0.75, 0x2000, 0.375),
])
def test_output_alpha_follows_the_engines_blend_state(fields, base_alpha, flags, expected):
    # BaseShader.cpp SetNormalBlendingShadowState / TextureIsTranslucent (engine code, not in the
    # spec), on §7 step 11's alpha = lerp(base.a * M.a, M.a, bamask) or M.a with self-illumination
    known = {f.name for f in dataclasses.fields(SourceMaterial)}
    m = material("base", **{k: v for k, v in fields.items() if k in known})
    for k, v in fields.items():
        if k not in known:  # fields the resolver adds (contract: read with getattr until then)
            object.__setattr__(m, k, v)
    _, alpha, _, r = shade(m, {"base": vtf_base(base_alpha, flags)})
    assert alpha == pytest.approx(expected, abs=1e-7)
    assert r.additive is False


@pytest.mark.parametrize(("reference", "base_alpha", "expected"), [
    (None, 0.65, 0.0), (None, 0.75, 1.0),  # no $alphatestreference: the default state's 0.7
    (0.0, 0.65, 0.0), (0.0, 0.75, 1.0),  # 0 is not > 0: the default 0.7 again
    (0.6, 0.65, 1.0),
])
def test_alpha_test_reference_defaults_to_the_engines_0_7(reference, base_alpha, expected):
    # DrawSkin_DX9_Internal: AlphaFunc(GEQUAL, $alphatestreference) only when it is > 0; otherwise
    # CShaderShadowDX8::SetDefaultState's AlphaFunc(GEQUAL, 0.7)
    m = material("base", alpha_test=True)
    if reference is not None:
        object.__setattr__(m, "alpha_test_reference", reference)
    assert shade(m, {"base": vtf_base(base_alpha, 0x2000)})[1] == expected


def test_additive_adds_the_colour_weighted_by_the_shaders_alpha_when_it_blends():
    # SetAdditiveBlendingShadowState: ONE, ONE when nothing is translucent (alpha 1), SRC_ALPHA, ONE
    # with $alpha < 1: the pixel adds rgb * alpha and hides nothing behind it
    m = material("base")
    object.__setattr__(m, "additive", True)
    _, alpha, _, r = shade(m, {"base": vtf_base(0.25, 0x2000)}, cube=np.ones((6, 3)))
    assert r.additive is True and alpha == 1.0
    m2 = replace(m, alpha=0.5)
    object.__setattr__(m2, "additive", True)
    _, alpha, _, r = shade(m2, {"base": vtf_base(0.25, 0x2000)}, cube=np.ones((6, 3)))
    assert r.additive is True and alpha == pytest.approx(0.125)


def test_without_a_base_texture_the_skin_path_is_opaque_whatever_alpha_says():
    # DrawSkin_DX9_Internal calls SetDefaultBlendingShadowState only when $basetexture is a texture
    assert shade(material(alpha=0.5))[1] == 1.0
    assert shade(material("base", alpha=0.5))[1] == pytest.approx(0.5)  # the slot without its file


def test_loose_images_are_translucent_by_their_alpha():
    # a PNG/TGA has no VTF flags: an alpha below 1 anywhere counts as the ALPHA flag
    m = material("base", translucent=True)
    assert shade(m, {"base": texture("base", (1, 1, 1, 0.5))})[1] == pytest.approx(0.5)
    assert shade(m, {"base": texture("base", (1, 1, 1, 1.0))})[1] == 1.0


def test_step12_display_encoding():
    # §7 step 12: out = linear_to_srgb(clip(color, 0, 1)) in LDR
    assert to_display(np.array([-1.0, 0.214041140, 7.0])) == pytest.approx([0.0, 0.5, 1.0], abs=1e-7)
    x = np.linspace(0, 1, 101)
    assert linear_to_srgb(srgb_to_linear(x)) == pytest.approx(x, abs=1e-12)


# --- profiles and engine rules -------------------------------------------------------------------------------


def test_later_branch_without_half_lambert_uses_saturated_n_dot_l():
    # spec §6: $phongdisablehalflambert (later branches): w = saturate(N·L) instead of h²
    m = material(half_lambert=False, boost=0.0)
    _, _, t, _ = shade(m, lights=[sun_from((math.sqrt(0.75), 0.0, 0.5))])
    assert t["diffuse"] == pytest.approx([0.5] * 3, abs=1e-12)


def test_not_the_skin_path_has_no_specular():
    # spec §0: without the skin shader $phong is forced off
    m = material(phong=False, fresnel_ranges=F1)
    rgb, _, t, r = shade(m, lights=[sun_from(UP)])
    assert t["specular"] == pytest.approx([0, 0, 0]) and rgb == pytest.approx([1.0] * 3)
    assert any("skin path" in w for w in r.warnings)


def test_at_most_four_lights():
    with pytest.raises(ValueError, match="at most 4"):
        shade(material(), lights=[sun_from(UP)] * 5)


def test_coverage_and_non_finite_pixels_are_left_out():
    g = GBuffer(position=np.array([[0, 0, 0], [0, 0, np.nan], [0, 0, 0]], dtype=float), uv=np.zeros((3, 2)),
                normal=np.tile(UP, (3, 1)), coverage=np.array([1.0, 1.0, 0.0]))
    r = evaluate(material(), {}, g, (0, 0, 10), [], np.ones((6, 3)))
    assert r.rgb.tolist() == [[1.0, 1.0, 1.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    assert r.alpha.tolist() == [1.0, 0.0, 0.0] and r.coverage.tolist() == [True, False, False]
    assert any("non-finite" in w for w in r.warnings)


def test_non_finite_vmt_constants_become_finite_with_warnings():
    m = material(boost=float("inf"), fresnel_ranges=(float("nan"), 0.5, 1.0), exponent=Exponent("constant", np.nan))
    rgb, _, t, r = shade(m, eye=view_at(0.3), lights=[sun_from(reflect_dir(0.3))])
    assert np.isfinite(rgb).all()
    assert any("$phongboost" in w for w in r.warnings) and any("$phongfresnelranges[0]" in w for w in r.warnings)
    assert any("$phongexponent" in w for w in r.warnings)
    # boost -> FLT_MAX; x -> its default 0, so F = f² = 0.49; k from the (white) texture = 150 at LR = 1;
    # NL = R·N = 0.3: S = 0.3 * 0.49 * FLT_MAX
    assert t["specular"][0] == pytest.approx(0.3 * 0.49 * FLT_MAX, rel=1e-9)


def test_phong_pow_choices():
    # spec §4.1 and module docstring: pow(0,0) = 1, pow(0,k<0) = 0, capped at FLT_MAX
    assert phong_pow(np.array([0.0, 0.5]), 0.0).tolist() == [1.0, 1.0]
    assert phong_pow(np.array([0.0, 0.5, 1.0]), -1.0).tolist() == [0.0, 2.0, 1.0]
    assert phong_pow(np.array([1e-10]), -1e4)[0] == FLT_MAX
    k = np.array([-2.0, 0.0, 3.0])
    assert phong_pow(np.zeros(3), k).tolist() == [0.0, 1.0, 0.0]


# --- wiki checks ---------------------------------------------------------------------------------------------


def wiki_fresnel(n_dot_v, ranges):
    """The Valve wiki's own version: f = (1 - saturate(N·V))²; mix(y, z, 2f - 1) where f > 0.5, else mix(x, y, 2f)."""
    x, y, z = ranges
    f = (1.0 - np.clip(n_dot_v, 0.0, 1.0)) ** 2
    return np.where(f > 0.5, y + (z - y) * (2 * f - 1), x + (y - x) * (2 * f))


@pytest.mark.parametrize("ranges", [(0.0, 0.5, 1.0), (0.05, 0.5, 1.0), (1.0, 3.0, 8.0), (-100.0, 37.0, 100.0),
                                    (1.0, 1.0, 1.0), (0.9, 0.1, -0.5)])
def test_fresnel_matches_the_wiki_version_on_a_dense_grid(ranges):
    ndv = np.linspace(-1.0, 1.0, 200_001)
    scale = max(1.0, *map(abs, ranges))
    assert np.abs(fresnel_ranges(ndv, ranges) - wiki_fresnel(ndv, ranges)).max() <= 1e-13 * scale


@settings(max_examples=60, deadline=None)
@given(st.tuples(*[st.floats(-100, 100)] * 3))
def test_fresnel_matches_the_wiki_version_for_any_ranges(ranges):
    ndv = np.linspace(-1.0, 1.0, 4001)
    assert np.abs(fresnel_ranges(ndv, ranges) - wiki_fresnel(ndv, ranges)).max() <= 1e-12 * max(1.0, *map(abs, ranges))


def test_exponent_texture_spans_the_wikis_range_1_to_150():
    # wiki (Russian VDC, spec §5): exponent texture red maps 0..255 to 1..150; through the model
    m = material("exponent", fresnel_ranges=F1)
    for texel, k in ((0, 1.0), (255, 150.0)):
        e = texture("exponent", np.array([texel, 0, 0, 255], dtype=np.uint8) / 255.0)
        assert lobe(m, {"exponent": e}) == pytest.approx(COS ** (k + 1), rel=1e-6)


# --- hypothesis properties over the extreme ranges of spec §4 ----------------------------------------------------

ranges_st = st.tuples(*[st.floats(-100, 100)] * 3)


def random_scene(seed: int, n: int = 48):
    """Random pixels (positions, interpolated frames, UVs), textures with degenerate texels, 4 lights."""
    rng = np.random.default_rng(seed)
    vn = rng.normal(size=(n, 3))
    vn[:4] *= 1e-14  # near-zero interpolated normals
    tangent = rng.normal(size=(n, 3))
    g = GBuffer(position=rng.uniform(-1, 1, (n, 3)), uv=rng.uniform(-3, 3, (n, 2)), vertex_normal=vn,
                tangent=tangent, binormal_sign=rng.choice([-1.0, 1.0], n))
    bump = rng.uniform(0, 1, (4, 4, 4))
    bump[0, :2] = (0.5, 0.5, 0.5, 1.0)  # zero-length tangent-space normals
    tex = {
        "base": texture("base", rng.uniform(0, 1, (4, 4, 4))),
        "bump": texture("bump", bump),
        "exponent": texture("exponent", rng.uniform(0, 1, (4, 4, 4))),
        "phongwarp": texture("phongwarp", rng.uniform(0, 2, (4, 4, 4))),
        "lightwarp": texture("lightwarp", rng.uniform(0, 1, (1, 8, 4))),
    }
    lights = [
        Light("point", tuple(rng.uniform(0, 1e3, 3)), position=tuple(g.position[0])),  # at a pixel: d = 0
        Light("spot", tuple(rng.uniform(0, 10, 3)), position=tuple(rng.uniform(-3, 3, 3)),
              direction=tuple(rng.normal(size=3)), inner_angle=0.3, outer_angle=1.2, exponent=2.0),
        Light("directional", tuple(rng.uniform(0, 5, 3)), direction=tuple(rng.normal(size=3))),
        Light("point", (1.0, 2.0, 3.0), position=tuple(rng.uniform(-3, 3, 3)), attenuation=(0.0, 1.0, 0.0)),
    ]
    eye = tuple(rng.normal(size=3) * 4)
    return g, tex, lights, eye, rng.uniform(0, 2, (6, 3))


def exponent_for(kind: str, k: float) -> tuple[Exponent, bool]:
    if kind == "constant":
        return Exponent("constant", max(abs(k), 1e-6)), False
    if kind == "factor":
        return Exponent("factor", float("nan"), factor=k), False
    if kind == "fastpath":
        return Exponent("fastpath", max(k, 0.0)), True
    return Exponent("texture", 150.0), False


@settings(max_examples=60, deadline=None)
@given(kind=st.sampled_from(["constant", "factor", "texture", "fastpath"]), k=st.floats(-1e4, 1e4),
       boost=st.floats(-1e3, 1e3), ranges=ranges_st, rim=st.booleans(), warps=st.booleans(),
       seed=st.integers(0, 2**32 - 1))
def test_property_finite_for_finite_inputs(kind, k, boost, ranges, rim, warps, seed):
    g, tex, lights, eye, cube = random_scene(seed)
    exponent, fast = exponent_for(kind, k)
    roles = ("base",) if fast else ("base", "bump", "exponent") + (("phongwarp", "lightwarp") if warps else ())
    m = material(*roles, exponent=exponent, fastpath=fast, boost=boost, fresnel_ranges=ranges,
                 rim=Rim(enabled=rim and not fast, exponent=3.0, boost=-5.0, mask=0.5),
                 tint=None if seed % 2 else (2.0, 0.5, 1.0), envmap=EnvMap(fresnel=0.7, scale=16.0),
                 selfillum=SelfIllum(fresnel=True, fresnel_min_max_exp=(0.1, 2.0, -3.0)) if seed % 3 == 0 else None)
    r = evaluate(m, tex, g, eye, lights, cube, envmap=const_cube, terms=True)
    assert np.isfinite(r.rgb).all() and np.isfinite(r.alpha).all() and np.isfinite(r.normal).all()
    assert all(np.isfinite(v).all() for v in r.terms.values())
    assert np.allclose(np.linalg.norm(r.normal, axis=-1), 1.0)


@settings(max_examples=40, deadline=None)
@given(kind=st.sampled_from(["constant", "factor", "texture", "fastpath"]), k=st.floats(-1e4, 1e4),
       ranges=ranges_st, seed=st.integers(0, 2**32 - 1))
def test_property_boost_zero_means_no_specular(kind, k, ranges, seed):
    g, tex, lights, eye, cube = random_scene(seed)
    exponent, fast = exponent_for(kind, k)
    m = material("base", "bump", "exponent", exponent=exponent, fastpath=fast, boost=0.0, fresnel_ranges=ranges)
    r = evaluate(m, tex, g, eye, lights, cube, terms=True)
    assert np.all(r.terms["specular"] == 0.0)


@settings(max_examples=60, deadline=None)
@given(st.floats(-1.0, 1.0))
def test_property_unit_ranges_give_f_one_and_default_ranges_give_zero_facing(ndv):
    assert fresnel_ranges(ndv, (1.0, 1.0, 1.0)) == 1.0
    assert fresnel_ranges(1.0, (0.0, 0.5, 1.0)) == 0.0


def tilted_row(angles_deg) -> GBuffer:
    """Pixels at the origin whose normals tilt from +Z about Y; with eye and light on +Z, LR = cos 2θ."""
    t = np.radians(np.asarray(angles_deg, dtype=np.float64))
    normal = np.stack([np.sin(t), np.zeros_like(t), np.cos(t)], axis=-1)
    return GBuffer(position=np.zeros((t.size, 3)), uv=np.zeros((t.size, 2)), normal=normal)


def lobe_row(k: float, g: GBuffer) -> np.ndarray:
    m = material(exponent=Exponent("constant", k), fresnel_ranges=F1)
    return evaluate(m, {}, g, (0, 0, 1e6), [sun_from(UP)], BLACK_CUBE, terms=True).terms["specular"][:, 0]


@settings(max_examples=60, deadline=None)
@given(k1=st.floats(1e-3, 1e4), k2=st.floats(1e-3, 1e4), angle=st.floats(0.5, 44.0))
def test_property_monotonic_in_exponent_off_peak(k1, k2, angle):
    lo, hi = sorted((k1, k2))
    g = tilted_row([angle])
    assert lobe_row(lo, g)[0] >= lobe_row(hi, g)[0]


def test_property_exponent_to_infinity_narrows_the_lobe():
    angles = np.linspace(0.0, 44.0, 4401)
    g = tilted_row(angles)
    widths = []
    for k in (1.0, 10.0, 100.0, 1e3, 1e4):
        s = lobe_row(k, g)
        assert s[0] == pytest.approx(1.0, abs=1e-12)  # the peak stays 1 (LR = NL = 1)
        widths.append(angles[s >= 0.5].max())  # half-maximum angle
    assert all(a > b for a, b in zip(widths, widths[1:], strict=False))
    assert widths[-1] < 0.5  # degrees, at k = 1e4
    far = lobe_row(1e4, tilted_row([5.0]))[0]
    assert far < 1e-40  # cos(10°)^1e4 · cos 5°: gone, and exactly representable (float64, not 0 by float32)
    assert lobe_row(1e4, tilted_row([0.2]))[0] == pytest.approx(math.cos(math.radians(0.4)) ** 1e4
                                                               * math.cos(math.radians(0.2)), rel=1e-9)


def test_fast_sampler_equals_texture_sample():
    # the model's prepared bilinear lookup is texture.sample (repeat, clamp, strips), to float32 precision
    from source_phong_addon.core.sampler import Sampler
    from source_phong_addon.core.texture import sample

    rng = np.random.default_rng(3)
    uv = rng.uniform(-2, 3, (5000, 2))
    for shape, clamp in (((8, 16, 4), False), ((8, 16, 4), True), ((1, 32, 4), False), ((3, 5, 4), False)):
        t = texture("bump", rng.uniform(-2, 2, shape), clamp=clamp)  # raw: filtered as stored
        assert np.abs(Sampler(t)(uv[:, 0], uv[:, 1]).T - sample(t, uv)).max() < 1e-6


def test_non_finite_texels_stay_finite():
    bump = np.array([[[np.nan, 0.5, np.inf, 1.0], [0.5, -np.inf, 1.0, np.nan]]])
    warp = np.array([[[np.inf, np.inf, np.inf, 1.0], [-np.inf, 0.0, np.nan, 1.0]]])
    m = material("bump", "phongwarp", "lightwarp")
    tex = {"bump": texture("bump", bump), "phongwarp": texture("phongwarp", warp),
           "lightwarp": texture("lightwarp", warp)}
    g, _, lights, eye, cube = random_scene(7)
    r = evaluate(m, tex, g, eye, lights, cube, terms=True)
    assert np.isfinite(r.rgb).all() and all(np.isfinite(v).all() for v in r.terms.values())
