"""Game discovery in the preferences: Steam's libraries listed as game folders, each searched by
the shade operator (the add-on enabled for real, in a fresh process)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

from tests.core.test_game_materials import make_game
from tests.core.test_steam import make_steam

REPO = Path(__file__).resolve().parents[2]

SCRIPT = textwrap.dedent(
    """
    import json, os, sys
    import bpy
    steam, game = sys.argv[-2:]
    bpy.ops.preferences.addon_enable(module="source_phong_addon")
    prefs = bpy.context.preferences.addons["source_phong_addon"].preferences
    bpy.ops.preferences.source_phong_find_steam_games(steam_root=steam)
    again = bpy.ops.preferences.source_phong_find_steam_games(steam_root=steam)  # no duplicates
    listed = [[f.title, f.path, f.enabled] for f in prefs.game_folders]
    prefs.game_folders[0].enabled = False
    searched = prefs.search_paths()
    prefs.add_game_folder(game)
    mat = bpy.data.materials.new("hands")
    obj = bpy.data.objects.new("o", bpy.data.meshes.new("m"))
    bpy.context.scene.collection.objects.link(obj)
    obj.data.materials.append(mat)
    res = bpy.ops.object.source_phong_shade_from_game(scope="SCENE")
    print("RESULT" + json.dumps([listed, searched, sorted(res), "Source Phong" in mat.node_tree.nodes]), flush=True)
    os._exit(0)  # bpy 4.2 segfaults in its exit teardown after registering classes
    """
)


def test_steam_games_listed_and_searched(tmp_path):
    steam, games = make_steam(tmp_path / "steam")
    game = make_game(tmp_path / "game")
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(tmp_path / "user"))
    run = subprocess.run([sys.executable, "-c", SCRIPT, str(steam), str(game)], capture_output=True, text=True,
                         env=env, cwd=REPO, timeout=300)
    line = [ln for ln in run.stdout.splitlines() if ln.startswith("RESULT")]
    assert line, run.stdout[-2000:] + run.stderr[-2000:]
    listed, searched, result, shaded = json.loads(line[-1][6:])
    assert listed == [["Half-Life 2", str(games["hl2"]), True], ["Team Fortress 2", str(games["tf"]), True]]
    assert searched == [str(games["tf"])]  # the disabled one is not searched
    assert result == ["FINISHED"] and shaded  # the added game folder (gameinfo.txt + VPK) was searched
