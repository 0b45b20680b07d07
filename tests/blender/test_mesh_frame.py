"""The engine's per-vertex tangent frame (blender/mesh_frame.py, spec §2.1): the corner attributes,
and the Source-exact normal map applied in it against the model fed the same frame (spec §2.2)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from source_phong_addon.core.params import Exponent, SourceMaterial, TextureSlot
from source_phong_addon.core.texture import Texture

RES = 48
CYCLES_BOUND = 0.05  # 8-bit sRGB levels, as tests/blender/test_nodes.py (float32 shading, 1 sample)
FRAME_AOVS = {"sp_xtan": "tangent", "sp_xbin": "binormal", "sp_xnrm": "vertex_normal"}


def test_engine_binormal_is_the_normalised_cross_product_times_w():
    from source_phong_addon.blender.mesh_frame import engine_binormal

    n = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 2.0], [1.0, 0.0, 0.0]])
    s = np.array([[1.0, 0.0, 0.0], [0.0, 3.0, 0.0], [1.0, 0.0, 0.0]])
    got = engine_binormal(n, s, np.array([-1.0, 1.0, 1.0]))
    # cross((0,0,1), (1,0,0)) = (0,1,0), times -1; cross((0,0,2), (0,3,0)) = (-6,0,0) -> unit; parallel -> 0
    assert np.array_equal(got, [[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])


def _coarse_sphere(name: str = "coarse sphere", segments: tuple[int, int] = (8, 6)):
    """A 8 x 6 UV sphere, smooth: the interpolated normal is far from unit between vertices, so a
    binormal built per pixel from it departs from the interpolated per-vertex one."""
    import bmesh
    import bpy

    mesh = bpy.data.meshes.new(name)
    bm = bmesh.new()
    bm.loops.layers.uv.new("UVMap")  # calc_uvs fills an existing layer
    bmesh.ops.create_uvsphere(bm, u_segments=segments[0], v_segments=segments[1], radius=1.0, calc_uvs=True)
    bm.to_mesh(mesh)
    bm.free()
    for poly in mesh.polygons:
        poly.use_smooth = True
    return mesh


def test_write_engine_frame_stores_the_four_attributes(empty_scene):
    from source_phong_addon.blender.mesh_frame import (
        BINORMAL_ATTRIBUTE,
        TANGENT_ATTRIBUTE,
        TANGENT_W_ATTRIBUTE,
        VERTEX_NORMAL_ATTRIBUTE,
        engine_binormal,
        has_engine_frame,
        write_engine_frame,
    )

    mesh = _coarse_sphere()
    assert not has_engine_frame(mesh)
    write_engine_frame(mesh)
    assert has_engine_frame(mesh)

    def read(name: str, key: str, width: int) -> np.ndarray:
        a = np.empty(len(mesh.loops) * width, np.float32)
        mesh.attributes[name].data.foreach_get(key, a)
        return a.reshape(-1, width) if width > 1 else a

    n, s = read(VERTEX_NORMAL_ATTRIBUTE, "vector", 3), read(TANGENT_ATTRIBUTE, "vector", 3)
    w, t = read(TANGENT_W_ATTRIBUTE, "value", 1), read(BINORMAL_ATTRIBUTE, "vector", 3)
    assert set(np.unique(w)) <= {-1.0, 1.0}
    assert np.abs(t - engine_binormal(n, s, w)).max() <= 2.0**-23  # float32 storage of float64
    assert np.abs(np.linalg.norm(t, axis=1) - 1.0).max() <= 1e-6


def _bump(n: int = 8) -> Texture:
    """A strong normal map (tilts up to ~60°), raw, smooth enough for the bilinear to matter little."""
    rng = np.random.default_rng(7)
    px = np.empty((1, n, n, 4), np.float32)
    px[..., 0:2] = 0.5 + 0.42 * (2.0 * rng.random((1, n, n, 2)) - 1.0)
    px[..., 2] = 0.75
    px[..., 3] = 1.0
    return Texture("t/bump", "bump", "raw", px, source_file="t/bump")


MATERIAL = SourceMaterial(path="frame.vmt", shader="vertexlitgeneric", profile="sdk2013-mp", phong=True,
                          exponent=Exponent("constant", 12.0), fresnel_ranges=(1.0, 1.0, 1.0),
                          textures={"bump": TextureSlot("bump", "t/bump", "raw")})


def _render(engine_frame: bool, tmp: Path, segments: tuple[int, int] = (8, 6), write_frame: bool = True):
    """The coarse sphere in the canonical sphere scene, Cycles, the material built with or without
    ``engine_frame``; returns (beauty, the model's G-buffer with the interpolated frame, scene)."""
    import bpy

    from source_phong_addon.blender.mesh_frame import (
        BINORMAL_ATTRIBUTE,
        TANGENT_ATTRIBUTE,
        VERTEX_NORMAL_ATTRIBUTE,
        write_engine_frame,
    )
    from source_phong_addon.blender.nodes import build_material
    from source_phong_addon.blender.nodes.graph import Graph
    from source_phong_addon.core.model import GBuffer
    from source_phong_addon.core.scene import read_exr
    from source_phong_addon.harness.render import (
        RENDER_LAYOUT,
        add_frame_aovs,
        configure,
        gbuffer_from_channels,
        register_frame_aovs,
        scene_description,
    )
    from source_phong_addon.harness.scenes import build_scene

    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    canon = build_scene("sphere", scene, n_lights=3)
    mesh = _coarse_sphere(segments=segments)
    if write_frame:
        write_engine_frame(mesh)
    canon.obj.data = mesh
    mat = build_material(MATERIAL, {"bump": _bump()}, lights=canon.lights, ambient=canon.ambient, engine="cycles",
                         engine_frame=engine_frame)
    add_frame_aovs(mat)
    g = Graph(mat.node_tree)
    for aov_name, attr in zip(FRAME_AOVS, (TANGENT_ATTRIBUTE, BINORMAL_ATTRIBUTE, VERTEX_NORMAL_ATTRIBUTE),
                              strict=True):
        node = g.node("ShaderNodeAttribute", attribute_type="GEOMETRY")
        node.attribute_name = attr
        world = g.node("ShaderNodeVectorTransform", vector_type="VECTOR", convert_from="OBJECT", convert_to="WORLD")
        g.links.new(node.outputs["Vector"], world.inputs[0])
        aov = g.node("ShaderNodeOutputAOV")
        aov.aov_name = aov_name
        g.links.new(world.outputs[0], aov.inputs["Color"])  # Cycles writes float32 passes: no hi/lo
    mesh.materials.append(mat)
    register_frame_aovs(bpy.context.view_layer)
    for aov_name in FRAME_AOVS:
        bpy.context.view_layer.aovs.add().name = aov_name
    configure(scene, "cycles", 1, RES)
    scene.render.filepath = str(tmp / f"frame_{engine_frame}_{segments[0]}_{write_frame}.exr")
    bpy.ops.render.render(write_still=True)
    raw = read_exr(scene.render.filepath)
    gb, beauty = gbuffer_from_channels(raw, RENDER_LAYOUT, "cycles render")
    frame = {key: np.stack([raw[f"ViewLayer.{name}.{c}"] for c in "RGB"], axis=-1).astype(np.float64)
             for name, key in FRAME_AOVS.items()}
    model_gb = GBuffer(position=gb.position, uv=gb.uv, coverage=gb.coverage, **frame)
    return beauty, model_gb, scene_description(canon, MATERIAL, "cycles", 1, RES, mat)


@pytest.mark.slow
def test_the_engine_frame_path_matches_the_model_and_the_fallback_is_measured(empty_scene, tmp_path):
    """Exact path: the model fed the same interpolated per-vertex frame, within the Cycles bound.
    The Normal Map node (per-pixel binormal from the interpolated normal and tangent) on the same
    mesh: its error against the engine's frame is measured and printed (docs/formats.md §3)."""
    from source_phong_addon.core.model import evaluate
    from source_phong_addon.harness.compare import interior, metrics

    def error(beauty, gb, s) -> float:
        want = evaluate(MATERIAL, {"bump": _bump()}, gb, s.camera.position, s.lights, s.ambient_cube)
        inside = interior(gb.coverage)
        mt = metrics(beauty[..., :3], np.clip(want.rgb, 0.0, 1.0), inside)
        assert mt.pixels > RES * RES // 16, mt
        return mt.max_all

    exact = error(*_render(True, tmp_path))
    fallback = error(*_render(False, tmp_path))
    fine_exact = error(*_render(True, tmp_path, (64, 32)))
    fine_fallback = error(*_render(False, tmp_path, (64, 32)))
    print(f"\nengine frame (corner attributes) vs model: max {exact:.4f}/255 (8x6 sphere), {fine_exact:.4f}/255 "
          f"(64x32); Normal Map node fallback vs model: max {fallback:.3f}/255 (8x6), {fine_fallback:.3f}/255 "
          "(64x32), normal map tilting up to ~60 degrees")
    assert exact <= CYCLES_BOUND and fine_exact <= CYCLES_BOUND
    assert fallback > 10 * CYCLES_BOUND  # the mesh does show the per-pixel binormal: the test can fail


@pytest.mark.slow
def test_the_engine_frame_material_falls_back_on_a_mesh_without_the_attributes(empty_scene, tmp_path):
    """Built with ``engine_frame`` on a mesh that has no frame attributes: the Normal Map node's
    result (the pick is a + t (b - a) with a = normalize(0) = 0, t = 1), up to an ulp of the normal
    (2^-24 relative) carried through pow(R.L, k): k ulps of the brightest value."""
    with_option, _, _ = _render(True, tmp_path, write_frame=False)
    without, _, _ = _render(False, tmp_path, write_frame=False)
    k = MATERIAL.exponent.value
    assert np.abs(with_option - without).max() <= k * 2.0**-23 * np.abs(without).max()


def test_use_engine_frame_switches_a_built_material(empty_scene):
    from source_phong_addon.blender.nodes import build_material
    from source_phong_addon.blender.nodes.material import use_engine_frame

    mat = build_material(MATERIAL, {"bump": _bump()}, light_kinds=("point",), engine="cycles")
    assert mat["source_phong_frame"] == "normal-map"
    group_input = mat.node_tree.nodes["Source Phong"].inputs["Normal"]
    assert group_input.links[0].from_node.bl_idname == "ShaderNodeNormalMap"
    assert use_engine_frame(mat) and mat["source_phong_frame"] == "engine"
    assert group_input.links[0].from_node.bl_idname == "ShaderNodeMix"  # the pick between the two paths
    names = {n.attribute_name for n in mat.node_tree.nodes if n.bl_idname == "ShaderNodeAttribute"}
    assert "source_phong_binormal" in names
    assert not use_engine_frame(mat)  # once


def test_the_operator_writes_the_frame_and_switches_the_materials(addon):
    from source_phong_addon.blender.mesh_frame import has_engine_frame
    from source_phong_addon.blender.nodes import build_material

    bpy = addon
    mesh = _coarse_sphere()
    obj = bpy.data.objects.new("sphere", mesh)
    bpy.context.scene.collection.objects.link(obj)
    mesh.materials.append(build_material(MATERIAL, {"bump": _bump()}, light_kinds=("point",), engine="cycles"))
    with bpy.context.temp_override(selected_objects=[obj], active_object=obj):
        assert bpy.ops.object.source_phong_write_tangent_frame() == {"FINISHED"}
    assert has_engine_frame(mesh)
    assert mesh.materials[0]["source_phong_frame"] == "engine"
    with bpy.context.temp_override(selected_objects=[]), pytest.raises(RuntimeError, match="No mesh objects"):
        bpy.ops.object.source_phong_write_tangent_frame()  # an ERROR report raises in background mode


def test_a_rebuild_keeps_the_engine_frame(addon):
    """Re-importing into a material switched to the engine's frame keeps it switched, with one
    engine-frame path (the switch's nodes count as built, not as user edits to keep)."""
    from source_phong_addon.blender.importer import import_vmt
    from source_phong_addon.blender.nodes.material import use_engine_frame

    root = Path(__file__).resolve().parents[2] / "sample_vmts"
    vmt = root / "materials" / "models" / "sample" / "constant_exponent.vmt"
    first = import_vmt(vmt, roots=[root], assign=False).material
    assert use_engine_frame(first)
    count = len(first.node_tree.nodes)
    again = import_vmt(vmt, roots=[root], assign=False).material
    assert again == first and again["source_phong_frame"] == "engine"
    assert len(again.node_tree.nodes) == count
    assert sum(n.bl_idname == "ShaderNodeNormalMap" for n in again.node_tree.nodes) == 1
