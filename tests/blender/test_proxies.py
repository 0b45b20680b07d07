"""Proxies become drivers that evaluate, in real Blender, to the reference evaluator's values."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from source_phong_addon.core import proxies as core

# shipped with the repository (tests/fixtures/SOURCES.md): a 23-frame animated VTF
GLIDE = Path(__file__).resolve().parents[1] / "fixtures" / "corpus" / "StyledStrike__gmod-glide"

VMT = """VertexLitGeneric
{
    $basetexture glide/effects/afterburner_base
    $phong 1
    $phongexponent 20
    $phongboost 2
    $color "[1 0.5 0.25]"
    $selfillum 1
    $half 0.5
    Proxies
    {
        Sine { sinePeriod 2 sineMin 1 sineMax 3 timeOffset 0.25 resultVar $phongboost }
        LinearRamp { rate 0.125 initialValue 0.1 resultVar $ramp }
        Multiply { srcVar1 $ramp srcVar2 $half resultVar "$color[1]" }
        Clamp { srcVar1 $ramp min 0 max 0.4 resultVar "$selfillumtint[2]" }
        Divide { srcVar1 $ramp srcVar2 $zero resultVar $phongexponent }
        TextureScroll { textureScrollVar $basetexturetransform textureScrollRate 0.3 textureScrollAngle 120 }
        AnimatedTexture { animatedTextureVar $basetexture animatedTextureFrameNumVar $frame
                          animatedTextureFrameRate 10 }
        UniformNoise { resultVar $noise }
    }
}
"""


@pytest.fixture
def imported(empty_scene, tmp_path):
    import bpy

    from source_phong_addon.blender.importer import import_vmt

    folder = tmp_path / "materials" / "models" / "t"
    folder.mkdir(parents=True)
    path = folder / "anim.vmt"
    path.write_text(VMT)
    scene = empty_scene
    scene.render.fps, scene.render.fps_base = 30, 1.0
    result = import_vmt(path, roots=[GLIDE], profile="sdk2013-mp")
    bpy.ops.mesh.primitive_plane_add()
    obj = bpy.context.active_object
    obj.data.materials.append(result.material)  # drivers of a material run once an object uses it
    return bpy, scene, result


def _at(bpy, scene, frame):
    scene.frame_set(frame)
    bpy.context.view_layer.update()


def test_group_inputs_follow_the_reference_at_chosen_frames(imported):
    bpy, scene, result = imported
    mat, m = result.material, result.source
    node = mat.node_tree.nodes["Source Phong"]
    assert "Proxies: UniformNoise" in m.unsupported
    assert not any("Sine" in u for u in m.unsupported)
    drivers = mat.node_tree.animation_data.drivers
    assert len(drivers) >= 4 and all(d.driver.is_simple_expression for d in drivers)
    checked = 0
    for frame in (0, 1, 7, 20, 45, 96):
        _at(bpy, scene, frame)
        ref = core.reference_targets(m, frame / 30.0, {"$basetexture": 23})
        for name in ("Phong Boost", "Color", "Selfillum Tint", "Phong Exponent"):
            want = ref.inputs[name]
            got = node.inputs[name].default_value
            got = [got] if isinstance(got, float) else list(got)[: len(want)]
            assert got == pytest.approx(list(want), rel=1e-5, abs=1e-6), (name, frame)
            checked += 1
    assert checked == 24
    # independent of the reference: Sine by hand at frame 45 (t = 1.5 s)
    _at(bpy, scene, 45)
    want = (3 - 1) * (math.sin(2 * math.pi * (1.5 - 0.25) / 2) * 0.5 + 0.5) + 1
    assert node.inputs["Phong Boost"].default_value == pytest.approx(want, rel=1e-6)
    ramp = 0.125 * 1.5 + 0.1
    assert node.inputs["Phong Exponent"].default_value == pytest.approx(ramp, rel=1e-6)  # $zero: x / 0 = x
    assert node.inputs["Color"].default_value[1] == pytest.approx(
        (math.floor(ramp * 0.5 * 255 + 0.5) / 255) ** 2.2, rel=1e-5)
    assert node.inputs["Color"].default_value[0] == pytest.approx(1.0)


def test_texture_scroll_drives_a_mapping_node(imported):
    bpy, scene, result = imported
    tree = result.material.node_tree
    (mapping,) = [n for n in tree.nodes if n.bl_idname == "ShaderNodeMapping"]
    assert mapping.inputs["Vector"].links[0].from_node.bl_idname == "ShaderNodeUVMap"
    assert mapping.outputs["Vector"].links  # it feeds the base lookups (and only those)
    for frame in (0, 13, 77):
        _at(bpy, scene, frame)
        t = frame / 30.0
        s = t * math.cos(math.radians(120)) * 0.3
        tt = t * math.sin(math.radians(120)) * 0.3
        s, tt = s - math.floor(s), tt - math.floor(tt)
        loc = mapping.inputs["Location"].default_value
        assert (loc[0], loc[1]) == pytest.approx((s, -tt), abs=1e-6)  # v = 1 - t, scale 1


def test_animated_texture_samples_one_frame_atlas(imported):
    bpy, scene, result = imported
    tree = result.material.node_tree
    images = [n for n in tree.nodes if n.bl_idname == "ShaderNodeTexImage"]
    base = [n for n in images if n.image.name.startswith("glide/effects/afterburner_base")]
    # one lookup (4 Closest taps) of one atlas image holding the 23 VTF frames
    assert len(base) == 4 and len({n.image.name for n in base}) == 1
    assert {(n.interpolation, n.extension) for n in base} == {("Closest", "EXTEND")}
    (sel,) = [n for n in tree.nodes if n.bl_idname == "ShaderNodeValue" and n.label == "Source base frame"]
    for frame in (0, 2, 3, 40, 70):
        _at(bpy, scene, frame)
        assert sel.outputs[0].default_value == float(int(10 * frame / 30.0) % 23)
    from source_phong_addon.core.ingest import load

    _, textures, _ = load(Path(result.material["source_phong_vmt"]), roots=[GLIDE])
    tex = textures["base"]
    img = base[0].image
    w, h = tex.size
    assert tuple(img.size) == (w, 23 * h)
    px = np.empty(len(img.pixels), dtype=np.float32)
    img.pixels.foreach_get(px)
    atlas = px.reshape(23 * h, w, 4)[::-1]  # Blender rows bottom-up -> top-down: frame 0 first
    assert np.array_equal(np.rint(atlas * 255), np.rint(tex.pixels.reshape(23 * h, w, 4) * 255))

@pytest.mark.render
@pytest.mark.parametrize("engine, clamp_s, clamp_t", [("cycles", False, False), ("cycles", True, False),
                                                      ("cycles", True, True), ("eevee", False, True)])
def test_frame_atlas_lookup_renders_the_chosen_frame_exactly(empty_scene, render_cycles, render_eevee, engine,
                                                             clamp_s, clamp_t):
    """The atlas lookup at frame k is core.texture.sample of frame k, wrapping or clamping inside
    the frame (UVs from -0.3 to 1.3 cross every frame edge): nothing bleeds from the neighbours."""
    import bpy

    from source_phong_addon.blender import images
    from source_phong_addon.blender.nodes.material import new_material
    from source_phong_addon.blender.nodes.sampling import bilinear
    from source_phong_addon.core.texture import Texture, sample

    rng = np.random.default_rng(3)
    texels = rng.integers(0, 256, (3, 5, 6, 4)).astype(np.float32) / np.float32(255)  # 3 frames of 6x5
    tex = Texture("t/anim", "base", "raw", texels, source_file="t/anim", format="RGBA8888",
                  clamp_s=clamp_s, clamp_t=clamp_t)
    size, k = 24, 2
    mat, g = new_material("atlas")
    uv = g.node("ShaderNodeUVMap").outputs["UV"]
    uv = g.vmath("ADD", g.vmath("MULTIPLY", uv, (1.6, 1.6, 0.0)), (-0.3, -0.3, 0.0))
    rgb, _ = bilinear(g, images.frame_atlas(tex), uv, clamp_s=clamp_s, clamp_t=clamp_t, frames=3, frame=float(k))
    emit = g.node("ShaderNodeEmission")
    g.feed(emit.inputs["Color"], rgb)
    g.links.new(emit.outputs[0], g.node("ShaderNodeOutputMaterial").inputs["Surface"])
    bpy.ops.mesh.primitive_plane_add(size=2.0)
    bpy.context.active_object.data.materials.append(mat)
    cam = bpy.data.cameras.new("cam")
    cam.type, cam.ortho_scale = "ORTHO", 2.0
    cam_obj = bpy.data.objects.new("cam", cam)
    cam_obj.location = (0.0, 0.0, 2.0)
    empty_scene.collection.objects.link(cam_obj)
    empty_scene.camera = cam_obj
    got = (render_cycles if engine == "cycles" else render_eevee)(empty_scene, size=size)[..., :3]
    centres = (np.arange(size) + 0.5) / size
    u, v = np.meshgrid(centres, 1.0 - centres)  # row 0 at the top
    want = sample(dataclasses.replace(tex, pixels=texels[k:k + 1]), np.stack([u, v], -1) * 1.6 - 0.3)[..., :3]
    tolerance = _atlas_lookup_bound(frame_size=(6, 5), uv_scale=1.6, uv_offset=-0.3)
    if engine != "cycles":  # EEVEE's beauty is half float (blender_headless.md): one step below 1
        tolerance += 2.0**-11
    err = float(np.abs(got - want).max())
    assert err <= tolerance, (err, tolerance)  # a texel step is 1/255 = 4e-3; a wrong frame ~0.5


def _atlas_lookup_bound(frame_size: tuple[int, int], uv_scale: float, uv_offset: float) -> float:
    """A float32 bound on |render - core.texture.sample| for the 4-tap lookup of
    nodes/sampling.py (bilinear), counted in half-ulps of each operation's operands.

    The taps are Closest lookups at texel centres, exact while the index is right; only the
    weights fx, fy and the mix round. With h(x) the half-ulp of float32 values up to x:
      * UV at the pixel centre (the renderer's barycentric interpolation of the corner UVs, a
        handful of roundings of values <= 1): 8 h(1);
      * uv' = uv * scale + offset (MULTIPLY, ADD): scale * e_uv + 2 h(|uv'|max);
      * p = uv' * n - 0.5 (MULTIPLY_ADD, two roundings), f = p - floor(p) (one more):
        e_f = n * e_uv' + 2 h(|p|max) + h(1);
      * the bilinear changes by at most |c1 - c0| <= 1 per unit of fx or fy, and its three Mix
        nodes round three times each: e <= e_fx + e_fy + 9 h(1)."""
    def h(x: float) -> float:  # half an ulp of float32 values of magnitude up to x
        return 2.0 ** (np.floor(np.log2(max(x, 2.0**-126))) - 24)

    uv_max = max(abs(uv_offset), abs(uv_scale + uv_offset))
    e_uv = 8 * h(1.0)
    e_uv2 = uv_scale * e_uv + 2 * h(uv_max)
    e = 9 * h(1.0)
    for n in frame_size:
        e += n * e_uv2 + 2 * h(n * uv_max + 0.5) + h(1.0)
    return float(e)
