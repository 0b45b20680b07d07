"""The test fixtures render for real: a lit emission sphere in Cycles and EEVEE."""

from __future__ import annotations

import numpy as np
import pytest


def emission_sphere(scene, colour=(0.25, 0.5, 1.0)):
    import bpy

    mesh = bpy.data.meshes.new("sphere")
    obj = bpy.data.objects.new("sphere", mesh)
    scene.collection.objects.link(obj)
    import bmesh

    bm = bmesh.new()
    bmesh.ops.create_uvsphere(bm, u_segments=32, v_segments=16, radius=1.0)
    bm.to_mesh(mesh)
    bm.free()
    mat = bpy.data.materials.new("emit")
    if bpy.app.version < (5, 0, 0):
        mat.use_nodes = True  # deprecated in 5.0, where materials always have a node tree
    nodes = mat.node_tree.nodes
    nodes.clear()
    emit = nodes.new("ShaderNodeEmission")
    emit.inputs["Color"].default_value = (*colour, 1.0)
    out = nodes.new("ShaderNodeOutputMaterial")
    mat.node_tree.links.new(emit.outputs["Emission"], out.inputs["Surface"])
    mesh.materials.append(mat)
    cam = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
    cam.data.type = "ORTHO"
    cam.data.ortho_scale = 2.5
    cam.location = (0.0, -5.0, 0.0)
    cam.rotation_euler = (np.pi / 2, 0.0, 0.0)
    scene.collection.objects.link(cam)
    scene.camera = cam
    return colour


@pytest.mark.render
@pytest.mark.parametrize("engine", ["cycles", "eevee"])
def test_render_helper_gives_an_image_of_the_expected_size(empty_scene, engine, request):
    colour = emission_sphere(empty_scene)
    render = request.getfixturevalue(f"render_{engine}")
    px = render(empty_scene, size=24)
    assert px.shape == (24, 24, 4)
    centre = px[12, 12]
    # Standard view transform, linear EXR: the emission colour comes back as written.
    assert np.allclose(centre[:3], colour, atol=2e-3), centre
    assert centre[3] == pytest.approx(1.0, abs=1e-3)
    assert px[0, 0, 3] == pytest.approx(0.0, abs=1e-3)  # film_transparent: corners are empty
    coverage = (px[..., 3] > 0.5).mean()
    assert 0.4 < coverage < 0.6  # a disc of radius 1 in a 2.5-wide frame covers ~50%
