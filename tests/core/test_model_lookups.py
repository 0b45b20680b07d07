"""The model's fast paths (core/sampler.py) against their plain forms:
textures sharing a lattice looked up together, reused scratch buffers, cube faces by index,
blocks of any size. Each fast path must give exactly the values of the plain one.
"""

from __future__ import annotations

import copy
from dataclasses import replace
from types import MappingProxyType

import numpy as np
import pytest

from source_phong_addon.core import model, sampler
from source_phong_addon.core.lights import Light
from source_phong_addon.core.model import GBuffer, cube_face_coordinates, evaluate
from source_phong_addon.core.params import (
    ROLE_COLOUR_SPACE,
    EnvMap,
    Exponent,
    Rim,
    SelfIllum,
    SourceMaterial,
    TextureSlot,
)
from source_phong_addon.core.texture import Texture, sample

ROLES = ("base", "bump", "exponent", "selfillummask")


def tex(role: str, rng: np.random.Generator, h: int, w: int, clamp_s: bool = False, clamp_t: bool = False,
        lo: float = 0.0, hi: float = 1.0) -> Texture:
    px = rng.uniform(lo, hi, (1, h, w, 4)).astype(np.float32)
    return Texture(f"test/{role}", role, ROLE_COLOUR_SPACE[role], px, clamp_s=clamp_s, clamp_t=clamp_t)


def material(*roles: str, **fields) -> SourceMaterial:
    slots = MappingProxyType({r: TextureSlot(r, f"test/{r}", ROLE_COLOUR_SPACE[r]) for r in roles})
    base = SourceMaterial(path="test.vmt", shader="vertexlitgeneric", profile="sdk2013-mp", phong=True,
                          exponent=Exponent("texture", 150.0), tint=None, textures=slots)
    return replace(base, **fields)


def decoded(t: Texture) -> Texture:
    """The texture as the shader's filter sees it: sRGB texels decoded to linear (spec Q5)."""
    return replace(t, pixels=np.stack([sampler.linear_texels(t, f) for f in range(t.frames)]), colour_space="raw")


def uvs(rng: np.random.Generator, n: int = 4000) -> np.ndarray:
    uv = rng.uniform(-2.0, 3.0, (n, 2))
    uv[:20] = rng.uniform(-1e12, 1e12, (20, 2))  # huge coordinates are reduced first
    uv[20:30] = [0.0, 1.0]  # exact borders
    return uv


@pytest.mark.parametrize("h, w, clamp_s, clamp_t", [(16, 16, False, False), (16, 16, True, False),
                                                     (16, 16, False, True), (6, 10, True, True), (1, 12, False, False)])
def test_shared_sampler_gives_each_texture_its_own_float32_values(h, w, clamp_s, clamp_t):
    rng = np.random.default_rng(h * w + clamp_s + 2 * clamp_t)
    samplers = {r: sampler.Sampler(tex(r, rng, h, w, clamp_s, clamp_t, -2.0, 3.0), channels=ch)
                for r, ch in zip(ROLES, (4, 4, 4, 3), strict=True)}
    joint = sampler.Sampler.shared(samplers)
    uv = uvs(rng)
    got = joint.lookup(uv)
    assert set(got) == set(ROLES)
    for role, s in samplers.items():
        alone = s(uv[:, 0], uv[:, 1])
        assert got[role].dtype == alone.dtype == np.float32
        assert got[role].shape == (s.channels, uv.shape[0])
        assert np.array_equal(got[role], alone)  # bit for bit, not just close
    # and both are texture.sample of the texels decoded first (sRGB base, spec Q5), to float32
    # precision (texture.sample does not reduce huge coordinates first)
    base = tex("base", np.random.default_rng(h * w + clamp_s + 2 * clamp_t), h, w, clamp_s, clamp_t, -2.0, 3.0)
    assert np.abs(got["base"][:, 20:].T - sample(decoded(base), uv[20:])).max() < 1e-5 * np.abs(got["base"]).max()


def test_shared_sampler_refuses_textures_on_different_lattices():
    rng = np.random.default_rng(1)
    with pytest.raises(ValueError, match="lattice"):
        sampler.Sampler.shared({"base": sampler.Sampler(tex("base", rng, 8, 8)),
                               "bump": sampler.Sampler(tex("bump", rng, 8, 16))})
    with pytest.raises(ValueError, match="lattice"):
        sampler.Sampler.shared({"base": sampler.Sampler(tex("base", rng, 8, 8)),
                               "bump": sampler.Sampler(tex("bump", rng, 8, 8, clamp_s=True))})


def test_textures_are_grouped_by_lattice_and_constants_stay_alone():
    rng = np.random.default_rng(2)
    samplers = {"base": sampler.Sampler(tex("base", rng, 8, 8)), "bump": sampler.Sampler(tex("bump", rng, 8, 8)),
                "exponent": sampler.Sampler(tex("exponent", rng, 4, 8)),
                "selfillummask": sampler.Sampler(tex("selfillummask", rng, 1, 1), channels=3)}
    groups = sampler.shared_samplers(samplers)
    members = sorted(tuple(sorted(role for role, _, _ in g.members)) for g in groups)
    assert members == [("base", "bump"), ("exponent",), ("selfillummask",)]
    uv = uvs(rng, 500)
    got: dict[str, np.ndarray] = {}
    for g in groups:
        got.update(g.lookup(uv))
    for role, s in samplers.items():
        assert np.array_equal(got[role], s(uv[:, 0], uv[:, 1]))


def test_scratch_buffers_are_reused_without_overwriting_returned_texels():
    rng = np.random.default_rng(4)
    s = sampler.Sampler(tex("base", rng, 16, 16))
    scratch = sampler.Scratch()
    uv1, uv2 = uvs(rng, 300), uvs(rng, 200)  # the second block is smaller: a view of the same buffer
    first = s(uv1[:, 0], uv1[:, 1], scratch=scratch)
    kept = first.copy()
    second = s(uv2[:, 0], uv2[:, 1], scratch=scratch)
    assert np.array_equal(first, kept)
    assert np.array_equal(second, s(uv2[:, 0], uv2[:, 1]))
    assert len(scratch._buffers) == 2  # texels and steps, allocated once


def scene(rng: np.random.Generator, n: int = 3000):
    g = GBuffer(position=rng.uniform(-1, 1, (n, 3)), uv=rng.uniform(-1, 2, (n, 2)),
                vertex_normal=rng.normal(size=(n, 3)), tangent=rng.normal(size=(n, 3)),
                binormal_sign=np.where(rng.uniform(size=n) < 0.5, -1.0, 1.0),
                coverage=(rng.uniform(size=n) > 0.1).astype(float))
    lights = [Light("point", (3.0, 2.0, 1.0), position=(3.0, -2.0, 2.0)),
              Light("directional", (0.5, 0.5, 0.6), direction=(0.0, 0.3, -1.0))]
    return g, lights, rng.uniform(0, 0.3, (6, 3))


def full_material_and_textures(rng: np.random.Generator, same_lattice: bool):
    m = material("base", "bump", "exponent", "selfillummask", "lightwarp", "phongwarp",
                 rim=Rim(True, 4.0, 2.0, 0.5), envmap=EnvMap(fresnel=0.5), selfillum=SelfIllum(tint=(2.0, 1.0, 0.5)))
    size = (32, 32)
    textures = {r: tex(r, rng, *(size if same_lattice or r != "bump" else (16, 32))) for r in ROLES}
    textures["lightwarp"] = tex("lightwarp", rng, 1, 32)
    textures["phongwarp"] = tex("phongwarp", rng, 8, 32)
    cube = [rng.uniform(0, 1, (8, 8, 3)) for _ in range(6)]
    return m, textures, cube


@pytest.mark.parametrize("same_lattice", [True, False])
def test_evaluate_with_shared_lookups_equals_one_lookup_per_texture(monkeypatch, same_lattice):
    rng = np.random.default_rng(5)
    m, textures, cube = full_material_and_textures(rng, same_lattice)
    g, lights, amb = scene(rng)
    fused = evaluate(m, textures, g, (0.3, -5.0, 1.0), lights, amb, envmap=cube, terms=True)

    def one_per_texture(samplers):
        out = []
        for role, s in samplers.items():
            s = copy.copy(s)
            s.members = ((role, 0, s.channels),)
            out.append(s)
        return out

    monkeypatch.setattr(model, "shared_samplers", one_per_texture)
    separate = evaluate(m, textures, g, (0.3, -5.0, 1.0), lights, amb, envmap=cube, terms=True)
    assert np.array_equal(fused.rgb, separate.rgb)
    assert np.array_equal(fused.alpha, separate.alpha)
    for name in model.TERMS:
        assert np.array_equal(fused.terms[name], separate.terms[name])


def test_block_size_does_not_change_any_value(monkeypatch):
    # Blocks of 7 pixels (the last one shorter, scratch buffers reused) give the same pixels as one block.
    rng = np.random.default_rng(6)
    m, textures, cube = full_material_and_textures(rng, True)
    g, lights, amb = scene(rng, 500)
    one = evaluate(m, textures, g, (0.3, -5.0, 1.0), lights, amb, envmap=cube, terms=True)
    monkeypatch.setattr(model, "CHUNK", 7)
    many = evaluate(m, textures, g, (0.3, -5.0, 1.0), lights, amb, envmap=cube, terms=True)
    assert np.array_equal(one.rgb, many.rgb)
    assert np.array_equal(one.normal, many.normal)
    for name in model.TERMS:
        assert np.array_equal(one.terms[name], many.terms[name])


def select_rule(x, y, z):
    """The cube map face rule written out with masks and np.select (the model's former code)."""
    ax, ay, az = np.abs(x), np.abs(y), np.abs(z)
    xmaj = (ax >= ay) & (ax >= az)
    ymaj = ~xmaj & (ay >= az)
    face = np.where(xmaj, np.where(x >= 0, 0, 1), np.where(ymaj, np.where(y >= 0, 2, 3), np.where(z >= 0, 4, 5)))
    ma = np.maximum(np.where(xmaj, ax, np.where(ymaj, ay, az)), 1e-300)
    sc = np.select([face == 0, face == 1, face == 5], [-z, z, -x], x)
    tc = np.select([face == 2, face == 3], [z, -z], -y)
    return face, 0.5 * (sc / ma + 1.0), 0.5 * (tc / ma + 1.0)


def test_cube_face_coordinates_equal_the_select_rule_ties_and_zeros_included():
    rng = np.random.default_rng(7)
    d = rng.normal(size=(20000, 3))
    d[:3000] = np.round(d[:3000])  # many exact ties and zeros
    d[3000:3100] = 0.0
    d[3100:3200, 0] = d[3100:3200, 1]  # |x| = |y|
    d[3200:3300, 2] = -d[3200:3300, 1]  # |y| = |z|
    d[3300:3400] = rng.choice([-1.0, 1.0], (100, 1)) * np.abs(d[3300:3400, :1])  # |x| = |y| = |z|
    d[3400:3410] = -0.0
    got = cube_face_coordinates(d[:, 0], d[:, 1], d[:, 2])
    want = select_rule(d[:, 0], d[:, 1], d[:, 2])
    assert np.issubdtype(got[0].dtype, np.integer) and got[0].dtype.itemsize == 8
    assert np.array_equal(got[0], want[0])
    for a, b in zip(got[1:], want[1:], strict=True):
        assert np.array_equal(a, b)
        assert np.array_equal(np.signbit(a), np.signbit(b))
