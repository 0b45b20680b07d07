"""Export VMT round trip over real materials: import, edit the group's inputs, export, re-import,
and every group input comes back as edited (exactly as float32; ``$color`` within the gamma
table's step, spec §2.14); the file keeps everything it does not change."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from source_phong_addon.core.keyvalues import decode
from source_phong_addon.core.vmt_writer import color_error_bound

REPO = Path(__file__).resolve().parents[2]
RIM = REPO / "sample_vmts" / "materials" / "models" / "sample" / "rimlight.vmt"


def _edit(name: str, value):
    """A new value for an input that the engine reads back unchanged (inside its clamps and
    switches: ``$rimlightexponent`` >= 1, no boolean crossing 0), or None to leave it."""
    if isinstance(value, list):
        if name in ("Color", "Phong Tint", "Envmap Tint", "Selfillum Tint"):
            return [0.3, 0.5, 0.7, value[3]] if len(value) == 4 else [0.3, 0.5, 0.7]
        if name == "Fresnel Ranges":
            return [v * 0.5 + 0.125 for v in value]
        return None
    edits = {"Phong Boost": value * 0.5 + 0.75, "Phong Exponent": value + 3.25, "Phong Exponent Factor": value + 2.5,
             "Fresnel": 0.375, "Rim Exponent": max(value, 1.0) + 1.5, "Rim Boost": value + 0.5,
             "Envmap Fresnel": 0.5, "Blend Tint Over Base": 0.5, "Detail Blend Factor": 0.5}
    if name == "Alpha" and value < 1.0:  # below 1 stays below 1: the blend state does not change
        return 0.25
    return edits.get(name)


def _inputs(mat) -> dict:
    from source_phong_addon.blender.importer import _group_inputs

    return _group_inputs(mat)


def _game_roots(path: Path) -> list[Path]:
    """The folder above the nearest ``materials`` (where its textures and includes are), if any."""
    return [p.parent for p in path.parents if p.name.lower() == "materials"][:1]


def _round_trip(vmt: Path, corpus: Path, out: Path) -> tuple[int, int]:
    """Import, edit, export, re-import ``vmt``; assert every input; (inputs compared, edited).
    The export lands under ``out`` at the same relative path, and both imports search the
    original game folder: the same textures and includes are found."""
    from source_phong_addon.blender.export import driven_inputs, export_material
    from source_phong_addon.blender.importer import import_vmt
    from source_phong_addon.core.errors import SourcePhongError

    roots = _game_roots(vmt)
    try:
        mat = import_vmt(vmt, lights=[], asset=False, roots=roots, mode="SOURCE").material
    except SourcePhongError:  # a malformed file (the import tests list them): nothing to export
        return 0, 0
    if mat.node_tree.nodes.get("Source Phong") is None:
        return 0, 0
    node = mat.node_tree.nodes["Source Phong"]
    driven = driven_inputs(mat)
    expected = _inputs(mat)
    edited = 0
    for name, value in list(expected.items()):
        new = None if name in driven else _edit(name, value)
        if new is not None and not (name == "Phong Boost" and value == 0.0):  # 0: not on the skin path
            node.inputs[name].default_value = new
            edited += _inputs(mat)[name] != value
            expected[name] = _inputs(mat)[name]  # as the float32 socket holds it
    target = out / vmt.relative_to(corpus)
    target.parent.mkdir(parents=True, exist_ok=True)
    written = export_material(mat, target)
    assert not [n for n in written.notes if "Phong Boost" not in n], (vmt, written.notes)
    again = import_vmt(target, lights=[], asset=False, roots=roots, mode="SOURCE").material
    got = _inputs(again)
    assert set(got) == set(expected), (vmt, set(got) ^ set(expected))
    for name, want in expected.items():
        if name == "Color":  # the gamma table's entries (spec §2.14): half a step, plus float32 rounding
            bound = [color_error_bound(v) + 2**-24 for v in want[:3]]
            err = np.abs(np.subtract(got[name][:3], want[:3]))
            assert np.all(err <= bound), (vmt, name, got[name], want, bound)
        else:
            assert got[name] == want, (vmt, name, got[name], want)
    return len(expected), edited


def test_every_corpus_material_round_trips_its_edited_inputs(empty_scene, any_corpus, tmp_path):
    vmts = sorted(any_corpus.rglob("*.vmt"))
    assert vmts
    compared = edited = 0
    for vmt in vmts:
        n, e = _round_trip(vmt, any_corpus, tmp_path / "out")
        compared, edited = compared + n, edited + e
    print("COUNTS", len(vmts), compared, edited)
    assert edited > len(vmts)  # most materials had several inputs edited


def test_an_unedited_export_is_the_original_text_and_only_edits_change_it(empty_scene, tmp_path):
    from source_phong_addon.blender.export import edited_inputs, export_material
    from source_phong_addon.blender.importer import import_vmt

    mat = import_vmt(RIM, lights=[], asset=False, mode="SOURCE").material
    assert edited_inputs(mat) == {}
    export_material(mat, tmp_path / "same.vmt")
    assert (tmp_path / "same.vmt").read_bytes().decode() == decode(RIM.read_bytes())
    mat.node_tree.nodes["Source Phong"].inputs["Phong Boost"].default_value = 2.0
    assert edited_inputs(mat) == {"Phong Boost": 2.0}
    export_material(mat, tmp_path / "edited.vmt")
    before = decode(RIM.read_bytes()).splitlines()
    after = (tmp_path / "edited.vmt").read_text().splitlines()
    changed = [(a, b) for a, b in zip(before, after, strict=True) if a != b]
    assert len(changed) == 1 and "$phongboost" in changed[0][1].lower() and '"2"' in changed[0][1]


def test_export_operator_writes_the_edit(addon, tmp_path):
    from source_phong_addon.blender.importer import import_vmt

    bpy = addon
    mat = import_vmt(RIM, lights=[], asset=False, mode="SOURCE").material
    mat.node_tree.nodes["Source Phong"].inputs["Rim Boost"].default_value = 3.0
    with bpy.context.temp_override(material=mat):
        assert bpy.ops.material.source_phong_export_vmt(filepath=str(tmp_path / "x.vmt")) == {"FINISHED"}
    assert '"$rimlightboost" "3"' in (tmp_path / "x.vmt").read_text().lower()


def test_a_material_found_in_a_vpk_exports_from_the_archives_text(empty_scene, tmp_path):
    from source_phong_addon.blender.export import export_material
    from source_phong_addon.blender.importer import game_filesystem, import_from_game
    from source_phong_addon.core.game_materials import MaterialFinder
    from source_phong_addon.core.resolve import read_material
    from tests.core.test_game_materials import make_game

    fs = game_filesystem(game=make_game(tmp_path / "game"))
    mat = import_from_game("models/vpk/hands", MaterialFinder(fs), lights=[], asset=False, mode="SOURCE").material
    mat.node_tree.nodes["Source Phong"].inputs["Phong Boost"].default_value = 2.5
    out = tmp_path / "out" / "materials" / "models" / "vpk" / "hands.vmt"
    out.parent.mkdir(parents=True)
    export_material(mat, out)
    assert read_material(out, fs=fs).boost == 2.5
    original = fs.read("materials/models/vpk/hands.vmt").decode()
    assert out.read_bytes().decode() == original.replace('"$phongboost" "1"', '"$phongboost" "2.5"')
