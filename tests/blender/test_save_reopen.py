"""Nothing is lost on save: every import path packs the images it creates and keeps its materials.

Each test imports through a real path (the operator with files, with a folder, drag and drop,
the panel's re-import), saves the .blend, reopens it and compares every material's node values
and every image it uses texel for texel (hashes of the float32 pixels: exact, the packed PNGs
and 32-bit EXRs are lossless).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
SAMPLE_ROOT = REPO / "sample_vmts" / "materials" / "models" / "sample"
# the shared corpus beside the repo (as in CI); SOURCE_PHONG_CORPUS points elsewhere
CORPUS = Path(os.environ.get("SOURCE_PHONG_CORPUS", REPO.parent / "shared" / "corpus" / "vmt"))


def _value(v):
    try:
        return [round(float(x), 7) for x in v]
    except TypeError:
        return round(float(v), 7) if isinstance(v, (int, float)) else str(v)


def _tree_images(tree, seen) -> set[str]:
    names: set[str] = set()
    if tree is None or tree.name in seen:
        return names
    seen.add(tree.name)
    for node in tree.nodes:
        if getattr(node, "image", None) is not None:
            names.add(node.image.name)
        if getattr(node, "node_tree", None) is not None:
            names |= _tree_images(node.node_tree, seen)
    return names


def _nodes(tree) -> dict:
    out = {}
    for node in tree.nodes:
        values = {s.identifier: _value(s.default_value) for s in node.inputs
                  if not s.is_linked and hasattr(s, "default_value")}
        ref = getattr(node, "node_tree", None) or getattr(node, "image", None)
        out[node.name] = (node.bl_idname, ref.name if ref is not None else None, values)
    return out


def _pixels_hash(image) -> tuple:
    px = np.empty(len(image.pixels), dtype=np.float32)
    image.pixels.foreach_get(px)
    return (tuple(image.size), bool(image.packed_file is not None), hashlib.sha256(px.tobytes()).hexdigest(),
            bool(np.any(px != 0)))


def snapshot(bpy) -> dict:
    """Every Source Phong material: its nodes' values, and the pixels of every image it uses."""
    mats = {}
    for mat in bpy.data.materials:
        if "source_phong_vmt" not in mat:
            continue
        imgs = _tree_images(mat.node_tree, set())
        mats[mat.name] = {
            "vmt": mat["source_phong_vmt"],
            "nodes": _nodes(mat.node_tree),
            "images": {name: _pixels_hash(bpy.data.images[name]) for name in sorted(imgs)},
        }
    return mats


def save_and_reopen(bpy, path: Path) -> None:
    bpy.ops.wm.save_as_mainfile(filepath=str(path), compress=False)
    bpy.ops.wm.read_factory_settings(use_empty=True)  # nothing survives in memory
    bpy.ops.wm.open_mainfile(filepath=str(path))


def assert_survives(bpy, tmp_path: Path, expect: int) -> dict:
    before = snapshot(bpy)
    assert len(before) == expect
    images = {name: h for m in before.values() for name, h in m["images"].items()}
    assert images, "the materials use images"
    assert all(packed for _, packed, _, _ in images.values()), "every image packed before the save"
    save_and_reopen(bpy, tmp_path / "scene.blend")
    after = snapshot(bpy)
    assert sorted(after) == sorted(before)
    for name, mat in before.items():
        assert after[name]["nodes"] == mat["nodes"], name
        assert after[name]["images"] == mat["images"], name  # size, packed, texels, not blank
    return before


def test_operator_import_of_the_samples_survives_save(addon, empty_scene, tmp_path):
    bpy = addon
    # The sample folder: 8-bit VTFs (packed PNGs), a float envmap cube, PNG/TGA sources (float)
    res = bpy.ops.import_scene.source_phong_vmt(directory=str(SAMPLE_ROOT), filepath=str(SAMPLE_ROOT))
    assert res == {"FINISHED"}
    n = len(list(SAMPLE_ROOT.rglob("*.vmt")))
    before = assert_survives(bpy, tmp_path, n)
    kinds = {name for m in before.values() for name in m["images"]}
    assert any(name.startswith("cube ") for name in kinds)  # the envmap atlas is among them
    for mat in bpy.data.materials:
        assert mat.users >= 1  # imported unassigned: kept by a fake user


def test_drag_and_drop_and_reimport_survive_save(addon, empty_scene, tmp_path):
    bpy = addon
    files = [{"name": "envmap.vmt"}, {"name": "derived/vtf_derived.vmt"}]
    # Drag and drop fills directory + files and calls invoke, which imports at once
    res = bpy.ops.import_scene.source_phong_vmt("INVOKE_DEFAULT", directory=str(SAMPLE_ROOT), files=files)
    assert res == {"FINISHED"}
    mat = next(m for m in bpy.data.materials if m.name == "envmap")
    obj = bpy.data.objects.new("o", bpy.data.meshes.new("m"))
    empty_scene.collection.objects.link(obj)
    with bpy.context.temp_override(material=mat, object=obj):
        assert bpy.ops.material.source_phong_reimport() == {"FINISHED"}
    assert_survives(bpy, tmp_path, 2)


@pytest.mark.slow
def test_operator_import_of_the_corpus_survives_save(addon, empty_scene, tmp_path):
    if not CORPUS.is_dir():
        pytest.skip("the shared corpus (shared/corpus/vmt beside the repo) is not present")
    bpy = addon
    res = bpy.ops.import_scene.source_phong_vmt(directory=str(CORPUS), filepath=str(CORPUS))
    assert res == {"FINISHED"}
    assert_survives(bpy, tmp_path, len(list(CORPUS.rglob("*.vmt"))))
