"""The engine's file system, as far as materials need it: search paths over loose folders and VPKs.

Paths are *engine-relative* ("materials/models/x.vtf"), matched case-insensitively (the engine
runs on Windows; VPK entries are stored lower case) and with backslashes accepted. A path that
would leave the search roots (absolute, a drive letter, a ``..`` component) raises
``PathEscapeError``: nothing in a VMT may make us read outside the roots we were given.

Search order (first hit wins, as the engine's ``CBaseFileSystem::FindFile``):

1. for ``GameFileSystem.for_vmt``: the folder above the nearest ``materials/`` of the VMT;
2. ``roots`` in the order given (a game/mod folder with ``materials/``, the ``materials`` folder
   itself, a ``*_dir.vpk`` file, or a ``gameinfo.txt`` / folder holding one, which is expanded);
3. the search paths of ``game`` (its ``gameinfo.txt`` ``FileSystem/SearchPaths`` entries whose
   key contains ``game``), with ``|gameinfo_path|``, ``|all_source_engine_paths|``, ``*.vpk``
   (mounted as ``*_dir.vpk``) and trailing wildcards (``custom/*``).

Lookups are fast: every folder's listing is read once, lower-cased, and kept (shared between
file systems of the same process and re-read when the folder's mtime changes); a VPK's
directory is read once when first needed, and shared the same way. Call ``refresh()`` on a
long-lived file system after files change on disk.
"""

from __future__ import annotations

import os
import re
import struct
import threading
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .errors import MissingFileError, SourcePhongError

__all__ = ["GameFileSystem", "Located", "PathEscapeError", "normalise_path"]

_DRIVE = re.compile(r"^[A-Za-z]:")


class PathEscapeError(SourcePhongError):
    """A path that would leave the search roots (absolute, drive letter, ``..``)."""

    def __init__(self, path: str, reason: str) -> None:
        super().__init__(f"refused path {path!r}: {reason}")
        self.path = path
        self.reason = reason


def normalise_path(path: str) -> str:
    """Lower-case, '/'-separated, no empty or '.' components; refuses escapes.

    >>> normalise_path("Materials\\\\Models//X.VTF")
    'materials/models/x.vtf'
    """
    raw = path
    path = path.replace("\\", "/").strip()
    if not path:
        raise PathEscapeError(raw, "empty path")
    if _DRIVE.match(path):
        raise PathEscapeError(raw, "drive letters are not allowed")
    if path.startswith("/"):
        raise PathEscapeError(raw, "absolute paths are not allowed")
    if "\x00" in path:
        raise PathEscapeError(raw, "NUL byte in path")
    parts = []
    for part in path.split("/"):
        if part in ("", "."):
            continue
        if part == "..":
            raise PathEscapeError(raw, "'..' components are not allowed")
        if ":" in part:  # alternate data streams, URLs, stray drive letters
            raise PathEscapeError(raw, "':' is not allowed in a path component")
        parts.append(part)
    if not parts:
        raise PathEscapeError(raw, "empty path")
    return "/".join(parts).lower()


@dataclass(frozen=True)
class Located:
    """Where a path was found: ``location`` is human-readable ("x/pak01_dir.vpk:materials/a.vtf")."""

    path: str  # the normalised engine path
    location: str
    file: str  # the file on disk holding the data (the loose file, or the _dir.vpk)
    mtime: float  # of ``file``; with ``location`` a cache key for decoded data
    archive: bool = False


class _Mount:
    label: str
    prefix: str = ""  # a loose folder restricted to a subtree ("materials/"); "" for the rest
    problems: list[str] = []  # read-only default; mounts that can fail own a list

    def find(self, path: str) -> Located | None:  # pragma: no cover - interface
        raise NotImplementedError

    def read(self, path: str) -> bytes | None:  # pragma: no cover - interface
        raise NotImplementedError

    def refresh(self) -> None:
        pass


# Folder listings shared by every GameFileSystem of the process (a batch makes one per VMT),
# keyed by path and checked against the folder's mtime once per file system instance.
_LISTINGS: dict[str, tuple[int, dict[str, str]]] = {}
_LISTINGS_LOCK = threading.Lock()


def _shared_listing(real_dir: str) -> dict[str, str] | None:
    try:
        mtime = os.stat(real_dir).st_mtime_ns
    except OSError:
        return None
    with _LISTINGS_LOCK:
        hit = _LISTINGS.get(real_dir)
    if hit is not None and hit[0] == mtime:
        return hit[1]
    try:
        names = sorted(os.listdir(real_dir))  # sorted: the same winner among case twins
    except OSError:  # not a folder, or unreadable
        return None
    listing: dict[str, str] = {}
    for name in names:
        listing.setdefault(name.lower(), name)
    with _LISTINGS_LOCK:
        _LISTINGS[real_dir] = (mtime, listing)
    return listing


class _LooseFolder(_Mount):
    """A folder on disk. ``prefix`` restricts it to a subtree: the ``materials`` folder given as a
    root serves only "materials/..." paths, from itself."""

    def __init__(self, base: Path, prefix: str = "") -> None:
        self.base = base
        self.prefix = prefix
        self.label = str(base)
        self._listings: dict[str, dict[str, str] | None] = {}

    def refresh(self) -> None:
        self._listings.clear()

    def _listing(self, real_dir: str) -> dict[str, str] | None:
        try:
            return self._listings[real_dir]
        except KeyError:
            pass
        listing = _shared_listing(real_dir)
        self._listings[real_dir] = listing
        return listing

    def _real(self, path: str) -> str | None:
        if self.prefix:
            if not path.startswith(self.prefix):
                return None
            path = path[len(self.prefix) :]
        real = str(self.base)
        for part in path.split("/"):
            listing = self._listing(real)
            if listing is None:
                return None
            name = listing.get(part)
            if name is None:
                return None
            real = os.path.join(real, name)
        return real

    def find(self, path: str) -> Located | None:
        real = self._real(path)
        if real is None:
            return None
        try:
            st = os.stat(real)
        except OSError:
            return None
        if not os.path.isfile(real):
            return None
        return Located(path, real, real, st.st_mtime)

    def read(self, path: str) -> bytes | None:
        real = self._real(path)
        if real is None or not os.path.isfile(real):
            return None
        try:
            with open(real, "rb") as f:
                return f.read()
        except OSError:
            return None


# sourcepp's vpkpp.VPK (srctools.vpk.VPK where sourcepp has no wheel): neither has usable stubs
_PACKS: dict[tuple[str, float], Any] = {}  # opened VPK directories, shared like the listings
_BROKEN: dict[tuple[str, float], str] = {}  # directories that failed to open: why (not retried)
_VPK_SIGNATURE = 0x55AA1234
_VPK_IN_DIR = 0x7FFF  # archive index of entries stored in the _dir file itself
_MAX_PROBLEMS = 20  # problems kept per archive or gameinfo.txt


class _Vpk(_Mount):
    """A ``*_dir.vpk`` archive, read through sourcepp's vpkpp (srctools.vpk where it is missing)."""

    def __init__(self, dir_file: Path) -> None:
        self.file = dir_file
        self.label = str(dir_file)
        self._pack: Any = None  # vpkpp.VPK or srctools VPK, as in _PACKS
        self._entries: dict[str, str] | None = None  # srctools fallback: lower -> stored name
        self._failed = False
        self._mtime = 0.0
        self.problems: list[str] = []
        self._sizes: dict[int, int] = {}  # archive index -> bytes on disk
        self._tree_size = 0
        self._check_header()

    def _problem(self, text: str) -> None:
        if len(self.problems) < _MAX_PROBLEMS:
            self.problems.append(f"{self.file}: {text}")

    def _check_header(self) -> None:
        """The directory header against the file's size, read before any archive library sees it
        (VPK 1: signature, version, tree size; VPK 2 adds four section sizes)."""
        try:
            size = os.path.getsize(self.file)
            with open(self.file, "rb") as f:
                head = f.read(28)
        except OSError as exc:
            self._failed = True
            self._problem(f"VPK cannot be read ({exc.strerror or exc}); not searched")
            return
        if len(head) < 12 or struct.unpack_from("<I", head)[0] != _VPK_SIGNATURE:
            self._failed = True
            self._problem("not a VPK directory (bad signature); not searched")
            return
        version, tree = struct.unpack_from("<II", head, 4)
        header = {1: 12, 2: 28}.get(version)
        if header is None or len(head) < header:
            self._failed = True
            self._problem(f"VPK version {version} is not supported (1 or 2); not searched")
            return
        self._tree_size = tree
        claimed = header + tree + (sum(struct.unpack_from("<4I", head, 12)) if version == 2 else 0)
        if claimed > size:
            self._failed = True
            self._problem(f"corrupt VPK: its header claims {claimed} bytes, the file has {size}; not searched")

    def _archive_size(self, index: int) -> int:
        """Bytes of the archive holding an entry: the _dir file itself (0x7fff) or ``x_NNN.vpk``."""
        if index not in self._sizes:
            if index == _VPK_IN_DIR:
                target = self.file
            else:
                stem = self.file.stem[: -len("_dir")] if self.file.stem.lower().endswith("_dir") else self.file.stem
                target = self.file.with_name(f"{stem}_{index:03d}{self.file.suffix}")
            try:
                self._sizes[index] = os.path.getsize(target)
            except OSError:
                self._sizes[index] = 0
        return self._sizes[index]

    def refresh(self) -> None:
        self._pack = None
        self._entries = None
        self._failed = False
        self._sizes.clear()
        self.problems.clear()
        self._check_header()

    def _open(self) -> Any:
        if self._pack is not None or self._failed:
            return self._pack
        try:
            self._mtime = os.stat(self.file).st_mtime
        except OSError:
            self._failed = True
            return None
        try:
            from sourcepp import vpkpp
        except ImportError:
            vpkpp = None
        if vpkpp is not None:
            key = (str(self.file), self._mtime)
            with _LISTINGS_LOCK:
                pack = _PACKS.get(key)
                broken = _BROKEN.get(key)
            if broken is not None:
                self._problem(broken)
                self._failed = True
                return None
            if pack is None:
                why = "corrupt VPK (its directory cannot be read); not searched"
                try:
                    pack = vpkpp.VPK.open(str(self.file))
                except Exception as exc:  # broad on purpose: sourcepp's C++ errors arrive as any type
                    pack = None
                    why = f"corrupt VPK ({exc}); not searched"
                if pack is None:
                    self._problem(why)
                    with _LISTINGS_LOCK:
                        _BROKEN[key] = why
                    self._failed = True
                    return None
                with _LISTINGS_LOCK:
                    _PACKS[key] = pack
            if not pack.get_entry_count() and self._tree_size > 0:
                self._problem("corrupt VPK: its directory lists no files; nothing found in it")
            self._pack = pack
            return pack
        try:  # pragma: no cover - only where sourcepp has no wheel
            from srctools.vpk import VPK

            pack = VPK(str(self.file))
            self._entries = {name.lower(): name for name in pack.filenames()}
            self._pack = pack
        except Exception as exc:  # broad on purpose: srctools' pure-Python reader raises whatever
            # parsing a corrupt directory hits; a broken archive is just not a search path
            self._failed = True
            self._problem(f"corrupt VPK ({exc}); not searched")
        return self._pack

    def _has(self, pack, path: str) -> bool:
        if self._entries is not None:  # pragma: no cover - srctools fallback
            return path in self._entries
        return pack.has_entry(path)  # vpkpp: case-insensitive, entries stored lower case

    def find(self, path: str) -> Located | None:
        pack = self._open()
        if pack is None or not self._has(pack, path):
            return None
        return Located(path, f"{self.file}:{path}", str(self.file), self._mtime, archive=True)

    def read(self, path: str) -> bytes | None:
        pack = self._open()
        if pack is None:
            return None
        if self._entries is not None:  # pragma: no cover - srctools fallback
            name = self._entries.get(path)
            if name is None:
                return None
            info = pack[name]
            if not self._fits(path, len(info.start_data) + info.arch_len, info.arch_index):
                return None
            return info.read()
        entry = pack.find_entry(path)
        if entry is None or not self._fits(path, entry.length, entry.archive_index):
            return None
        return pack.read_entry(path)

    def _fits(self, path: str, length: int, index: int) -> bool:
        """An entry's length against the bytes that can hold it (the directory, for preload
        data, and its archive), so that a 2 KB file cannot make the reader allocate gigabytes."""
        room = self._archive_size(_VPK_IN_DIR) + (self._archive_size(index) if index != _VPK_IN_DIR else 0)
        if length > room:
            self._problem(f"entry {path!r} claims {length} bytes, more than its archive holds ({room}); skipped")
            return False
        return True


def _dir_vpk(path: Path) -> Path:
    """``x.vpk`` in a search path means the archive ``x_dir.vpk`` (spec: VPK naming)."""
    if path.stem.lower().endswith("_dir"):
        return path
    return path.with_name(path.stem + "_dir" + path.suffix)


def _ci_path(base: Path, rel: str) -> Path:
    """``base/rel`` with each component matched case-insensitively where it exists on disk."""
    cur = base
    for part in rel.replace("\\", "/").split("/"):
        if part in ("", "."):
            continue
        if part == "..":
            cur = cur.parent
            continue
        cand = cur / part
        if not cand.exists() and cur.is_dir():
            low = part.lower()
            for name in sorted(os.listdir(cur)):
                if name.lower() == low:
                    cand = cur / name
                    break
        cur = cand
    return cur


def _read_gameinfo(gameinfo: Path, problems: list[str]) -> list[tuple[str, str]]:
    """The (key, value) SearchPaths entries of a gameinfo.txt, in file order.

    Read with the engine's KeyValues reader (``core.keyvalues``: no escapes, backslashes in paths
    literal). A file that cannot be read, is not text, or has no ``GameInfo`` block adds a
    problem and no search paths; syntax problems the reader survives add one problem.
    """
    from .keyvalues import VMTSyntaxError, decode, parse

    try:
        doc = parse(decode(gameinfo.read_bytes()), str(gameinfo))
    except OSError as exc:
        problems.append(f"{gameinfo}: cannot be read ({exc.strerror or exc}); no search paths from it")
        return []
    except VMTSyntaxError as exc:
        problems.append(f"{exc}; no search paths from this gameinfo.txt")
        return []
    if doc.diagnostics:
        problems.append(
            f"{gameinfo}: {len(doc.diagnostics)} syntax problem(s), the first: {doc.diagnostics[0].location()}"
            f"{doc.diagnostics[0].message}; search paths read as far as they go"
        )
    info = next((r for r in doc.roots if r.name == "gameinfo"), None)
    if info is None:
        problems.append(f"{gameinfo}: no 'GameInfo' block; no search paths from it")
        return []
    entries: list[tuple[str, str]] = []
    for fsys in info.children:
        if fsys.name != "filesystem":
            continue
        for block in fsys.children:
            if block.name != "searchpaths" or not block.is_block:
                continue
            entries.extend((kv.key, kv.text) for kv in block.children if kv.text is not None)
        break  # find_key: the first FileSystem block
    return entries


def _game_mounts(game_dir: Path, problems: list[str]) -> list[_Mount]:
    """Expand a game folder's gameinfo.txt SearchPaths into mounts (engine order)."""
    gameinfo = _ci_path(game_dir, "gameinfo.txt")
    if not gameinfo.is_file():
        raise MissingFileError("no gameinfo.txt", str(game_dir))
    base = game_dir.parent  # the engine's base dir (where hl2.exe lives)
    mounts: list[_Mount] = []
    for key, value in _read_gameinfo(gameinfo, problems):
        ids = {p.strip().lower() for p in key.split("+")}
        if "game" not in ids:  # platform, gamebin, mod-only ids are not material paths
            continue
        value = value.strip()
        low = value.lower()
        if low.startswith("|gameinfo_path|"):
            target = _ci_path(game_dir, value[len("|gameinfo_path|") :])
        elif low.startswith("|all_source_engine_paths|"):
            target = _ci_path(base, value[len("|all_source_engine_paths|") :])
        else:
            target = _ci_path(base, value)
        if target.name.endswith("*"):
            stem = target.name[:-1].lower()
            try:
                names = sorted(os.listdir(target.parent))
            except OSError:
                continue
            for name in names:
                sub = target.parent / name
                if not name.lower().startswith(stem):
                    continue
                if sub.is_dir():
                    mounts.extend(_folder_mounts(sub))
                elif name.lower().endswith("_dir.vpk"):
                    mounts.append(_Vpk(sub))
            continue
        if target.suffix.lower() == ".vpk":
            vpk = _dir_vpk(target)
            if vpk.is_file():
                mounts.append(_Vpk(vpk))
            continue
        if target.is_dir():
            mounts.extend(_folder_mounts(target))
    return mounts


def _folder_mounts(folder: Path) -> list[_Mount]:
    """A search-path folder; the engine also mounts a ``pak01_dir.vpk`` inside it, first."""
    mounts: list[_Mount] = []
    pak = _ci_path(folder, "pak01_dir.vpk")
    if pak.is_file():
        mounts.append(_Vpk(pak))
    mounts.append(_LooseFolder(folder))
    return mounts


def _root_vpk(file: Path) -> _Vpk:
    """A VPK named as a root is opened now (once per process: shared), so a broken one is named
    in ``warnings`` before anything is looked up in it."""
    vpk = _Vpk(file)
    vpk._open()
    return vpk


def _root_mounts(root: Path, problems: list[str]) -> list[_Mount]:
    """One ``roots`` entry: materials folder, game/mod folder, VPK, or gameinfo.txt."""
    if root.suffix.lower() == ".vpk" and not root.is_file() and _dir_vpk(root).is_file():
        return [_root_vpk(_dir_vpk(root))]  # "pak01.vpk" names the archive "pak01_dir.vpk"
    if root.is_file():
        name = root.name.lower()
        if name == "gameinfo.txt":
            return _game_mounts(root.parent, problems)
        if name.endswith(".vpk"):
            return [_root_vpk(_dir_vpk(root))]
        raise SourcePhongError("a search root must be a folder, a *_dir.vpk or a gameinfo.txt", str(root))
    if not root.is_dir():
        raise MissingFileError("search root does not exist", str(root))
    listing = {n.lower() for n in os.listdir(root)}
    if root.name.lower() == "materials" and "materials" not in listing:
        return [_LooseFolder(root, prefix="materials/")]
    if "gameinfo.txt" in listing and "materials" not in listing:
        return _game_mounts(root, problems)
    return [_LooseFolder(root)]


class GameFileSystem:
    """Ordered search paths over loose folders and VPKs, with case-insensitive lookups."""

    def __init__(self, roots: Sequence[str | Path] = (), game: str | Path | None = None) -> None:
        self.mounts: list[_Mount] = []
        self._problems: list[str] = []  # gameinfo.txt problems found while mounting
        for root in roots:
            self._add(_root_mounts(Path(root), self._problems))
        if game is not None:
            game = Path(game)
            if game.is_file():
                game = game.parent
            self._add(_game_mounts(game, self._problems))

    def _add(self, mounts: list[_Mount]) -> None:
        seen = {(type(m), m.label, m.prefix) for m in self.mounts}
        for m in mounts:
            key = (type(m), m.label, m.prefix)
            if key not in seen:
                seen.add(key)
                self.mounts.append(m)

    @classmethod
    def for_vmt(
        cls, vmt_path: str | Path, roots: Sequence[str | Path] = (), game: str | Path | None = None
    ) -> GameFileSystem:
        """Search the folder above the VMT's nearest ``materials/`` first, then ``roots``, ``game``."""
        fs = cls((), None)
        vmt = Path(vmt_path).resolve()
        for parent in vmt.parents:
            if parent.name.lower() == "materials":
                fs._add([_LooseFolder(parent.parent)])
                break
        rest = cls(roots, game)
        fs._add(rest.mounts)
        fs._problems.extend(rest._problems)
        return fs

    @property
    def warnings(self) -> list[str]:
        """Search paths that could not be used, each once: a broken or binary gameinfo.txt, a
        corrupt VPK (found when it is mounted or first opened), an entry larger than its archive."""
        out = list(self._problems)
        for m in self.mounts:
            out.extend(p for p in m.problems if p not in out)
        return out

    @property
    def search_paths(self) -> list[str]:
        """Human-readable search paths, in order."""
        return [m.label + (f" ({m.prefix}*)" if m.prefix else "") for m in self.mounts]

    def refresh(self) -> None:
        """Forget cached folder listings (after files changed on disk)."""
        for m in self.mounts:
            m.refresh()

    def _candidates(self, path: str) -> Iterator[tuple[_Mount, Located]]:
        norm = normalise_path(path)
        for m in self.mounts:
            hit = m.find(norm)
            if hit is not None:
                yield m, hit

    def find(self, path: str) -> Located | None:
        """Where ``path`` is found first, or None; raises ``PathEscapeError`` for escapes."""
        for _m, hit in self._candidates(path):
            return hit
        return None

    def locate(self, path: str) -> str | None:
        """A human-readable location: the file path, or "archive_dir.vpk:entry"."""
        hit = self.find(path)
        return None if hit is None else hit.location

    def exists(self, path: str) -> bool:
        return self.find(path) is not None

    def read(self, path: str) -> bytes | None:
        """The bytes of the first match, or None if absent; raises ``PathEscapeError``."""
        for m, _hit in self._candidates(path):
            data = m.read(normalise_path(path))
            if data is not None:
                return data
        return None


# --- Input files: what the user asks us to import (operator, drag and drop, CLI) -------------

VMT_SUFFIX = ".vmt"
_SNIFF_BYTES = 1 << 16
# A VMT opens with its shader name (quoted or bare) and the '{' of its body, after optional
# whitespace and // comments (spec: VMT syntax is KeyValues).
_VMT_START = re.compile(r'\A(?:\s|//[^\n]*\n)*(?:"[^"\n]*"|[^\s{}"]+)(?:\s|//[^\n]*\n)*\{')
_CONTROL = re.compile(r"[\x00-\x08\x0e-\x1f\x7f]")


def check_vmt_file(path: str | Path) -> Path:
    """``path`` as a VMT worth importing, or ``SourcePhongError`` saying why not: missing, not a
    ``.vmt``, empty, binary data, or text that does not open as a material (``Shader {``). The
    engine reads anything best-effort; an import must not turn a readme or a VTF into a material."""
    from .keyvalues import decode

    path = Path(path)
    shown = str(path)
    if not path.exists():
        raise SourcePhongError("no such file", shown)
    if not path.is_file():
        raise SourcePhongError("not a file", shown)
    if path.suffix.lower() != VMT_SUFFIX:
        raise SourcePhongError(f"not a .vmt file (a Valve material); {path.suffix or 'no extension'} is "
                               "not imported", shown)
    try:
        with open(path, "rb") as f:
            head = f.read(_SNIFF_BYTES)
    except OSError as exc:
        raise SourcePhongError(f"cannot be read: {exc.strerror or exc}", shown) from None
    if not head.strip():
        raise SourcePhongError("empty file, not a material", shown)
    utf16 = head[:2] == b"\xff\xfe"
    if not utf16 and b"\x00" in head.rstrip(b"\x00"):
        raise SourcePhongError("binary data, not a VMT (a text file)", shown)
    text = decode(head)
    if _CONTROL.search(text):
        raise SourcePhongError("binary data, not a VMT (a text file)", shown)
    if not _VMT_START.match(text):
        raise SourcePhongError("does not start like a material (a shader name, then '{')", shown, 1)
    return path


def vmt_files(paths: Sequence[str | Path]) -> list[Path]:
    """The VMTs named by ``paths``: files (each checked by ``check_vmt_file``) and folders (every
    ``.vmt`` below, sorted). A missing path, an empty path or a folder without VMTs raises
    ``SourcePhongError``: nothing else is ever imported in their place."""
    found: list[Path] = []
    for raw in paths:
        if not str(raw).strip():
            raise SourcePhongError("empty path: no file or folder given")
        p = Path(raw)
        if p.is_dir():
            inside = sorted(q for q in p.rglob("*") if q.suffix.lower() == VMT_SUFFIX and q.is_file())
            if not inside:
                raise SourcePhongError("folder holds no .vmt files", str(p))
            found += inside
        elif p.exists():
            found.append(check_vmt_file(p))
        else:
            raise SourcePhongError("no such file or folder", str(p))
    return found


# --- Listing what the search paths hold (finding a material by its basename) ----------------


def engine_files(fs: GameFileSystem, top: str = "materials", suffix: str = ".vmt") -> list[str]:
    """The distinct engine paths (lower case, sorted) of every file under ``top/`` ending in
    ``suffix`` that any mount of ``fs`` holds: loose folders walked, VPK directories listed."""
    top, suffix = normalise_path(top), suffix.lower()
    found: set[str] = set()
    for mount in fs.mounts:
        found.update(_mount_files(mount, top, suffix))
    return sorted(found)


def _mount_files(mount: _Mount, top: str, suffix: str) -> list[str]:
    if isinstance(mount, _LooseFolder):
        if mount.prefix:  # the materials folder itself, serving "materials/..."
            if not (top + "/").startswith(mount.prefix):
                return []
            real = mount._real(top) if top + "/" != mount.prefix else str(mount.base)
        else:
            real = mount._real(top)
        if real is None or not os.path.isdir(real):
            return []
        out = []
        for folder, _dirs, files in os.walk(real):
            rel = os.path.relpath(folder, real).replace(os.sep, "/").lower()
            base = top if rel == "." else f"{top}/{rel}"
            out += [f"{base}/{f.lower()}" for f in files if f.lower().endswith(suffix)]
        return out
    if isinstance(mount, _Vpk):
        pack = mount._open()
        if pack is None:
            return []
        if mount._entries is not None:  # pragma: no cover - srctools fallback
            names = list(mount._entries)
        else:
            names = []
            pack.run_for_all_entries(lambda path, _entry: names.append(path))
        return [n.lower() for n in names if n.lower().startswith(top + "/") and n.lower().endswith(suffix)]
    return []
