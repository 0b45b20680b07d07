"""Shade from game files: slots named by basename, engine path, $cdmaterials or SourceIO's
full_path are rebuilt in place from a game folder with a VPK holding VMTs."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.blender.test_save_reopen import assert_survives
from tests.core.test_game_materials import make_game

REPO = Path(__file__).resolve().parents[2]
SAMPLE_DIR = REPO / "sample_vmts" / "materials" / "models" / "sample"


def _mesh_with_slots(bpy, scene, name, materials):
    obj = bpy.data.objects.new(name, bpy.data.meshes.new(name))
    scene.collection.objects.link(obj)
    for mat in materials:
        obj.data.materials.append(mat)
    return obj


def model_scene(bpy, scene):
    """What a model importer leaves: plain materials named after their VMTs."""
    mats = {n: bpy.data.materials.new(n) for n in
            ("hands", "models/loose/body", "skin", "dup", "nothing", "imported_by_sourceio")}
    mats["imported_by_sourceio"]["full_path"] = "models/loose/body"  # SourceIO's record
    mats["hands"]["other_addon"] = 7  # someone else's property, kept by an in-place rebuild
    a = _mesh_with_slots(bpy, scene, "a", [mats["hands"], mats["models/loose/body"], mats["skin"]])
    a["cdmaterials"] = "models/nothere;models/custom"  # what a QC/MDL importer may record
    b = _mesh_with_slots(bpy, scene, "b", [mats["hands"], mats["dup"], mats["nothing"],
                                           mats["imported_by_sourceio"]])
    return mats, a, b


def test_shading_rebuilds_every_slot_in_place_and_reports(addon, empty_scene, tmp_path):
    bpy = addon
    game = make_game(tmp_path)
    mats, a, b = model_scene(bpy, empty_scene)
    pointers = {n: m.as_pointer() for n, m in mats.items()}
    n_materials = len(bpy.data.materials)
    from source_phong_addon.blender.importer import game_filesystem, shade_objects
    from source_phong_addon.core.game_materials import MaterialFinder

    entries = shade_objects([a, b], MaterialFinder(game_filesystem(game=game)))
    got = {(e.object, e.slot): (e.status, e.path, e.via) for e in entries}
    assert got == {
        ("a", 0): ("found", "materials/models/vpk/hands.vmt", "search"),
        ("a", 1): ("found", "materials/models/loose/body.vmt", "engine path"),
        ("a", 2): ("found", "materials/models/custom/skin.vmt", "$cdmaterials"),
        ("b", 0): ("found", "materials/models/vpk/hands.vmt", "search"),
        ("b", 1): ("ambiguous", None, ""),
        ("b", 2): ("not found", None, ""),
        ("b", 3): ("found", "materials/models/loose/body.vmt", "engine path"),
    }
    assert next(e for e in entries if e.status == "ambiguous").candidates == [
        "materials/models/a/dup.vmt", "materials/models/b/dup.vmt"]
    assert len(bpy.data.materials) == n_materials  # nothing new, nothing removed
    for name, mat in mats.items():
        assert mat.as_pointer() == pointers[name] and mat.name == name
        shaded = "Source Phong" in mat.node_tree.nodes if mat.node_tree else False
        assert shaded == (name not in ("dup", "nothing")), name
    assert mats["hands"]["other_addon"] == 7
    assert a.material_slots[0].material == b.material_slots[0].material == mats["hands"]
    assert mats["hands"]["source_phong_vmt"].endswith("hl2_misc_dir.vpk:materials/models/vpk/hands.vmt")
    # textures of a VMT inside the VPK come from the VPK: no stand-ins
    assert not mats["hands"]["source_phong_warnings"]
    # the panel's re-import finds a VPK material again through the search paths it was found in
    hands = mats["hands"]
    hands.node_tree.nodes["Source Phong"].inputs["Phong Boost"].default_value = 9.0  # an edit, kept
    with bpy.context.temp_override(material=hands, object=a):
        assert bpy.ops.material.source_phong_reimport() == {"FINISHED"}
    assert hands.as_pointer() == pointers["hands"] and not hands["source_phong_warnings"]
    assert hands.node_tree.nodes["Source Phong"].inputs["Phong Boost"].default_value == 9.0
    assert_survives(bpy, tmp_path, 4)  # save, reopen: every shaded material and texel


def test_shade_operator_on_the_scene_and_on_the_selection(addon, empty_scene, tmp_path):
    """(The preferences' game folders are searched in test_preferences_games.py, where the
    add-on is enabled for real.)"""
    bpy = addon
    game = make_game(tmp_path)
    mats, a, b = model_scene(bpy, empty_scene)
    a.select_set(True)
    bpy.context.view_layer.objects.active = a
    assert bpy.ops.object.source_phong_shade_from_game(scope="SELECTED", game=str(game)) == {"FINISHED"}
    assert "Source Phong" in mats["skin"].node_tree.nodes
    untouched = mats["imported_by_sourceio"].node_tree  # None before 5.0: a new material has no tree
    assert untouched is None or "Source Phong" not in untouched.nodes  # b was not selected
    assert bpy.ops.object.source_phong_shade_from_game(scope="SCENE", game=str(game)) == {"FINISHED"}
    assert "Source Phong" in mats["imported_by_sourceio"].node_tree.nodes


def test_shade_operator_without_a_game_is_an_error(addon, empty_scene, tmp_path):
    bpy = addon
    model_scene(bpy, empty_scene)
    with pytest.raises(RuntimeError, match="gameinfo.txt"):
        bpy.ops.object.source_phong_shade_from_game(scope="SCENE", game=str(tmp_path))


def test_importing_a_vmt_beside_a_material_of_its_name_reuses_it(addon, empty_scene):
    bpy = addon
    mat = bpy.data.materials.new("envmap")
    obj = _mesh_with_slots(bpy, empty_scene, "o", [mat])
    pointer = mat.as_pointer()
    from source_phong_addon.blender.importer import import_vmt

    result = import_vmt(SAMPLE_DIR / "envmap.vmt", lights=[])
    assert result.material.as_pointer() == pointer and result.updated
    assert [m.name for m in bpy.data.materials] == ["envmap"]  # no envmap.001
    assert obj.material_slots[0].material == mat and "Source Phong" in mat.node_tree.nodes
    # a material of that name imported from another file is left alone
    other = import_vmt(SAMPLE_DIR / "derived" / "vtf_derived.vmt", lights=[]).material
    other.name = "rimlight"
    again = import_vmt(SAMPLE_DIR / "rimlight.vmt", lights=[]).material
    assert again != other and again.name == "rimlight.001"


def test_engine_path_naming(addon, empty_scene):
    from source_phong_addon.blender.importer import import_vmt

    mat = import_vmt(SAMPLE_DIR / "rimlight.vmt", lights=[], engine_name=True).material
    assert mat.name == "models/sample/rimlight"
    assert mat["full_path"] == "models/sample/rimlight"  # SourceIO finds it under its own key
    assert mat["source_phong_engine_path"] == "materials/models/sample/rimlight.vmt"


def test_shade_command_on_a_blend(addon, empty_scene, tmp_path):
    import json
    import subprocess
    import sys

    bpy = addon
    game = make_game(tmp_path)
    model_scene(bpy, empty_scene)
    scene = tmp_path / "model.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(scene))
    out = tmp_path / "shaded.blend"
    run = subprocess.run([sys.executable, "-m", "source_phong_addon", "shade", str(scene), "--game", str(game),
                          "--out", str(out), "--json"], capture_output=True, text=True, cwd=REPO, timeout=300)
    assert run.returncode == 0, run.stderr[-3000:]
    summary = json.loads(run.stdout)
    assert summary["counts"] == {"found": 5, "ambiguous": 1, "not found": 1}
    strict = subprocess.run([sys.executable, "-m", "source_phong_addon", "shade", str(scene), "--game", str(game),
                             "--out", str(tmp_path / "strict.blend"), "--strict"], capture_output=True, text=True,
                            cwd=REPO, timeout=300)
    assert strict.returncode == 1 and "one of materials/models/a/dup.vmt" in strict.stdout
    bpy.ops.wm.open_mainfile(filepath=str(out))
    assert "Source Phong" in bpy.data.materials["hands"].node_tree.nodes
    assert bpy.data.objects["a"].material_slots[0].material == bpy.data.materials["hands"]
    bad = subprocess.run([sys.executable, "-m", "source_phong_addon", "shade", str(scene), "--game", str(tmp_path),
                          "--out", str(tmp_path / "x.blend")], capture_output=True, text=True, cwd=REPO, timeout=300)
    assert bad.returncode == 2 and "gameinfo.txt" in bad.stderr and not (tmp_path / "x.blend").exists()


def test_import_by_engine_path_operator_and_cli(addon, empty_scene, tmp_path):
    import json
    import subprocess
    import sys

    bpy = addon
    game = make_game(tmp_path)
    res = bpy.ops.import_scene.source_phong_engine_path(engine_path="materials/models/vpk/hands.vmt", game=str(game),
                                                         engine_name=True)
    assert res == {"FINISHED"}
    mat = bpy.data.materials["models/vpk/hands"]
    assert mat["source_phong_vmt"].endswith("hl2_misc_dir.vpk:materials/models/vpk/hands.vmt")
    with pytest.raises(RuntimeError, match="not found"):
        bpy.ops.import_scene.source_phong_engine_path(engine_path="models/vpk/absent", game=str(game))
    with pytest.raises(RuntimeError, match="ambiguous"):
        bpy.ops.import_scene.source_phong_engine_path(engine_path="dup", game=str(game))
    out = tmp_path / "lib.blend"
    run = subprocess.run([sys.executable, "-m", "source_phong_addon", "import", "materials/models/vpk/hands.vmt",
                          "models/loose/body", str(SAMPLE_DIR / "rimlight.vmt"), "--game", str(game), "--out",
                          str(out), "--json", "--quiet"], capture_output=True, text=True, cwd=tmp_path, timeout=300)
    summary = json.loads(run.stdout)
    assert run.returncode == 0 and summary["imported"] == 3 == summary["total"], summary["failed"]
    assert {f["path"] for f in summary["files"]} == {"materials/models/vpk/hands.vmt", "models/loose/body",
                                                     str(SAMPLE_DIR / "rimlight.vmt")}


CORPUS = Path(__import__("os").environ.get("SOURCE_PHONG_CORPUS", REPO.parent / "shared" / "corpus" / "vmt"))


def _corpus_roots() -> list[Path]:
    return sorted(p for p in CORPUS.iterdir() if (p / "materials").is_dir()) if CORPUS.is_dir() else []


@pytest.mark.slow
def test_corpus_slots_shade_alike_from_folders_and_from_a_vpk(addon, empty_scene, tmp_path):
    """Every corpus VMT under a game-style root, as a slot named by basename or by engine path:
    shaded from the loose folders, then from one VPK holding the same files, to the same values."""
    roots = _corpus_roots()
    if not roots:
        pytest.skip("the shared corpus (shared/corpus/vmt beside the repo) is not present")
    from sourcepp import vpkpp

    from source_phong_addon.blender.importer import shade_objects
    from source_phong_addon.core.filesystem import GameFileSystem
    from source_phong_addon.core.game_materials import MaterialFinder

    bpy = addon
    files = {}  # engine path -> file (the first root wins, as in the search order)
    for root in roots:
        for f in sorted((root / "materials").rglob("*")):
            if f.is_file():
                files.setdefault(f.relative_to(root).as_posix().lower(), f)
    vmts = sorted(p for p in files if p.endswith(".vmt"))
    basenames = [p.rsplit("/", 1)[-1][:-4] for p in vmts]
    pack = vpkpp.VPK.create(str(tmp_path / "corpus_dir.vpk"))
    for path, f in files.items():
        assert pack.add_entry_from_mem(path, f.read_bytes())
    assert pack.bake()

    results = []
    for fs in (GameFileSystem(roots), GameFileSystem([tmp_path / "corpus_dir.vpk"])):
        bpy.ops.wm.read_factory_settings(use_empty=True)
        obj = bpy.data.objects.new("model", bpy.data.meshes.new("model"))
        bpy.context.scene.collection.objects.link(obj)
        for i, path in enumerate(vmts):  # even slots by basename, odd ones by engine path
            obj.data.materials.append(bpy.data.materials.new(basenames[i] if i % 2 == 0 else path[10:-4]))
        entries = shade_objects([obj], MaterialFinder(fs), lights=[])
        statuses = []
        for i, e in enumerate(entries):
            unique = basenames.count(basenames[i]) == 1
            expect = "found" if (i % 2 == 1 or unique) else "ambiguous"
            assert e.status == expect, (e.material, e.status, e.error)
            if e.status == "found":
                assert e.path == vmts[i]
                mat = obj.material_slots[i].material
                statuses.append((vmts[i], mat["source_phong_params"], sorted(mat.node_tree.nodes.keys())))
        results.append(statuses)
    assert results[0] == results[1]  # the same materials, whether loose or inside the VPK
    assert len(results[0]) >= 40
