"""VTF files: header validation in pure Python, then decoding of mip 0 to float32 RGBA.

Nothing reaches a native decoder before ``read_header`` has checked, against the file's length,
everything the decoder would trust: the signature, version 7.0–7.5, the header size, the image
size (1..16384), the frame/face/depth/mip counts, the format id, the resource directory (7.3+)
and that every byte of image data the header claims is present. A file that fails raises
``VTFError(path, reason)``. Decoded pixels are at most 16 bytes per texel of the data the file
holds (float32 RGBA), so the allocation is bounded by the file size (DXT1: 32x the bytes), and
by ``MAX_DECODED_BYTES``, checked before the pixels are allocated.

Decoding (``decode``): sourcepp's vtfpp where it is installed (``backend="sourcepp"``: its
pixel-format conversion runs on the mip-0 bytes ``read_header`` located, in row chunks on a few
threads), else srctools.vtf (``backend="srctools"``, e.g. macOS where sourcepp has no wheel; it
is also the independent decoder of the tests; ATI1N/ATI2N, which srctools lacks or
half-implements, the float formats, which it reads as metadata only, and RGBX8888, which it does
not know, decode there with numpy: both backends decode every format in ``FORMATS``). 8-bit and
block-compressed formats (DXT1/3/5, ATI1N/ATI2N, the 8-bit formats, BLUESCREEN) decode through
RGBA8888 and are scaled by 1/255; the float and 16-bit formats (RGBA16161616F, RGBA16161616,
R32F, RGB323232F, RGBA32323232F, RG1616F, RG3232F, RGBA1010102) decode to float32 directly, HDR
values above 1 kept. Alpha stays as stored (VTFs hold straight, unpremultiplied alpha).

The result has the shape (frames, faces, H, W, 4): faces is 6 for cubemaps (Source order: right
+X, left -X, back +Y, front -Y, up +Z, down -Z; the 7.1–7.4 sphere map face is dropped), 1
otherwise. Volume textures (depth > 1) decode slice 0.

Where decoders (and the engine) disagree, the result follows the engine's D3D9 sampling and is
the same from both backends (``_engine_conventions``): A8 reads (0, 0, 0, a); the X formats
(BGRX8888, BGRX5551, RGBX8888, UVLX8888) read alpha 1; a BLUESCREEN texel of pure blue is
(0, 0, 0, 0); ARGB8888 is stored G, B, A, R in byte order (as VTFLib, VTFEdit and srctools read
it; sourcepp reads it literally). The signed formats (UV88, UVWQ8888, UVLX8888) come back as
their unsigned bytes / 255, the raw data, as both decoders give them.

Format ids 37/38 are ATI2N/ATI1N as in SDK 2013's ``imageformat.h`` (srctools does the same);
ASW and later renumbered them 34/35, which are accepted too. The formats ASW added at 30–32 and
36 are accepted with their ASW meaning (SDK 2013 has only unused depth formats there).
"""

from __future__ import annotations

import io
import os
import struct
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from .errors import SourcePhongError
from .params import ColourSpace, vec3
from .texture import Texture

__all__ = [
    "FLAG",
    "FORMATS",
    "MAX_DECODED_BYTES",
    "MAX_SIZE",
    "VTFError",
    "check_decoded_size",
    "VTFHeader",
    "decode",
    "have_sourcepp",
    "load_texture",
    "read_header",
]

MAX_SIZE = 16384  # the engine's largest texture side; anything larger is refused before any allocation
MAX_RESOURCES = 32  # MAX_RSRC_DICTIONARY_ENTRIES in SDK 2013 vtf.h
MAX_HEADER = 80 + 8 * MAX_RESOURCES + 16  # the 7.3+ header with a full directory, plus padding
# Decoded float32 RGBA (16 bytes a texel, every frame and face of mip 0) above this is refused
# before anything is allocated: 2 GiB holds an 8192x8192 texture with 16 frames, or a 4096
# cubemap with 4; the engine's own limit (16384 per side) would allow 4 GiB a face.
MAX_DECODED_BYTES = 2 << 30

# VTF flags (SDK 2013 public/vtf/vtf.h). SRGB is bit 6 in that lineage (7.5 CS:GO moved it).
FLAG = {
    "POINTSAMPLE": 0x1,
    "TRILINEAR": 0x2,
    "CLAMPS": 0x4,
    "CLAMPT": 0x8,
    "ANISOTROPIC": 0x10,
    "HINT_DXT5": 0x20,
    "SRGB": 0x40,
    "NORMAL": 0x80,
    "NOMIP": 0x100,
    "NOLOD": 0x200,
    "ALL_MIPS": 0x400,
    "PROCEDURAL": 0x800,
    "ONEBITALPHA": 0x1000,
    "EIGHTBITALPHA": 0x2000,
    "ENVMAP": 0x4000,
    "RENDERTARGET": 0x8000,
    "DEPTHRENDERTARGET": 0x10000,
    "NODEBUGOVERRIDE": 0x20000,
    "SINGLECOPY": 0x40000,
    "NODEPTHBUFFER": 0x800000,
    "CLAMPU": 0x2000000,
    "VERTEXTEXTURE": 0x4000000,
    "SSBUMP": 0x8000000,
    "BORDER": 0x20000000,
}


@dataclass(frozen=True)
class _Format:
    name: str
    size: int  # bytes per texel, or per 4x4 block when ``block``
    block: bool = False
    float: bool = False  # decode to float32 directly (HDR / >8-bit)


# id -> format. P8 (7) was never implemented by Valve; NULL (33) and the console formats are
# not valid in PC files; both are refused as unknown.
FORMATS: dict[int, _Format] = {
    0: _Format("RGBA8888", 4),
    1: _Format("ABGR8888", 4),
    2: _Format("RGB888", 3),
    3: _Format("BGR888", 3),
    4: _Format("RGB565", 2),
    5: _Format("I8", 1),
    6: _Format("IA88", 2),
    8: _Format("A8", 1),
    9: _Format("RGB888_BLUESCREEN", 3),
    10: _Format("BGR888_BLUESCREEN", 3),
    11: _Format("ARGB8888", 4),
    12: _Format("BGRA8888", 4),
    13: _Format("DXT1", 8, block=True),
    14: _Format("DXT3", 16, block=True),
    15: _Format("DXT5", 16, block=True),
    16: _Format("BGRX8888", 4),
    17: _Format("BGR565", 2),
    18: _Format("BGRX5551", 2),
    19: _Format("BGRA4444", 2),
    20: _Format("DXT1_ONEBITALPHA", 8, block=True),
    21: _Format("BGRA5551", 2),
    22: _Format("UV88", 2),
    23: _Format("UVWQ8888", 4),
    24: _Format("RGBA16161616F", 8, float=True),
    25: _Format("RGBA16161616", 8, float=True),
    26: _Format("UVLX8888", 4),
    27: _Format("R32F", 4, float=True),
    28: _Format("RGB323232F", 12, float=True),
    29: _Format("RGBA32323232F", 16, float=True),
    30: _Format("RG1616F", 4, float=True),  # ASW+
    31: _Format("RG3232F", 8, float=True),  # ASW+
    32: _Format("RGBX8888", 4),  # ASW+
    34: _Format("ATI2N", 16, block=True),  # ASW+ numbering
    35: _Format("ATI1N", 8, block=True),  # ASW+ numbering
    36: _Format("RGBA1010102", 4, float=True),  # ASW+
    37: _Format("ATI2N", 16, block=True),  # SDK 2013 numbering
    38: _Format("ATI1N", 8, block=True),  # SDK 2013 numbering
}

_NO_LOW_RES = (-1, 33)  # IMAGE_FORMAT_UNKNOWN; 33 (ASW's NULL) is what vtfpp writes for "none"
_TAG_LOW_RES = b"\x01\x00\x00"
_TAG_HIGH_RES = b"\x30\x00\x00"
_RES_NO_DATA = 0x02  # resource flag: the 4 bytes are the value, no data block elsewhere


class VTFError(SourcePhongError):
    """A VTF that is refused or cannot be decoded; names the file and the reason."""

    def __init__(self, path: str, reason: str) -> None:
        super().__init__(f"invalid VTF: {reason}", path)
        self.reason = reason


@dataclass(frozen=True)
class VTFHeader:
    path: str
    version: tuple[int, int]
    header_size: int
    width: int
    height: int
    flags: int
    frames: int
    first_frame: int
    reflectivity: tuple[float, float, float]
    bumpmap_scale: float
    format_id: int
    mip_count: int
    low_format_id: int
    low_width: int
    low_height: int
    depth: int
    faces: int  # as stored (7 with a sphere map)
    high_res_offset: int
    resources: tuple[tuple[bytes, int, int], ...] = ()  # (tag, flags, data/offset), 7.3+

    @property
    def format(self) -> str:
        return FORMATS[self.format_id].name

    @property
    def is_cubemap(self) -> bool:
        return bool(self.flags & FLAG["ENVMAP"])

    def has(self, flag: str) -> bool:
        return bool(self.flags & FLAG[flag])

    def mip_size(self, mip: int) -> tuple[int, int, int]:
        """(width, height, depth) of a mip level."""
        return max(self.width >> mip, 1), max(self.height >> mip, 1), max(self.depth >> mip, 1)

    def mip0_offset(self, frame: int = 0, face: int = 0) -> int:
        """Byte offset of mip 0, ``frame``, ``face``, slice 0 (mips are stored smallest first)."""
        fmt = FORMATS[self.format_id]
        off = self.high_res_offset
        for mip in range(self.mip_count - 1, 0, -1):
            w, h, d = self.mip_size(mip)
            off += self.frames * self.faces * d * _image_bytes(fmt, w, h)
        return off + (frame * self.faces + face) * self.depth * _image_bytes(fmt, self.width, self.height)


def _image_bytes(fmt: _Format, width: int, height: int) -> int:
    if fmt.block:
        return max(1, (width + 3) // 4) * max(1, (height + 3) // 4) * fmt.size
    return width * height * fmt.size


def _high_res_bytes(fmt: _Format, w: int, h: int, depth: int, mips: int, frames: int, faces: int) -> int:
    total = 0
    for mip in range(mips):
        total += frames * faces * max(depth >> mip, 1) * _image_bytes(fmt, max(w >> mip, 1), max(h >> mip, 1))
    return total


def _faces(flags: int, minor: int) -> int:
    """Cubemaps store 7 faces (6 + sphere map) in 7.1–7.4 and 6 in 7.0 and 7.5, as vtfpp reads them."""
    if not flags & FLAG["ENVMAP"]:
        return 1
    return 7 if 1 <= minor <= 4 else 6


def read_header(data: bytes, path: str = "<vtf>") -> VTFHeader:
    """Validate a VTF's header against its length; raise ``VTFError`` naming the first problem.

    In the order the engine's loader reads it: signature and version, the image fields, the
    low-res thumbnail, the resource dictionary (7.3+), then the length of the image data."""
    n = len(data)
    major, minor, header_size = _check_version(data, path)
    width, height, flags, frames, first_frame = struct.unpack_from("<HHIHH", data, 16)
    reflectivity = struct.unpack_from("<3f", data, 32)
    (bumpmap_scale,) = struct.unpack_from("<f", data, 48)
    fmt_id, mips, low_fmt_id, low_w, low_h = struct.unpack_from("<iBiBB", data, 52)
    depth = struct.unpack_from("<H", data, 63)[0] if minor >= 2 else 1
    depth, faces = _check_image(path, minor, width, height, flags, frames, fmt_id, mips, depth)
    low_bytes = _low_res_bytes(path, low_fmt_id, low_w, low_h)
    fmt = FORMATS[fmt_id]
    high_bytes = _high_res_bytes(fmt, width, height, depth, mips, frames, faces)
    resources: tuple[tuple[bytes, int, int], ...] = ()
    if minor < 3:
        high_off = header_size + low_bytes
    else:
        high_off, resources = _read_resources(data, path, header_size, low_bytes)
    if high_off + high_bytes > n:
        raise VTFError(
            path,
            f"data shorter than the header claims: {fmt.name} {width}x{height}, {mips} mips, "
            f"{frames} frames, {faces} faces, depth {depth} need {high_bytes} bytes at offset "
            f"{high_off}, the file has {n - high_off if n > high_off else 0}",
        )
    return VTFHeader(
        path=path,
        version=(major, minor),
        header_size=header_size,
        width=width,
        height=height,
        flags=flags,
        frames=frames,
        first_frame=first_frame,
        reflectivity=vec3(reflectivity),
        bumpmap_scale=float(bumpmap_scale),
        format_id=fmt_id,
        mip_count=mips,
        low_format_id=low_fmt_id,
        low_width=low_w,
        low_height=low_h,
        depth=depth,
        faces=faces,
        high_res_offset=high_off,
        resources=resources,
    )


def _check_version(data: bytes, path: str) -> tuple[int, int, int]:
    """Signature, version 7.0-7.5 and a header size that fits the file: (major, minor, size)."""
    n = len(data)
    if n < 4 or data[:4] != b"VTF\0":
        raise VTFError(path, f"bad signature {bytes(data[:4])!r} (expected b'VTF\\x00')")
    if n < 64:
        raise VTFError(path, f"truncated header: {n} bytes, a VTF header is at least 64")
    major, minor, header_size = struct.unpack_from("<III", data, 4)
    if major != 7 or not 0 <= minor <= 5:
        raise VTFError(path, f"version {major}.{minor} is not supported (expected 7.0-7.5)")
    min_header = 64 if minor < 2 else 80
    if minor >= 3:
        min_header = 80  # + 8 per resource, checked with the resources
    if not min_header <= header_size <= MAX_HEADER:
        raise VTFError(path, f"header size {header_size} is outside {min_header}..{MAX_HEADER} for 7.{minor}")
    if header_size > n:
        raise VTFError(path, f"header size {header_size} is larger than the file ({n} bytes)")
    return major, minor, header_size


def _check_image(path: str, minor: int, width: int, height: int, flags: int, frames: int, fmt_id: int,
                 mips: int, depth: int) -> tuple[int, int]:
    """The high-res image fields: size, format, frames, depth, faces, mip count; (depth, faces)."""
    if not (1 <= width <= MAX_SIZE and 1 <= height <= MAX_SIZE):
        raise VTFError(path, f"image size {width}x{height} is outside 1..{MAX_SIZE}")
    if fmt_id not in FORMATS:
        raise VTFError(path, f"unknown image format id {fmt_id}")
    if frames < 1:
        raise VTFError(path, "frame count is 0")
    depth = max(depth, 1)  # 7.2+ writers store 0 for "flat" (as srctools and vtfpp read it)
    if depth > MAX_SIZE:
        raise VTFError(path, f"depth {depth} is outside 1..{MAX_SIZE}")
    faces = _faces(flags, minor)
    if faces > 1 and depth > 1:
        raise VTFError(path, "a cubemap cannot also be a volume texture (depth > 1)")
    max_mips = max(width, height, depth).bit_length()  # floor(log2) + 1
    if not 1 <= mips <= max_mips:
        raise VTFError(path, f"mip count {mips} is outside 1..{max_mips} for {width}x{height}")
    return depth, faces


def _low_res_bytes(path: str, low_fmt_id: int, low_w: int, low_h: int) -> int:
    """Bytes of the low-res thumbnail (0 when there is none), after checking its format and size."""
    if low_fmt_id in _NO_LOW_RES:
        return 0
    if low_fmt_id not in FORMATS:
        raise VTFError(path, f"unknown low-res image format id {low_fmt_id}")
    if not (low_w <= 16 and low_h <= 16):
        raise VTFError(path, f"low-res image {low_w}x{low_h} is larger than 16x16")
    return _image_bytes(FORMATS[low_fmt_id], low_w, low_h) if low_w and low_h else 0


def _read_resources(
    data: bytes, path: str, header_size: int, low_bytes: int
) -> tuple[int, tuple[tuple[bytes, int, int], ...]]:
    """The 7.3+ resource dictionary: (offset of the high-res image, every (tag, flags, value)).
    Each resource with data must lie inside the file; the images must lie past the header."""
    n = len(data)
    (num_res,) = struct.unpack_from("<I", data, 68)
    if num_res > MAX_RESOURCES:
        raise VTFError(path, f"{num_res} resources (at most {MAX_RESOURCES})")
    if 80 + 8 * num_res > header_size:
        raise VTFError(path, f"{num_res} resources do not fit in the header size {header_size}")
    high_off = low_off = -1
    resources: list[tuple[bytes, int, int]] = []
    seen: set[bytes] = set()
    for i in range(num_res):
        tag, rflags, value = struct.unpack_from("<3sBI", data, 80 + 8 * i)
        if tag in seen:
            raise VTFError(path, f"duplicate resource {tag!r}")
        seen.add(tag)
        resources.append((tag, rflags, value))
        if tag == _TAG_HIGH_RES:
            high_off = value
        elif tag == _TAG_LOW_RES:
            low_off = value
        elif not rflags & _RES_NO_DATA:
            if value < header_size or value + 4 > n:
                raise VTFError(path, f"resource {tag!r} at offset {value} lies outside the file ({n} bytes)")
            (size,) = struct.unpack_from("<I", data, value)
            if value + 4 + size > n:
                raise VTFError(path, f"resource {tag!r} claims {size} bytes at {value}; the file has {n}")
    if high_off < 0:
        raise VTFError(path, "no high-resolution image resource")
    if low_bytes:
        if low_off < 0:
            raise VTFError(path, "a low-res format is set but there is no low-res image resource")
        if low_off < header_size or low_off + low_bytes > n:
            raise VTFError(path, f"low-res image ({low_bytes} bytes at {low_off}) lies outside the file ({n})")
    if high_off < header_size:
        raise VTFError(path, f"image data offset {high_off} lies inside the header ({header_size} bytes)")
    return high_off, tuple(resources)


def check_decoded_size(path: str, width: int, height: int, frames: int = 1, faces: int = 1) -> int:
    """Bytes of the float32 RGBA image (width x height x frames x faces x 16), checked against
    ``MAX_DECODED_BYTES`` before it is allocated; raises ``VTFError`` naming the limit."""
    need = width * height * frames * faces * 16
    if need > MAX_DECODED_BYTES:
        raise VTFError(
            path,
            f"decoding {width}x{height} x {frames} frame(s) x {faces} face(s) needs {need} bytes of float32 "
            f"RGBA, more than the limit of {MAX_DECODED_BYTES >> 20} MiB",
        )
    return need


def have_sourcepp() -> bool:
    try:
        from sourcepp import vtfpp  # noqa: F401
    except ImportError:
        return False
    return True


_INV255 = np.float32(1.0 / 255.0)


def _rgba8_to_float(buf: bytes | memoryview, h: int, w: int, out: np.ndarray) -> None:
    np.multiply(np.frombuffer(buf, np.uint8).reshape(h, w, 4), _INV255, out=out, dtype=np.float32)


def _engine_conventions(fmt: str, px: np.ndarray) -> None:
    """Resolve the formats where decoders differ, in place (see the module docstring)."""
    if fmt == "A8":
        px[..., :3] = 0.0  # D3DFMT_A8 samples as (0, 0, 0, a)
    elif fmt in ("BGRX8888", "BGRX5551", "RGBX8888", "UVLX8888"):
        px[..., 3] = 1.0  # the X channel is padding; D3D reads alpha 1
    elif fmt.endswith("_BLUESCREEN"):
        px[..., :3] *= px[..., 3:4] > 0  # a keyed-out (alpha 0) texel is transparent black


_CHUNK_TEXELS = 1 << 18  # rows are converted in chunks of about this many texels, in threads
_POOL: ThreadPoolExecutor | None = None


def _pool() -> ThreadPoolExecutor:
    global _POOL
    if _POOL is None:
        _POOL = ThreadPoolExecutor(max(1, min(4, os.cpu_count() or 1)), thread_name_prefix="vtf")
    return _POOL


def _decode_sourcepp(data: bytes, hdr: VTFHeader, out: np.ndarray) -> None:
    """vtfpp's pixel-format conversion on the validated mip-0 data of each frame and face.

    ``read_header`` has already located every image, so vtfpp only converts pixel data (the
    same code ``vtfpp.VTF.get_image_data_as`` runs), in row chunks on a few threads: the
    conversion releases the GIL, and chunks keep the buffers in cache.
    """
    from sourcepp import vtfpp

    fmt = FORMATS[hdr.format_id]
    src = vtfpp.ImageFormat[fmt.name.replace("DXT1_ONEBITALPHA", "DXT1_ONE_BIT_ALPHA")]
    target = vtfpp.ImageFormat.RGBA32323232F if fmt.float else vtfpp.ImageFormat.RGBA8888
    convert = vtfpp.ImageConversion.convert_image_data_to_format
    h, w = hdr.height, hdr.width
    step = 4 if fmt.block else 1
    rows = max(step, (_CHUNK_TEXELS // w) // step * step)
    if fmt.block and (h % 4 or w % 4):
        rows = h  # a partial block row or column: convert the image in one piece
    row_bytes = _image_bytes(fmt, w, 4) // 4 if fmt.block else w * fmt.size  # exact for w % 4 == 0

    jobs = []
    for frame in range(hdr.frames):
        for face in range(out.shape[1]):
            base = hdr.mip0_offset(frame, face)
            for y0 in range(0, h, rows):
                jobs.append((frame, face, base, y0, min(rows, h - y0)))

    def run(job: tuple[int, int, int, int, int]) -> None:
        frame, face, base, y0, n = job
        if n == h:
            raw = data[base : base + _image_bytes(fmt, w, h)]
        else:
            raw = data[base + y0 * row_bytes : base + (y0 + n) * row_bytes]
        buf = convert(raw, src, target, w, n)
        dst = out[frame, face, y0 : y0 + n]
        if len(buf) != w * n * (16 if fmt.float else 4):
            raise VTFError(hdr.path, f"sourcepp converted {len(buf)} bytes for frame {frame} face {face}")
        if fmt.float:
            dst[...] = np.frombuffer(buf, np.float32).reshape(n, w, 4)
        else:
            _rgba8_to_float(buf, n, w, dst)

    if len(jobs) == 1 or w * h < 2 * _CHUNK_TEXELS:
        for job in jobs:
            run(job)
    else:
        for _ in _pool().map(run, jobs):
            pass
    if fmt.name == "ARGB8888":
        # vtfpp reads bytes (A, R, G, B); the files hold (G, B, A, R): R=s2, G=s3, B=s0, A=s1.
        out[:] = out[..., [2, 3, 0, 1]]


def _decode_raw_float(data: bytes, hdr: VTFHeader, out: np.ndarray) -> None:
    """numpy decoder of the float/16-bit formats (srctools reads only their metadata)."""
    fmt = FORMATS[hdr.format_id]
    h, w = hdr.height, hdr.width
    n = w * h
    for frame in range(hdr.frames):
        for face in range(out.shape[1]):
            off = hdr.mip0_offset(frame, face)
            dst = out[frame, face].reshape(n, 4)
            dst[:] = (0.0, 0.0, 0.0, 1.0)
            if fmt.name == "RGBA16161616F":
                dst[:] = np.frombuffer(data, "<f2", n * 4, off).reshape(n, 4)
            elif fmt.name == "RGBA16161616":
                dst[:] = np.frombuffer(data, "<u2", n * 4, off).reshape(n, 4) / np.float32(65535)
            elif fmt.name == "RGBA32323232F":
                dst[:] = np.frombuffer(data, "<f4", n * 4, off).reshape(n, 4)
            elif fmt.name == "RGB323232F":
                dst[:, :3] = np.frombuffer(data, "<f4", n * 3, off).reshape(n, 3)
            elif fmt.name == "R32F":
                dst[:, 0] = np.frombuffer(data, "<f4", n, off)
            elif fmt.name == "RG1616F":
                dst[:, :2] = np.frombuffer(data, "<f2", n * 2, off).reshape(n, 2)
            elif fmt.name == "RG3232F":
                dst[:, :2] = np.frombuffer(data, "<f4", n * 2, off).reshape(n, 2)
            elif fmt.name == "RGBA1010102":
                v = np.frombuffer(data, "<u4", n, off)
                for c in range(3):
                    dst[:, c] = ((v >> (10 * c)) & 0x3FF) / np.float32(1023)
                dst[:, 3] = (v >> 30) / np.float32(3)
            else:  # pragma: no cover - FORMATS and this list are kept in step
                raise VTFError(hdr.path, f"no fallback decoder for {fmt.name}")


def _bc4(blocks: np.ndarray, bw: int, bh: int, w: int, h: int) -> np.ndarray:
    """BC4 (one ATI1N channel): (bh*bw, 8) uint8 blocks -> (h, w) float32 in 0..1."""
    e0 = blocks[:, 0].astype(np.float32)
    e1 = blocks[:, 1].astype(np.float32)
    bits = np.zeros(len(blocks), np.uint64)
    for i in range(6):
        bits |= blocks[:, 2 + i].astype(np.uint64) << np.uint64(8 * i)
    idx = (bits[:, None] >> (np.arange(16, dtype=np.uint64) * np.uint64(3))) & np.uint64(7)
    pal = np.empty((len(blocks), 8), np.float32)
    pal[:, 0], pal[:, 1] = e0, e1
    six = (e0 > e1)[:, None]  # 6 interpolated values, else 4 plus 0 and 255
    i7 = np.arange(1, 7, dtype=np.float32)
    i5 = np.arange(1, 5, dtype=np.float32)
    p7 = ((7 - i7) * e0[:, None] + i7 * e1[:, None]) / 7
    p5 = np.concatenate([((5 - i5) * e0[:, None] + i5 * e1[:, None]) / 5, np.tile([0.0, 255.0], (len(blocks), 1))], 1)
    pal[:, 2:] = np.where(six, p7, p5)
    v = np.round(np.take_along_axis(pal, idx.astype(np.intp), 1)) / np.float32(255)
    return v.reshape(bh, bw, 4, 4).transpose(0, 2, 1, 3).reshape(bh * 4, bw * 4)[:h, :w]


def _decode_ati(data: bytes, hdr: VTFHeader, out: np.ndarray) -> None:
    """numpy ATI1N/ATI2N decoder with vtfpp's channel conventions (srctools lacks ATI1N).

    ATI1N reads (v, v, v, 1); ATI2N (D3D9 "ATI2") stores the green block first and reads
    (x, y, sqrt(max(0, 1 - (2x-1)^2 - (2y-1)^2)), 1), the blue channel being the unsigned z.
    """
    fmt = FORMATS[hdr.format_id]
    h, w = hdr.height, hdr.width
    bw, bh = max(1, (w + 3) // 4), max(1, (h + 3) // 4)
    for frame in range(hdr.frames):
        for face in range(out.shape[1]):
            raw = np.frombuffer(data, np.uint8, bw * bh * fmt.size, hdr.mip0_offset(frame, face))
            dst = out[frame, face]
            dst[..., 3] = 1.0
            if fmt.name == "ATI1N":
                dst[..., :3] = _bc4(raw.reshape(-1, 8), bw, bh, w, h)[..., None]
            else:
                blocks = raw.reshape(-1, 16)
                x = _bc4(blocks[:, 8:], bw, bh, w, h)
                y = _bc4(blocks[:, :8], bw, bh, w, h)
                dst[..., 0], dst[..., 1] = x, y
                z = np.sqrt(np.clip(1 - (2 * x - 1) ** 2 - (2 * y - 1) ** 2, 0, 1))
                dst[..., 2] = np.round(z * 255) / np.float32(255)


def _decode_raw_rgba8(data: bytes, hdr: VTFHeader, out: np.ndarray) -> None:
    """numpy decoder of the 4-byte R, G, B, A/X formats srctools does not know (RGBX8888, ASW)."""
    h, w = hdr.height, hdr.width
    for frame in range(hdr.frames):
        for face in range(out.shape[1]):
            off = hdr.mip0_offset(frame, face)
            _rgba8_to_float(memoryview(data)[off : off + w * h * 4], h, w, out[frame, face])


_NUMPY_RGBA8 = frozenset({"RGBX8888"})  # formats the srctools path decodes with numpy instead


def _decode_srctools(data: bytes, hdr: VTFHeader, out: np.ndarray) -> None:
    fmt = FORMATS[hdr.format_id]
    if fmt.float:
        _decode_raw_float(data, hdr, out)
        return
    if fmt.name in ("ATI1N", "ATI2N"):
        _decode_ati(data, hdr, out)
        return
    if fmt.name in _NUMPY_RGBA8:
        _decode_raw_rgba8(data, hdr, out)
        return
    from srctools import vtf as st_vtf

    if hdr.low_format_id == 33:  # srctools knows only -1 for "no low-res image"
        patched = bytearray(data)
        struct.pack_into("<i", patched, 57, -1)
        data = bytes(patched)

    h, w = hdr.height, hdr.width
    # Broad on purpose, around srctools' calls only: its pure-Python reader fails on a file it does
    # not expect (e.g. a 7.0 cubemap, which it reads with 7 faces) with whatever its parsing hits
    # (ValueError, struct.error, IndexError, KeyError, ...); each is this file's problem.
    try:
        vtf = st_vtf.VTF.read(io.BytesIO(data))
    except Exception as exc:
        raise VTFError(hdr.path, f"srctools cannot decode it: {exc!r}") from exc
    sides = st_vtf.CUBES if hdr.is_cubemap else None
    for frame in range(hdr.frames):
        for face in range(out.shape[1]):
            try:
                img = vtf.get(frame=frame, side=sides[face]) if sides else vtf.get(frame=frame)
                img.load()
            except Exception as exc:  # as above: srctools on a file it does not expect
                raise VTFError(hdr.path, f"srctools cannot decode it: {exc!r}") from exc
            # Frame keeps its RGBA8888 pixels in an array('B'); its __buffer__ needs Python 3.12.
            _rgba8_to_float(img._data, h, w, out[frame, face])


def decode(data: bytes, path: str = "<vtf>", backend: str = "auto") -> tuple[VTFHeader, np.ndarray]:
    """Validate, then decode mip 0 of every frame (and cubemap face) to float32 RGBA.

    Returns (header, pixels) with pixels of shape (frames, faces, H, W, 4), faces 6 for a
    cubemap and 1 otherwise. ``backend``: "auto" (sourcepp if installed), "sourcepp", "srctools".
    """
    hdr = read_header(data, path)
    if backend == "auto":
        backend = "sourcepp" if have_sourcepp() else "srctools"
    faces = 6 if hdr.is_cubemap else 1  # the sphere map (7th face) is not used by the engine
    check_decoded_size(path, hdr.width, hdr.height, hdr.frames, faces)
    out = np.empty((hdr.frames, faces, hdr.height, hdr.width, 4), np.float32)
    if backend == "sourcepp":
        _decode_sourcepp(data, hdr, out)
    elif backend == "srctools":
        _decode_srctools(data, hdr, out)
    else:
        raise ValueError(f"unknown VTF backend {backend!r}")
    _engine_conventions(hdr.format, out)
    return hdr, out


def load_texture(
    data: bytes,
    source_file: str,
    tex_path: str,
    role: str,
    colour_space: ColourSpace,
    backend: str = "auto",
) -> Texture:
    """Decode a VTF into a ``Texture`` carrying its role, colour space and sampler flags."""
    hdr, px = decode(data, source_file, backend)
    cube = px if hdr.is_cubemap else None
    return Texture(
        path=tex_path,
        role=role,
        colour_space=colour_space,
        pixels=px[:, 0],
        source_file=source_file,
        format=hdr.format,
        clamp_s=hdr.has("CLAMPS"),
        clamp_t=hdr.has("CLAMPT"),
        flags=hdr.flags,
        srgb=hdr.has("SRGB"),
        cube_faces=cube,
    )
