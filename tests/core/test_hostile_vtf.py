"""Hostile VTFs and VPKs, generated here: every mutation is refused with a VTFError naming the file,
or decodes to pixels no larger than the data can describe; corrupt archives become named
warnings, never tracebacks or allocations the archive cannot back.

The memory bound: decoded float32 RGBA is 16 bytes a texel, and the densest format (DXT1/ATI1N,
8 bytes per 4x4 block) holds half a byte a texel, so pixels.nbytes <= 32 * len(data).
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest
from sourcepp import vpkpp, vtfpp

from source_phong_addon.core import vtf
from source_phong_addon.core.errors import SourcePhongError
from source_phong_addon.core.filesystem import GameFileSystem
from source_phong_addon.core.vtf import VTFError, decode, read_header

F = vtfpp.ImageFormat


def _vtf(fmt, *, w=16, h=16, version=4, cube=False, frames=1, mips=True) -> bytes:
    img = np.random.default_rng(int(fmt.value) + version).integers(0, 256, (h, w, 4), dtype=np.uint8)
    opts = vtfpp.VTF.CreationOptions()
    opts.output_format = fmt
    opts.version = version
    opts.is_cubemap = cube
    opts.initial_frame_count = frames
    opts.compute_mips = mips
    opts.compute_thumbnail = True
    opts.width_resize_method = opts.height_resize_method = vtfpp.ImageConversion.ResizeMethod.NONE
    return bytes(vtfpp.VTF.create(img.tobytes(), F.RGBA8888, w, h, opts).bake())


SEEDS = {
    "dxt1_v74": lambda: _vtf(F.DXT1),
    "dxt5_v75": lambda: _vtf(F.DXT5, version=5),
    "bgra_cube_v74": lambda: _vtf(F.BGRA8888, cube=True, w=8, h=8),
    "rgba_v72": lambda: _vtf(F.RGBA8888, version=2, mips=False),
    "bgr_v70": lambda: _vtf(F.BGR888, version=0, w=8, h=8),
}


def _put(fmt: str, offset: int, *values):
    def mutate(d: bytes) -> bytes:
        out = bytearray(d)
        if offset + struct.calcsize(fmt) <= len(out):
            struct.pack_into(fmt, out, offset, *values)
        return bytes(out)

    return mutate


def _cut(n: int):
    return lambda d: d[: max(0, len(d) - n)] if n > 0 else d[:-n]


# name -> mutation; applied to every seed (>= 50 distinct corrupt files in all)
MUTATIONS = {
    "empty": lambda d: b"",
    "signature": lambda d: b"VTF\x01" + d[4:],
    "only_signature": lambda d: d[:4],
    "header_63": lambda d: d[:63],
    "cut_1": _cut(1),
    "cut_8": _cut(8),
    "cut_half": lambda d: d[: len(d) // 2],
    "cut_to_header": lambda d: d[: read_header(d).header_size],
    "major_6": _put("<I", 4, 6),
    "minor_9": _put("<I", 8, 9),
    "header_size_0": _put("<I", 12, 0),
    "header_size_huge": _put("<I", 12, 0xFFFFFFFF),
    "width_0": _put("<H", 16, 0),
    "width_max": _put("<H", 16, 0xFFFF),
    "height_max": _put("<H", 18, 0xFFFF),
    "size_16384": _put("<HH", 16, 16384, 16384),
    "flags_all": _put("<I", 20, 0xFFFFFFFF),
    "flags_envmap": _put("<I", 20, vtf.FLAG["ENVMAP"]),
    "frames_0": _put("<H", 24, 0),
    "frames_max": _put("<H", 24, 0xFFFF),
    "first_frame_max": _put("<H", 26, 0xFFFF),
    "reflectivity_nan": _put("<3f", 32, float("nan"), float("inf"), -float("inf")),
    "bumpscale_inf": _put("<f", 48, float("inf")),
    "format_neg": _put("<i", 52, -7),
    "format_p8": _put("<i", 52, 7),
    "format_null": _put("<i", 52, 33),
    "format_rgba32f": _put("<i", 52, 29),
    "format_huge": _put("<i", 52, 0x7FFFFFFF),
    "mips_0": _put("<B", 56, 0),
    "mips_255": _put("<B", 56, 255),
    "lowres_format_bad": _put("<i", 57, 1234),
    "lowres_size_255": _put("<BB", 61, 255, 255),
    "depth_max": _put("<H", 63, 0xFFFF),
    "depth_2": _put("<H", 63, 2),
    "resources_max": _put("<I", 68, 0xFFFFFFFF),
    "resources_33": _put("<I", 68, 33),
    "resource0_offset_end": _put("<I", 84, 0xFFFFFFF0),
    "resource1_offset_end": _put("<I", 92, 0xFFFFFFF0),
    "resource0_tag_dup": lambda d: _put("<4s", 88, d[80:84])(d) if len(d) > 92 else d,
    "zero_body": lambda d: d[:80] + bytes(len(d) - 80),
    "ff_body": lambda d: d[:80] + b"\xff" * (len(d) - 80),
    "random_body": lambda d: d[:80] + np.random.default_rng(5).integers(0, 256, len(d) - 80, np.uint8).tobytes(),
    "random_header": lambda d: d[:4] + np.random.default_rng(6).integers(0, 256, 76, np.uint8).tobytes() + d[80:],
    "appended_garbage": lambda d: d + b"\x00" * 1000,
    "doubled": lambda d: d + d,
}


CASES = [(s, m) for s in SEEDS for m in MUTATIONS]


@pytest.fixture(scope="module")
def seeds() -> dict[str, bytes]:
    return {name: make() for name, make in SEEDS.items()}


def test_the_suite_is_big_enough():
    assert len(MUTATIONS) >= 40 and len(CASES) >= 50


@pytest.mark.parametrize("backend", ["sourcepp", "srctools"])
@pytest.mark.parametrize("seed, mutation", CASES)
def test_mutation_is_refused_or_bounded(seeds, seed, mutation, backend):
    data = MUTATIONS[mutation](seeds[seed])
    try:
        hdr, px = decode(data, "materials/hostile.vtf", backend)
    except VTFError as exc:
        assert str(exc).startswith("materials/hostile.vtf: invalid VTF: ")
        return
    assert px.dtype == np.float32 and px.ndim == 5
    assert px.shape == (hdr.frames, 6 if hdr.is_cubemap else 1, hdr.height, hdr.width, 4)
    assert px.nbytes <= 32 * len(data)


def test_decoded_size_is_checked_before_allocation(seeds, monkeypatch):
    data = seeds["dxt1_v74"]
    monkeypatch.setattr(vtf, "MAX_DECODED_BYTES", 16 * 16 * 16 - 1)  # one byte short of 16x16 RGBA32F
    with pytest.raises(VTFError, match=r"16x16 x 1 frame\(s\) x 1 face\(s\) needs 4096 bytes.*limit"):
        decode(data, "big.vtf")
    monkeypatch.setattr(vtf, "MAX_DECODED_BYTES", 16 * 16 * 16)
    assert decode(data, "big.vtf")[1].nbytes == 16 * 16 * 16


def test_cubemap_is_decoded_at_its_size(seeds):
    """Six faces of mip 0, float32: no sphere map, no mips, no copies in the result."""
    data = seeds["bgra_cube_v74"]
    hdr, px = decode(data, "cube.vtf")
    assert hdr.faces == 7 and px.shape == (1, 6, 8, 8, 4)
    assert px.nbytes == 6 * 8 * 8 * 16 and px.base is None


@pytest.mark.parametrize("fmt_id", sorted(vtf.FORMATS))
def test_srctools_fallback_decodes_every_format(fmt_id):
    """The fallback (the only decoder where sourcepp has no wheel) decodes every format the
    primary does, to the same texels (within one 8-bit step for the lossy re-encodes)."""
    name = vtf.FORMATS[fmt_id].name.replace("DXT1_ONEBITALPHA", "DXT1_ONE_BIT_ALPHA")
    data = bytearray(_vtf(F[name], mips=False))
    struct.pack_into("<i", data, 52, fmt_id)  # vtfpp writes ASW ids; test the SDK 2013 ones too
    a = decode(bytes(data), "x.vtf", "sourcepp")[1]
    b = decode(bytes(data), "x.vtf", "srctools")[1]
    assert a.shape == b.shape
    # ATI2N's z is derived from x and y (unbounded slope near z = 0): compare what is stored
    channels = [0, 1, 3] if name == "ATI2N" else [0, 1, 2, 3]
    assert np.abs(a - b)[..., channels].max() <= 1 / 255 + 1e-6


# --- VPK ------------------------------------------------------------------------------------------


def _vpk(folder: Path, name: str = "pak01") -> tuple[Path, bytes]:
    payload = np.random.default_rng(1).integers(0, 256, 1000, np.uint8).tobytes()
    path = folder / f"{name}_dir.vpk"
    pack = vpkpp.VPK.create(str(path))
    pack.add_entry_from_mem("materials/a.vtf", payload)
    pack.bake("", vpkpp.BakeOptions())
    return path, payload


def _entry_field(data: bytes) -> int:
    """Offset of the directory entry of materials/a.vtf (after its name): CRC, preload, index,
    offset, length, terminator."""
    return data.index(b"a\x00", data.index(b"materials\x00")) + 2


VPK_MUTATIONS = {
    "signature": lambda d, e: b"\x00" * 4 + d[4:],
    "version_3": lambda d, e: d[:4] + struct.pack("<I", 3) + d[8:],
    "tree_huge": lambda d, e: d[:8] + struct.pack("<I", 0x7FFFFFFF) + d[12:],
    "sections_huge": lambda d, e: d[:12] + struct.pack("<I", 0x7FFFFFFF) + d[16:],
    "cut_header": lambda d, e: d[:10],
    "cut_tree": lambda d, e: d[: e - 4],
    "empty": lambda d, e: b"",
    "length_2gib": lambda d, e: d[: e + 12] + struct.pack("<I", 0x7FFFFFF0) + d[e + 16 :],
    "length_4gib": lambda d, e: d[: e + 12] + struct.pack("<I", 0xFFFFFFFF) + d[e + 16 :],
    "offset_huge": lambda d, e: d[: e + 8] + struct.pack("<I", 0xFFFFFF00) + d[e + 12 :],
    "archive_999": lambda d, e: d[: e + 6] + struct.pack("<H", 999) + d[e + 8 :],
    "archive_in_dir": lambda d, e: d[: e + 6] + struct.pack("<H", 0x7FFF) + d[e + 8 :],
    "preload_max": lambda d, e: d[: e + 4] + struct.pack("<H", 0xFFFF) + d[e + 6 :],
    "terminator": lambda d, e: d[: e + 16] + b"\x12\x34" + d[e + 18 :],
    "random_tree": lambda d, e: d[:28] + np.random.default_rng(2).integers(0, 256, len(d) - 28, np.uint8).tobytes(),
}


@pytest.mark.parametrize("mutation", sorted(VPK_MUTATIONS))
def test_corrupt_vpk_is_a_named_warning(tmp_path, mutation):
    good, payload = _vpk(tmp_path)
    data = good.read_bytes()
    bad = tmp_path / "bad_dir.vpk"
    bad.write_bytes(VPK_MUTATIONS[mutation](data, _entry_field(data)))
    (tmp_path / "bad_000.vpk").write_bytes((tmp_path / "pak01_000.vpk").read_bytes())
    fs = GameFileSystem([bad])
    try:
        got = fs.read("materials/a.vtf")
    except SourcePhongError:
        return
    assert got is None or got == payload or len(got) <= 1000 + 0xFFFF
    if got is None:
        assert fs.warnings and all(str(bad) in w for w in fs.warnings), fs.warnings


def test_vpk_entry_longer_than_its_archive_is_not_allocated(tmp_path):
    good, _ = _vpk(tmp_path)
    data = good.read_bytes()
    e = _entry_field(data)
    good.write_bytes(VPK_MUTATIONS["length_2gib"](data, e))
    fs = GameFileSystem([good])
    assert fs.find("materials/a.vtf") is not None
    assert fs.read("materials/a.vtf") is None
    assert any("claims 2147483632 bytes" in w for w in fs.warnings)


def test_corrupt_vpk_root_is_named_when_mounted(tmp_path):
    bad = tmp_path / "broken_dir.vpk"
    bad.write_bytes(struct.pack("<III", 0x55AA1234, 2, 1 << 30) + bytes(16))
    fs = GameFileSystem([bad])
    assert fs.warnings == [f"{bad}: corrupt VPK: its header claims {28 + (1 << 30)} bytes, the file has 28; "
                           "not searched"]


@pytest.mark.parametrize(
    "content, expect",
    [
        (np.random.default_rng(3).integers(0, 256, 300, np.uint8).tobytes(), "binary data"),
        (b"", "no 'GameInfo' block"),
        (b'"GameInfo" { "FileSystem" { "SearchPaths" { "game" "|gameinfo_path|." ', "syntax problem"),
        (b"\xff\xfe" + "GameInfo { }".encode("utf-16-le"), None),
        (b'"Other" { }', "no 'GameInfo' block"),
    ],
    ids=["binary", "empty", "unclosed", "utf16", "no_gameinfo"],
)
def test_broken_gameinfo_is_a_named_warning(tmp_path, content, expect):
    game = tmp_path / "mod"
    game.mkdir()
    (game / "gameinfo.txt").write_bytes(content)
    fs = GameFileSystem([], game=game)
    if expect is None:
        assert fs.warnings == []
    else:
        assert len(fs.warnings) == 1 and expect in fs.warnings[0] and "gameinfo.txt" in fs.warnings[0]


def test_gameinfo_problems_reach_the_material_warnings(tmp_path):
    from source_phong_addon.core.vmt import read_vmt

    game = tmp_path / "mod"
    (game / "materials").mkdir(parents=True)
    (game / "gameinfo.txt").write_bytes(b"\x00\x01\x02garbage\x03\x04")
    vmt = game / "materials" / "m.vmt"
    vmt.write_text("VertexLitGeneric { $basetexture x }")
    mat = read_vmt(vmt, fs=GameFileSystem.for_vmt(vmt, game=game))
    assert any(w.startswith("search path: ") and "gameinfo.txt" in w for w in mat.warnings)


def test_image_memory_is_checked_before_reading_pixels(monkeypatch):
    from source_phong_addon.core import images
    from source_phong_addon.core.oiio import openimageio

    if openimageio() is None:
        pytest.skip("OpenImageIO is not available in this environment")
    png = Path(__file__).resolve().parents[2] / "sample_vmts/materials/models/sample/derived/base_checker.png"
    px, _ = images.read_image(png)
    h, w = px.shape[1:3]
    monkeypatch.setattr(vtf, "MAX_DECODED_BYTES", w * h * 16)  # less than OIIO's copy plus ours
    with pytest.raises(images.ImageError, match=rf"base_checker.png: cannot read image: decoding {w}x{h}x\d needs"):
        images.read_image(png)


def test_a_vpk_root_is_opened_when_mounted(tmp_path):
    """A VPK given as a root whose directory is garbage is named at once, not at a lookup."""
    good, _ = _vpk(tmp_path)
    data = good.read_bytes()
    bad = tmp_path / "garbage_dir.vpk"
    bad.write_bytes(VPK_MUTATIONS["random_tree"](data, _entry_field(data)))
    first = GameFileSystem([bad]).warnings
    assert first and first[0].startswith(f"{bad}: corrupt VPK")
    assert GameFileSystem([bad]).warnings == first  # a second file system: the same, from the cache
