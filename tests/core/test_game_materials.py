"""Finding a slot's VMT in a game: engine path, $cdmaterials, search by basename; VPK VMTs loaded."""

from __future__ import annotations

from pathlib import Path

import pytest
from sourcepp import vpkpp

from source_phong_addon.core.filesystem import GameFileSystem
from source_phong_addon.core.game_materials import (
    AMBIGUOUS,
    FOUND,
    NOT_FOUND,
    MaterialFinder,
    engine_vmt_path,
    load_located,
    slot_base_name,
)

REPO = Path(__file__).resolve().parents[2]
SAMPLE_DIR = REPO / "sample_vmts" / "materials" / "models" / "sample"

GAMEINFO = """"GameInfo"
{
\tgame "Test Mod"
\tFileSystem
\t{
\t\tSearchPaths
\t\t{
\t\t\tgame+mod\t\t\tmymod/custom/*
\t\t\tgame+mod+mod_write\t|gameinfo_path|.
\t\t\tgame\t\t\t\t"|all_source_engine_paths|hl2\\hl2_misc.vpk"
\t\t}
\t}
}
"""


def _write(path: Path, data: bytes) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)
    return path


def make_game(tmp: Path) -> Path:
    """A mod folder whose gameinfo.txt mounts custom/*, itself and an hl2 VPK. The VPK holds
    ``models/vpk/hands.vmt`` (the envmap sample) and every sample texture; loose VMTs: the rim
    light sample as ``models/loose/body`` and in ``custom`` as ``models/custom/skin``; two
    different ``dup.vmt`` (ambiguous by basename)."""
    base = tmp / "base"
    mod = base / "mymod"
    _write(mod / "gameinfo.txt", GAMEINFO.encode())
    entries = {f"materials/models/sample/{p.name}": p.read_bytes() for p in SAMPLE_DIR.glob("*.vtf")}
    entries["materials/models/vpk/hands.vmt"] = (SAMPLE_DIR / "envmap.vmt").read_bytes()
    (base / "hl2").mkdir(parents=True)
    pack = vpkpp.VPK.create(str(base / "hl2" / "hl2_misc_dir.vpk"))
    for name, data in entries.items():
        assert pack.add_entry_from_mem(name, data)
    assert pack.bake()
    rim = (SAMPLE_DIR / "rimlight.vmt").read_bytes()
    _write(mod / "materials" / "models" / "loose" / "Body.vmt", rim)
    _write(mod / "custom" / "mypack" / "materials" / "models" / "custom" / "skin.vmt", rim)
    _write(mod / "materials" / "models" / "a" / "dup.vmt", rim)
    _write(mod / "materials" / "models" / "b" / "dup.vmt", rim)
    return mod


@pytest.fixture
def finder(tmp_path) -> MaterialFinder:
    return MaterialFinder(GameFileSystem(game=make_game(tmp_path)))


def test_engine_paths_normalise():
    assert engine_vmt_path("models/X") == "materials/models/x.vmt"
    assert engine_vmt_path("Materials\\Models\\X.VMT") == "materials/models/x.vmt"
    assert slot_base_name("hands.001") == "hands" and slot_base_name("hands") == "hands"


def test_found_by_engine_path_in_a_vpk_and_loose(finder):
    hit = finder.find("models/vpk/hands")
    assert (hit.status, hit.path, hit.via) == (FOUND, "materials/models/vpk/hands.vmt", "engine path")
    assert hit.located.archive and hit.located.file.endswith("hl2_misc_dir.vpk")
    loose = finder.find("materials/models/loose/body.vmt")
    assert loose.status == FOUND and not loose.located.archive


def test_found_by_basename_via_cdmaterials_then_search(finder):
    assert finder.find("skin", cdmaterials=["models/nothere/", "models/custom"]).via == "$cdmaterials"
    hit = finder.find("hands.001")  # a Blender duplicate name, found by searching the VPK too
    assert (hit.status, hit.path, hit.via) == (FOUND, "materials/models/vpk/hands.vmt", "search")
    skin = finder.find("skin")  # custom/* folders are searched
    assert skin.status == FOUND and "custom" in skin.located.file


def test_ambiguous_and_not_found(finder):
    dup = finder.find("dup")
    assert dup.status == AMBIGUOUS
    assert dup.candidates == ("materials/models/a/dup.vmt", "materials/models/b/dup.vmt")
    assert finder.find("dup", cdmaterials=["models/b"]).path == "materials/models/b/dup.vmt"
    assert finder.find("nothing").status == NOT_FOUND
    assert finder.find("models/vpk/nothing").status == NOT_FOUND
    assert finder.find("../../etc/passwd").status == NOT_FOUND  # an escape is never looked up


def test_a_vmt_inside_a_vpk_loads_with_its_textures(finder):
    material, textures, warnings, key = load_located(finder.fs, finder.find("models/vpk/hands"))
    assert key.endswith("hl2_misc_dir.vpk:materials/models/vpk/hands.vmt")
    assert material.envmap is not None and material.phong
    assert {"base", "bump", "envmap"} <= set(textures)
    assert not any(t.stand_in for t in textures.values()), warnings


def test_engine_files_list_loose_folders_vpks_and_a_materials_root(tmp_path):
    from source_phong_addon.core.filesystem import engine_files

    game = make_game(tmp_path)
    listed = engine_files(GameFileSystem(game=game))
    assert listed == sorted(set(listed))
    assert {"materials/models/vpk/hands.vmt", "materials/models/loose/body.vmt",
            "materials/models/custom/skin.vmt", "materials/models/a/dup.vmt"} <= set(listed)
    assert not [p for p in listed if not p.endswith(".vmt")]
    root = GameFileSystem([game / "materials"])  # a materials folder given as the root itself
    assert "materials/models/loose/body.vmt" in engine_files(root)
    assert MaterialFinder(root).find("body").path == "materials/models/loose/body.vmt"
