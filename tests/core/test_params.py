"""The parameter table: one row per parameter, defaults shared with SourceMaterial and the
resolver, and docs/parameters.md generated from it."""

from __future__ import annotations

from pathlib import Path

from source_phong_addon.core import param_table
from source_phong_addon.core.param_table import PARAMETERS, by_name, default, proxy_target, runtime_defaults
from source_phong_addon.core.params import EnvMap, Rim, SelfIllum, SourceMaterial
from source_phong_addon.core.resolve import read_material

DOCS = Path(__file__).resolve().parents[2] / "docs" / "parameters.md"


def test_each_parameter_once_in_lower_case():
    names = [p.name for p in PARAMETERS]
    assert len(names) == len(set(names))
    assert all(n.startswith("$") and n == n.lower() for n in names)


def test_every_row_cites_the_spec_and_names_a_known_feature():
    for p in PARAMETERS:
        assert p.spec.startswith("§"), p.name
        assert p.feature in ("", "phong_exponent_factor", "luminance_phong_mask", "disable_half_lambert"), p.name


def test_source_material_defaults_come_from_the_table():
    m = SourceMaterial("x.vmt", "vertexlitgeneric", "sdk2013-mp", True)
    assert m.boost == default("$phongboost") == 1.0
    assert m.fresnel_ranges == default("$phongfresnelranges") == (0.0, 0.5, 1.0)  # spec §1.1
    assert m.tint == default("$phongtint") and m.alpha == default("$alpha")
    assert m.alpha_test_reference == default("$alphatestreference")
    assert Rim().exponent == default("$rimlightexponent") == 4.0 and Rim().boost == default("$rimlightboost")
    assert EnvMap().tint == default("$envmaptint") and EnvMap().fresnel == default("$envmapfresnel")
    assert SelfIllum().fresnel_min_max_exp == default("$selfillumfresnelminmaxexp") == (0.0, 1.0, 1.0)


def test_resolver_lists_the_table_runtime_defaults(tmp_path):
    vmt = tmp_path / "materials" / "m.vmt"
    vmt.parent.mkdir()
    vmt.write_text('VertexLitGeneric { "$basetexture" "b" "$bumpmap" "n" "$phong" "1" }')
    m = read_material(vmt)
    for name, value in runtime_defaults().items():
        assert m.params[name].value == value and m.params[name].source == "default (runtime)", name


def test_proxy_targets_read_the_table():
    assert proxy_target("$phongtint") == ("vector", (1.0, 1.0, 1.0))
    assert proxy_target("$phongboost") == ("float", (1.0,))
    assert proxy_target("$basetexture") is None and proxy_target("$nosuchvar") is None


def test_feature_rows_name_their_profiles():
    assert param_table.profiles_of(by_name("$phongexponentfactor")) == ("sdk2013-mp",)
    assert param_table.profiles_of(by_name("$phongdisablehalflambert")) == ("rd",)
    assert len(param_table.profiles_of(by_name("$phongboost"))) == 3


def test_docs_parameters_md_is_current():
    assert DOCS.read_text() == param_table.markdown(), (
        "docs/parameters.md is stale: python -m source_phong_addon.core.param_table --markdown > docs/parameters.md"
    )


def test_markdown_cli(capsys):
    assert param_table.main(["--markdown"]) == 0
    assert capsys.readouterr().out == param_table.markdown()
    assert param_table.main([]) == 2


def _m(body: str, **kw):
    from source_phong_addon.core.resolve import resolve
    from source_phong_addon.core.vmt import read_vmt

    return resolve(read_vmt("t.vmt", data=f"VertexLitGeneric {{ {body} }}".encode(), **kw))


def test_constant_exponent_and_the_exponent_texture_rule():
    bump = '"$basetexture" "b" "$bumpmap" "n" "$phong" "1" '
    m = _m(bump)  # spec §2.5: white stand-in -> 1 + 149
    assert m.constant_exponent() == 150.0 and not m.samples_exponent_texture
    m = _m(bump + '"$phongexponenttexture" "e"')
    assert m.constant_exponent() is None and m.samples_exponent_texture
    m = _m(bump + '"$phongexponenttexture" "e" "$phongexponent" "20"')  # constant wins over R
    assert m.constant_exponent() == 20.0 and not m.samples_exponent_texture
    m = _m(bump + '"$phongexponenttexture" "e" "$phongexponent" "20" "$phongtint" "[0 0 0]" "$phongalbedotint" "1"')
    assert m.constant_exponent() == 20.0 and m.samples_exponent_texture  # G: albedo tint
    m = _m(bump + '"$phongexponenttexture" "e" "$phongexponent" "20" "$rimlight" "1" "$rimmask" "1"')
    assert m.samples_exponent_texture  # A: rim mask
    assert _m(bump + '"$phongexponentfactor" "9"').constant_exponent() == 10.0  # 1 + factor * 1
    fast = _m('"$basetexture" "b" "$phong" "1" "$basemapalphaphongmask" "1" "$phongexponent" "7"')
    assert fast.fastpath and fast.constant_exponent() == 7.0 and not fast.samples_exponent_texture


def test_the_material_and_the_model_share_one_exponent_rule():
    """params.uniform_exponent / reads_exponent_texture serve both: with every texture bound the
    model's constants give the material's answers; without an exponent texture the material folds
    the white stand-in into a constant (stand_in_exponent) where the model samples it."""
    import numpy as np

    from source_phong_addon.core.model_constants import constant_exponent, needs_exponent_texture, shader_constants
    from source_phong_addon.core.texture import Texture

    bump = '"$basetexture" "b" "$bumpmap" "n" "$phong" "1" "$phongexponenttexture" "e" '
    bodies = ["", '"$phongexponent" "20"', '"$phongexponentfactor" "9"', '"$phongtint" "[-1 0 0]"',
              '"$phongexponent" "20" "$rimlight" "1" "$rimmask" "1"', '"$basemapalphaphongmask" "1"',
              '"$basemapalphaphongmask" "1" "$phongexponent" "7"',
              '"$basemapalphaphongmask" "1" "$phongexponentfactor" "3"']
    for body in bodies:
        for profile in ("sdk2013-sp", "sdk2013-mp"):
            m = _m(bump + body, profile=profile)
            tex = {role: Texture(f"t/{role}", role, slot.colour_space, np.ones((1, 1, 1, 4), np.float32))
                   for role, slot in m.textures.items()}
            c = shader_constants(m, tex)
            assert constant_exponent(c) == m.constant_exponent(), (body, profile)
            assert needs_exponent_texture(c) == m.samples_exponent_texture, (body, profile)
    m = _m(bump + '"$phongtint" "[-1 0 0]" "$phongexponent" "20"')
    assert m.samples_exponent_texture  # spec §2.6: a negative red selects the albedo tint (its G)
    assert _m(bump).stand_in_exponent() == 150.0 and _m(bump + '"$phongexponentfactor" "9"',
                                                        profile="sdk2013-mp").stand_in_exponent() == 10.0
