"""Materials built for Cycles (engine="cycles"): Cycles' own Linear lookups where they are the
model's bilinear (one extension for both axes), 4-tap elsewhere. Their accuracy against the model
is what the harness render tests and scripts/samples.sh check (the harness builds for its engine)."""

from __future__ import annotations

import numpy as np

from source_phong_addon.core.params import Exponent, Rim, SourceMaterial, TextureSlot
from source_phong_addon.core.texture import Texture


def _sharp(clamp_s: bool = False, clamp_t: bool = False) -> tuple[SourceMaterial, dict[str, Texture]]:
    """8x8 random texels: every texel edge is a step, where any filter other than float bilinear shows."""
    rng = np.random.default_rng(7)
    slots = {"base": TextureSlot("base", "t/base", "sRGB"), "bump": TextureSlot("bump", "t/bump", "raw")}
    m = SourceMaterial(path="sharp.vmt", shader="vertexlitgeneric", profile="sdk2013-mp", phong=True,
                       exponent=Exponent("constant", 12.0), boost=1.5, fresnel_ranges=(0.2, 0.6, 1.0),
                       rim=Rim(True, 3.0, 1.0, 0.0), textures=slots)
    bump = rng.random((1, 8, 8, 4), dtype=np.float32)
    bump[..., 2] = 0.8 + 0.2 * bump[..., 2]  # plausible normals (z > 0)
    tex = {"base": Texture("t/base", "base", "sRGB", rng.random((1, 8, 8, 4), dtype=np.float32), source_file="t/base",
                           clamp_s=clamp_s, clamp_t=clamp_t),
           "bump": Texture("t/bump", "bump", "raw", bump, source_file="t/bump", clamp_s=clamp_s, clamp_t=clamp_t)}
    return m, tex


def _lookups(mat) -> list:
    return [n for n in mat.node_tree.nodes if n.bl_idname == "ShaderNodeTexImage"]


def test_cycles_build_uses_one_linear_lookup_per_texture(empty_scene):
    from source_phong_addon.blender.nodes import build_material

    m, tex = _sharp()
    native = _lookups(build_material(m, tex, light_kinds=("point",), engine="cycles"))
    # the sRGB base keeps its 4 taps: Cycles' lookup would decode after filtering (spec Q5)
    assert sorted((n.image.name, n.interpolation) for n in native) == [("t/base", "Closest")] * 4 + [
        ("t/bump", "Linear")]
    assert {n.extension for n in native} == {"REPEAT"}
    exact = _lookups(build_material(m, tex, light_kinds=("point",)))
    assert len(exact) == 8 and {n.interpolation for n in exact} == {"Closest"}


def test_cycles_build_keeps_the_4_tap_where_one_axis_clamps(empty_scene):
    """Cycles' image node has one extension for both axes: a CLAMPS-only texture stays exact."""
    from source_phong_addon.blender.nodes import build_material

    m, tex = _sharp(clamp_s=True)
    assert {n.interpolation for n in _lookups(build_material(m, tex, light_kinds=("point",), engine="cycles"))} == {
        "Closest"}
    m, tex = _sharp(clamp_s=True, clamp_t=True)
    native = _lookups(build_material(m, tex, light_kinds=("point",), engine="cycles"))
    assert [(n.interpolation, n.extension) for n in native if n.image.name == "t/bump"] == [("Linear", "EXTEND")]
