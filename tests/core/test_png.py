"""core.png: the PNG bytes Blender packs for 8-bit textures."""

from __future__ import annotations

import struct
import zlib

import numpy as np
import pytest

from source_phong_addon.core.images import read_image
from source_phong_addon.core.png import SIGNATURE, encode_png, to_bytes


def _chunks(data: bytes) -> list[tuple[bytes, bytes]]:
    assert data[:8] == SIGNATURE
    out, i = [], 8
    while i < len(data):
        (n,) = struct.unpack(">I", data[i:i + 4])
        tag, body = data[i + 4:i + 8], data[i + 8:i + 8 + n]
        (crc,) = struct.unpack(">I", data[i + 8 + n:i + 12 + n])
        assert crc == zlib.crc32(tag + body)
        out.append((tag, body))
        i += 12 + n
    return out


def test_png_holds_the_texels_top_row_first():
    rgba = np.random.default_rng(0).integers(0, 256, (5, 7, 4), dtype=np.uint8)
    chunks = _chunks(encode_png(rgba))
    assert [t for t, _ in chunks] == [b"IHDR", b"IDAT", b"IEND"]
    assert struct.unpack(">IIBBBBB", chunks[0][1]) == (7, 5, 8, 6, 0, 0, 0)
    rows = np.frombuffer(zlib.decompress(chunks[1][1]), np.uint8).reshape(5, 1 + 7 * 4)
    assert (rows[:, 0] == 0).all()  # filter type None on every row
    assert np.array_equal(rows[:, 1:].reshape(5, 7, 4), rgba)


def test_png_reads_back_through_the_image_reader():
    """core.images (OpenImageIO, unassociated alpha) reads our PNG as the texels we wrote."""
    rgba = np.random.default_rng(1).integers(0, 256, (9, 4, 4), dtype=np.uint8)
    px, fmt = read_image("t.png", data=encode_png(rgba))
    assert fmt == "PNG" and px.shape == (1, 9, 4, 4)
    assert np.array_equal(to_bytes(px[0]), rgba)


def test_to_bytes_inverts_the_8bit_decode_exactly():
    k = np.arange(256, dtype=np.uint8)
    assert np.array_equal(to_bytes(k.astype(np.float32) * np.float32(1 / 255)), k)
    assert np.array_equal(to_bytes(k / np.float32(255)), k)


@pytest.mark.parametrize("bad", [np.zeros((2, 2, 3), np.uint8), np.zeros((2, 2, 4), np.float32),
                                 np.zeros((0, 2, 4), np.uint8)])
def test_bad_arrays_are_refused(bad):
    with pytest.raises(ValueError, match="encode_png"):
        encode_png(bad)
