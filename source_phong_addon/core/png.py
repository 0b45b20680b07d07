"""8-bit RGBA -> PNG file bytes, fast: what Blender packs for textures from 8-bit VTF formats.

Why our own writer: Blender 4.2 ships no Python OpenImageIO, and ``Image.pack()`` encodes on the
calling thread at ~16 Mpixel/s here (it was most of a batch import). A PNG is three chunks around
one zlib stream, so the stdlib's zlib (which releases the GIL: encodes run in threads beside node
building) does it all: filter type 0 (none) on every row and compression level 1 give
~40 Mpixel/s per core and files the size of Blender's own (the corpus: 19.3 MB vs 20.5 MB).
"""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np

SIGNATURE = b"\x89PNG\r\n\x1a\n"
LEVEL = 1  # zlib level: ~10x faster than the default 6 for ~30% larger files


def _chunk(tag: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data))


def to_bytes(texels: np.ndarray) -> np.ndarray:
    """float texels that are exactly k/255 (an 8-bit VTF format's decode) -> uint8 k."""
    return (np.asarray(texels, dtype=np.float32) * np.float32(255.0) + np.float32(0.5)).astype(np.uint8)


def encode_png(rgba: np.ndarray, level: int = LEVEL) -> bytes:
    """PNG (8-bit RGBA, no interlace, filter 0) of ``rgba`` (H, W, 4) uint8, row 0 at the top."""
    rgba = np.asarray(rgba)
    if rgba.dtype != np.uint8 or rgba.ndim != 3 or rgba.shape[2] != 4:
        raise ValueError(f"encode_png: expected (H, W, 4) uint8, got {rgba.shape} {rgba.dtype}")
    h, w, _ = rgba.shape
    if h < 1 or w < 1:
        raise ValueError(f"encode_png: empty image {w}x{h}")
    rows = np.zeros((h, 1 + 4 * w), dtype=np.uint8)  # each row: filter byte 0, then the texels
    rows[:, 1:] = rgba.reshape(h, 4 * w)
    header = struct.pack(">IIBBBBB", w, h, 8, 6, 0, 0, 0)  # 8 bits, colour type 6 (RGBA)
    return SIGNATURE + _chunk(b"IHDR", header) + _chunk(b"IDAT", zlib.compress(rows.data, level)) + _chunk(b"IEND", b"")


def write_png(path: str | Path, pixels: np.ndarray, level: int = LEVEL) -> Path:
    """Write ``pixels`` to ``path`` as PNG: (H, W, 3) or (H, W, 4), uint8 or floats in 0..1 that
    are already display-encoded (sRGB), row 0 at the top. RGB gets an opaque alpha. The one PNG
    writer of the project: packed textures, the report's figures and the contact sheet."""
    px = np.asarray(pixels)
    if px.ndim != 3 or px.shape[2] not in (3, 4):
        raise ValueError(f"write_png: expected (H, W, 3|4), got {px.shape}")
    if px.dtype != np.uint8:
        px = (np.clip(np.nan_to_num(px.astype(np.float32)), 0.0, 1.0) * np.float32(255.0)
              + np.float32(0.5)).astype(np.uint8)
    if px.shape[2] == 3:
        px = np.concatenate([px, np.full(px.shape[:2] + (1,), 255, np.uint8)], axis=-1)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(encode_png(np.ascontiguousarray(px), level))
    return path


def png_size(data: bytes) -> tuple[int, int]:
    """(width, height) from a PNG's IHDR chunk."""
    if data[:8] != SIGNATURE or data[12:16] != b"IHDR":
        raise ValueError("png_size: not a PNG")
    w, h = struct.unpack(">II", data[16:24])
    return int(w), int(h)
