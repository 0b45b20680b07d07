"""Import through the real operators: samples and corpus, drag and drop, preferences, batch."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SAMPLE_DIR = REPO / "sample_vmts" / "materials" / "models" / "sample"
SAMPLES = sorted(SAMPLE_DIR.rglob("*.vmt"))


def test_operator_imports_every_sample_and_reuses_materials(addon, empty_scene):
    bpy = addon
    assert len(SAMPLES) >= 8
    for path in SAMPLES:
        assert bpy.ops.import_scene.source_phong_vmt(filepath=str(path)) == {"FINISHED"}
    mats = {m["source_phong_vmt"]: m for m in bpy.data.materials if "source_phong_vmt" in m}
    assert set(mats) == {str(p.resolve()) for p in SAMPLES}
    for mat in mats.values():
        group = mat.node_tree.nodes["Source Phong"].node_tree
        assert group.name.startswith("Source Phong")
    # importing a file again updates its material instead of adding one
    n = len(bpy.data.materials)
    bpy.ops.import_scene.source_phong_vmt(filepath=str(SAMPLES[0]))
    assert len(bpy.data.materials) == n
    # the same texture file gives one image, shared by every material that uses it
    names = [im.name for im in bpy.data.images]
    assert len(names) == len(set(names))


def _selected_mesh(bpy, scene):
    """An empty mesh object, active and selected: what "assign" imports to."""
    obj = bpy.data.objects.new("o", bpy.data.meshes.new("m"))
    scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)
    return obj


def test_import_assigns_to_the_selected_object(addon, empty_scene):
    bpy = addon
    obj = _selected_mesh(bpy, empty_scene)
    from source_phong_addon.blender.importer import import_vmt

    result = import_vmt(SAMPLES[0], assign=True)
    assert obj.active_material == result.material


def test_bad_vmt_reports_and_the_batch_goes_on(addon, empty_scene, tmp_path):
    bpy = addon
    bad = tmp_path / "bad.vmt"
    bad.write_text('"VertexLitGeneric"\n{\n  "$basetexture" "x"\n  { {\n')
    good = SAMPLES[0]
    res = bpy.ops.import_scene.source_phong_vmt(
        directory=str(tmp_path), files=[{"name": "bad.vmt"}], filepath=str(bad)
    )
    assert res in ({"FINISHED"}, {"CANCELLED"})
    assert bpy.ops.import_scene.source_phong_vmt(filepath=str(good)) == {"FINISHED"}


def test_file_handler_accepts_vmt(addon):
    bpy = addon
    fh = bpy.types.FileHandler.bl_rna_get_subclass_py("SOURCEPHONG_FH_vmt")
    assert fh is not None
    assert fh.bl_file_extensions == ".vmt"
    assert fh.bl_import_operator == "import_scene.source_phong_vmt"


PREFS_SCRIPT = textwrap.dedent(
    """
    import json, sys
    import bpy
    step = sys.argv[-1]
    if step == "read":  # bpy as a module starts from factory preferences: load the saved ones
        bpy.ops.wm.read_userpref()
        import addon_utils

        addon_utils.enable("source_phong_addon", default_set=False)  # register the saved add-on
    if "source_phong_addon" not in bpy.context.preferences.addons:
        bpy.ops.preferences.addon_enable(module="source_phong_addon")
    prefs = bpy.context.preferences.addons["source_phong_addon"].preferences
    if step == "write":
        prefs.game_paths = "/games/tf;/games/hl2/hl2_misc_dir.vpk"
        prefs.profile = "sdk2013-sp"
        prefs.mode = "BLENDER"
        bpy.ops.wm.save_userpref()
    print("RESULT" + json.dumps([prefs.game_paths, prefs.profile, prefs.mode]), flush=True)
    import os
    os._exit(0)  # bpy 4.2 segfaults in its exit teardown after registering classes
    """
)


def _bpy_version() -> tuple[int, ...]:
    import bpy

    return tuple(bpy.app.version)


@pytest.mark.xfail(
    _bpy_version() < (4, 3, 0), strict=True,
    reason="bpy 4.2 as a module segfaults in wm.read_userpref(), so saved preferences cannot be read back",
)
def test_preferences_round_trip(tmp_path):
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(tmp_path / "user"))
    outs = []
    for step in ("write", "read"):
        run = subprocess.run([sys.executable, "-c", PREFS_SCRIPT, step], capture_output=True, text=True,
                             env=env, cwd=REPO, timeout=300)
        line = [ln for ln in run.stdout.splitlines() if ln.startswith("RESULT")]
        assert line, run.stdout[-2000:] + run.stderr[-2000:]
        outs.append(json.loads(line[-1][6:]))
    assert outs[1] == ["/games/tf;/games/hl2/hl2_misc_dir.vpk", "sdk2013-sp", "BLENDER"]


def test_batch_import_of_the_corpus_reopens_intact(any_corpus, tmp_path):
    corpus = any_corpus
    out = tmp_path / "library.blend"
    run = subprocess.run(
        [sys.executable, "-m", "source_phong_addon", "import", str(corpus), str(SAMPLE_DIR),
         "--out", str(out), "--json", "--quiet"],
        capture_output=True, text=True, cwd=REPO, timeout=600,
    )
    summary = json.loads(run.stdout[run.stdout.index("{"):])
    assert summary["total"] == len(list(corpus.rglob("*.vmt"))) + len(SAMPLES)
    # Only a truly malformed file may fail; every failure names its file and reason.
    assert summary["imported"] >= summary["total"] - 2, summary["failed"]
    assert all(f["path"] and f["error"] for f in summary["failed"])
    check = textwrap.dedent(
        f"""
        import bpy, json
        bpy.ops.wm.open_mainfile(filepath={str(out)!r})
        mats = [m for m in bpy.data.materials if "source_phong_vmt" in m]
        groups = {{m.node_tree.nodes["Source Phong"].node_tree.name for m in mats}}
        imgs = [im for im in bpy.data.images if "source_phong_texture" in im]
        print("RESULT" + json.dumps([len(mats), len(groups), len(imgs),
              all(im.packed_file is not None for im in imgs),
              all(im.size[0] > 0 and len(im.pixels) > 0 for im in imgs)]))
        """
    )
    run2 = subprocess.run([sys.executable, "-c", check], capture_output=True, text=True, timeout=300)
    line = [ln for ln in run2.stdout.splitlines() if ln.startswith("RESULT")]
    assert line, run2.stderr[-2000:]
    n_mats, n_groups, n_imgs, packed, loaded = json.loads(line[-1][6:])
    assert n_mats == summary["imported"]
    assert 1 <= n_groups < n_mats  # identical specialisations share one node group
    assert n_imgs > 25 and packed and loaded  # 32 textures load from the shipped subset, > 50 from the corpus


def _light(bpy, scene, name, kind, energy, location):
    data = bpy.data.lights.new(name, kind)
    data.energy = energy
    obj = bpy.data.objects.new(name, data)
    obj.location = location
    scene.collection.objects.link(obj)
    return obj


def test_reimport_feeds_the_strongest_lights_at_the_object(addon, empty_scene):
    bpy = addon
    mesh = bpy.data.meshes.new("m")
    obj = bpy.data.objects.new("o", mesh)
    empty_scene.collection.objects.link(obj)
    near = _light(bpy, empty_scene, "near", "POINT", 100.0, (0, 0, 2))
    far = [_light(bpy, empty_scene, f"far{i}", "POINT", 100.0, (0, 0, 10 + i)) for i in range(4)]
    from source_phong_addon.blender.importer import import_vmt, strongest_lights

    bpy.context.view_layer.update()  # world matrices of the new objects
    assert strongest_lights(empty_scene, (0, 0, 0)) == [near, *far[:3]]
    mat = import_vmt(SAMPLES[0], lights=[]).material
    assert not [s for s in mat.node_tree.nodes["Source Phong"].inputs if s.name.startswith("Light ")]
    with bpy.context.temp_override(material=mat, object=obj):
        assert bpy.ops.material.source_phong_reimport(use_strongest=True) == {"FINISHED"}
    new = next(m for m in bpy.data.materials if m.get("source_phong_vmt") == str(SAMPLES[0].resolve()))
    node = new.node_tree.nodes["Source Phong"]
    slots = {s.name.split()[1] for s in node.inputs if s.name.startswith("Light ")}
    assert slots == {"0", "1", "2", "3"}
    assert [new.source_phong.light_0, new.source_phong.light_1] == [near, far[0]]
    # the slot colour is driven by the light: change the light, the input follows
    # (drivers of a material run once an object in the view layer uses it)
    obj.data.materials.append(new)
    near.data.energy = 200.0
    bpy.context.view_layer.update()
    from source_phong_addon.blender.lights import colour_scale

    assert node.inputs["Light 0 Color"].default_value[0] == pytest.approx(200.0 * colour_scale("POINT"), rel=1e-5)


def test_node_groups_are_assets_with_a_model_preview(addon, empty_scene):
    import numpy as np

    from source_phong_addon.blender.importer import import_vmt

    result = import_vmt(SAMPLES[0])
    group = result.material.node_tree.nodes["Source Phong"].node_tree
    assert group.asset_data is not None
    assert "Source Phong" in [t.name for t in group.asset_data.tags]
    preview = group.preview
    assert tuple(preview.image_size) == (64, 64)
    px = np.empty(64 * 64 * 4, dtype=np.float32)
    preview.image_pixels_float.foreach_get(px)
    px = px.reshape(64, 64, 4)
    assert px[32, 32, 3] == 1.0 and px[0, 0, 3] == 0.0  # a sphere on a transparent background
    assert px[32, 32, :3].max() > 0.05  # lit, not black


def test_mode_switch_rebuilds_as_blender_lit_and_back(addon, empty_scene):
    bpy = addon
    mesh = bpy.data.meshes.new("m")
    obj = bpy.data.objects.new("o", mesh)
    empty_scene.collection.objects.link(obj)
    from source_phong_addon.blender.importer import import_vmt

    mat = import_vmt(SAMPLES[0], lights=[]).material
    assert mat.source_phong.mode == "SOURCE" and "Source Phong" in mat.node_tree.nodes
    mat.source_phong.mode = "BLENDER"
    with bpy.context.temp_override(material=mat, object=obj):
        assert bpy.ops.material.source_phong_reimport() == {"FINISHED"}
    new = next(m for m in bpy.data.materials if m.get("source_phong_vmt") == str(SAMPLES[0].resolve()))
    kinds = {n.bl_idname for n in new.node_tree.nodes}
    assert new["source_phong_mode"] == "BLENDER" and new.source_phong.mode == "BLENDER"
    assert "ShaderNodeBsdfDiffuse" in kinds and ({"ShaderNodeBsdfGlossy", "ShaderNodeBsdfAnisotropic"} & kinds
                                                 or "ShaderNodeScript" in kinds)
    new.source_phong.mode = "SOURCE"
    with bpy.context.temp_override(material=new, object=obj):
        assert bpy.ops.material.source_phong_reimport() == {"FINISHED"}
    back = next(m for m in bpy.data.materials if m.get("source_phong_vmt") == str(SAMPLES[0].resolve()))
    assert "Source Phong" in back.node_tree.nodes


def test_operator_imports_a_whole_folder_the_corpus(addon, empty_scene, any_corpus):
    bpy = addon
    corpus = any_corpus
    res = bpy.ops.import_scene.source_phong_vmt(directory=str(corpus), filepath=str(corpus))
    assert res == {"FINISHED"}
    imported = [m for m in bpy.data.materials if "source_phong_vmt" in m]
    # every corpus VMT reads (only a truly malformed file may fail, and none is that bad)
    assert len(imported) == len(list(corpus.rglob("*.vmt")))


def test_operator_assigns_and_uses_the_requested_mode(addon, empty_scene):
    bpy = addon
    obj = _selected_mesh(bpy, empty_scene)
    res = bpy.ops.import_scene.source_phong_vmt(filepath=str(SAMPLES[0]), assign=True, mode="BLENDER")
    assert res == {"FINISHED"}
    assert obj.active_material is not None and obj.active_material["source_phong_mode"] == "BLENDER"


CHECK_IMAGES = """
import bpy, json, sys
import numpy as np
from pathlib import Path
from source_phong_addon.core.ingest import load
bpy.ops.wm.open_mainfile(filepath=sys.argv[1])
exact, files = [], []
for mat in bpy.data.materials:
    if "source_phong_vmt" not in mat:
        continue
    _, textures, _ = load(Path(mat["source_phong_vmt"]))
    for node in mat.node_tree.nodes:
        if node.bl_idname != "ShaderNodeTexImage" or node.image is None:
            continue
        im = node.image
        tex = next((t for t in textures.values() if im["source_phong_texture"].startswith(t.source_file + "|")), None)
        if tex is None or tex.frames != 1:
            continue
        px = np.empty(len(im.pixels), np.float32)
        im.pixels.foreach_get(px)
        w, h = tex.size
        exact.append(bool(np.abs(px.reshape(h, w, 4)[::-1] - tex.pixels[0]).max() < 1e-6))
        files.append([im.packed_file is not None, im.filepath, im.is_float])
print("RESULT" + json.dumps([exact, files]))
"""


@pytest.mark.parametrize("how", ["pack", "save"])
def test_batch_textures_packed_or_saved_reopen_texel_exact(tmp_path, how):
    """--textures pack: every image inside the .blend; save: PNG/EXR files beside it, relative
    paths; either way each image reads back as the decoded texels."""
    out = tmp_path / "lib" / "library.blend"
    run = subprocess.run(
        [sys.executable, "-m", "source_phong_addon", "import", str(SAMPLE_DIR), "--out", str(out),
         "--textures", how, "--json", "--quiet"], capture_output=True, text=True, cwd=REPO, timeout=600)
    summary = json.loads(run.stdout[run.stdout.index("{"):])
    assert summary["imported"] == len(SAMPLES), summary["failed"]
    run2 = subprocess.run([sys.executable, "-c", CHECK_IMAGES, str(out)], capture_output=True, text=True,
                          cwd=REPO, timeout=300)
    line = [ln for ln in run2.stdout.splitlines() if ln.startswith("RESULT")]
    assert line, run2.stderr[-2000:]
    exact, files = json.loads(line[-1][6:])
    assert len(exact) >= 8 and all(exact)
    if how == "pack":
        assert all(packed for packed, _, _ in files)
    else:
        assert not any(packed for packed, _, _ in files)
        for _, path, is_float in files:
            assert path.startswith("//library_textures/") and path.endswith(".exr" if is_float else ".png")
            assert (out.parent / path[2:]).is_file()


def test_8bit_textures_are_byte_images_and_others_float(addon, empty_scene):
    import numpy as np

    from source_phong_addon.blender.images import texture_image
    from source_phong_addon.core.texture import Texture

    bpy = addon
    import_vmt_result = bpy.ops.import_scene.source_phong_vmt(filepath=str(SAMPLE_DIR / "constant_exponent.vmt"))
    assert import_vmt_result == {"FINISHED"}
    base = next(im for im in bpy.data.images if im.name.endswith("base_checker"))
    assert not base.is_float  # BGR888: a byte buffer holds k/255 exactly, and packs 4x smaller
    # packed as a PNG from the start (an interactive import survives a save)
    assert base.source == "FILE" and base.packed_file is not None and base.packed_file.data[:8] == b"\x89PNG\r\n\x1a\n"
    px = np.linspace(0.0, 2.0, 2 * 2 * 4, dtype=np.float32).reshape(1, 2, 2, 4)  # HDR values
    hdr = texture_image(Texture("t/hdr", "base", "raw", px, source_file="t/hdr", format="RGBA16161616F"))
    assert hdr.is_float
    back = np.empty(16, dtype=np.float32)
    hdr.pixels.foreach_get(back)
    assert np.allclose(np.sort(back), np.sort(px.ravel()))


def test_shards_partition_the_files():
    from source_phong_addon.commands.import_cmd import collect, shard_of

    files = collect([SAMPLE_DIR])
    for n in (1, 2, 3, len(files) + 2):
        shares = [shard_of(files, k, n) for k in range(1, n + 1)]
        assert sorted(f for s in shares for f in s) == sorted(files)  # every file once
        assert max(map(len, shares)) - min(map(len, shares)) <= 1  # equal shares


@pytest.mark.parametrize("shard", ["0/2", "3/2", "x"])
def test_a_bad_shard_is_a_usage_error(tmp_path, shard):
    run = subprocess.run([sys.executable, "-m", "source_phong_addon", "import", str(SAMPLE_DIR), "--out",
                          str(tmp_path / "x.blend"), "--shard", shard], capture_output=True, text=True, cwd=REPO,
                         timeout=300)
    assert run.returncode == 2 and "--shard" in run.stderr
    assert not (tmp_path / "x.blend").exists()


LIST_LIBRARY = """
import bpy, json, sys
bpy.ops.wm.open_mainfile(filepath=sys.argv[1])
mats = sorted(m["source_phong_vmt"] for m in bpy.data.materials if "source_phong_vmt" in m)
groups = sorted(g.name for g in bpy.data.node_groups)
imgs = sorted((im.name, im.packed_file is not None) for im in bpy.data.images)
print("RESULT" + json.dumps([mats, groups, imgs]))
"""


def test_two_jobs_give_the_library_one_job_gives(tmp_path):
    """--jobs 2: shards imported by two processes and merged; shared groups and images stay one."""
    libraries = []
    for jobs in (1, 2):
        out = tmp_path / f"lib{jobs}.blend"
        run = subprocess.run([sys.executable, "-m", "source_phong_addon", "import", str(SAMPLE_DIR), "--out",
                              str(out), "--jobs", str(jobs), "--json", "--quiet"], capture_output=True, text=True,
                             cwd=REPO, timeout=600)
        summary = json.loads(run.stdout[run.stdout.index("{"):])
        assert summary["imported"] == len(SAMPLES) and not summary["failed"]
        listed = subprocess.run([sys.executable, "-c", LIST_LIBRARY, str(out)], capture_output=True, text=True,
                                cwd=REPO, timeout=300)
        line = [ln for ln in listed.stdout.splitlines() if ln.startswith("RESULT")]
        assert line, listed.stderr[-2000:]
        libraries.append(json.loads(line[-1][6:]))
    assert libraries[0] == libraries[1]
    mats, groups, imgs = libraries[1]
    assert len(mats) == len(SAMPLES) and all(packed for _, packed in imgs)
    assert not [name for name, _ in imgs if name[-4:-3] == "." and name[-3:].isdigit()]  # no "x.001" copies


def test_the_same_file_through_symlinks_updates_one_material(empty_scene, tmp_path):
    import bpy

    from source_phong_addon.blender.importer import import_vmt, material_key

    real = SAMPLE_DIR / "constant_exponent.vmt"
    (tmp_path / "folder_link").symlink_to(SAMPLE_DIR, target_is_directory=True)
    (tmp_path / "file_link.vmt").symlink_to(real)
    name = import_vmt(real, lights=[]).material.name  # an update replaces the datablock, keeping its name
    for alias in (tmp_path / "folder_link" / real.name, tmp_path / "file_link.vmt"):
        assert material_key(alias) == material_key(real) == str(real.resolve())
        again = import_vmt(alias, lights=[])
        assert again.updated and again.material.name == name
    assert sum("source_phong_vmt" in m for m in bpy.data.materials) == 1


def _batch_args(tmp_path):
    import argparse

    return argparse.Namespace(out=tmp_path / "lib.blend", textures="pack", root=[], game=None,
                              profile="sdk2013-mp", quiet=True)


def test_a_batch_lists_a_bad_vmt_and_goes_on(empty_scene, tmp_path):
    from source_phong_addon.commands.import_cmd import import_files

    bad = tmp_path / "bad.vmt"
    bad.write_text("# a readme saved as .vmt\n")  # refused (not a material), never imported best-effort
    summary = import_files([bad, SAMPLES[0]], _batch_args(tmp_path))
    assert summary["imported"] == 1
    assert [f["path"] for f in summary["failed"]] == [str(bad)]
    assert f"{bad}:" in summary["failed"][0]["error"]


def test_a_batch_does_not_swallow_a_programming_error(empty_scene, tmp_path, monkeypatch):
    """Only bad input (SourcePhongError, OSError) is listed as failed; a bug stops the batch."""
    from source_phong_addon.blender import importer
    from source_phong_addon.commands.import_cmd import import_files

    def broken(*args, **kwargs):
        raise TypeError("a bug in the node builder")

    monkeypatch.setattr(importer, "build_material", broken)
    with pytest.raises(TypeError, match="a bug in the node builder"):
        import_files([SAMPLES[0]], _batch_args(tmp_path))
    assert not (tmp_path / "lib.blend").exists()
