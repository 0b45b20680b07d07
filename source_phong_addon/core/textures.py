"""Find and decode a material's textures the engine's way, with stand-ins for the missing ones.

For a texture slot with path ``p`` (normalised, no extension) the candidates are, in order:

1. ``materials/p.vtf`` — the engine only ever loads VTFs, so a VTF wins over any image;
2. the "VTF-derived" images ``materials/p`` + ``.tga``, ``.png``, ``.dds``, ``.exr``, ``.tif``,
   ``.tiff`` (``images.IMAGE_EXTENSIONS`` order; the source art that VTFs are compiled from),
   used next to or instead of a VTF when there is none or it cannot be decoded;
3. a path that already names one of those extensions is tried as written, first.

Each file is searched through the whole ``GameFileSystem`` before the next candidate, so a VTF
in a VPK beats a TGA in a loose folder. The slot's role gives the colour space (spec §2.14,
``params.ROLE_COLOUR_SPACE``).

A missing, refused or undecodable texture gives a warning, a ``MissingTexture`` entry and a
substitute, chosen by ``missing``:

- ``"error"`` (default): what the engine binds for a texture it cannot find, whatever the role —
  its error texture, a 32×32 checker of 4×4-texel squares, magenta (255, 0, 255, 255) and black
  with alpha 128, magenta at texel (0, 0), no mips (``CTextureManager::Init``:
  ``CreateCheckerboardTexture(m_pErrorTexture, 4, color, color2)`` in the engine's
  materialsystem/texturemanager.cpp; the spec does not cover it). As a cubemap, every face.
- ``"neutral"``: the stand-ins of an *unset* slot (spec §1.1): bump → flat normal
  (127, 127, 255)/255 with alpha 1; exponent and every other role → white (TEXTURE_WHITE);
  envmap → black, i.e. no reflection, as a 1×1 cubemap.

``$envmap env_cubemap`` names the map's nearest cubemap, which only exists in a map: it always
gets the neutral (black) stand-in and is not a missing file. Nothing here raises for bad data.

Decoded pixels are cached per (source file location, mtime): a batch decodes each file once,
and the arrays are shared read-only between the Textures built from them.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

import numpy as np

from . import images, vtf
from .filesystem import GameFileSystem, Located, PathEscapeError, normalise_path
from .params import ROLE_COLOUR_SPACE, ColourSpace, SourceMaterial
from .texture import Texture, solid

__all__ = [
    "DEFAULT_CACHE",
    "MissingMode",
    "MissingTexture",
    "TextureCache",
    "TextureSet",
    "error_texture",
    "load_texture",
    "load_texture_set",
    "load_textures",
    "stand_in",
]

MissingMode = Literal["error", "neutral"]
FLAT_NORMAL = (127 / 255, 127 / 255, 1.0, 1.0)  # TEXTURE_NORMALMAP_FLAT (spec §1.1 $bumpmap)
WHITE = (1.0, 1.0, 1.0, 1.0)  # TEXTURE_WHITE (spec §1.1 $phongexponenttexture, §2.14)
BLACK = (0.0, 0.0, 0.0, 1.0)
ERROR_SIZE = 32  # ERROR_TEXTURE_SIZE
ERROR_CHECKER = 4  # the checker bit: squares of 4×4 texels
ERROR_MAGENTA = (1.0, 0.0, 1.0, 1.0)  # color2 (255, 0, 255, 255)
ERROR_BLACK = (0.0, 0.0, 0.0, 128 / 255)  # color1 (0, 0, 0, 128)


@dataclass(frozen=True)
class MissingTexture:
    """A texture the material names that could not be bound, and what was bound instead."""

    role: str
    path: str  # the engine path searched: "materials/<path>.vtf"
    reason: Literal["not found", "undecodable", "refused"]
    stand_in: MissingMode  # "error": the engine's error texture; "neutral": the unset-slot stand-in
    message: str  # the warning, naming the file(s) tried


@dataclass(frozen=True)
class TextureSet:
    """``load_texture_set``'s result: role -> Texture, warnings, and the missing files by role."""

    textures: Mapping[str, Texture]
    warnings: tuple[str, ...]
    missing: tuple[MissingTexture, ...]


def _as_cube(tex: Texture) -> Texture:
    cube = np.broadcast_to(tex.pixels[:, None], (tex.frames, 6, *tex.pixels.shape[1:]))
    return Texture(tex.path, tex.role, tex.colour_space, cube[:, 0], format=tex.format, stand_in=True,
                   cube_faces=cube)


def stand_in(role: str, path: str = "") -> Texture:
    """The neutral substitute for an unset ``role`` (see the module docstring)."""
    cs = ROLE_COLOUR_SPACE.get(role, "raw")
    if role == "bump":
        return solid(path, role, cs, FLAT_NORMAL)
    if role == "envmap":
        return _as_cube(solid(path, role, cs, BLACK))
    return solid(path, role, cs, WHITE)


def _error_pixels() -> np.ndarray:
    i = np.arange(ERROR_SIZE)
    dark = ((i[:, None] & ERROR_CHECKER) ^ (i[None, :] & ERROR_CHECKER)) != 0  # [y, x]
    black, magenta = np.asarray(ERROR_BLACK, np.float32), np.asarray(ERROR_MAGENTA, np.float32)
    px = np.where(dark[..., None], black, magenta).astype(np.float32)
    px = px.reshape(1, ERROR_SIZE, ERROR_SIZE, 4)
    px.flags.writeable = False
    return px


_ERROR_PIXELS = _error_pixels()


def error_texture(role: str, path: str = "") -> Texture:
    """The engine's error texture bound in ``role`` (see the module docstring)."""
    tex = Texture(path, role, ROLE_COLOUR_SPACE.get(role, "raw"), _ERROR_PIXELS, format="error", stand_in=True)
    return _as_cube(tex) if role == "envmap" else tex


def _substitute(role: str, path: str, missing: MissingMode) -> Texture:
    if missing == "error":
        return error_texture(role, path)
    if missing == "neutral":
        return stand_in(role, path)
    raise ValueError(f"missing must be 'error' or 'neutral', not {missing!r}")


@dataclass(frozen=True)
class _Decoded:
    pixels: np.ndarray  # (frames, H, W, 4), read-only
    cube: np.ndarray | None  # (frames, 6, H, W, 4), read-only
    format: str
    flags: int
    clamp_s: bool
    clamp_t: bool
    srgb: bool

    @property
    def nbytes(self) -> int:
        return int(self.cube.nbytes if self.cube is not None else self.pixels.nbytes)


class TextureCache:
    """Decoded pixels by (location, mtime), least recently used dropped beyond ``max_bytes``."""

    def __init__(self, max_bytes: int = 2 << 30) -> None:
        self.max_bytes = max_bytes
        self.decodes = 0  # how many files were actually decoded (for tests and benchmarks)
        self._items: OrderedDict[tuple[str, float], _Decoded] = OrderedDict()
        self._bytes = 0
        self._lock = threading.Lock()

    def clear(self) -> None:
        with self._lock:
            self._items.clear()
            self._bytes = 0

    def get(self, key: tuple[str, float]) -> _Decoded | None:
        with self._lock:
            hit = self._items.get(key)
            if hit is not None:
                self._items.move_to_end(key)
            return hit

    def put(self, key: tuple[str, float], value: _Decoded) -> None:
        with self._lock:
            self.decodes += 1
            if key in self._items:
                return
            self._items[key] = value
            self._bytes += value.nbytes
            while self._bytes > self.max_bytes and len(self._items) > 1:
                _k, old = self._items.popitem(last=False)
                self._bytes -= old.nbytes


DEFAULT_CACHE = TextureCache()


def _frozen(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


def _decode(hit: Located, fs: GameFileSystem) -> _Decoded | None:
    """Decode one file (VTF or image); None if it vanished; raises VTFError / ImageError."""
    if not hit.path.endswith(".vtf") and not hit.archive:
        px, fmt = images.read_image(hit.location)  # OpenImageIO reads loose files itself
        return _Decoded(_frozen(px), None, fmt, 0, False, False, False)
    data = fs.read(hit.path)
    if data is None:
        return None
    if not hit.path.endswith(".vtf"):
        px, fmt = images.read_image(hit.location, data)
        return _Decoded(_frozen(px), None, fmt, 0, False, False, False)
    hdr, px = vtf.decode(data, hit.location)
    cube = _frozen(px) if hdr.is_cubemap else None
    pixels = px[:, 0]
    pixels.flags.writeable = False
    return _Decoded(pixels, cube, hdr.format, hdr.flags, hdr.has("CLAMPS"), hdr.has("CLAMPT"), hdr.has("SRGB"))


def _candidates(path: str) -> list[str]:
    base = f"materials/{path}"
    lower = path.lower()
    first = [base] if lower.endswith(images.IMAGE_EXTENSIONS) else []
    return first + [base + ".vtf"] + [base + ext for ext in images.IMAGE_EXTENSIONS]


def load_texture(
    path: str,
    role: str,
    fs: GameFileSystem,
    colour_space: ColourSpace | None = None,
    cache: TextureCache | None = DEFAULT_CACHE,
    *,
    missing: MissingMode = "error",
) -> tuple[Texture, list[str]]:
    """One texture slot: (Texture, warnings). Never raises for missing or bad data."""
    tex, warnings, _ = _load_one(path, role, fs, colour_space, cache, missing)
    return tex, warnings


def _load_one(
    path: str,
    role: str,
    fs: GameFileSystem,
    colour_space: ColourSpace | None,
    cache: TextureCache | None,
    missing: MissingMode,
) -> tuple[Texture, list[str], MissingTexture | None]:
    cs: ColourSpace = colour_space or ROLE_COLOUR_SPACE.get(role, "raw")
    warnings: list[str] = []
    shown = path or "<empty>"
    bound = "the engine's error texture" if missing == "error" else "the neutral stand-in"
    try:
        if not path.strip():
            raise PathEscapeError(path, "empty path")
        norm = normalise_path(path)
        if norm.endswith(".vtf"):
            norm = norm[:-4]
        if norm == "env_cubemap" and role == "envmap":
            warnings.append(
                f"{role}: 'env_cubemap' is the map's nearest cubemap, bound at run time; "
                "using a stand-in (no reflection)"
            )
            return stand_in(role, norm), warnings, None
        cands = _candidates(norm)
    except PathEscapeError as exc:
        text = f"{role}: texture path {shown!r} refused ({exc.reason}); using {bound}"
        return _substitute(role, path, missing), [text], MissingTexture(role, shown, "refused", missing, text)

    for cand in cands:
        tex = _load_candidate(cand, norm, role, cs, fs, cache, warnings)
        if tex is not None:
            return tex, warnings, None

    reason: Literal["not found", "undecodable"] = "undecodable" if warnings else "not found"
    what = "could not be decoded" if warnings else "not found"
    text = (f"{role}: texture 'materials/{norm}.vtf' {what} (also tried "
            f"{', '.join(images.IMAGE_EXTENSIONS)}); using {bound}")
    warnings.append(text)
    entry = MissingTexture(role, f"materials/{norm}.vtf", reason, missing, text)
    return _substitute(role, norm, missing), warnings, entry


def _load_candidate(
    cand: str,
    norm: str,
    role: str,
    cs: ColourSpace,
    fs: GameFileSystem,
    cache: TextureCache | None,
    warnings: list[str],
) -> Texture | None:
    """One candidate file decoded (through the cache), or None (with a warning if it is bad)."""
    hit = fs.find(cand)
    if hit is None:
        return None
    key = (hit.location, hit.mtime)
    dec = cache.get(key) if cache is not None else None
    if dec is None:
        try:
            dec = _decode(hit, fs)
        except (vtf.VTFError, images.ImageError) as exc:
            warnings.append(f"{role}: {exc}")
            return None
        if dec is None:
            warnings.append(f"{role}: {hit.location} could not be read")
            return None
        if cache is not None:
            cache.put(key, dec)
    if role == "envmap" and dec.cube is None:
        warnings.append(f"{role}: {hit.location} is not a cubemap (no ENVMAP flag)")
    return Texture(
        path=norm,
        role=role,
        colour_space=cs,
        pixels=dec.pixels,
        source_file=hit.location,
        format=dec.format,
        clamp_s=dec.clamp_s,
        clamp_t=dec.clamp_t,
        flags=dec.flags,
        srgb=dec.srgb,
        cube_faces=dec.cube,
    )


def load_texture_set(
    material: SourceMaterial,
    fs: GameFileSystem,
    cache: TextureCache | None = DEFAULT_CACHE,
    *,
    missing: MissingMode = "error",
) -> TextureSet:
    """Every texture slot of ``material``, with the missing files by role. Never raises for bad data."""
    out: dict[str, Texture] = {}
    warnings: list[str] = []
    absent: list[MissingTexture] = []
    for role, slot in material.textures.items():
        tex, warn, entry = _load_one(slot.path, role, fs, slot.colour_space or None, cache, missing)
        out[role] = tex
        warnings.extend(warn)
        if entry is not None:
            absent.append(entry)
    return TextureSet(out, tuple(warnings), tuple(absent))


def load_textures(
    material: SourceMaterial,
    fs: GameFileSystem,
    cache: TextureCache | None = DEFAULT_CACHE,
    *,
    missing: MissingMode = "error",
) -> tuple[dict[str, Texture], list[str]]:
    """Every texture slot of ``material``: (role -> Texture, warnings); ``load_texture_set`` also
    lists the missing files. Never raises for bad data."""
    got = load_texture_set(material, fs, cache, missing=missing)
    return dict(got.textures), list(got.warnings)
