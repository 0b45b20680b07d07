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
    return SIGNATURE + _chunk(b"IHDR", header) + _chunk(b"IDAT", zlib.compress(rows, level)) + _chunk(b"IEND", b"")
