"""Steam library discovery: libraryfolders.vdf (current and older format) -> Source game folders."""

from __future__ import annotations

from pathlib import Path

from source_phong_addon.core.steam import find_source_games, library_folders


def _game(library: Path, folder: str, mod: str, title: str) -> Path:
    d = library / "steamapps" / "common" / folder / mod
    d.mkdir(parents=True)
    (d / "gameinfo.txt").write_text('"GameInfo"\n{\n\tgame\t"' + title + '"\n}\n')
    return d


def make_steam(tmp: Path, old_format: bool = False) -> tuple[Path, dict[str, Path]]:
    steam = tmp / "Steam"
    lib2 = tmp / "Library Two"
    (steam / "steamapps").mkdir(parents=True)
    lib2.mkdir()
    if old_format:
        vdf = ('"LibraryFolders"\n{\n\t"TimeNextStatsReport"\t"1"\n\t"1"\t"'
               + str(lib2).replace("\\", "\\\\") + '"\n}\n')
    else:
        vdf = ('"libraryfolders"\n{\n\t"0"\n\t{\n\t\t"path"\t\t"' + str(steam).replace("\\", "\\\\") + '"\n\t\t"apps"\n'
               '\t\t{\n\t\t\t"440"\t"1"\n\t\t}\n\t}\n\t"1"\n\t{\n\t\t"path"\t\t"'
               + str(lib2).replace("\\", "\\\\") + '"\n\t}\n\t"2"\n\t{\n\t\t"path"\t"'
               + str(tmp / "gone") + '"\n\t}\n}\n')
    (steam / "steamapps" / "libraryfolders.vdf").write_text(vdf)
    games = {
        "tf": _game(steam, "Team Fortress 2", "tf", "Team Fortress 2"),
        "hl2": _game(lib2, "Half-Life 2", "hl2", "Half-Life 2"),
    }
    (lib2 / "steamapps" / "common" / "Half-Life 2" / "bin").mkdir()  # no gameinfo.txt: not a game
    (steam / "steamapps" / "common" / "Some Other Game" / "data").mkdir(parents=True)
    return steam, games


def test_libraries_and_games_current_format(tmp_path):
    steam, games = make_steam(tmp_path)
    assert library_folders(steam) == [steam, tmp_path / "Library Two"]  # the missing one left out
    found = find_source_games([steam])
    assert [(g.name, g.folder, g.gameinfo.name) for g in found] == [
        ("Half-Life 2", games["hl2"], "gameinfo.txt"), ("Team Fortress 2", games["tf"], "gameinfo.txt")]
    assert found[0].library == tmp_path / "Library Two"


def test_older_format_and_no_vdf(tmp_path):
    steam, games = make_steam(tmp_path, old_format=True)
    assert [g.folder for g in find_source_games([steam])] == [games["hl2"], games["tf"]]
    (steam / "steamapps" / "libraryfolders.vdf").unlink()
    assert [g.folder for g in find_source_games([steam])] == [games["tf"]]  # the root is a library
    assert find_source_games([tmp_path / "no steam here"]) == []
