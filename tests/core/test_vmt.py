"""VMT evaluation for a profile: which assignment wins, fallback blocks, patch, values."""

from __future__ import annotations

from dataclasses import replace

import pytest

from source_phong_addon.core.errors import SourcePhongError
from source_phong_addon.core.filesystem import GameFileSystem
from source_phong_addon.core.keyvalues import VMTSyntaxError
from source_phong_addon.core.profiles import PROFILES
from source_phong_addon.core.vmt import (
    VMTIncludeError,
    normalise_texture_path,
    parse_value,
    parse_vector,
    read_vmt,
)

MP = PROFILES["sdk2013-mp"]


def ev(text: str, profile=MP, tmp_path=None, name="m.vmt"):
    return read_vmt(name, data=text.encode(), profile=profile)


def raw(mat, key):
    v = mat.get(key)
    return None if v is None else v.raw


def write(root, rel, text):
    p = root / rel
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(text)
    return p


# --- which assignment wins --------------------------------------------------------------------


def test_duplicate_keys_first_wins_with_warning():
    m = ev('VertexLitGeneric\n{\n"$phongboost" "2"\n"$PhongBoost" "9"\n}')
    assert raw(m, "$phongboost") == "2"
    assert any("multiply defined" in w and "m.vmt:3" in w for w in m.warnings)


def test_duplicate_flag_first_wins():
    m = ev("VertexLitGeneric { $translucent 1 $translucent 0 }")
    assert m.flags["$translucent"].value.int_value == 1


@pytest.mark.parametrize(
    ("prefix", "applies_mp"),
    [
        ("hdr", True),
        ("ldr", False),
        ("srgb", True),
        ("!srgb", False),
        ("360", False),
        ("!360", True),
        ("lowfill", False),
        ("!lowfill", True),
    ],
)
def test_prefixed_conditional_keys_replace_when_they_hold(prefix, applies_mp):
    m = ev(f'VertexLitGeneric {{ "$color2" "[1 1 1]" "{prefix}?$color2" "[0.5 0.5 0.5]" }}')
    assert raw(m, "$color2") == ("[0.5 0.5 0.5]" if applies_mp else "[1 1 1]")
    if applies_mp:
        assert m.vars["$color2"].condition == prefix


def test_prefixed_conditional_follows_the_profile():
    ldr = replace(MP, hdr=False, name="ldr")
    m = ev('VertexLitGeneric { "$a" "1" "ldr?$a" "2" "hdr?$b" "3" }', profile=ldr)
    assert raw(m, "$a") == "2" and raw(m, "$b") is None


def test_unknown_prefixed_condition_is_skipped_with_warning():
    m = ev('VertexLitGeneric { "gameconsole?$a" "2" }')
    assert raw(m, "$a") is None
    assert any("unrecognised conditional 'gameconsole?'" in w for w in m.warnings)


def test_conditional_flag_does_not_replace():
    m = ev('VertexLitGeneric { "$translucent" "1" "hdr?$translucent" "0" }')
    assert m.flags["$translucent"].value.int_value == 1


def test_value_suffix_conditionals():
    text = 'VertexLitGeneric\n{\n"$a" "x360" [$X360]\n"$a" "pc" [!$X360]\n"$b" "win" [$WIN32]\n"$c" "posix" [$POSIX]\n}'
    m = ev(text)
    assert raw(m, "$a") == "pc" and raw(m, "$b") == "win" and raw(m, "$c") is None
    linux = replace(MP, platform="linux", name="linux")
    assert raw(ev(text, profile=linux), "$c") == "posix"
    x360 = replace(MP, platform="x360", name="x360")
    m = ev(text, profile=x360)
    assert raw(m, "$a") == "x360" and raw(m, "$b") is None


def test_block_suffix_conditional():
    m = ev("VertexLitGeneric { Proxies [$X360] { Sine { resultvar $a } } }")
    assert m.proxies == ()
    m = ev("VertexLitGeneric { Proxies [!$X360] { Sine { resultvar $a } } }")
    assert [p.name for p in m.proxies] == ["Sine"] and m.proxies[0].params == {"resultvar": "$a"}


def test_percent_keys_kept_for_tools_not_used():
    m = ev('Water { "%compilewater" "1" "%keywords" "tf" "$a" "1" }')
    assert m.tool_keys == {"%compilewater": "1", "%keywords": "tf"}
    assert "%compilewater" not in m.vars and raw(m, "$a") == "1"


# --- fallback blocks ----------------------------------------------------------------------------


def test_fallback_block_wins_over_top_level():
    m = ev('VertexLitGeneric\n{\n"$phongboost" "1"\n">=DX90" { "$phongboost" "5" }\n"<DX90" { "$phongboost" "7" }\n}')
    assert raw(m, "$phongboost") == "5"
    assert m.fallback_block == ">=DX90"
    assert m.vars["$phongboost"].source == "m.vmt:4 (>=DX90 block)"
    assert not any("multiply" in w for w in m.warnings)


def test_only_one_fallback_block_in_the_documented_order():
    text = (
        'VertexLitGeneric { "dx9" { "$a" "dx9" "$c" "1" } ">=dx90_20b" { "$a" "20b" } '
        '"VertexLitGeneric_>=dx90" { "$a" "x" "$b" "2" } }'
    )
    m = ev(text)
    assert m.fallback_block == ">=dx90_20b"
    assert raw(m, "$a") == "20b" and raw(m, "$b") is None and raw(m, "$c") is None
    no2b = replace(MP, ps_2_b=False, name="no2b")
    m = ev(text, profile=no2b)
    assert m.fallback_block.lower() == "vertexlitgeneric_>=dx90" and raw(m, "$b") == "2"


@pytest.mark.parametrize(
    ("dx", "hdr", "blocks", "expected"),
    [
        (95, True, ["<dx90", "<dx95", ">dx90", "hdr", "ldr", "dx9"], ">dx90"),
        (80, True, ["dx9", "<dx95", "<dx90"], "<dx90"),
        (90, True, ["dx9", ">dx90", "<dx95", "<=dx90"], "<dx95"),
        (90, True, ["dx9", ">dx90", "<=dx90"], "<=dx90"),
        (95, False, ["dx9", "hdr", "srgb", "ldr", "hdr_dx9"], "ldr"),
        (95, True, ["dx9", "srgb", "ldr", "hdr", "hdr_dx9"], "hdr_dx9"),
        (95, True, ["dx9", "srgb", "ldr"], "srgb"),
    ],
)
def test_fallback_order_by_profile(dx, hdr, blocks, expected):
    text = "VertexLitGeneric { " + " ".join(f'"{b}" {{ "$a" "{b}" }}' for b in blocks) + " }"
    m = ev(text, profile=replace(MP, dx_level=dx, hdr=hdr, name="p"))
    assert raw(m, "$a") == expected


def test_conditional_key_replaces_even_the_fallback_value():
    m = ev('VertexLitGeneric { ">=dx90" { "$a" "1" } "srgb?$a" "2" }')
    assert raw(m, "$a") == "2"


# --- values -------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "vec", "count"),
    [
        ("[1 2 3]", (1, 2, 3, 0), 3),
        ("{255 51 0}", (1, 0.2, 0, 0), 3),
        ("[.25 .25 .25}", (0.25, 0.25, 0.25, 0), 3),
        ("[0.5]", (0.5, 0, 0, 0), 1),
        ("[1 2 3 4 5]", (1, 2, 3, 4), 4),
        ("[.007 .007 .007  ]", (0.007, 0.007, 0.007, 0), 3),
        ("  [1 1", (1, 1, 0, 0), 2),
    ],
)
def test_vectors(text, vec, count):
    got, n, _ = parse_vector(text)
    assert got == pytest.approx(vec) and n == count


def test_vector_with_a_non_number_drops_the_var():
    m = ev('VertexLitGeneric { "$phongtint" "[1 x 1]" }')
    assert m.get("$phongtint") is None
    assert any("cannot parse the vector" in w for w in m.warnings)


def test_scalar_where_a_vector_is_expected_and_int_values():
    v, _ = parse_value("0.9")
    assert v.vector == (0.9, 0.9, 0.9, 0.9) and v.int_value == 0
    v, _ = parse_value("1.5abc")
    assert v.number == 1.5 and v.int_value == 1
    v, _ = parse_value("abc")
    assert v.number == 0.0
    assert parse_value("")[0] is None
    v, _ = parse_value("center .5 .5 scale 1 1 rotate 0 translate 0 0")
    assert v.kind == "matrix"
    assert parse_value("[" + " ".join(["1"] * 16) + "]")[0].kind == "matrix"
    # sscanf never splits a number: a 3-vector is no matrix, however its digits could be cut
    assert parse_value("[0.784314 0.784314 0.784314" + " " * 20 + "]")[0].kind == "vector"


def test_empty_value_creates_no_variable_so_a_later_duplicate_counts():
    m = ev('VertexLitGeneric { "$envmap" "" "$envmap" "env_cubemap" }')
    assert raw(m, "$envmap") == "env_cubemap"


@pytest.mark.parametrize(
    ("raw_path", "norm"),
    [("Models\\Player\\Pyro.VTF", "models/player/pyro"), ("/models//x", "models/x"), ("a/b.vtf ", "a/b")],
)
def test_texture_path_normalisation(raw_path, norm):
    assert normalise_texture_path(raw_path) == norm


def test_shader_name_case_insensitive():
    assert ev("VertexlitGeneric { }").shader == "vertexlitgeneric"


def test_no_material_is_an_error():
    with pytest.raises(VMTSyntaxError, match="m.vmt:1:1: expected a shader name"):
        ev("   // nothing\n")


# --- patch and #base ----------------------------------------------------------------------------


def test_patch_insert_vs_replace(tmp_path):
    write(tmp_path, "materials/base.vmt", 'VertexLitGeneric\n{\n"$basetexture" "a"\n"$phongboost" "1"\n}\n')
    p = write(
        tmp_path,
        "materials/p.vmt",
        'patch\n{\ninclude "materials/base.vmt"\ninsert\n{\n"$phongboost" "3"\n"$detail" "d"\n}\n'
        'replace\n{\n"$basetexture" "b"\n"$envmap" "e"\n}\n}\n',
    )
    m = read_vmt(p, fs=GameFileSystem.for_vmt(p))
    assert m.shader == "vertexlitgeneric"
    assert raw(m, "$phongboost") == "3" and raw(m, "$detail") == "d"  # insert adds and overwrites
    assert raw(m, "$basetexture") == "b"  # replace overwrites what exists
    assert raw(m, "$envmap") is None  # ... and adds nothing
    assert m.vars["$phongboost"].source.endswith("p.vmt:6 (patch insert)")
    assert m.patch_chain == ("materials/base.vmt",)


def test_patch_chain_deeper_patch_overwrites(tmp_path):
    write(tmp_path, "materials/base.vmt", 'VertexLitGeneric { "$a" "base" }')
    write(tmp_path, "materials/mid.vmt", 'patch { include "materials/base.vmt" insert { "$a" "mid" "$m" "1" } }')
    top = write(tmp_path, "materials/top.vmt", 'patch { include "materials\\mid.vmt" insert { "$a" "top" "$t" "1" } }')
    m = read_vmt(top, fs=GameFileSystem.for_vmt(top))
    # AccumulatePatchKeyValues merges each deeper file's sections over the accumulated ones
    assert raw(m, "$a") == "mid" and raw(m, "$m") == "1" and raw(m, "$t") == "1"
    assert m.patch_chain == ("materials/mid.vmt", "materials/base.vmt")


def test_patch_cycle_is_refused(tmp_path):
    write(tmp_path, "materials/a.vmt", 'patch { include "materials/b.vmt" }')
    b = write(tmp_path, "materials/b.vmt", 'patch\n{\ninclude "materials/a.vmt"\n}')
    with pytest.raises(
        VMTIncludeError, match="without a cycle, found materials/b.vmt -> materials/a.vmt -> materials/b.vmt"
    ):
        read_vmt(b, fs=GameFileSystem.for_vmt(b))


def test_patch_depth_guard(tmp_path):
    for i in range(12):
        write(tmp_path, f"materials/p{i}.vmt", f'patch {{ include "materials/p{i + 1}.vmt" }}')
    write(tmp_path, "materials/p12.vmt", 'VertexLitGeneric { "$a" "1" }')
    top = tmp_path / "materials/p0.vmt"
    with pytest.raises(VMTIncludeError, match="at most 10 chained patch includes"):
        read_vmt(top, fs=GameFileSystem.for_vmt(top))
    # 10 links are fine
    top = tmp_path / "materials/p2.vmt"
    assert raw(read_vmt(top, fs=GameFileSystem.for_vmt(top)), "$a") == "1"


def test_patch_include_missing_or_escaping(tmp_path):
    p = write(tmp_path, "materials/p.vmt", 'patch\n{\n  include "materials/nope.vmt"\n}')
    with pytest.raises(VMTIncludeError, match=r"p.vmt:3:3: expected the patched material 'materials/nope.vmt'"):
        read_vmt(p, fs=GameFileSystem.for_vmt(p))
    for bad in ("../../etc/passwd", "/etc/passwd", "C:/x.vmt"):
        p = write(tmp_path, "materials/e.vmt", f'patch {{ include "{bad}" }}')
        with pytest.raises(VMTIncludeError, match="inside the search roots"):
            read_vmt(p, fs=GameFileSystem.for_vmt(p))


def test_base_directive_merges_under_own_keys(tmp_path):
    write(tmp_path, "materials/models/base.vmt", 'VertexLitGeneric { "$phongboost" "9" "$phong" "1" }')
    m_path = write(tmp_path, "materials/models/m.vmt", '#base "base.vmt"\nVertexLitGeneric { "$phongboost" "2" }')
    m = read_vmt(m_path, fs=GameFileSystem.for_vmt(m_path))
    assert raw(m, "$phongboost") == "2" and raw(m, "$phong") == "1"
    assert "#base materials/models/base.vmt" in m.vars["$phong"].source


def test_corpus_patch_free_files_evaluate(any_corpus):
    n = 0
    for path in sorted(any_corpus.rglob("*.vmt")):
        m = read_vmt(path, fs=GameFileSystem.for_vmt(path))
        assert m.shader
        n += 1
    assert n >= 97  # the shipped subset (tests/fixtures) has 97, the full corpus 135


def test_a_missing_vmt_is_a_source_phong_error(tmp_path):
    """A VMT that is not there is bad input (listed by a batch), not an OS error that escapes it;
    it stays a FileNotFoundError for callers that catch that."""
    missing = tmp_path / "gone.vmt"
    with pytest.raises(SourcePhongError, match="gone.vmt: no such file") as info:
        read_vmt(missing)
    assert isinstance(info.value, FileNotFoundError) and info.value.path == str(missing)
