"""Missing textures: the engine's error texture by default, the neutral stand-in when the add-on
preference says so, on every import path (file, engine path, shading slots from the game's files),
and each missing file listed by role in the material panel's data. The add-on is enabled for real
(its preferences exist only then), in a fresh process."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
MAGENTA = [1.0, 0.0, 1.0, 1.0]  # the error checker's colours (core.textures ERROR_*)
DARK = [0.0, 0.0, 0.0, 128 / 255]
WHITE = [1.0, 1.0, 1.0, 1.0]
FLAT = [127 / 255, 127 / 255, 1.0, 1.0]  # spec §1.1 $bumpmap unset: TEXTURE_NORMALMAP_FLAT

SCRIPT = textwrap.dedent(
    """
    import json, os, sys
    from pathlib import Path
    import bpy
    import numpy as np
    game = Path(sys.argv[-1])
    bpy.ops.preferences.addon_enable(module="source_phong_addon")
    from source_phong_addon.blender import importer, panels
    from source_phong_addon.core.filesystem import GameFileSystem
    from source_phong_addon.core.game_materials import MaterialFinder
    prefs = bpy.context.preferences.addons["source_phong_addon"].preferences
    default = prefs.missing_textures

    def texels(path):
        # every distinct RGBA of the image bound for texture ``path`` (images.image_key), its size
        im = next(i for i in bpy.data.images if str(i.get("source_phong_texture", "")).startswith(path + "|"))
        px = np.empty(len(im.pixels), np.float32)
        im.pixels.foreach_get(px)
        return [list(im.size), np.unique(px.reshape(-1, 4), axis=0).tolist()]

    out = {"default": default}
    finder = MaterialFinder(GameFileSystem([game]))
    for mode in ("ERROR", "NEUTRAL"):
        prefs.missing_textures = mode
        tag = mode.lower()
        a = importer.import_vmt(game / f"materials/models/m/{tag}_file.vmt", lights=[])
        b = importer.import_from_game(f"models/m/{tag}_engine", finder, lights=[])
        mat = bpy.data.materials.new(f"models/m/{tag}_slot")
        obj = bpy.data.objects.new(tag, bpy.data.meshes.new(tag))
        bpy.context.scene.collection.objects.link(obj)
        obj.data.materials.append(mat)
        shaded = importer.shade_objects([obj], finder, lights=[])
        out[mode] = {
            "statuses": [e.status for e in shaded],
            "missing": a.missing,
            "sections": [[t, lines] for t, _, lines in panels.report_sections(a.material)],
            "kept": [m["source_phong_missing"] for m in (a.material, b.material, mat)],
            "base": [texels(f"gone/{tag}_{how}_b") for how in ("file", "engine", "slot")],
            "bump": texels(f"gone/{tag}_file_n"),
        }
    print("RESULT" + json.dumps(out), flush=True)
    os._exit(0)  # bpy 4.2 segfaults in its exit teardown after registering classes
    """
)


def _game(root: Path) -> Path:
    """A loose game folder: per mode and import path one VMT whose base and bump files are gone."""
    folder = root / "materials" / "models" / "m"
    folder.mkdir(parents=True)
    for tag in ("error", "neutral"):
        for how in ("file", "engine", "slot"):
            (folder / f"{tag}_{how}.vmt").write_text(
                f'"VertexLitGeneric"\n{{\n"$basetexture" "gone/{tag}_{how}_b"\n"$bumpmap" "gone/{tag}_{how}_n"\n'
                '"$phong" "1"\n}\n'
            )
    return root


def _close(a: list[list[float]], b: list[list[float]]) -> bool:
    # The images hold float32 copies of k/255 values: equal to float32 rounding (half an ulp of 1).
    if len(a) != len(b):
        return False
    return all(abs(x - y) <= 2**-24 for u, v in zip(a, b, strict=True) for x, y in zip(u, v, strict=True))


def test_preference_chooses_the_stand_in_and_the_panel_lists_missing_roles(tmp_path):
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(tmp_path / "user"))
    run = subprocess.run([sys.executable, "-c", SCRIPT, str(_game(tmp_path / "game"))], capture_output=True,
                         text=True, env=env, cwd=REPO, timeout=300)
    line = [ln for ln in run.stdout.splitlines() if ln.startswith("RESULT")]
    assert line, run.stdout[-2000:] + run.stderr[-2000:]
    out = json.loads(line[-1][6:])
    assert out["default"] == "ERROR"
    for mode in ("ERROR", "NEUTRAL"):
        got, tag = out[mode], mode.lower()
        assert got["statuses"] == ["found"]
        assert got["missing"] == [f"base: gone/{tag}_file_b", f"bump: gone/{tag}_file_n"]
        assert got["sections"][0] == ["Missing textures", got["missing"]]
        for kept, how in zip(got["kept"], ("file", "engine", "slot"), strict=True):
            assert kept.splitlines() == [f"base: gone/{tag}_{how}_b", f"bump: gone/{tag}_{how}_n"]
    for size, colours in out["ERROR"]["base"] + [out["ERROR"]["bump"]]:
        # the engine's error texture in every role: a 32×32 checker of magenta and dark (alpha 128)
        assert size == [32, 32] and _close(sorted(colours), sorted([DARK, MAGENTA]))
    for size, colours in out["NEUTRAL"]["base"]:
        assert size == [1, 1] and _close(colours, [WHITE])
    size, colours = out["NEUTRAL"]["bump"]
    assert size == [1, 1] and _close(colours, [FLAT])
