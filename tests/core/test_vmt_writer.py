"""The VMT writer: edited group inputs back to $parameters, patched into the original text."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from source_phong_addon.core.filesystem import GameFileSystem
from source_phong_addon.core.resolve import gamma_to_linear_table, read_material
from source_phong_addon.core.vmt import read_vmt
from source_phong_addon.core.vmt_writer import (
    color_error_bound,
    export_vmt,
    format_value,
    inverse_color,
)

BASE = ('"VertexLitGeneric"\n{\n\t// a comment\n\t"$basetexture" "m/b"\n\t"$bumpmap" "m/n"\n\t"$phong" "1"\n'
        '\t"$rimlight" "1"\n\t"$phongboost" "9"\n\t"$unknownkey" "keep me"\n'
        '\t"Proxies" { "Sine" { "resultVar" "$alpha" } }\n}\n')


def _vmt(tmp_path: Path, text: str, name: str = "x") -> Path:
    path = tmp_path / "materials" / "models" / f"{name}.vmt"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(text.encode())
    return path


def _export(path: Path, inputs: dict) -> str:
    fs = GameFileSystem.for_vmt(path)
    text, _ = export_vmt(str(path), inputs, fs=fs)
    path.write_text(text, newline="")
    return text


def test_a_changed_value_is_rewritten_in_place_and_nothing_else_changes(tmp_path):
    path = _vmt(tmp_path, BASE)
    text = _export(path, {"Phong Boost": 2.0})
    assert text == BASE.replace('"$phongboost" "9"', '"$phongboost" "2"')
    assert read_material(path).boost == 2.0


def test_an_absent_parameter_is_added_first_and_wins(tmp_path):
    path = _vmt(tmp_path, BASE.replace('"$phong" "1"', '"$phong" "1"\n\t">=dx90" { "$phongboost" "5" }'))
    assert read_material(path).boost == 5.0  # the fallback block wins over the top-level key
    _export(path, {"Phong Boost": 3.5, "Rim Boost": 0.25, "Fresnel Ranges": (0.1, 0.2, 0.3)})
    m = read_material(path)
    assert m.boost == 3.5 and m.rim.boost == 0.25  # the fallback block's key was the one rewritten
    # the same float32 as the socket held (the text is float32's shortest form)
    assert np.array_equal(np.float32(m.fresnel_ranges), np.float32((0.1, 0.2, 0.3)))
    assert "keep me" in path.read_text() and read_vmt(path).proxies[0].name == "Sine"


def test_a_patch_material_gets_an_insert_block(tmp_path):
    _vmt(tmp_path, BASE, "orig")
    patch = _vmt(tmp_path, '"patch"\n{\n\t"include" "materials/models/orig.vmt"\n'
                           '\t"replace" { "$phongboost" "4" }\n}\n')
    fs = GameFileSystem.for_vmt(patch)
    assert read_material(patch, fs=fs).boost == 4.0
    text, _ = export_vmt(str(patch), {"Phong Boost": 1.5, "Rim Exponent": 7.0}, fs=fs)
    patch.write_text(text)
    assert '"insert"' in text
    m = read_material(patch, fs=fs)
    assert (m.boost, m.rim.exponent) == (1.5, 7.0)


def test_crlf_line_ends_are_kept(tmp_path):
    path = _vmt(tmp_path, BASE.replace("\n", "\r\n"))
    text = _export(path, {"Phong Boost": 2.0, "Rim Boost": 3.0})
    assert text.count("\r\n") == BASE.count("\n") + 1 and "\n" not in text.replace("\r\n", "")
    assert (read_material(path).boost, read_material(path).rim.boost) == (2.0, 3.0)


def test_exponent_goes_to_the_parameter_that_sets_it(tmp_path):
    path = _vmt(tmp_path, BASE.replace('"$phongboost" "9"', '"$phongexponentfactor" "10"'))
    assert read_material(path).exponent.source == "factor"
    _export(path, {"Phong Exponent": 33.0})  # spec §2.5: k = 1 + factor without an exponent texture
    assert read_material(path).exponent.factor == 32.0
    plain = _vmt(tmp_path, BASE, "plain")
    _export(plain, {"Phong Exponent": 12.5})
    assert read_material(plain).exponent.value == 12.5


def test_values_are_written_to_read_back_as_the_same_float32():
    for v in (0.1, 1 / 3, 2.0, 1e-7, 123456.78, -0.5):
        f = np.float32(v)
        assert np.float32(float(format_value(float(f)))) == f
    assert format_value((1.0, 0.5, 0.25, 1.0)) == "[1 0.5 0.25]"


def test_color_passes_the_gamma_table_exactly_on_its_entries_and_within_half_a_step_elsewhere():
    for k in (0, 1, 17, 128, 242):
        entry = (k / 255) ** 2.2  # spec §2.14
        assert gamma_to_linear_table(inverse_color(entry)) == pytest.approx(entry, rel=1e-12)
        assert gamma_to_linear_table(inverse_color(entry, 0.5) * 0.5) == pytest.approx(entry, rel=1e-12)
    assert gamma_to_linear_table(inverse_color(1.0)) == 1.0 and inverse_color(2.5) == 2.5
    rng = np.random.default_rng(1)
    for v in rng.uniform(0.0, 1.0, 200):
        bound = color_error_bound(v)
        assert abs(gamma_to_linear_table(inverse_color(v)) - v) <= bound + 1e-12
        assert bound <= ((243 / 255) ** 2.2 - (242 / 255) ** 2.2) / 2 or v > (242 / 255) ** 2.2
    # the widest gap: between the last entry below 0.95 (k = 242) and 1
    assert color_error_bound(0.95) == pytest.approx((1 - (242 / 255) ** 2.2) / 2)


def test_a_zero_color2_is_lifted_so_that_the_edited_color_shows(tmp_path):
    path = _vmt(tmp_path, BASE.replace('"$phong" "1"', '"$phong" "1"\n\t"$color2" "[0 0.5 1]"'))
    entry = (128 / 255) ** 2.2  # a table entry (spec §2.14): exact through $color × $color2
    _export(path, {"Color": (entry, entry, entry, 1.0)})
    assert read_material(path).color == pytest.approx((entry,) * 3, rel=1e-12)
    assert '"$color2" "[1 0.5 1]"' in path.read_text()


def test_edits_the_engine_would_read_otherwise_are_named(tmp_path):
    from source_phong_addon.core.vmt_writer import parameters_for_inputs

    path = _vmt(tmp_path, BASE)
    evaluated = read_vmt(path)
    got = parameters_for_inputs(read_material(path), evaluated, {"Rim Exponent": 0.5, "Phong Tint": (0, 0, 0, 1),
                                                                  "Envmap Scale": 2.0})
    assert got.values == {"$rimlightexponent": "0.5", "$phongtint": "[0 0 0]"}
    assert [n.split(":")[0] for n in got.notes] == ["Rim Exponent", "Phong Tint", "Envmap Scale"]


def test_selfillum_fresnel_constants_go_back_to_min_max_exp(tmp_path):
    path = _vmt(tmp_path, BASE.replace('"$phong" "1"', '"$phong" "1"\n\t"$selfillum" "1"\n\t"$selfillumfresnel" "1"'
                                                          '\n\t"$selfillumfresnelminmaxexp" "[0.2 2 3]"'))
    # spec §2.9: bias = min/max = 0.1, brightness = max; a new brightness keeps the bias
    _export(path, {"Selfillum Brightness": 4.0, "Selfillum Fresnel": (0.25, 0.75, 5.0)})
    lo, hi, exponent = read_material(path).selfillum.fresnel_min_max_exp
    assert (lo, hi, exponent) == (1.0, 4.0, 5.0)
