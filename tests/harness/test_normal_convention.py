"""Source normal maps are DirectX-style: the group's shading normal equals the engine's.

The engine's binormal is T = cross(N, S) * w with S = dP/du and T = dP/dv in D3D texture space,
where v grows downward (studiomdl flips Blender/SMD's upward v). On Blender's plane (u along +X,
v along +Y, N = +Z) that is T = -Y, w = -1. The model given that tangent frame must rebuild exactly
the normal the node group used in the render, on a sharp random 8x8 normal map (where a wrong
green channel or tangent sign would be large), and must not with w = +1.
"""

from __future__ import annotations

import numpy as np
import pytest

from source_phong_addon.core.model import GBuffer, evaluate
from source_phong_addon.core.params import Exponent, SourceMaterial, TextureSlot
from source_phong_addon.core.texture import Texture


def random_normal_map(seed: int = 1, n: int = 8) -> np.ndarray:
    rng = np.random.default_rng(seed)
    v = rng.normal(size=(n, n, 3))
    v[..., 2] = np.abs(v[..., 2]) + 1.0
    v /= np.linalg.norm(v, axis=-1, keepdims=True)
    texels = np.round((v * 0.5 + 0.5) * 255) / 255  # as an 8-bit VTF stores it
    return np.concatenate([texels, np.ones((n, n, 1))], -1)


@pytest.mark.render
def test_render_normal_is_the_engine_normal_with_the_d3d_binormal(empty_scene, tmp_path):
    from source_phong_addon.core.scene import read_gbuffer, read_scene
    from source_phong_addon.harness.compare import interior, metrics
    from source_phong_addon.harness.render import render_material

    bump = random_normal_map()
    m = SourceMaterial(path="rnd.vmt", shader="vertexlitgeneric", profile="sdk2013-mp", phong=True,
                       exponent=Exponent("constant", 20.0), textures={"bump": TextureSlot("bump", "t/b", "raw")})
    tex = {"bump": Texture("t/b", "bump", "raw", bump[None].astype(np.float32), source_file="t/b")}
    result = render_material(m, tex, scene_name="plane", engine="cycles", resolution=48, out=tmp_path / "r.exr")
    scene = read_scene(result.json)
    gb, beauty = read_gbuffer(result.exr, scene.gbuffer)
    covered = gb.coverage > 0.5
    assert covered.sum() > 500
    # the G-buffer holds the mesh's interpolated frame, not the group's shading normal
    assert gb.normal is None
    assert np.abs(gb.vertex_normal[covered] - [0.0, 0.0, 1.0]).max() < 1e-6
    assert np.abs(gb.tangent[covered] - [1.0, 0.0, 0.0]).max() < 1e-6
    assert np.abs(gb.binormal_sign[covered] + 1.0).max() < 1e-6  # a constant, interpolated in float32

    def model(w: float) -> np.ndarray:
        frame = GBuffer(position=gb.position, uv=gb.uv, vertex_normal=gb.vertex_normal, tangent=gb.tangent,
                        binormal_sign=np.full(covered.shape, w), coverage=gb.coverage)
        return evaluate(m, tex, frame, scene.camera.position, scene.lights, scene.ambient_cube).rgb

    mask = interior(gb.coverage)
    assert metrics(beauty, model(-1.0), mask).max_all <= 2.0  # the group's normal is the engine's
    assert metrics(beauty, model(+1.0), mask).max_all > 10.0  # the test can tell the signs apart
