"""Fuzzing VTF header validation and decoding with hypothesis: only VTFError, no crash or hang.

Inputs are real headers (corpus files of each version 7.0–7.5, a vtfpp cubemap, HDR and ATI2N
files) mutated field-wise (dimensions, format ids, counts, resource entries, offsets), byte-wise,
and truncated. Every input goes through ``decode`` (validation, then sourcepp), and the ones the
validator accepts also through the srctools backend. The default run is bounded to a few
seconds (CI). A longer run:

    SOURCE_PHONG_FUZZ_EXAMPLES=20000 .venv-5.0/bin/python -m pytest tests/core/test_fuzz_vtf.py -q

(about 75 s on 2 cores, no failure found; the ``hypothesis`` database in .hypothesis/ keeps any failure).
The same switch sizes the VPK run (byte-mutated and truncated ``_dir.vpk`` files read through
``GameFileSystem``: bounded reads or named warnings); ``SOURCE_PHONG_FUZZ_EXAMPLES=100000`` is the
long run of each format.
"""

from __future__ import annotations

import os
import struct
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from sourcepp import vtfpp

from source_phong_addon.core.vtf import VTFError, decode
from source_phong_addon.harness.corpus import corpus_root

EXAMPLES = int(os.environ.get("SOURCE_PHONG_FUZZ_EXAMPLES", "300"))
REPO = Path(__file__).resolve().parents[2]
FIXTURES = REPO / "tests" / "fixtures" / "corpus"  # shipped: tests/fixtures/SOURCES.md
CORPUS = corpus_root(REPO)

SEEDS = [
    "tpan496__Horde/content/materials/models/horde/gonarch/crown.vtf",  # 7.0 DXT1 128x16
    "tpan496__Horde/content/materials/models/horde/gargantua/garg_eye_chrome.vtf",  # 7.1 BGRA8888
    "redsunservers__VSH-Rewrite/materials/models/player/hwm_saxton_hale/shades/eye-saxxy.vtf",  # 7.2
    "wiremod__wire/materials/beer/wiremod/gate_metal.vtf",  # 7.4 DXT1 16x16
    "TeamSpen210__srctools/tests/test_vtf/hotspot.vtf",  # 7.5 with a hotspot resource
    "momentum-mod__game/mp/game/momentum/materials/vgui/colorpicker_sv.vtf",  # RGBA8888 16x16
]


def _synthetic() -> list[bytes]:
    F = vtfpp.ImageFormat
    out = []
    img = np.random.default_rng(0).integers(0, 256, (8, 8, 4), dtype=np.uint8)
    # 7.0 and 7.1 too: their shorter headers are the ones a corpus seed would otherwise bring
    for fmt, cube, ver in [(F.BGRA8888, True, 4), (F.ATI2N, False, 4), (F.DXT5, False, 5),
                           (F.DXT1, False, 0), (F.BGRA8888, False, 1)]:
        o = vtfpp.VTF.CreationOptions()
        o.output_format = fmt
        o.is_cubemap = cube
        o.version = ver
        out.append(vtfpp.VTF.create(img.tobytes(), F.RGBA8888, 8, 8, o).bake())
    o = vtfpp.VTF.CreationOptions()
    o.output_format = F.RGBA16161616F
    hdr = np.ones((8, 8, 4), np.float32).tobytes()
    out.append(vtfpp.VTF.create(hdr, F.RGBA32323232F, 8, 8, o).bake())
    return out


def _seed_files() -> list[bytes]:
    """Each seed from the shipped fixtures (tests/fixtures/SOURCES.md) or, for those only the full
    corpus has, from the corpus when it is present."""
    out = []
    for p in SEEDS:
        for root in (FIXTURES, CORPUS):
            if root is not None and (root / p).is_file():
                out.append((root / p).read_bytes())
                break
    return out


SEED_DATA = _seed_files() + _synthetic()

# (offset, struct format) of every header field a decoder trusts.
FIELDS = [
    (4, "<I"),  # major
    (8, "<I"),  # minor
    (12, "<I"),  # header size
    (16, "<H"),  # width
    (18, "<H"),  # height
    (20, "<I"),  # flags
    (24, "<H"),  # frames
    (26, "<H"),  # first frame
    (52, "<i"),  # format
    (56, "<B"),  # mips
    (57, "<i"),  # low-res format
    (61, "<B"),  # low-res width
    (62, "<B"),  # low-res height
    (63, "<H"),  # depth
    (68, "<I"),  # resource count
    (80, "<I"),  # resource 0 tag+flags
    (84, "<I"),  # resource 0 offset
    (88, "<I"),  # resource 1 tag+flags
    (92, "<I"),  # resource 1 offset
    (96, "<I"),  # resource 2 tag+flags
    (100, "<I"),  # resource 2 offset
]
INTERESTING = [0, 1, 2, 3, 4, 5, 6, 7, 13, 15, 33, 34, 37, 38, 0x30, 0x4000, 0x7FFF, 0x8000, 0xFFFF,
               16384, 16385, 0x7FFFFFFF, 0xFFFFFFFF, -1]  # fmt: skip


@st.composite
def mutated(draw) -> bytes:
    data = bytearray(draw(st.sampled_from(SEED_DATA)))
    for _ in range(draw(st.integers(0, 4))):
        off, fmt = draw(st.sampled_from(FIELDS))
        if off + struct.calcsize(fmt) > len(data):
            continue
        size = struct.calcsize(fmt)
        lo, hi = (-(2 ** (8 * size - 1)), 2 ** (8 * size - 1) - 1) if fmt[-1].islower() else (0, 2 ** (8 * size) - 1)
        value = draw(st.one_of(st.sampled_from(INTERESTING), st.integers(lo, hi)))
        if not lo <= value <= hi:
            value &= 2 ** (8 * size) - 1
            if fmt[-1].islower() and value > hi:
                value -= 2 ** (8 * size)
        struct.pack_into(fmt, data, off, value)
    for _ in range(draw(st.integers(0, 3))):  # random byte flips anywhere in the first 256 bytes
        i = draw(st.integers(0, min(len(data), 256) - 1))
        data[i] = draw(st.integers(0, 255))
    if draw(st.booleans()):
        data = data[: draw(st.integers(0, len(data)))]
    return bytes(data)


@settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    derandomize=EXAMPLES <= 300,  # CI: the same bounded run every time
)
@given(mutated())
def test_mutated_headers_only_raise_vtf_error(data: bytes):
    try:
        hdr, px = decode(data, "fuzz.vtf")
    except VTFError as exc:
        assert exc.path == "fuzz.vtf" and exc.reason
        return
    # Accepted: pixels are bounded by the data the file holds (so is the work of decoding them)
    # and decode with srctools too (or are refused by it with VTFError).
    assert px.nbytes <= 64 * len(data) + 16 * 4 * 4 * 64, (px.shape, len(data))
    assert px.shape[:3] == (hdr.frames, 6 if hdr.is_cubemap else 1, hdr.height)
    try:
        decode(data, "fuzz.vtf", "srctools")
    except VTFError:
        pass


def test_seeds_decode():
    assert len(SEED_DATA) >= 9
    for data in SEED_DATA:
        decode(data, "seed.vtf")


@pytest.mark.parametrize("n", [0, 3, 4, 12, 63, 64, 79, 80])
def test_tiny_files(n: int):
    for data in SEED_DATA:
        with pytest.raises(VTFError):
            decode(data[:n], "tiny.vtf")


# --- VPK directories: the same switch sets the number of mutated archives ----------------------


def _vpk_seed(folder: Path) -> tuple[Path, bytes]:
    from sourcepp import vpkpp

    payload = bytes(range(256)) * 4
    path = folder / "seed_dir.vpk"
    pack = vpkpp.VPK.create(str(path))
    pack.add_entry_from_mem("materials/a.vtf", payload)
    pack.add_entry_from_mem("materials/b/c.vmt", b"VertexLitGeneric { }")
    pack.bake("", vpkpp.BakeOptions())
    return path, payload


@settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
    derandomize=EXAMPLES <= 300,
)
@given(st.data())
def test_mutated_vpk_reads_bounded_or_warns(tmp_path_factory, data):
    from source_phong_addon.core.errors import SourcePhongError
    from source_phong_addon.core.filesystem import GameFileSystem

    folder = tmp_path_factory.mktemp("vpk")
    seed, payload = _vpk_seed(folder)
    raw = bytearray(seed.read_bytes())
    for _ in range(data.draw(st.integers(1, 6))):
        i = data.draw(st.integers(0, len(raw) - 1))
        raw[i] = data.draw(st.integers(0, 255))
    if data.draw(st.booleans()):
        raw = raw[: data.draw(st.integers(0, len(raw)))]
    bad = folder / "bad_dir.vpk"
    bad.write_bytes(bytes(raw))
    (folder / "bad_000.vpk").write_bytes((folder / "seed_000.vpk").read_bytes())
    fs = GameFileSystem([bad])
    archive = (folder / "bad_000.vpk").stat().st_size + len(raw)
    for name in ("materials/a.vtf", "materials/b/c.vmt"):
        try:
            got = fs.read(name)
        except SourcePhongError:
            continue
        assert got is None or len(got) <= archive  # never more than the archive can hold
    for w in fs.warnings:
        assert w.startswith(str(bad))
