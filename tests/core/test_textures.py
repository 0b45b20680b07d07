"""load_textures: lookup precedence, derived images, stand-ins, warnings, the decode cache."""

from __future__ import annotations

import os
import struct
from pathlib import Path
from types import MappingProxyType

import numpy as np
import pytest
from sourcepp import vpkpp, vtfpp

from source_phong_addon.core import images
from source_phong_addon.core.filesystem import GameFileSystem
from source_phong_addon.core.oiio import openimageio
from source_phong_addon.core.params import ROLE_COLOUR_SPACE, SourceMaterial, TextureSlot
from source_phong_addon.core.textures import (
    MissingTexture,
    TextureCache,
    error_texture,
    load_texture,
    load_texture_set,
    load_textures,
    stand_in,
)

F = vtfpp.ImageFormat


def material(**paths: str) -> SourceMaterial:
    slots = {role: TextureSlot(role, p, ROLE_COLOUR_SPACE[role]) for role, p in paths.items()}
    return SourceMaterial("x.vmt", "vertexlitgeneric", "sdk2013-mp", True, textures=MappingProxyType(slots))


def write_vtf(path: Path, img: np.ndarray, fmt=F.BGRA8888) -> Path:
    opts = vtfpp.VTF.CreationOptions()
    opts.output_format = fmt
    opts.compute_mips = False
    path.parent.mkdir(parents=True, exist_ok=True)
    h, w = img.shape[:2]
    path.write_bytes(vtfpp.VTF.create(np.ascontiguousarray(img).tobytes(), F.RGBA8888, w, h, opts).bake())
    return path


def write_image(path: Path, img: np.ndarray, fmt=None) -> Path:
    """Straight-alpha float RGBA -> file via OpenImageIO (EXR stores associated alpha)."""
    oiio = openimageio()
    path.parent.mkdir(parents=True, exist_ok=True)
    h, w, c = img.shape
    spec = oiio.ImageSpec(w, h, c, fmt or oiio.UINT8)
    data = img.astype(np.float32).copy()
    if path.suffix == ".exr":
        data[..., :3] *= data[..., 3:]
    else:
        spec.attribute("oiio:UnassociatedAlpha", 1)
    buf = oiio.ImageBuf(spec)
    buf.set_pixels(oiio.ROI(0, w, 0, h), data)
    assert buf.write(str(path)), buf.geterror()
    return path


def write_dds(path: Path, rgba8: np.ndarray) -> Path:
    """An uncompressed 32-bit BGRA DDS, written by hand (OpenImageIO has no DDS writer)."""
    h, w = rgba8.shape[:2]
    pf = struct.pack("<II4sIIIII", 32, 0x41, b"\0\0\0\0", 32, 0xFF0000, 0xFF00, 0xFF, 0xFF000000)
    header = struct.pack("<IIIIIII", 124, 0x100F, h, w, w * 4, 0, 0) + b"\0" * 44 + pf
    header += struct.pack("<IIIII", 0x1000, 0, 0, 0, 0)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(b"DDS " + header + rgba8[..., [2, 1, 0, 3]].tobytes())
    return path


def gradient(h=8, w=16) -> np.ndarray:
    img = np.zeros((h, w, 4), np.float32)
    img[..., 0] = np.linspace(0, 1, w)
    img[..., 1] = 0.25
    img[..., 2] = np.linspace(1, 0, h)[:, None]
    img[..., 3] = np.linspace(0.2, 1, h)[:, None]
    return np.round(img * 255) / 255


def test_stand_ins():
    bump = stand_in("bump", "x")
    np.testing.assert_array_equal(bump.pixels[0, 0, 0], np.float32([127 / 255, 127 / 255, 1, 1]))
    assert bump.stand_in and bump.colour_space == "raw"
    for role in ("base", "exponent", "lightwarp", "selfillummask"):
        np.testing.assert_array_equal(stand_in(role).pixels, np.ones((1, 1, 1, 4), np.float32))
    env = stand_in("envmap")
    assert env.is_cubemap and env.cube_faces.shape == (1, 6, 1, 1, 4) and env.pixels.max() == 1.0
    assert env.pixels[0, 0, 0, :3].max() == 0.0


def test_missing_textures_give_warnings_and_neutral_stand_ins(tmp_path: Path):
    (tmp_path / "materials").mkdir()
    fs = GameFileSystem([tmp_path])
    tex, warnings = load_textures(material(base="m/b", bump="m/n", exponent="m/e"), fs, TextureCache(),
                                  missing="neutral")
    assert set(tex) == {"base", "bump", "exponent"}
    assert all(t.stand_in for t in tex.values())
    assert tex["bump"].pixels[0, 0, 0, 0] == np.float32(127 / 255)
    assert tex["exponent"].pixels.min() == 1.0 and tex["base"].pixels.min() == 1.0
    assert len(warnings) == 3
    assert "bump: texture 'materials/m/n.vtf' not found" in warnings[1]


def test_error_texture_is_the_engines_checker():
    # CTextureManager::Init: 32x32, CreateCheckerboardTexture(tex, 4, (0,0,0,128), (255,0,255,255)),
    # color1 where (x & 4) ^ (y & 4)
    tex = error_texture("base", "x")
    assert tex.stand_in and tex.size == (32, 32) and tex.frames == 1 and tex.format == "error"
    px = tex.pixels[0]
    magenta, black = np.float32([1, 0, 1, 1]), np.float32([0, 0, 0, 128 / 255])
    for y, x in ((0, 0), (3, 3), (4, 4), (31, 31), (0, 8)):
        np.testing.assert_array_equal(px[y, x], magenta)
    for y, x in ((0, 4), (4, 0), (3, 7), (31, 0), (27, 31)):
        np.testing.assert_array_equal(px[y, x], black)
    assert (px[..., 0] == 1).sum() == 32 * 32 // 2
    env = error_texture("envmap")
    assert env.is_cubemap and env.cube_faces.shape == (1, 6, 32, 32, 4)
    np.testing.assert_array_equal(env.cube_faces[0, 5], px)
    assert error_texture("bump").colour_space == "raw"


def test_missing_textures_bind_the_error_texture_by_default_and_are_listed(tmp_path: Path):
    (tmp_path / "materials/m").mkdir(parents=True)
    (tmp_path / "materials/m/broken.vtf").write_bytes(b"VTF\0junk")
    fs = GameFileSystem([tmp_path])
    got = load_texture_set(material(base="m/b", bump="m/broken", envmap="env_cubemap"), fs, TextureCache())
    assert got.textures["base"].format == "error" and got.textures["bump"].format == "error"
    assert got.textures["envmap"].format == "stand-in"  # env_cubemap: the map's cubemap, not a missing file
    assert [(m.role, m.path, m.reason, m.stand_in) for m in got.missing] == [
        ("base", "materials/m/b.vtf", "not found", "error"),
        ("bump", "materials/m/broken.vtf", "undecodable", "error"),
    ]
    assert all(isinstance(m, MissingTexture) and m.message in got.warnings for m in got.missing)
    assert "using the engine's error texture" in got.missing[0].message
    neutral = load_texture_set(material(base="m/b"), fs, TextureCache(), missing="neutral")
    assert neutral.textures["base"].format == "stand-in" and neutral.missing[0].stand_in == "neutral"
    refused, warnings = load_texture("../../x", "exponent", fs)
    assert refused.format == "error" and "refused" in warnings[0]
    with pytest.raises(ValueError, match="'error' or 'neutral'"):
        load_texture("m/b", "base", fs, missing="white")  # type: ignore[arg-type]


def test_found_textures_are_not_missing(tmp_path: Path):
    write_vtf(tmp_path / "materials/m/b.vtf", np.zeros((4, 4, 4), np.uint8))
    got = load_texture_set(material(base="m/b"), GameFileSystem([tmp_path]), TextureCache())
    assert got.missing == () and not got.textures["base"].stand_in


@pytest.mark.parametrize("bad", ["../../etc/passwd", "/etc/passwd", "C:/x", "   "])
def test_escaping_paths_are_refused(tmp_path: Path, bad: str):
    fs = GameFileSystem([tmp_path])
    tex, warnings = load_texture(bad, "base", fs)
    assert tex.stand_in
    assert len(warnings) == 1 and "refused" in warnings[0]


def test_vtf_first_then_derived_images(tmp_path: Path):
    img = gradient()
    mats = tmp_path / "materials" / "m"
    write_image(mats / "tex.png", img)
    fs = GameFileSystem([tmp_path])
    cache = TextureCache()
    t, w = load_texture("m/tex", "base", fs, cache=cache)
    assert (t.format, w) == ("PNG", []) and t.source_file.endswith("tex.png")
    np.testing.assert_allclose(t.pixels[0], img, atol=1e-6)  # straight alpha kept
    write_vtf(mats / "TEX.vtf", np.round(img * 255).astype(np.uint8))
    fs = GameFileSystem([tmp_path])
    t, w = load_texture("M\\Tex.vtf", "base", fs, cache=cache)
    assert t.format == "BGRA8888" and t.source_file.endswith("TEX.vtf") and w == []
    np.testing.assert_allclose(t.pixels[0], img, atol=1e-6)
    # A corrupt VTF: a warning, then the derived image.
    (mats / "TEX.vtf").write_bytes(b"VTF\0" + b"\xff" * 100)
    t, w = load_texture("m/tex", "base", fs, cache=cache)
    assert t.format == "PNG" and len(w) == 1 and "invalid VTF" in w[0]
    os.unlink(mats / "tex.png")
    fs = GameFileSystem([tmp_path])
    t, w = load_texture("m/tex", "bump", fs, cache=cache)
    assert t.stand_in and "could not be decoded" in w[-1]


def test_path_with_image_extension_is_tried_as_written(tmp_path: Path):
    write_image(tmp_path / "materials" / "m" / "a.tga", gradient())
    t, w = load_texture("m/a.tga", "exponent", GameFileSystem([tmp_path]), cache=None)
    assert t.format == "TARGA" and not w and t.colour_space == "raw"


@pytest.mark.parametrize("ext", [".png", ".tga", ".tif", ".exr", ".dds"])
def test_derived_image_formats(tmp_path: Path, ext: str):
    img = gradient()
    path = tmp_path / f"img{ext}"
    if ext == ".dds":
        write_dds(path, np.round(img * 255).astype(np.uint8))
    else:
        oiio = openimageio()
        fmt = {".tif": oiio.UINT16, ".exr": oiio.HALF}.get(ext, oiio.UINT8)
        write_image(path, img, fmt)
    px, _fmt = images.read_image(path)
    assert px.shape == (1, 8, 16, 4) and px.dtype == np.float32
    np.testing.assert_allclose(px[0], img, atol=2e-3)  # unpremultiplied, 0..1


def test_exr_float_values_kept(tmp_path: Path):
    img = np.ones((4, 4, 4), np.float32)
    img[..., 0] = 6.5
    write_image(tmp_path / "hdr.exr", img, openimageio().FLOAT)
    px, fmt = images.read_image(tmp_path / "hdr.exr")
    assert fmt == "OPENEXR" and px[0, 0, 0, 0] == 6.5


def test_grey_images_fill_rgb(tmp_path: Path):
    img = np.linspace(0, 1, 16, dtype=np.float32).reshape(4, 4, 1)
    write_image(tmp_path / "g.png", np.round(img * 255) / 255)
    px, _ = images.read_image(tmp_path / "g.png")
    np.testing.assert_allclose(px[0, ..., 1], img[..., 0], atol=1e-6)
    assert px[..., 3].min() == 1.0


def test_corrupt_image_is_an_image_error(tmp_path: Path):
    (tmp_path / "bad.png").write_bytes(b"\x89PNG\r\n\x1a\nnot really")
    with pytest.raises(images.ImageError, match="bad.png"):
        images.read_image(tmp_path / "bad.png")


def test_textures_in_a_vpk(tmp_path: Path):
    img = np.round(gradient() * 255).astype(np.uint8)
    opts = vtfpp.VTF.CreationOptions()
    opts.output_format = F.BGRA8888
    vtf_bytes = vtfpp.VTF.create(img.tobytes(), F.RGBA8888, 16, 8, opts).bake()
    png = write_image(tmp_path / "src.png", gradient()).read_bytes()
    pack = vpkpp.VPK.create(str(tmp_path / "pak01_dir.vpk"))
    pack.add_entry_from_mem("materials/m/v.vtf", vtf_bytes)
    pack.add_entry_from_mem("materials/m/p.png", png)
    assert pack.bake()
    fs = GameFileSystem([tmp_path / "pak01_dir.vpk"])
    tex, warnings = load_textures(material(base="m/v", bump="m/p"), fs, TextureCache())
    assert not warnings
    assert tex["base"].format == "BGRA8888" and tex["base"].source_file.endswith("pak01_dir.vpk:materials/m/v.vtf")
    assert tex["bump"].format == "PNG"
    np.testing.assert_allclose(tex["bump"].pixels[0], gradient(), atol=1e-6)


def test_cache_decodes_each_file_once(tmp_path: Path):
    p = write_vtf(tmp_path / "materials" / "m" / "a.vtf", np.full((8, 8, 4), 200, np.uint8))
    fs = GameFileSystem([tmp_path])
    cache = TextureCache()
    t1, _ = load_texture("m/a", "base", fs, cache=cache)
    t2, _ = load_texture("m/a", "exponent", fs, cache=cache)
    assert cache.decodes == 1
    assert t1.pixels is t2.pixels and not t1.pixels.flags.writeable
    assert (t1.colour_space, t2.colour_space) == ("sRGB", "raw")
    st = p.stat()
    os.utime(p, (st.st_atime, st.st_mtime + 10))  # a changed file is decoded again
    load_texture("m/a", "base", fs, cache=cache)
    assert cache.decodes == 2


def test_env_cubemap_is_a_stand_in(tmp_path: Path):
    tex, warnings = load_texture("env_cubemap", "envmap", GameFileSystem([tmp_path]))
    assert tex.stand_in and tex.is_cubemap and "run time" in warnings[0]


def test_corpus_material_textures(fixture_corpus: Path):
    vmt = fixture_corpus / "lasa01__plumber_core/plumber_fs/tests/test_filesystem/game/materials/de_test/grid.vmt"
    fs = GameFileSystem.for_vmt(vmt)
    tex, warnings = load_textures(material(base="de_test/grid", bump="de_test/grid_normal"), fs, TextureCache())
    assert warnings == []
    assert tex["base"].format == "DXT1" and tex["base"].size == (512, 512) and tex["base"].colour_space == "sRGB"
    assert tex["bump"].colour_space == "raw" and not tex["bump"].stand_in
