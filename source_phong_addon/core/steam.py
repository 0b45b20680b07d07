"""Installed Source games, found the way Steam lists them (no bpy).

Steam keeps its library folders in ``<steam>/steamapps/libraryfolders.vdf`` (KeyValues): the
current format is ``"libraryfolders" { "0" { "path" "..." ... } "1" { ... } }``, the older one
``"LibraryFolders" { "1" "D:\\\\SteamLibrary" ... }``. Games live in
``<library>/steamapps/common/<game>/``; a Source game or mod is a folder there holding a
``gameinfo.txt`` (``Team Fortress 2/tf``, ``Half-Life 2/hl2``), one level down.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

__all__ = ["SteamGame", "default_steam_roots", "find_source_games", "library_folders"]


@dataclass(frozen=True)
class SteamGame:
    name: str  # the gameinfo.txt "game" title, else the folder name
    folder: Path  # the game/mod folder holding gameinfo.txt (what GameFileSystem(game=...) takes)
    gameinfo: Path
    library: Path  # the Steam library it is installed in


def default_steam_roots() -> list[Path]:
    """Where Steam installs itself by default on this platform (existing folders only)."""
    home = Path.home()
    candidates: list[Path] = []
    if sys.platform.startswith("win"):
        candidates += _windows_registry_steam()
        for var in ("ProgramFiles(x86)", "ProgramFiles"):
            if os.environ.get(var):
                candidates.append(Path(os.environ[var]) / "Steam")
    elif sys.platform == "darwin":
        candidates.append(home / "Library" / "Application Support" / "Steam")
    else:
        candidates += [
            home / ".steam" / "steam",
            home / ".local" / "share" / "Steam",
            home / ".var" / "app" / "com.valvesoftware.Steam" / ".local" / "share" / "Steam",  # Flatpak
            home / "snap" / "steam" / "common" / ".local" / "share" / "Steam",  # Snap
        ]
    return _unique(p for p in candidates if p.is_dir())


def _windows_registry_steam() -> list[Path]:  # pragma: no cover - Windows only
    if sys.platform != "win32":  # mypy reads this check too: winreg exists only on Windows
        return []
    import winreg

    found = []
    for hive, key, value in ((winreg.HKEY_CURRENT_USER, r"Software\Valve\Steam", "SteamPath"),
                             (winreg.HKEY_LOCAL_MACHINE, r"SOFTWARE\WOW6432Node\Valve\Steam", "InstallPath")):
        try:
            with winreg.OpenKey(hive, key) as k:
                found.append(Path(winreg.QueryValueEx(k, value)[0]))
        except OSError:
            continue
    return found


def _unique(paths: Iterable[Path]) -> list[Path]:
    seen: set[str] = set()
    out = []
    for p in paths:
        try:
            key = str(p.resolve())
        except OSError:
            key = str(p)
        if key not in seen:
            seen.add(key)
            out.append(p)
    return out


def library_folders(steam_root: Path) -> list[Path]:
    """The Steam library folders ``steam_root``'s ``libraryfolders.vdf`` lists (the root first:
    it is always a library), existing folders only. A missing or unreadable file gives the root."""
    from srctools.keyvalues import Keyvalues

    libraries = [steam_root]
    vdf = steam_root / "steamapps" / "libraryfolders.vdf"
    try:
        with open(vdf, encoding="utf-8", errors="replace") as f:
            root = Keyvalues.parse(f, str(vdf))  # escapes on: the file writes "D:\\SteamLibrary"
    except Exception:  # unreadable, or a srctools parse error: the root alone
        return [steam_root] if steam_root.is_dir() else []
    for block in root:
        if block.real_name.lower() != "libraryfolders" or not block.has_children():
            continue
        for entry in block:
            if entry.has_children():  # current format: "0" { "path" "..." }
                path = entry.find_key("path", or_blank=True).value
            elif entry.real_name.isdigit():  # older format: "1" "D:\\SteamLibrary"
                path = entry.value
            else:
                continue
            if path:
                libraries.append(Path(path))
    return _unique(p for p in libraries if p.is_dir())


def _game_title(gameinfo: Path) -> str | None:
    from srctools.keyvalues import Keyvalues

    try:
        with open(gameinfo, encoding="utf-8", errors="replace") as f:
            root = Keyvalues.parse(f, str(gameinfo), allow_escapes=False)
        title = root.find_key("GameInfo", or_blank=True).find_key("game", or_blank=True).value
    except Exception:  # a broken gameinfo.txt still names a folder
        return None
    return title.strip() or None


def find_source_games(steam_roots: Sequence[Path] | None = None) -> list[SteamGame]:
    """Every folder with a ``gameinfo.txt`` one level below ``steamapps/common/<game>/`` in every
    Steam library, sorted by title then folder. ``steam_roots`` default to Steam's default
    locations (``default_steam_roots``)."""
    roots = default_steam_roots() if steam_roots is None else list(steam_roots)
    games: list[SteamGame] = []
    seen: set[str] = set()
    for steam in roots:
        for library in library_folders(Path(steam)):
            common = library / "steamapps" / "common"
            try:
                installed = sorted(os.scandir(common), key=lambda e: e.name)
            except OSError:
                continue
            for game_dir in installed:
                if not game_dir.is_dir():
                    continue
                try:
                    subs = sorted(os.scandir(game_dir.path), key=lambda e: e.name)
                except OSError:
                    continue
                for sub in subs:
                    if not sub.is_dir():
                        continue
                    info = _gameinfo_in(Path(sub.path))
                    if info is None or str(info) in seen:
                        continue
                    seen.add(str(info))
                    title = _game_title(info) or f"{game_dir.name}/{sub.name}"
                    games.append(SteamGame(title, Path(sub.path), info, library))
    return sorted(games, key=lambda g: (g.name.lower(), str(g.folder)))


def _gameinfo_in(folder: Path) -> Path | None:
    try:
        names = os.listdir(folder)
    except OSError:
        return None
    for name in names:
        if name.lower() == "gameinfo.txt" and (folder / name).is_file():
            return folder / name
    return None
