"""Resolution into SourceMaterial: runtime defaults, gate, fastpath, precedence, tint, rim, switches."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest

from source_phong_addon.core.filesystem import GameFileSystem
from source_phong_addon.core.params import Detail
from source_phong_addon.core.resolve import (
    apply_texture_rules,
    gamma_to_linear_table,
    read_material,
    resolve,
    shader_model,
)
from source_phong_addon.core.texture import Texture
from source_phong_addon.core.vmt import read_vmt


def mat(body: str, profile="sdk2013-mp", shader="VertexLitGeneric", fs=None):
    text = f"{shader}\n{{\n{body}\n}}\n"
    return resolve(read_vmt("t.vmt", data=text.encode(), profile=profile), fs)


BUMP = '"$basetexture" "b" "$bumpmap" "n" "$phong" "1"'


def warned(m, text):
    return any(text in w for w in m.warnings)


def test_runtime_defaults_not_help_defaults():
    m = mat(BUMP)
    assert m.phong and not m.fastpath
    assert m.exponent.source == "texture" and m.exponent.value == 150.0  # not the help default 5
    assert m.boost == 1.0 and m.fresnel_ranges == (0.0, 0.5, 1.0) and m.tint == (1.0, 1.0, 1.0)
    assert m.rim.enabled is False and m.half_lambert is True
    assert m.params["$phongboost"].source == "default (runtime)"
    assert warned(m, "not the wiki's default 5")


@pytest.mark.parametrize(
    ("body", "phong"),
    [
        ('"$phong" "1" "$basetexture" "b"', False),
        ('"$phong" "1" "$bumpmap" "n"', True),
        ('"$phong" "1" "$lightwarptexture" "w"', True),
        ('"$phong" "1" "$basemapalphaphongmask" "1"', True),
        ('"$phong" "1" "$basemapalphaphongmask" "2"', False),
        ('"$phong" "0.9" "$bumpmap" "n"', False),
        ('"$phong" "[1 1 1]" "$bumpmap" "n"', True),
    ],
)
def test_skin_shader_gate(body, phong):
    assert mat(body).phong is phong


def test_gate_warning_and_other_shaders():
    m = mat('"$phong" "1" "$basetexture" "b"')
    assert warned(m, "forces $phong 0")
    m = mat(BUMP, shader="LightmappedGeneric")
    assert not m.phong and warned(m, "only VertexLitGeneric has the Phong path")


def test_int_switch_fraction_is_off_with_warning():
    m = mat(BUMP + ' "$rimlight" "0.9"')
    assert not m.rim.enabled and warned(m, "$rimlight '0.9' is read as the integer 0 (off)")


@pytest.mark.parametrize(
    ("body", "source", "value", "factor"),
    [
        (' "$phongexponent" "20" "$phongexponenttexture" "e"', "constant", 20.0, 0.0),
        (' "$phongexponent" "0.5"', "constant", 0.5, 0.0),
        (' "$phongexponent" "0" "$phongexponenttexture" "e"', "texture", math.nan, 0.0),
        (' "$phongexponent" "-3"', "texture", 150.0, 0.0),
        (' "$phongexponenttexture" "e" "$phongexponentfactor" "40" "$phongexponent" "9"', "factor", math.nan, 40.0),
        (' "$phongexponentfactor" "40"', "factor", 41.0, 40.0),
    ],
)
def test_exponent_precedence(body, source, value, factor):
    e = mat(BUMP + body).exponent
    assert e.source == source and e.factor == factor
    assert (math.isnan(e.value) and math.isnan(value)) or e.value == value


def test_exponent_factor_is_mp_only():
    m = mat(BUMP + ' "$phongexponentfactor" "40" "$phongexponent" "9"', profile="sdk2013-sp")
    assert m.exponent.source == "constant" and m.exponent.value == 9.0
    assert "$phongexponentfactor" in m.unsupported and warned(m, "MP only")


def test_fastpath_nobump():
    m = mat('"$phong" "1" "$basetexture" "b" "$basemapalphaphongmask" "1" "$phongtint" "[1 0 0]"')
    assert m.fastpath and m.mask_source == "base_alpha"
    assert m.exponent.source == "fastpath" and m.exponent.value == 0.0
    assert m.tint == (1.0, 1.0, 1.0) and warned(m, "ignored in FASTPATH_NOBUMP")
    m = mat('"$phong" "1" "$basemapalphaphongmask" "1" "$phongexponent" "12"')
    assert m.fastpath and m.exponent.value == 12.0
    # anything in the fastpath exclusion list turns it off
    for extra in (
        '"$phongexponenttexture" "e"',
        '"$rimlight" "1"',
        '"$detail" "d"',
        '"$selfillum" "1"',
        '"$phongwarptexture" "w"',
        '"$blendtintbybasealpha" "1"',
    ):
        assert not mat('"$phong" "1" "$basemapalphaphongmask" "1" ' + extra).fastpath, extra


def _vtf_header(flags: int) -> bytes:
    """A valid 4x4 RGBA8888 VTF 7.2 (one mip, no low-res image) with ``flags``."""
    head = struct.pack("<4sIIIHHIHH4x3f4xfiBiBBH", b"VTF\0", 7, 2, 80, 4, 4, flags, 1, 0,
                       0.0, 0.0, 0.0, 1.0, 0, 1, -1, 0, 0, 1)
    return head.ljust(80, b"\0") + bytes(4 * 4 * 4)


def test_fastpath_with_lightwarp_depends_on_base_translucency(tmp_path):
    (tmp_path / "materials").mkdir()
    (tmp_path / "materials/opaque.vtf").write_bytes(_vtf_header(0))
    (tmp_path / "materials/alpha.vtf").write_bytes(_vtf_header(0x2000))
    vmt = tmp_path / "materials/m.vmt"
    fs = GameFileSystem.for_vmt(vmt)
    body = '"$phong" "1" "$lightwarptexture" "w" "$basetexture" "{}"'
    assert mat(body.format("opaque"), fs=fs).fastpath
    assert not mat(body.format("alpha"), fs=fs).fastpath


def test_tint_rules():
    assert mat(BUMP + ' "$phongtint" "[0 0 0]"').tint == (1.0, 1.0, 1.0)
    exp = BUMP + ' "$phongexponenttexture" "e" "$phongalbedotint" "1"'
    assert mat(exp + ' "$phongtint" "[0 0 0]"').tint is None  # albedo
    m = mat(exp)  # Q1: the {1,1,1} default keeps the albedo tint off
    assert m.tint == (1.0, 1.0, 1.0) and warned(m, "Q1")
    assert mat(exp + ' "$phongtint" "{255 128 0}"').tint == pytest.approx((1.0, 128 / 255, 0.0))
    assert mat(BUMP + ' "$phongtint" "[0 0 0]" "$phongalbedotint" "1"').tint == (1.0, 1.0, 1.0)


def test_rim_clamp_and_mask_gating():
    r = mat(BUMP + ' "$rimlight" "1" "$rimlightexponent" "0.2" "$rimlightboost" "3"').rim
    assert r.enabled and r.exponent == 1.0 and r.boost == 3.0 and r.mask == 0.0
    r = mat(BUMP + ' "$rimlight" "1" "$rimmask" "1" "$phongexponenttexture" "e"').rim
    assert r.mask == 1.0 and r.exponent == 4.0
    assert mat(BUMP + ' "$rimlight" "1" "$rimmask" "1"').rim.mask == 0.0  # no exponent texture
    assert mat(BUMP + ' "$rimlight" "1" "$rimmask" "0.5" "$phongexponenttexture" "e"').rim.mask == 0.0
    assert not mat('"$rimlight" "1" "$bumpmap" "n"').rim.enabled  # no $phong


def test_color_gamma_table():
    assert gamma_to_linear_table(0.96) == 1.0
    assert gamma_to_linear_table(1.5) == 1.5
    assert gamma_to_linear_table(-0.2) == 0.0
    assert gamma_to_linear_table(0.5) == pytest.approx((128 / 255) ** 2.2)
    m = mat(BUMP + ' "$color" "[0.5 0.5 1]" "$color2" "{255 255 128}"')
    assert m.color == pytest.approx(((128 / 255) ** 2.2, (128 / 255) ** 2.2, (128 / 255) ** 2.2))


def test_envmap_and_selfillum():
    m = mat(
        BUMP + ' "$envmap" "env_cubemap" "$envmaptint" "[.5 .5 .5]" "$envmapfresnel" "1" '
        '"$normalmapalphaenvmapmask" "1" "$envmapmask" "m"'
    )
    assert m.envmap.tint == (0.5, 0.5, 0.5) and m.envmap.fresnel == 1.0
    assert m.envmap.normalmap_alpha_mask and m.envmap.scale == 16.0
    assert m.textures["envmap"].colour_space == "raw"
    assert warned(m, "$envmapmask is not used by the skin")
    m = mat(BUMP + ' "$selfillum" "1" "$selfillumtint" "[32 12 3]" "$selfillumfresnel" "1"')
    assert m.selfillum.tint == (32.0, 12.0, 3.0) and m.selfillum.fresnel
    assert m.selfillum.fresnel_min_max_exp == (0.0, 1.0, 1.0)
    assert mat(BUMP).envmap is None and mat(BUMP).selfillum is None


def test_later_branch_parameters_and_profile_warnings():
    body = BUMP + ' "$basemapluminancephongmask" "1" "$phongdisablehalflambert" "1" "$phongalbedoboost" "3"'
    m = mat(body)
    assert m.luminance_phong_mask == 0.0 and m.half_lambert
    assert {"$basemapluminancephongmask", "$phongdisablehalflambert", "$phongalbedoboost"} <= set(m.unsupported)
    assert warned(m, "SDK 2013 has no luminance mask")
    rd = mat(body, profile="rd")
    assert rd.luminance_phong_mask == 1.0 and rd.half_lambert is False
    assert "$phongalbedoboost" in rd.unsupported


def test_invert_phong_mask_warning():
    m = mat(BUMP + ' "$invertphongmask" "1"')
    assert m.invert_phong_mask and warned(m, "only the envmap mask")


def test_textures_normalised_and_colour_spaces():
    m = mat(
        '"$basetexture" "Models\\X\\Base.vtf" "$bumpmap" "models/x/n" "$phong" "1" "$detail" "d" "$detailblendmode" "4"'
    )
    assert m.textures["base"].path == "models/x/base" and m.textures["base"].colour_space == "sRGB"
    assert m.textures["bump"].colour_space == "raw" and m.textures["detail"].colour_space == "sRGB"
    assert m.params["$basetexture"].value == "models/x/base"


def test_unknown_keys_and_proxies():
    m = mat(BUMP + ' "$envmapfrensel" "1" Proxies { Sine { resultVar $x } UniformNoise { resultVar $y } }')
    assert warned(m, "$envmapfrensel is not a VertexLitGeneric parameter")
    assert "Proxies: UniformNoise" in m.unsupported  # Sine becomes a driver (core/proxies.py)
    assert [p.name for p in m.proxies] == ["Sine", "UniformNoise"]


def test_sample_alyx_face(samples):
    m = read_material(samples / "materials/models/sample/alyx_face.vmt")
    assert m.phong and not m.fastpath
    assert m.exponent.source == "texture" and math.isnan(m.exponent.value)
    assert m.boost == 6.0 and m.fresnel_ranges == (0.05, 0.5, 1.0) and m.tint == (1.0, 1.0, 1.0)
    assert m.mask_source == "bump_alpha" and m.rim == type(m.rim)()
    assert set(m.textures) == {"base", "bump", "exponent"}


def test_every_corpus_vmt_reads_and_resolves(any_corpus):
    n = 0
    for path in sorted(any_corpus.rglob("*.vmt")):
        m = read_material(path)
        assert m.shader and m.profile == "sdk2013-mp"
        n += 1
    assert n >= 97  # the shipped subset (tests/fixtures) has 97, the full corpus 135


def test_every_corpus_vmt_resolves_for_every_profile(any_corpus):
    for profile in ("sdk2013-sp", "rd"):
        for path in sorted(any_corpus.rglob("*.vmt"))[:60]:
            assert read_material(path, profile=profile).profile == profile


# --- engine rules of resolution (spec §0, §2.9, §2.12, §6) ------------------------------------------


def test_plain_vertexlitgeneric_path_is_lambert_unless_halflambert():
    # spec §0: the plain path sets HALFLAMBERT from $halflambert; the skin path forces it on
    plain = mat('"$phong" "1" "$basetexture" "b"')
    assert not plain.phong and plain.half_lambert is False
    assert mat('"$phong" "1" "$basetexture" "b" "$halflambert" "1"').half_lambert is True
    assert mat('"$basetexture" "b"').half_lambert is False
    skin = mat(BUMP + ' "$halflambert" "0"')
    assert skin.phong and skin.half_lambert is True and warned(skin, "ignored by the Phong path")


def test_rd_profile_half_lambert_and_luminance_mask():
    # spec §6: $phongdisablehalflambert turns the skin path's half-Lambert off; luminance mask on
    rd = mat(BUMP + ' "$phongdisablehalflambert" "1" "$basemapluminancephongmask" "1"', profile="rd")
    assert rd.half_lambert is False and rd.luminance_phong_mask == 1.0 and not rd.unsupported
    assert mat(BUMP + ' "$phongdisablehalflambert" "0"', profile="rd").half_lambert is True
    # the combo belongs to the Phong path: the plain path still follows $halflambert
    plain = mat('"$basetexture" "b" "$halflambert" "1" "$phongdisablehalflambert" "1"', profile="rd")
    assert plain.half_lambert is True
    assert mat(BUMP + ' "$phongexponentfactor" "3"', profile="rd").exponent.factor == 0.0


@pytest.mark.parametrize(
    ("shader", "model", "warning"),
    [
        ("VertexLitGeneric", "vertexlitgeneric", None),
        ("UnlitGeneric", "unlitgeneric", None),
        ("LightmappedGeneric", "unlitgeneric", "recognised but not modelled: drawn as UnlitGeneric"),
        ("Refract", "unlitgeneric", "recognised but not modelled: drawn as UnlitGeneric"),
        ("MyCustomShader", "unlitgeneric", "not a shader this add-on knows: drawn as UnlitGeneric"),
    ],
)
def test_shader_choice_is_marked_and_never_silently_phong(shader, model, warning):
    m = mat(BUMP, shader=shader)
    assert m.shader == shader.lower() and shader_model(m.shader) == model
    assert m.phong is (model == "vertexlitgeneric")
    if warning is None:
        assert not warned(m, "drawn as UnlitGeneric")
    else:
        assert warned(m, warning)


def test_unlitgeneric_resolves_opacity_and_detail_not_phong_keys():
    m = mat('"$basetexture" "b" "$translucent" "1" "$detail" "d" "$phongboost" "3"', shader="UnlitGeneric")
    assert m.translucent and m.detail is not None and not m.phong
    assert "$translucent" not in m.unsupported and "$detail" not in m.unsupported
    assert "$phongboost" in m.unsupported


def test_opacity_fields_and_defaults():
    m = mat(BUMP)
    assert (m.translucent, m.alpha_test, m.additive, m.nocull, m.vertex_alpha) == (False,) * 5
    assert m.alpha_test_reference == 0.7  # the default shadow state's AlphaFunc(GEQUAL, 0.7)
    assert mat(BUMP + ' "$alphatestreference" "0"').alpha_test_reference == 0.7  # only > 0 is set
    m = mat(BUMP + ' "$alphatest" "1" "$alphatestreference" ".3" "$additive" "1" "$nocull" "1" "$vertexalpha" "1"')
    assert m.alpha_test and m.alpha_test_reference == pytest.approx(0.3)
    assert m.additive and m.nocull and m.vertex_alpha
    assert warned(m, "$vertexalpha is requested in the vertex format but never read")
    assert not {"$additive", "$nocull", "$vertexalpha", "$alphatestreference"} & set(m.unsupported)


def test_detail_constants_and_defaults():
    assert mat(BUMP).detail is None
    d = mat(BUMP + ' "$detail" "d"').detail
    assert d == Detail(scale=4.0, blend_mode=0, blend_factor=1.0, tint=(1.0, 1.0, 1.0))
    d = mat(BUMP + ' "$detail" "d" "$detailscale" "8" "$detailblendmode" "5" "$detailblendfactor" ".25" '
            '"$detailtint" "[1 .5 0]"').detail
    assert d == Detail(8.0, 5, 0.25, (1.0, 0.5, 0.0))


def _tex(role: str, alpha: float = 1.0, flags: int = 0, source: str = "materials/x.vtf", stand_in=False):
    px = np.full((1, 2, 2, 4), (1.0, 1.0, 1.0, alpha), dtype=np.float32)
    return Texture("x", role, "sRGB", px, source_file=source, flags=flags, stand_in=stand_in)


SELFILLUM = BUMP + ' "$selfillum" "1"'


@pytest.mark.parametrize(
    ("extra", "base", "cleared"),
    [
        ("", _tex("base"), True),  # opaque VTF: no alpha flags
        ("", _tex("base", flags=0x2000), False),  # EIGHTBITALPHA
        ("", _tex("base", flags=0x1000), False),  # ONEBITALPHA
        ("", None, True),  # no base texture: not translucent
        ("", _tex("base", flags=0x2000, stand_in=True), True),  # the error texture is opaque
        ("", _tex("base", alpha=0.5, source="materials/x.tga"), False),  # loose image with alpha
        ("", _tex("base", source="materials/x.tga"), True),
        (' "$selfillumfresnel" "1"', _tex("base"), False),
        (' "$selfillummask" "m"', _tex("base"), False),
    ],
)
def test_opaque_base_clears_selfillum(extra, base, cleared):
    # spec §2.9 first bullet: InitSkin_DX9 clears SELFILLUM on an opaque base without fresnel/mask
    m = mat(SELFILLUM + extra)
    assert m.selfillum is not None
    textures = {} if base is None else {"base": base}
    out = apply_texture_rules(m, textures)
    assert (out.selfillum is None) is cleared
    if cleared:
        assert out.params["$selfillum"].value == 0.0 and "opaque" in out.params["$selfillum"].source
        assert warned(out, "$selfillum is cleared")
    else:
        assert out is m


def test_opaque_base_clears_basealphaenvmapmask():
    m = mat(BUMP + ' "$envmap" "e" "$basealphaenvmapmask" "1"')
    out = apply_texture_rules(m, {"base": _tex("base")})
    assert out.params["$basealphaenvmapmask"].value == 0.0 and out.selfillum is None
    assert apply_texture_rules(m, {"base": _tex("base", flags=0x2000)}) is m


def test_texture_rules_change_nothing_without_selfillum():
    m = mat(BUMP)
    assert apply_texture_rules(m, {"base": _tex("base")}) is m
