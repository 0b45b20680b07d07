"""The bundled sample textures: regenerating them reproduces the committed files, and they mean
what the sample VMTs expect (formats, flags, conventions)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from source_phong_addon.core import images, vtf
from source_phong_addon.core.filesystem import GameFileSystem
from source_phong_addon.core.textures import TextureCache, load_texture

SAMPLE_DIR = Path(__file__).resolve().parents[2] / "sample_vmts"
TEX_DIR = SAMPLE_DIR / "materials" / "models" / "sample"


def _script():
    spec = importlib.util.spec_from_file_location("make_textures", SAMPLE_DIR / "make_textures.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def regenerated(tmp_path_factory) -> tuple[Path, list[Path]]:
    out = tmp_path_factory.mktemp("samples")
    return out, _script().generate(out)


def test_regeneration_is_deterministic(regenerated):
    out, written = regenerated
    assert len(written) == 13
    for new in written:
        rel = new.relative_to(out)
        old = TEX_DIR / rel
        assert old.is_file(), f"{rel} is not committed"
        if new.suffix == ".tga":
            # OpenImageIO writes its version into the TGA footer: compare the pixels.
            np.testing.assert_array_equal(images.read_image(new)[0], images.read_image(old)[0])
        else:
            assert new.read_bytes() == old.read_bytes(), f"{rel} differs from the committed file"


def test_every_sample_vmt_texture_exists():
    fs = GameFileSystem([SAMPLE_DIR])
    cache = TextureCache()
    import re

    for vmt in sorted(TEX_DIR.rglob("*.vmt")):
        for key, value in re.findall(r'"?(\$\w+)"?\s+"?(models/sample/[\w/]+)"?', vmt.read_text()):
            tex, warnings = load_texture(value, "base", fs, cache=cache)
            assert not tex.stand_in and not warnings, f"{vmt.name} {key} {value}: {warnings}"


def test_sample_conventions():
    def hdr(name: str) -> vtf.VTFHeader:
        return vtf.read_header((TEX_DIR / f"{name}.vtf").read_bytes(), name)

    assert hdr("base_checker").format == "BGR888" and hdr("base_checker").has("SRGB")
    for name in ("base_alpha", "normal_bumps", "exponent", "alyx_head_normal", "alyx_head_exponent"):
        assert hdr(name).format == "BGRA8888", name
    assert hdr("normal_bumps").has("NORMAL") and not hdr("normal_bumps").has("SRGB")
    lw, pw, env = hdr("lightwarp"), hdr("phongwarp"), hdr("envmap")
    assert (lw.width, lw.height, pw.width, pw.height) == (32, 4, 32, 32)
    assert lw.has("CLAMPS") and lw.has("CLAMPT")
    assert env.is_cubemap and (env.width, env.height) == (16, 16)
    for name in ("base_checker", "normal_bumps", "envmap", "alyx_faceandhair"):
        h = hdr(name)
        assert h.width <= 64 and h.height <= 64 and h.version == (7, 2) and h.mip_count == 1

    fs = GameFileSystem([SAMPLE_DIR])
    bump, _ = load_texture("models/sample/normal_bumps", "bump", fs, cache=None)
    n = bump.pixels[0, ..., :3] * 2 - 1
    # DirectX convention: just below a bump's top (rows increase downwards) the normal points
    # down the image, i.e. +green. The bump centres are at (i + 0.5) / 3.
    top = int(64 / 6)
    assert n[top + 4, top, 1] > 0.05 and n[top - 4, top, 1] < -0.05
    assert np.all(np.linalg.norm(n, axis=-1) > 0.97)
    mask = bump.pixels[0, 0, :, 3]
    assert mask[0] < 0.2 and mask[-1] > 0.99 and np.all(np.diff(mask) >= 0)
    exp, _ = load_texture("models/sample/exponent", "exponent", fs, cache=None)
    assert exp.pixels[0, 32, 0, 0] < 0.01 and exp.pixels[0, 32, -1, 0] > 0.99  # exponent 1 .. 150
    env_tex, _ = load_texture("models/sample/envmap", "envmap", fs, cache=None)
    assert env_tex.cube_faces.shape == (1, 6, 16, 16, 4)
    up, down = env_tex.cube_faces[0, 4].mean((0, 1)), env_tex.cube_faces[0, 5].mean((0, 1))
    assert up[2] > up[0] and down[0] > down[2]  # blue sky up, brown ground down


@pytest.mark.parametrize("name", ["base_checker", "normal_bumps", "exponent"])
def test_derived_images_match_the_vtfs(name: str):
    fs = GameFileSystem([SAMPLE_DIR])
    a, _ = load_texture(f"models/sample/{name}", "bump", fs, cache=None)
    b, warnings = load_texture(f"models/sample/derived/{name}", "bump", fs, cache=None)
    assert not warnings and b.format in ("PNG", "TARGA")
    np.testing.assert_array_equal(a.pixels, b.pixels)
