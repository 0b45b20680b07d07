"""A material slot's VMT, found in the game's files the way a model names it, and loaded.

A model imported from a Source game (SourceIO, Blender Source Tools from SMD/QC/DMX/MDL) names
each material slot after its VMT: by engine path (``models/player/hvyweapon/heavy_head_red``,
what the studio model stores when ``$cdmaterials`` is empty, and SourceIO's ``full_path``
property) or by basename (``heavy_head_red``) with the model's ``$cdmaterials`` folders
elsewhere. The engine finds a basename by trying ``materials/<cdmaterials>/<name>.vmt`` for each
``$cdmaterials`` entry in order (studiorender: the first that exists wins). Without
``$cdmaterials`` we search every VMT of the search paths by basename: one engine path is a
match, several different ones are ambiguous (reported, never guessed).

Everything goes through ``GameFileSystem``: loose folders, ``gameinfo.txt`` search paths with
``custom/*``, and VPKs, whose VMTs are read from the archive (their ``#include``/patch bases and
textures are looked up in the same search paths).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from .filesystem import GameFileSystem, Located, PathEscapeError, engine_files, normalise_path
from .params import SourceMaterial
from .texture import Texture

if TYPE_CHECKING:
    from .textures import MissingMode

__all__ = ["MaterialFinder", "MaterialMatch", "engine_vmt_path", "load_located", "slot_base_name"]

FOUND, NOT_FOUND, AMBIGUOUS = "found", "not found", "ambiguous"
_DUPLICATE = re.compile(r"\.\d{3}$")  # Blender's "name.001" for a second datablock of one name


def slot_base_name(name: str) -> str:
    """A slot's material name without Blender's ``.001`` duplicate suffix."""
    return _DUPLICATE.sub("", name.strip())


def engine_vmt_path(name: str) -> str:
    """``models/x``, ``materials/models/x.vmt``, ``Models\\X.VMT`` -> ``materials/models/x.vmt``;
    raises ``PathEscapeError`` for a name that would leave the search roots."""
    norm = normalise_path(name)
    if norm.endswith(".vmt"):
        norm = norm[:-4]
    if not norm.startswith("materials/"):
        norm = "materials/" + norm
    return norm + ".vmt"


@dataclass(frozen=True)
class MaterialMatch:
    """Where a slot's VMT is: ``status`` is "found", "not found" or "ambiguous"."""

    name: str  # as asked (the slot's material name)
    status: str
    path: str | None = None  # the engine path, "materials/.../x.vmt"
    located: Located | None = None
    candidates: tuple[str, ...] = ()  # ambiguous: every engine path with that basename
    via: str = ""  # "engine path", "$cdmaterials", "search"
    tried: tuple[str, ...] = field(default=(), compare=False)  # engine paths looked up, in order


class MaterialFinder:
    """Finds VMTs by slot name in one ``GameFileSystem`` (the basename index is built once)."""

    def __init__(self, fs: GameFileSystem) -> None:
        self.fs = fs
        self._index: dict[str, tuple[str, ...]] | None = None

    def index(self) -> dict[str, tuple[str, ...]]:
        """basename (lower case, no .vmt) -> the distinct engine paths of every VMT in the search paths."""
        if self._index is None:
            found: dict[str, list[str]] = {}
            for path in engine_files(self.fs, "materials", ".vmt"):  # sorted, distinct
                found.setdefault(path.rsplit("/", 1)[-1][:-4], []).append(path)
            self._index = {k: tuple(v) for k, v in found.items()}
        return self._index

    def find(self, name: str, cdmaterials: Sequence[str] = ()) -> MaterialMatch:
        """The VMT of a slot named ``name``: an engine path is looked up as it is; a basename under
        each ``$cdmaterials`` folder in order, then by searching every VMT of the search paths."""
        base = slot_base_name(name)
        tried: list[str] = []
        try:
            if "/" in base.replace("\\", "/"):
                path = engine_vmt_path(base)
                tried.append(path)
                hit = self.fs.find(path)
                if hit is not None:
                    return MaterialMatch(name, FOUND, path, hit, via="engine path", tried=tuple(tried))
                return MaterialMatch(name, NOT_FOUND, tried=tuple(tried))
            for folder in cdmaterials:
                if not folder.strip():
                    continue
                path = engine_vmt_path(folder.strip().rstrip("/\\") + "/" + base)
                tried.append(path)
                hit = self.fs.find(path)
                if hit is not None:
                    return MaterialMatch(name, FOUND, path, hit, via="$cdmaterials", tried=tuple(tried))
            key = engine_vmt_path(base).rsplit("/", 1)[-1][:-4]
        except PathEscapeError:
            return MaterialMatch(name, NOT_FOUND, tried=tuple(tried))
        candidates = self.index().get(key, ())
        if len(candidates) == 1:
            hit = self.fs.find(candidates[0])
            if hit is not None:
                return MaterialMatch(name, FOUND, candidates[0], hit, via="search", tried=tuple(tried))
        if len(candidates) > 1:
            return MaterialMatch(name, AMBIGUOUS, candidates=candidates, tried=tuple(tried))
        return MaterialMatch(name, NOT_FOUND, tried=tuple(tried))


def load_located(
    fs: GameFileSystem, match: MaterialMatch, profile: str = "sdk2013-mp", *, missing: MissingMode = "error"
) -> tuple[SourceMaterial, dict[str, Texture], list[str], str]:
    """Read and resolve a found VMT (loose or inside a VPK) through ``fs``; decode its textures
    (the shared ``TextureCache``; a missing one binds ``missing``'s stand-in, ``core.textures``).
    Returns (material, textures, warnings, key): ``key`` names the file for re-imports
    (the loose file's path, or ``archive_dir.vpk:materials/...``)."""
    from .errors import SourcePhongError
    from .resolve import resolve
    from .textures import load_textures
    from .vmt import read_vmt

    if match.located is None or match.path is None:
        raise SourcePhongError(f"{match.name}: no VMT to load ({match.status})")
    hit = match.located
    data = fs.read(match.path)
    if data is None:
        raise SourcePhongError("could not be read", hit.location)
    # A VPK entry is shown as <archive>/<engine path>: read_vmt takes the engine path from the
    # nearest "materials" folder of the path it is given.
    display = Path(hit.file) / match.path if hit.archive else Path(hit.file)
    evaluated = read_vmt(display, fs=fs, profile=profile, data=data)
    material = resolve(evaluated, fs)
    textures, tex_warnings = load_textures(material, fs, missing=missing)
    key = hit.location if hit.archive else str(Path(hit.file).resolve())
    return material, dict(textures), list(material.warnings) + list(tex_warnings), key
