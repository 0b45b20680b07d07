"""GameFileSystem: search order, case-insensitivity, VPKs, gameinfo.txt SearchPaths, escapes."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from sourcepp import vpkpp

from source_phong_addon.core.errors import SourcePhongError
from source_phong_addon.core.filesystem import GameFileSystem, PathEscapeError, normalise_path


def write(path: Path, data: bytes) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)
    return path


def make_vpk(dir_file: Path, entries: dict[str, bytes]) -> Path:
    pack = vpkpp.VPK.create(str(dir_file))
    for name, data in entries.items():
        assert pack.add_entry_from_mem(name, data)
    assert pack.bake()
    return dir_file


GAMEINFO = """"GameInfo"
{
\tgame "Test Mod"
\tFileSystem
\t{
\t\tSteamAppId 243750
\t\tSearchPaths
\t\t{
\t\t\tgame+mod\t\t\tmymod/custom/*
\t\t\tgame+mod+mod_write\t|gameinfo_path|.
\t\t\tgamebin\t\t\t\t|gameinfo_path|bin
\t\t\tgame\t\t\t\t"|all_source_engine_paths|hl2\\hl2_textures.vpk"
\t\t\tgame\t\t\t\t|all_source_engine_paths|hl2
\t\t\tplatform\t\t\t|all_source_engine_paths|platform
\t\t}
\t}
}
"""


@pytest.fixture
def game(tmp_path: Path) -> Path:
    base = tmp_path / "base"
    mod = base / "mymod"
    write(mod / "gameinfo.txt", GAMEINFO.encode())
    write(mod / "materials" / "Models" / "Mod.vtf", b"mod")
    write(mod / "materials" / "models" / "shared.vtf", b"from mod")
    write(mod / "custom" / "b_second" / "materials" / "models" / "shared.vtf", b"from custom b")
    write(mod / "custom" / "a_first" / "materials" / "models" / "shared.vtf", b"from custom a")
    write(base / "hl2" / "materials" / "models" / "hl2only.vtf", b"hl2 loose")
    write(base / "hl2" / "materials" / "models" / "both.vtf", b"hl2 loose both")
    write(base / "platform" / "materials" / "models" / "platform.vtf", b"platform")
    write(base / "mymod" / "bin" / "materials" / "models" / "bin.vtf", b"bin")
    make_vpk(
        base / "hl2" / "hl2_textures_dir.vpk",
        {"materials/models/invpk.vtf": b"in vpk", "materials/models/both.vtf": b"vpk both"},
    )
    return mod


def test_normalise_and_escapes():
    assert normalise_path("Materials\\Models//./X.VTF") == "materials/models/x.vtf"
    for bad, why in [
        ("/etc/passwd", "absolute"),
        ("\\\\server\\share\\x.vtf", "absolute"),
        ("C:/Windows/x.vtf", "drive"),
        ("c:x.vtf", "drive"),
        ("materials/../../secret.vtf", ".."),
        ("materials\\..\\x.vtf", ".."),
        ("", "empty"),
    ]:
        with pytest.raises(PathEscapeError, match=why):
            normalise_path(bad)
    assert issubclass(PathEscapeError, ValueError)


def test_loose_case_insensitive_and_backslashes(tmp_path: Path):
    write(tmp_path / "Materials" / "MODELS" / "Player" / "Skin.VTF", b"skin")
    fs = GameFileSystem([tmp_path])
    assert fs.read("materials/models/player/skin.vtf") == b"skin"
    assert fs.read("MATERIALS\\Models\\PLAYER\\skin.vtf") == b"skin"
    assert fs.locate("materials/models/player/skin.vtf") == str(
        tmp_path / "Materials" / "MODELS" / "Player" / "Skin.VTF"
    )
    assert fs.read("materials/models/player/missing.vtf") is None
    assert fs.locate("materials/models/nothing/x.vtf") is None
    with pytest.raises(PathEscapeError):
        fs.read("materials/../../../etc/passwd")
    with pytest.raises(PathEscapeError):
        fs.locate("/etc/passwd")


def test_materials_folder_as_root_serves_only_materials(tmp_path: Path):
    write(tmp_path / "materials" / "a.vtf", b"a")
    write(tmp_path / "other.txt", b"secret")
    fs = GameFileSystem([tmp_path / "materials"])
    assert fs.read("materials/a.vtf") == b"a"
    assert fs.read("other.txt") is None
    assert fs.read("materials/other.txt") is None


def test_vpk_root(tmp_path: Path):
    vpk = make_vpk(tmp_path / "pak01_dir.vpk", {"materials/Models/X.vtf": b"vpk data" * 100})
    fs = GameFileSystem([vpk])
    assert fs.read("materials/models/x.vtf") == b"vpk data" * 100
    assert fs.read("MATERIALS\\MODELS\\X.VTF") == b"vpk data" * 100
    assert fs.locate("materials/models/x.vtf") == f"{vpk}:materials/models/x.vtf"
    assert fs.find("materials/models/x.vtf").archive
    assert fs.read("materials/models/y.vtf") is None
    # A VPK given by its non-_dir name also mounts the _dir archive.
    assert GameFileSystem([tmp_path / "pak01.vpk"]).read("materials/models/x.vtf") is not None


def test_gameinfo_search_paths(game: Path):
    fs = GameFileSystem(game=game)
    base = game.parent
    # custom/* first, in sorted order, then the mod (|gameinfo_path|.), then the hl2 VPK, then hl2.
    assert fs.read("materials/models/shared.vtf") == b"from custom a"
    assert fs.read("materials/models/mod.vtf") == b"mod"
    assert fs.read("materials/models/invpk.vtf") == b"in vpk"
    assert fs.read("materials/models/both.vtf") == b"vpk both"  # the VPK line is above the folder
    assert fs.read("materials/models/hl2only.vtf") == b"hl2 loose"
    # gamebin and platform are not game search paths.
    assert fs.read("materials/models/bin.vtf") is None
    assert fs.read("materials/models/platform.vtf") is None
    assert fs.locate("materials/models/invpk.vtf") == (
        f"{base / 'hl2' / 'hl2_textures_dir.vpk'}:materials/models/invpk.vtf"
    )
    # A gameinfo.txt given as a root, or a folder holding one, means the same.
    assert GameFileSystem([game / "gameinfo.txt"]).read("materials/models/invpk.vtf") == b"in vpk"
    assert GameFileSystem(game=game / "gameinfo.txt").read("materials/models/shared.vtf") == b"from custom a"


def test_pak01_in_search_folder_is_mounted(tmp_path: Path):
    folder = tmp_path / "mod"
    write(folder / "materials" / "x.vtf", b"loose")
    make_vpk(folder / "pak01_dir.vpk", {"materials/x.vtf": b"packed", "materials/y.vtf": b"y"})
    write(folder / "gameinfo.txt", b"GameInfo { FileSystem { SearchPaths { game |gameinfo_path|. } } }")
    fs = GameFileSystem(game=folder)
    assert fs.read("materials/y.vtf") == b"y"
    assert fs.read("materials/x.vtf") == b"packed"


def test_for_vmt_puts_the_vmt_tree_first(tmp_path: Path, game: Path):
    addon = tmp_path / "addon"
    vmt = write(addon / "Materials" / "models" / "thing.vmt", b'"VertexLitGeneric" {}')
    write(addon / "Materials" / "models" / "shared.vtf", b"from addon")
    fs = GameFileSystem.for_vmt(vmt, game=game)
    assert fs.read("materials/models/shared.vtf") == b"from addon"
    assert fs.read("materials/models/invpk.vtf") == b"in vpk"
    assert fs.search_paths[0] == str(addon.resolve())


def test_missing_root_is_an_error(tmp_path: Path):
    """A bad root is the user's input: a SourcePhongError naming it, and still the
    FileNotFoundError / ValueError it was for callers that catch those."""
    with pytest.raises(FileNotFoundError) as missing:
        GameFileSystem([tmp_path / "nope"])
    assert isinstance(missing.value, SourcePhongError) and missing.value.path == str(tmp_path / "nope")
    with pytest.raises(FileNotFoundError) as no_gameinfo:
        GameFileSystem(game=tmp_path)
    assert isinstance(no_gameinfo.value, SourcePhongError)
    readme = write(tmp_path / "readme.txt", b"not a root")
    with pytest.raises(SourcePhongError, match="a search root must be a folder") as not_a_root:
        GameFileSystem([readme])
    assert isinstance(not_a_root.value, ValueError) and not_a_root.value.path == str(readme)


def test_lookups_are_indexed(tmp_path: Path, monkeypatch):
    """10 000 lookups (hits and misses) over 2 000 files list each folder once: no per-lookup
    scans (counted, not timed)."""
    for i in range(2000):
        write(tmp_path / "materials" / "models" / f"d{i % 20}" / f"T{i}.vtf", b"x")
    fs = GameFileSystem([tmp_path])
    listed: list[str] = []
    real_listdir = os.listdir

    def counting_listdir(path):
        listed.append(os.fspath(path))
        return real_listdir(path)

    monkeypatch.setattr(os, "listdir", counting_listdir)
    hits = sum(fs.find(f"materials/models/d{i % 20}/t{i % 4000}.vtf") is not None for i in range(10000))
    assert hits == 6000  # t0..t1999 exist, looked up 3 times each over 10 000 tries
    # at most the root, materials, models and the 20 d-folders, each once
    assert 0 < len(listed) == len(set(listed)) <= 23, len(listed)


def test_corpus_vmt_textures_resolve(fixture_corpus: Path):
    vmt = fixture_corpus / "lasa01__plumber_core/plumber_fs/tests/test_filesystem/game/materials/de_test/grid.vmt"
    fs = GameFileSystem.for_vmt(vmt)
    assert fs.locate("materials/de_test/grid.vtf").endswith("grid.vtf")
    assert fs.read("materials/DE_TEST/Grid_Normal.vtf")[:4] == b"VTF\0"
