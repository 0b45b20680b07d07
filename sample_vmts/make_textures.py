"""Generate the bundled sample textures: small, deterministic, written as real VTFs (and images).

    .venv-5.0/bin/python sample_vmts/make_textures.py [OUT_DIR]

OUT_DIR defaults to sample_vmts/materials/models/sample (the .vmt files there name these
textures). Every texture is computed with numpy from closed-form patterns (no randomness) and
written uncompressed (BGR888 / BGRA8888) through sourcepp's vtfpp as VTF 7.2 without mips,
thumbnail or computed reflectivity, so the bytes are exactly the pixels below and the same on
every run. The "VTF-derived" copies in ``derived/`` (PNG for base and exponent, TGA for the
normal map) are written through OpenImageIO; their decoded pixels equal the VTFs'.

Conventions (spec §1.1, §2.14): base textures carry the SRGB flag (0x40) and are sRGB-encoded;
normal maps are tangent space, DirectX (Y-down, "green flipped") convention, encoded
c = clip(round(127 + 128 n), 0, 255) so a flat normal is the engine's (127, 127, 255), with the
Phong mask in alpha; exponent maps hold R = exponent (1 + 149 R), G = albedo-tint amount,
B = 0, A = rim mask; warps are raw and clamped (CLAMPS | CLAMPT).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
DEFAULT_OUT = HERE / "materials" / "models" / "sample"

SRGB, CLAMPS, CLAMPT, NORMAL, NOMIP, NOLOD, EIGHTBITALPHA = 0x40, 0x4, 0x8, 0x80, 0x100, 0x200, 0x2000


def grid(h: int, w: int) -> tuple[np.ndarray, np.ndarray]:
    """Texel-centre coordinates (x right, y down), both in 0..1."""
    y, x = np.mgrid[0:h, 0:w].astype(np.float64)
    return (x + 0.5) / w, (y + 0.5) / h


def to8(a: np.ndarray) -> np.ndarray:
    return np.clip(np.round(a * 255.0), 0, 255).astype(np.uint8)


def encode_normal(n: np.ndarray) -> np.ndarray:
    """Unit normals in -1..1 to bytes; 0 -> 127 and 1 -> 255 as TEXTURE_NORMALMAP_FLAT."""
    return np.clip(np.round(127.0 + 128.0 * n), 0, 255).astype(np.uint8)


def normals_from_height(hgt: np.ndarray, strength: float) -> np.ndarray:
    """Tangent-space normals of a periodic height field, DirectX convention (+Y = down the image)."""
    h, w = hgt.shape
    dx = (np.roll(hgt, -1, 1) - np.roll(hgt, 1, 1)) * (w / 2.0)  # d height / d x (x right)
    dy = (np.roll(hgt, -1, 0) - np.roll(hgt, 1, 0)) * (h / 2.0)  # d height / d y (y down)
    n = np.stack([-dx * strength, -dy * strength, np.ones_like(hgt)], -1)
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


# --- the textures --------------------------------------------------------------------------------


def base_checker() -> np.ndarray:
    """64x64 RGB colour checker: 8x8 cells of distinct saturated and grey colours (sRGB)."""
    x, y = grid(64, 64)
    cx, cy = np.floor(x * 8).astype(int), np.floor(y * 8).astype(int)
    hue = ((cx + 3 * cy) % 8) / 8.0
    light = np.where((cx + cy) % 2 == 0, 0.85, 0.45)
    rgb = np.stack([np.clip(np.abs((hue * 6 + k) % 6 - 3) - 1, 0, 1) for k in (0, 4, 2)], -1)
    sat = np.where((cy % 4) == 3, 0.0, 0.75)[..., None]  # every fourth row is grey
    rgb = light[..., None] * (1 - sat + sat * rgb)
    return np.concatenate([to8(rgb), np.full((64, 64, 1), 255, np.uint8)], -1)


def base_alpha() -> np.ndarray:
    """64x64 warm base with an alpha gradient (left 0 to right 1): the mask of basealpha_mask.vmt."""
    x, y = grid(64, 64)
    stripes = 0.5 + 0.1 * np.cos(2 * np.pi * 4 * y)
    rgb = np.stack([0.75 * stripes + 0.1, 0.5 * stripes + 0.05, 0.35 * stripes], -1)
    return np.concatenate([to8(rgb), to8(x)[..., None]], -1)


def bump_height(h: int, w: int, n: int) -> np.ndarray:
    x, y = grid(h, w)
    return (np.sin(np.pi * n * x) * np.sin(np.pi * n * y)) ** 2


def normal_bumps() -> np.ndarray:
    """64x64 normal map of 3x3 smooth bumps (DirectX green), Phong mask gradient in alpha."""
    n = normals_from_height(bump_height(64, 64, 3), strength=0.12)
    x, y = grid(64, 64)
    mask = 0.15 + 0.85 * x  # weak on the left, full on the right
    return np.concatenate([encode_normal(n), to8(mask)[..., None]], -1)


def exponent() -> np.ndarray:
    """64x64: R exponent gradient (left 1 to right 150), G albedo-tint amount (top 0 to bottom 1),
    B 0, A rim mask (a soft disc: rim off in the middle)."""
    x, y = grid(64, 64)
    r = np.hypot(x - 0.5, y - 0.5)
    rim = np.clip((r - 0.2) / 0.2, 0, 1)
    return np.stack([to8(x), to8(y), np.zeros((64, 64), np.uint8), to8(rim)], -1)


def lightwarp() -> np.ndarray:
    """32x4 warm ramp indexed by half-Lambert: deep red shadow, orange terminator, warm white."""
    x, _ = grid(4, 32)
    rgb = np.stack([x**0.7, x**1.4 * 0.9 + 0.02, x**2.2 * 0.8 + 0.01], -1)
    return np.concatenate([to8(rgb), np.full((4, 32, 1), 255, np.uint8)], -1)


def phongwarp() -> np.ndarray:
    """32x32 Phong warp: u = specular, v = Fresnel (top 0, bottom 1): a tinted, stepped highlight."""
    u, v = grid(32, 32)
    step = np.floor(u * 4) / 4 * 0.5 + u * 0.5
    rgb = np.stack([step, step * (0.6 + 0.4 * v), step * (0.3 + 0.7 * v)], -1)
    return np.concatenate([to8(rgb), np.full((32, 32, 1), 255, np.uint8)], -1)


HDR_ENV_MAP_SCALE = 16.0  # integer HDR stores envmaps as radiance / 16 (spec §2.12)
CUBE_FACES = ("right", "left", "back", "front", "up", "down")  # Source order (+X -X +Y -Y +Z -Z)


def envmap_faces() -> list[np.ndarray]:
    """Six 16x16 faces of a simple sky: blue up, brown down, horizon gradients tinted per side."""
    x, y = grid(16, 16)
    tints = {"right": (1.0, 0.9, 0.8), "left": (0.8, 0.9, 1.0), "back": (0.9, 1.0, 0.9), "front": (1.0, 1.0, 1.0)}
    faces = []
    for name in CUBE_FACES:
        if name == "up":
            rgb = np.stack([0.35 + 0 * x, 0.55 + 0 * x, 0.9 - 0.1 * np.hypot(x - 0.5, y - 0.5)], -1)
        elif name == "down":
            rgb = np.stack([0.25 + 0 * x, 0.18 + 0 * x, 0.12 + 0.05 * x], -1)
        else:
            sky = np.stack([0.55 + 0.3 * y, 0.7 + 0.15 * y, 0.95 - 0.1 * y], -1)
            ground = np.stack([0.3 - 0.05 * y, 0.22 - 0.04 * y, 0.15 + 0 * y], -1)
            rgb = np.where((y < 0.5)[..., None], sky, ground) * np.array(tints[name])
        faces.append(np.concatenate([to8(rgb), np.full((16, 16, 1), 255, np.uint8)], -1))
    return faces


def alyx_faceandhair() -> np.ndarray:
    """Our stand-in for the wiki's Alyx base: skin tones with a dark hair band at the top."""
    x, y = grid(64, 64)
    skin = np.stack([0.78 + 0.05 * np.cos(2 * np.pi * x), 0.58 + 0 * x, 0.48 + 0 * x], -1)
    hair = np.stack([0.12 + 0.03 * np.sin(2 * np.pi * 8 * x), 0.08 + 0 * x, 0.06 + 0 * x], -1)
    t = np.clip((y - 0.22) / 0.08, 0, 1)[..., None]
    return np.concatenate([to8(hair * (1 - t) + skin * t), np.full((64, 64, 1), 255, np.uint8)], -1)


def alyx_head_normal() -> np.ndarray:
    """Soft large bumps (pores are beyond 64x64), Phong mask: face 1, hair 0.3."""
    hgt = bump_height(64, 64, 2) * 0.5 + 0.5 * bump_height(64, 64, 5) * 0.2
    n = normals_from_height(hgt, strength=0.05)
    _, y = grid(64, 64)
    mask = 0.3 + 0.7 * np.clip((y - 0.22) / 0.08, 0, 1)
    return np.concatenate([encode_normal(n), to8(mask)[..., None]], -1)


def alyx_head_exponent() -> np.ndarray:
    """Exponent ~ 1 + 149 * 0.2 = 31 on the face and 9 on the hair, no albedo tint, rim mask 1."""
    _, y = grid(64, 64)
    t = np.clip((y - 0.22) / 0.08, 0, 1)
    r = 0.05 + 0.15 * t
    return np.stack([to8(r), np.zeros((64, 64), np.uint8), np.zeros((64, 64), np.uint8), to8(1 + 0 * r)], -1)


# --- writers -------------------------------------------------------------------------------------


def _options(fmt, flags: int, cube: bool = False):
    from sourcepp import vtfpp

    opts = vtfpp.VTF.CreationOptions()
    opts.version = 2
    opts.output_format = fmt
    opts.flags = flags | NOMIP | NOLOD
    opts.compute_mips = False
    opts.compute_thumbnail = False
    opts.compute_reflectivity = False
    opts.compute_transparency_flags = False
    opts.is_cubemap = cube
    opts.width_resize_method = opts.height_resize_method = vtfpp.ImageConversion.ResizeMethod.NONE
    return opts


def write_vtf(path: Path, rgba: np.ndarray, alpha: bool, flags: int) -> None:
    from sourcepp import vtfpp

    fmt = vtfpp.ImageFormat.BGRA8888 if alpha else vtfpp.ImageFormat.BGR888
    h, w = rgba.shape[:2]
    vtf = vtfpp.VTF.create(np.ascontiguousarray(rgba).tobytes(), vtfpp.ImageFormat.RGBA8888, w, h, _options(fmt, flags))
    if alpha:
        vtf.flags = vtf.flags | EIGHTBITALPHA
    path.write_bytes(vtf.bake())


def write_cubemap(path: Path, faces: list[np.ndarray]) -> None:
    """An integer-HDR cubemap, as the engine builds them for HDR_TYPE_INTEGER: RGBA16161616 holding
    linear radiance / 16, read raw and scaled back by ENV_MAP_SCALE = 16 (spec §2.12, §2.14)."""
    from sourcepp import vtfpp

    def encode(face: np.ndarray) -> bytes:
        srgb = face[..., :3].astype(np.float64) / 255.0
        linear = np.where(srgb <= 0.04045, srgb / 12.92, ((srgb + 0.055) / 1.055) ** 2.4)
        rgba = np.concatenate([linear / HDR_ENV_MAP_SCALE, np.ones(face.shape[:2] + (1,))], -1)
        return np.round(rgba * 65535.0).astype("<u2").tobytes()

    h, w = faces[0].shape[:2]
    fmt = vtfpp.ImageFormat.RGBA16161616
    vtf = vtfpp.VTF.create(encode(faces[0]), fmt, w, h, _options(fmt, 0, cube=True))
    filt = vtfpp.ImageConversion.ResizeFilter.DEFAULT
    # VTF 7.2 cubemaps have a 7th face, the sphere map (unused by the engine): the "up" face.
    for i in range(vtf.face_count):
        face = faces[i] if i < 6 else faces[4]
        assert vtf.set_image(encode(face), fmt, w, h, filt, 0, 0, i)
    path.write_bytes(vtf.bake())


def write_image(path: Path, rgba: np.ndarray, channels: int) -> None:
    from source_phong_addon.core.oiio import openimageio

    oiio = openimageio()
    if oiio is None:
        raise SystemExit("OpenImageIO is not available: run with a venv that has bpy 4.5+ or OpenImageIO")
    h, w = rgba.shape[:2]
    spec = oiio.ImageSpec(w, h, channels, oiio.UINT8)
    spec.attribute("oiio:UnassociatedAlpha", 1)
    spec.attribute("compression", "none")  # TGA: no RLE, so the layout is fixed
    buf = oiio.ImageBuf(spec)
    buf.set_pixels(oiio.ROI(0, w, 0, h, 0, 1, 0, channels), np.ascontiguousarray(rgba[..., :channels]))
    if not buf.write(str(path)):
        raise SystemExit(f"{path}: {buf.geterror()}")


def generate(out: Path = DEFAULT_OUT) -> list[Path]:
    """Write every sample texture under ``out``; returns the paths written."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "derived").mkdir(exist_ok=True)
    written = []

    def vtf(name: str, rgba: np.ndarray, alpha: bool, flags: int = 0) -> None:
        write_vtf(out / f"{name}.vtf", rgba, alpha, flags)
        written.append(out / f"{name}.vtf")

    checker, bumps, expo = base_checker(), normal_bumps(), exponent()
    vtf("base_checker", checker, alpha=False, flags=SRGB)
    vtf("base_alpha", base_alpha(), alpha=True, flags=SRGB)
    vtf("normal_bumps", bumps, alpha=True, flags=NORMAL)
    vtf("exponent", expo, alpha=True)
    vtf("lightwarp", lightwarp(), alpha=False, flags=CLAMPS | CLAMPT)
    vtf("phongwarp", phongwarp(), alpha=False, flags=CLAMPS | CLAMPT)
    vtf("alyx_faceandhair", alyx_faceandhair(), alpha=False, flags=SRGB)
    vtf("alyx_head_normal", alyx_head_normal(), alpha=True, flags=NORMAL)
    vtf("alyx_head_exponent", alyx_head_exponent(), alpha=True)
    write_cubemap(out / "envmap.vtf", envmap_faces())
    written.append(out / "envmap.vtf")

    for name, rgba, channels, ext in [
        ("base_checker", checker, 3, "png"),
        ("normal_bumps", bumps, 4, "tga"),
        ("exponent", expo, 4, "png"),
    ]:
        path = out / "derived" / f"{name}.{ext}"
        write_image(path, rgba, channels)
        written.append(path)
    return written


def main(argv: list[str]) -> int:
    sys.path.insert(0, str(HERE.parent))
    out = Path(argv[1]) if len(argv) > 1 else DEFAULT_OUT
    for path in generate(out):
        print(f"{path.stat().st_size:7d}  {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
