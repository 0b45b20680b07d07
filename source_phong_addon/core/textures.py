"""Find and decode a material's textures the engine's way, with stand-ins for the missing ones.

For a texture slot with path ``p`` (normalised, no extension) the candidates are, in order:

1. ``materials/p.vtf`` — the engine only ever loads VTFs, so a VTF wins over any image;
2. the "VTF-derived" images ``materials/p`` + ``.tga``, ``.png``, ``.dds``, ``.exr``, ``.tif``,
   ``.tiff`` (``images.IMAGE_EXTENSIONS`` order; the source art that VTFs are compiled from),
   used next to or instead of a VTF when there is none or it cannot be decoded;
3. a path that already names one of those extensions is tried as written, first.

Each file is searched through the whole ``GameFileSystem`` before the next candidate, so a VTF
in a VPK beats a TGA in a loose folder. The slot's role gives the colour space (spec §2.14,
``params.ROLE_COLOUR_SPACE``). A missing, refused or undecodable texture gives a warning and
the engine's stand-in (spec §1.1): bump → flat normal (127, 127, 255)/255 with alpha 1;
exponent and every other role → white (TEXTURE_WHITE); envmap → black, i.e. no reflection
(the engine would show its error texture there; black is the neutral choice), as a 1×1 cubemap.
Nothing here raises for bad data.

Decoded pixels are cached per (source file location, mtime): a batch decodes each file once,
and the arrays are shared read-only between the Textures built from them.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from . import images, vtf
from .filesystem import GameFileSystem, Located, PathEscapeError, normalise_path
from .params import ROLE_COLOUR_SPACE, ColourSpace, SourceMaterial
from .texture import Texture, solid

__all__ = ["DEFAULT_CACHE", "TextureCache", "load_texture", "load_textures", "stand_in"]

FLAT_NORMAL = (127 / 255, 127 / 255, 1.0, 1.0)  # TEXTURE_NORMALMAP_FLAT (spec §1.1 $bumpmap)
WHITE = (1.0, 1.0, 1.0, 1.0)  # TEXTURE_WHITE (spec §1.1 $phongexponenttexture, §2.14)
BLACK = (0.0, 0.0, 0.0, 1.0)


def stand_in(role: str, path: str = "") -> Texture:
    """The engine's substitute texture for ``role`` (see the module docstring)."""
    cs = ROLE_COLOUR_SPACE.get(role, "raw")
    if role == "bump":
        return solid(path, role, cs, FLAT_NORMAL)
    if role == "envmap":
        tex = solid(path, role, cs, BLACK)
        cube = np.broadcast_to(tex.pixels[:, None], (1, 6, 1, 1, 4))
        return Texture(path, role, cs, cube[:, 0], format="stand-in", stand_in=True, cube_faces=cube)
    return solid(path, role, cs, WHITE)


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


def _frozen(a: np.ndarray | None) -> np.ndarray | None:
    if a is not None:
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
) -> tuple[Texture, list[str]]:
    """One texture slot: (Texture, warnings). Never raises for missing or bad data."""
    cs: ColourSpace = colour_space or ROLE_COLOUR_SPACE.get(role, "raw")
    warnings: list[str] = []
    shown = path or "<empty>"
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
            return stand_in(role, norm), warnings
        cands = _candidates(norm)
    except PathEscapeError as exc:
        warnings.append(f"{role}: texture path {shown!r} refused ({exc.reason}); using the engine's stand-in")
        return stand_in(role, path), warnings

    for cand in cands:
        hit = fs.find(cand)
        if hit is None:
            continue
        key = (hit.location, hit.mtime)
        dec = cache.get(key) if cache is not None else None
        if dec is None:
            try:
                dec = _decode(hit, fs)
            except (vtf.VTFError, images.ImageError) as exc:
                warnings.append(f"{role}: {exc}")
                continue
            if dec is None:
                warnings.append(f"{role}: {hit.location} could not be read")
                continue
            if cache is not None:
                cache.put(key, dec)
        tex = Texture(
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
        if role == "envmap" and dec.cube is None:
            warnings.append(f"{role}: {hit.location} is not a cubemap (no ENVMAP flag)")
        return tex, warnings

    what = "could not be decoded" if warnings else "not found"
    warnings.append(
        f"{role}: texture 'materials/{norm}.vtf' {what} (also tried "
        f"{', '.join(images.IMAGE_EXTENSIONS)}); using the engine's stand-in"
    )
    return stand_in(role, norm), warnings


def load_textures(
    material: SourceMaterial, fs: GameFileSystem, cache: TextureCache | None = DEFAULT_CACHE
) -> tuple[dict[str, Texture], list[str]]:
    """Every texture slot of ``material``: (role -> Texture, warnings). Never raises for bad data."""
    out: dict[str, Texture] = {}
    warnings: list[str] = []
    for role, slot in material.textures.items():
        tex, warn = load_texture(slot.path, role, fs, slot.colour_space or None, cache)
        out[role] = tex
        warnings.extend(warn)
    return out, warnings
