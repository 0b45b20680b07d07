"""VTF validation and decoding: every corpus VTF, two independent decoders, synthetic formats.

Agreement tolerance between sourcepp (vtfpp) and srctools, per channel on 0..255:
0 for the uncompressed 8-bit formats; <= 1 for the block formats DXT1/3/5 (decoders round the
1/3 and 2/3 palette entries differently) and for the 4/5/6-bit formats (bit replication versus
scaling); ATI1N/ATI2N x/y <= 1; the ATI2N reconstructed z is compared against its formula.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest
from sourcepp import vtfpp

from source_phong_addon.core import vtf
from source_phong_addon.core.vtf import VTFError, decode, load_texture, read_header

F = vtfpp.ImageFormat
EXACT = {
    "RGBA8888", "ABGR8888", "RGB888", "BGR888", "I8", "IA88", "A8", "RGB888_BLUESCREEN",
    "BGR888_BLUESCREEN", "ARGB8888", "BGRA8888", "BGRX8888", "UV88", "UVWQ8888", "UVLX8888",
}  # fmt: skip
ONE_LSB = 1.0 / 255 + 1e-4


def corpus_vtfs(corpus: Path) -> list[Path]:
    return sorted(corpus.rglob("*.vtf"))


def make_vtf(
    img: np.ndarray,
    fmt,
    src=F.RGBA8888,
    *,
    cube: bool = False,
    version: int = 4,
    frames: int = 1,
    mips: bool = True,
) -> bytes:
    opts = vtfpp.VTF.CreationOptions()
    opts.output_format = fmt
    opts.compute_mips = mips
    opts.compute_thumbnail = True
    opts.version = version
    opts.is_cubemap = cube
    opts.initial_frame_count = frames
    opts.width_resize_method = opts.height_resize_method = vtfpp.ImageConversion.ResizeMethod.NONE
    h, w = img.shape[:2]
    return vtfpp.VTF.create(img.tobytes(), src, w, h, opts).bake()


@pytest.fixture(scope="module")
def decoded_corpus(corpus: Path):
    out = []
    for path in corpus_vtfs(corpus):
        data = path.read_bytes()
        hdr, a = decode(data, str(path), "sourcepp")
        _, b = decode(data, str(path), "srctools")
        out.append((path, hdr, a, b))
    return out


def test_every_corpus_vtf_decodes_and_the_decoders_agree(decoded_corpus):
    assert len(decoded_corpus) == 141
    formats = set()
    for path, hdr, a, b in decoded_corpus:
        formats.add(hdr.format)
        faces = 6 if hdr.is_cubemap else 1
        assert a.shape == (hdr.frames, faces, hdr.height, hdr.width, 4), path
        assert a.dtype == np.float32 and np.isfinite(a).all(), path
        assert 0.0 <= a.min() and a.max() <= 1.0, path
        tol = 0.0 if hdr.format in EXACT else ONE_LSB
        err = float(np.abs(a - b).max())
        assert err <= tol, f"{path}: {hdr.format} sourcepp vs srctools differ by {err * 255:.2f}/255"
    # The srctools fixtures cover every 8-bit format plus DXT1/3/5.
    assert {"DXT1", "DXT3", "DXT5", "DXT1_ONEBITALPHA", "BGRA4444", "UVWQ8888", "A8"} <= formats


def test_corpus_header_facts(corpus: Path):
    base = corpus / "gemidyne__microtf2/assets/datapacks/warioware_mapassets/materials/liquids"
    anim = read_header((base / "!toxic_anim.vtf").read_bytes())
    assert (anim.version, anim.format, anim.width, anim.height, anim.frames, anim.mip_count) == (
        (7, 1), "DXT1", 256, 256, 15, 9
    )  # fmt: skip
    crown = read_header((corpus / "tpan496__Horde/content/materials/models/horde/gonarch/crown.vtf").read_bytes())
    assert (crown.version, crown.width, crown.height, crown.mip_count) == ((7, 0), 128, 16, 8)
    glow = read_header((base / "slimeglow.vtf").read_bytes())
    assert glow.flags == 0x0100400C and glow.is_cubemap and glow.faces == 7  # 7.2: + sphere map
    assert glow.has("CLAMPS") and glow.has("CLAMPT") and not glow.has("SRGB")


def test_animated_frames_are_all_decoded(fixture_corpus: Path):
    path = fixture_corpus / "StyledStrike__gmod-glide/materials/glide/effects/afterburner_base.vtf"
    hdr, px = decode(path.read_bytes(), str(path), "sourcepp")
    _, other = decode(path.read_bytes(), str(path), "srctools")
    assert np.abs(px - other).max() <= ONE_LSB
    assert hdr.frames == 23 and px.shape[0] == 23
    assert np.abs(px[0] - px[11]).mean() > 0.01  # the frames really differ


def test_cubemap_texture_from_corpus(fixture_corpus: Path):
    path = fixture_corpus / "gemidyne__microtf2/assets/datapacks/warioware_mapassets/materials/liquids/slimeglow.vtf"
    tex = load_texture(path.read_bytes(), str(path), "liquids/slimeglow", "envmap", "sRGB")
    assert tex.is_cubemap and tex.cube_faces.shape == (1, 6, 256, 256, 4)
    assert tex.pixels.shape == (1, 256, 256, 4)
    np.testing.assert_array_equal(tex.pixels, tex.cube_faces[:, 0])
    assert tex.clamp_s and tex.clamp_t and tex.format == "DXT1" and tex.flags == 0x0100400C


def test_srgb_and_clamp_flags_read():
    img = np.zeros((8, 8, 4), np.uint8)
    data = bytearray(make_vtf(img, F.BGRA8888))
    flags = struct.unpack_from("<I", data, 20)[0]
    struct.pack_into("<I", data, 20, flags | vtf.FLAG["SRGB"] | vtf.FLAG["CLAMPS"])
    tex = load_texture(bytes(data), "x.vtf", "x", "base", "sRGB")
    assert tex.srgb and tex.clamp_s and not tex.clamp_t


@pytest.mark.parametrize("fmt", [F.DXT1, F.DXT3, F.DXT5, F.BGRA8888, F.BGR888, F.RGBA8888, F.I8, F.BGRA4444])
def test_synthetic_formats_round_trip(fmt):
    rng = np.random.default_rng(int(fmt.value))
    img = rng.integers(0, 256, (24, 40, 4), dtype=np.uint8)
    img = np.repeat(np.repeat(img, 4, 0), 4, 1)[:28, :52]  # blocky, not a power of two
    data = make_vtf(np.ascontiguousarray(img), fmt)
    hdr, a = decode(data, "x.vtf", "sourcepp")
    _, b = decode(data, "x.vtf", "srctools")
    assert a.shape == (1, 1, 28, 52, 4)
    assert np.abs(a - b).max() <= (0 if fmt in (F.BGRA8888, F.BGR888, F.RGBA8888, F.I8) else ONE_LSB)
    if fmt in (F.BGRA8888, F.RGBA8888):
        np.testing.assert_array_equal(np.round(a[0, 0] * 255).astype(np.uint8), img)


@pytest.mark.parametrize("fmt", [F.ATI1N, F.ATI2N])
@pytest.mark.parametrize("sdk2013_id", [False, True])
def test_ati1n_ati2n(fmt, sdk2013_id):
    rng = np.random.default_rng(3)
    img = rng.integers(0, 256, (32, 64, 4), dtype=np.uint8)
    data = bytearray(make_vtf(img, fmt))
    asw = 35 if fmt == F.ATI1N else 34
    struct.pack_into("<i", data, 52, asw + 3 if sdk2013_id else asw)
    hdr, a = decode(bytes(data), "x.vtf", "sourcepp")
    _, b = decode(bytes(data), "x.vtf", "srctools")
    assert hdr.format == fmt.name
    a, b = a[0, 0], b[0, 0]
    if fmt == F.ATI1N:
        assert np.abs(a[..., 0] - img[..., 0] / 255).max() < 0.1  # BC4 keeps the red channel
        assert np.abs(a - b).max() <= ONE_LSB
    else:
        # vtfpp's encoder puts red in the first block, which ATI2 (D3D9) samples as green.
        assert np.abs(a[..., [1, 0]] - img[..., :2] / 255).max() < 0.1
        assert np.abs(a[..., [0, 1, 3]] - b[..., [0, 1, 3]]).max() <= ONE_LSB
        z = np.sqrt(np.clip(1 - (2 * a[..., 0] - 1) ** 2 - (2 * a[..., 1] - 1) ** 2, 0, 1))
        assert np.abs(a[..., 2] - z).max() < 3 / 255


def test_hdr_rgba16161616f_is_float():
    rng = np.random.default_rng(5)
    img = (rng.random((16, 16, 4)) * 8).astype(np.float32)
    data = make_vtf(img, F.RGBA16161616F, F.RGBA32323232F)
    hdr, a = decode(data, "hdr.vtf", "sourcepp")
    _, b = decode(data, "hdr.vtf", "srctools")
    assert hdr.format == "RGBA16161616F"
    assert a.max() > 7.0  # values above 1 are kept
    np.testing.assert_allclose(a[0, 0], img, rtol=2e-3, atol=1e-3)  # half-float precision
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("version", [0, 2, 4, 5])
def test_cubemap_faces(version):
    faces = [np.full((16, 16, 4), (30 * i, 255 - 30 * i, 7 * i, 255), np.uint8) for i in range(6)]
    opts = vtfpp.VTF.CreationOptions()
    opts.output_format = F.BGRA8888
    opts.is_cubemap = True
    opts.version = version
    v = vtfpp.VTF.create(faces[0].tobytes(), F.RGBA8888, 16, 16, opts)
    for i, face in enumerate(faces):
        v.set_image(face.tobytes(), F.RGBA8888, 16, 16, vtfpp.ImageConversion.ResizeFilter.DEFAULT, 0, 0, i)
    data = v.bake()
    hdr, px = decode(data, "cube.vtf", "sourcepp")
    assert hdr.faces == (7 if 1 <= version <= 4 else 6)
    assert px.shape == (1, 6, 16, 16, 4)
    for i in range(6):
        np.testing.assert_array_equal(np.round(px[0, i] * 255).astype(np.uint8), faces[i])
    if version:  # srctools reads 7.0 cubemaps with a sphere map; vtfpp (and we) without
        np.testing.assert_array_equal(decode(data, "cube.vtf", "srctools")[1], px)


def test_animated_synthetic_frames():
    frames = [np.full((8, 8, 4), (i * 40, 0, 0, 255), np.uint8) for i in range(3)]
    opts = vtfpp.VTF.CreationOptions()
    opts.output_format = F.BGRA8888
    opts.initial_frame_count = 3
    v = vtfpp.VTF.create(frames[0].tobytes(), F.RGBA8888, 8, 8, opts)
    for i, f in enumerate(frames):
        v.set_image(f.tobytes(), F.RGBA8888, 8, 8, vtfpp.ImageConversion.ResizeFilter.DEFAULT, 0, i)
    _, px = decode(v.bake(), "anim.vtf")
    assert px.shape == (3, 1, 8, 8, 4)
    assert [round(float(px[i, 0, 0, 0, 0]) * 255) for i in range(3)] == [0, 40, 80]


# --- refusals: before any native decoder sees the bytes ---------------------------------------


@pytest.fixture(scope="module")
def good() -> bytes:
    img = np.random.default_rng(0).integers(0, 256, (64, 64, 4), dtype=np.uint8)
    return make_vtf(img, F.DXT5, version=4)


@pytest.fixture(scope="module")
def good72(fixture_corpus: Path) -> bytes:
    return (
        fixture_corpus / "redsunservers__VSH-Rewrite/materials/models/player/hwm_saxton_hale/shades/eye-saxxy.vtf"
    ).read_bytes()


def patched(data: bytes, fmt: str, offset: int, *values) -> bytes:
    out = bytearray(data)
    struct.pack_into(fmt, out, offset, *values)
    return bytes(out)


@pytest.mark.parametrize(
    "mutate, reason",
    [
        (lambda d: b"VTX\0" + d[4:], "bad signature"),
        (lambda d: d[:40], "truncated header"),
        (lambda d: patched(d, "<I", 8, 6), "version 7.6"),
        (lambda d: patched(d, "<I", 4, 8), "version 8.4"),
        (lambda d: patched(d, "<H", 16, 0), "image size 0x"),
        (lambda d: patched(d, "<H", 18, 16385), "outside 1..16384"),
        (lambda d: patched(d, "<HH", 16, 16384, 16384), "data shorter than the header claims"),
        (lambda d: patched(d, "<i", 52, 7), "unknown image format id 7"),
        (lambda d: patched(d, "<i", 52, 99), "unknown image format id 99"),
        (lambda d: patched(d, "<i", 52, -1), "unknown image format id -1"),
        (lambda d: patched(d, "<H", 24, 0), "frame count is 0"),
        (lambda d: patched(d, "<H", 24, 60000), "data shorter than the header claims"),
        (lambda d: patched(d, "<B", 56, 0), "mip count 0"),
        (lambda d: patched(d, "<B", 56, 8), "mip count 8 is outside 1..7"),
        (lambda d: d[:-1], "data shorter than the header claims"),
        (lambda d: patched(d, "<I", 12, 10**6), "header size"),
        (lambda d: patched(d, "<I", 12, 40), "header size 40"),
        (lambda d: patched(d, "<I", 68, 1000), "1000 resources"),
        (lambda d: patched(d, "<I", 68, 5), "do not fit in the header"),
        (lambda d: patched(d, "<i", 57, 77), "unknown low-res image format id 77"),
        (lambda d: patched(d, "<BB", 61, 64, 64), "low-res image 64x64"),
    ],
)
def test_refusals(good: bytes, mutate, reason: str):
    with pytest.raises(VTFError, match=reason) as err:
        decode(mutate(good), "materials/bad.vtf")
    assert err.value.path == "materials/bad.vtf"
    assert "materials/bad.vtf" in str(err.value)


def test_refused_resource_offsets(good: bytes):
    hdr = read_header(good)
    tags = [t for t, _f, _v in hdr.resources]
    hi = 80 + 8 * tags.index(b"\x30\x00\x00")
    with pytest.raises(VTFError, match="data shorter"):
        read_header(patched(good, "<I", hi + 4, len(good) - 10))
    with pytest.raises(VTFError, match="inside the header"):
        read_header(patched(good, "<I", hi + 4, 8))
    # remove the high-res entry: retag it as an unknown inline resource
    with pytest.raises(VTFError, match="no high-resolution image"):
        read_header(patched(good, "<3sB", hi, b"ZZZ", 2))
    # a data-carrying resource pointing past the end
    with pytest.raises(VTFError, match="lies outside the file"):
        read_header(patched(good, "<3sBI", hi, b"ZZZ", 0, len(good) + 100))


def test_refusals_v72(good72: bytes):
    assert read_header(good72).version == (7, 2)
    with pytest.raises(VTFError, match="data shorter"):
        read_header(good72[:-8])
    with pytest.raises(VTFError, match="cannot also be a volume"):
        read_header(patched(patched(good72, "<I", 20, 0x4000), "<H", 63, 4))


def test_absurd_header_allocates_nothing(good: bytes):
    """A 16384² RGBA32323232F claim in a 5 kB file is refused, not allocated (4 GiB)."""
    bad = patched(patched(good, "<HH", 16, 16384, 16384), "<i", 52, 29)
    with pytest.raises(VTFError, match="data shorter"):
        decode(bad, "huge.vtf")
