"""core.ingest: read + resolve + decode + the init-time texture rules, with the missing files."""

from __future__ import annotations

from pathlib import Path

from source_phong_addon.core.ingest import ingest, load


def _vmt(tmp_path: Path, body: str) -> Path:
    vmt = tmp_path / "materials" / "m.vmt"
    vmt.parent.mkdir(parents=True, exist_ok=True)
    vmt.write_text("VertexLitGeneric {\n" + body + "\n}\n")
    return vmt


def test_missing_files_are_returned_by_role_with_the_error_texture(tmp_path):
    got = ingest(_vmt(tmp_path, '"$basetexture" "gone/b" "$bumpmap" "gone/n" "$phong" "1" "$selfillum" "1"'))
    assert [(m.role, m.reason, m.stand_in) for m in got.missing] == [
        ("base", "not found", "error"),
        ("bump", "not found", "error"),
    ]
    assert got.textures["base"].format == "error" and got.textures["bump"].format == "error"
    assert all(m.message in got.warnings for m in got.missing)
    # spec §2.9: the error texture has no alpha flags, so the engine clears $selfillum
    assert got.material.selfillum is None and "opaque" in got.material.params["$selfillum"].source


def test_neutral_mode_and_the_tuple_form(tmp_path):
    vmt = _vmt(tmp_path, '"$basetexture" "gone/b"')
    material, textures, warnings = load(vmt, missing="neutral")
    assert textures["base"].format == "stand-in" and any("neutral stand-in" in w for w in warnings)
    assert ingest(vmt, missing="neutral").missing[0].stand_in == "neutral"


def test_nothing_missing_for_the_samples(samples):
    got = ingest(samples / "materials/models/sample/alyx_face.vmt")
    assert got.missing == () and set(got.textures) == {"base", "bump", "exponent"}
