"""The node compiler: specialisation (pruning), sharing, constant folding, snapshots, node types."""

from __future__ import annotations

import dataclasses
import difflib
import os
from pathlib import Path

import numpy as np
import pytest

from source_phong_addon.core.params import Exponent, Rim, SelfIllum, SourceMaterial, TextureSlot
from source_phong_addon.core.texture import Texture

SNAPSHOTS = Path(__file__).parent / "snapshots"
SAMPLE_DIR = Path(__file__).resolve().parents[2] / "sample_vmts" / "materials" / "models" / "sample"
DEPRECATED = {"ShaderNodeSeparateRGB", "ShaderNodeCombineRGB", "ShaderNodeMixRGB", "ShaderNodeSeparateHSV",
              "ShaderNodeCombineHSV", "ShaderNodeBsdfVelvet"}
KINDS = ("point", "sun", "spot")


def _material(**kw) -> SourceMaterial:
    slots = {r: TextureSlot(r, f"t/{r}", "sRGB" if r == "base" else "raw") for r in kw.pop("roles", ("base", "bump"))}
    base = dict(path="t.vmt", shader="vertexlitgeneric", profile="sdk2013-mp", phong=True,
                exponent=Exponent("constant", 20.0), textures=slots)
    base.update(kw)
    return SourceMaterial(**base)


def _textures(m: SourceMaterial) -> dict[str, Texture]:
    rng = np.random.default_rng(1)
    return {r: Texture(s.path, r, s.colour_space, rng.random((1, 8, 8, 4), dtype=np.float32), source_file=s.path)
            for r, s in m.textures.items()}


def _group(mat):
    return mat.node_tree.nodes["Source Phong"].node_tree


def _idnames(tree) -> set[str]:
    return {n.bl_idname for n in tree.nodes}


def _build(m, kinds=("point",), **kw):
    from source_phong_addon.blender.nodes import build_material

    return build_material(m, _textures(m), light_kinds=kinds, **kw)


def test_constant_exponent_has_no_exponent_texture_and_exposes_the_value(empty_scene):
    m = _material(roles=("base", "bump", "exponent"))
    mat = _build(m)
    group = _group(mat)
    names = [s.name for s in group.interface.items_tree if s.in_out == "INPUT"]
    assert "Exponent Map" not in names and "Phong Exponent" in names
    images = [n.image.name for n in mat.node_tree.nodes if n.bl_idname == "ShaderNodeTexImage"]
    assert "t/exponent" not in images
    assert mat.node_tree.nodes["Source Phong"].inputs["Phong Exponent"].default_value == pytest.approx(20.0)


def test_texture_exponent_wires_the_exponent_map(empty_scene):
    m = _material(roles=("base", "bump", "exponent"), exponent=Exponent("texture", 150.0))
    mat = _build(m)
    assert mat.node_tree.nodes["Source Phong"].inputs["Exponent Map"].is_linked
    assert "Phong Exponent" not in mat.node_tree.nodes["Source Phong"].inputs


def test_unused_features_make_no_nodes(empty_scene):
    plain = _group(_build(_material()))
    names = {s.name for s in plain.interface.items_tree}
    assert not {"Rim Exponent", "Rim Boost", "Envmap Tint", "Selfillum Tint", "Phong Tint"} & names
    assert "ShaderNodeTexImage" not in _idnames(plain)  # no warps
    rim = _group(_build(_material(rim=Rim(True, 4.0, 1.0, 0.0))))
    assert len(rim.nodes) > len(plain.nodes)
    warp = _group(_build(_material(roles=("base", "bump", "lightwarp"))))
    assert "ShaderNodeTexImage" in _idnames(warp)


def test_equal_fresnel_ranges_fold_to_one_constant(empty_scene):
    ranges = _group(_build(_material(fresnel_ranges=(0.2, 0.5, 1.0))))
    flat = _group(_build(_material(fresnel_ranges=(0.3, 0.3, 0.3))))
    assert "Fresnel" in {s.name for s in flat.interface.items_tree}
    assert "Fresnel Ranges" not in {s.name for s in flat.interface.items_tree}
    assert len(flat.nodes) < len(ranges.nodes) - 5


def test_one_light_slot_per_light(empty_scene):
    one = _group(_build(_material(), kinds=("point",)))
    three = _group(_build(_material(), kinds=KINDS))
    names = {s.name for s in three.interface.items_tree}
    assert {"Light 0 Position", "Light 1 Direction", "Light 2 Cone"} <= names
    assert "Light 1 Position" not in names  # a sun has a direction only
    assert not any(s.name.startswith("Light 1") for s in one.interface.items_tree)


def test_same_specialisation_shares_one_datablock(empty_scene):
    import bpy

    a = _build(_material(boost=1.0, fresnel_ranges=(0.0, 0.5, 1.0)))
    b = _build(_material(boost=6.0, fresnel_ranges=(0.05, 0.5, 1.0), path="other.vmt"))
    c = _build(_material(rim=Rim(True, 4.0, 1.0, 0.0)))
    assert _group(a) is _group(b)
    assert _group(c) is not _group(a)
    assert a.node_tree.nodes["Source Phong"].inputs["Phong Boost"].default_value == 1.0
    assert b.node_tree.nodes["Source Phong"].inputs["Phong Boost"].default_value == 6.0
    assert len([g for g in bpy.data.node_groups if g.name.startswith("Source Phong L")]) == 2


def test_uber_group_is_a_superset(empty_scene):
    m = _material()
    special = _group(_build(m, kinds=KINDS))
    uber = _group(_build(m, kinds=KINDS, uber=True))
    assert uber is not special and "uber" in uber.name
    assert len(uber.nodes) > len(special.nodes)
    assert {s.name for s in special.interface.items_tree} <= {s.name for s in uber.interface.items_tree}


def test_images_are_shared_and_set_up_for_data(empty_scene):
    import bpy

    m = _material(roles=("base", "bump"))
    tex = _textures(m)
    from source_phong_addon.blender.nodes import build_material

    build_material(m, tex, light_kinds=("point",))
    build_material(dataclasses.replace(m, boost=3.0), tex, light_kinds=("point",))
    assert len(bpy.data.images) == 2
    img = bpy.data.images["t/base"]
    assert img.alpha_mode == "CHANNEL_PACKED" and img.colorspace_settings.name == "Non-Color"
    assert img["source_phong_colour_space"] == "sRGB"
    px = np.empty(8 * 8 * 4, np.float32)
    img.pixels.foreach_get(px)
    # row 0 of the core texture (top) is Blender's last row
    assert np.allclose(px.reshape(8, 8, 4)[7], tex["base"].pixels[0, 0])


def test_light_drivers_follow_the_blender_light(empty_scene):
    import bpy

    from source_phong_addon.blender.lights import colour_scale
    from source_phong_addon.harness.scenes import build_scene

    canon = build_scene("sphere", empty_scene)
    from source_phong_addon.blender.nodes import build_material

    mat = build_material(_material(), {}, lights=canon.lights, ambient=canon.ambient)
    canon.obj.data.materials.append(mat)
    point, sun, spot = canon.lights
    point.location = (1.0, -2.0, 3.0)
    point.data.energy = 100.0
    sun.rotation_euler = (0.3, 0.4, 0.5)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    depsgraph.update()
    # drivers write the evaluated copy (what the viewport and renders shade with)
    node = mat.evaluated_get(depsgraph).node_tree.nodes["Source Phong"]
    assert tuple(node.inputs["Light 0 Position"].default_value) == pytest.approx((1.0, -2.0, 3.0))
    assert node.inputs["Light 0 Color"].default_value[0] == pytest.approx(100.0 * colour_scale("POINT") * 1.0)
    want = -sun.matrix_world.col[2].xyz
    assert tuple(node.inputs["Light 1 Direction"].default_value) == pytest.approx(tuple(want), abs=1e-5)
    from source_phong_addon.blender.lights import engine_light

    cos_inner, cos_outer = engine_light(spot).spot_cosines()
    cone = node.inputs["Light 2 Cone"].default_value
    assert cone[0] == pytest.approx(cos_outer, abs=1e-6)
    assert cone[1] == pytest.approx(1.0 / (cos_inner - cos_outer), rel=1e-4)


UPDATE_SNAPSHOTS = "SOURCE_PHONG_UPDATE_SNAPSHOTS"  # =1 rewrites the goldens (review the diff, commit them)
SNAPSHOT_PROPS = ("operation", "data_type", "interpolation", "extension", "space", "use_clamp")


def _num(x: float) -> str:
    """6 decimals, trailing zeros dropped, never ``-0`` (io_report's fmtf idea): stable text."""
    text = f"{float(x):.6f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def _snapshot(tree) -> str:
    """The group as sorted text, one line per interface input (in socket order), per node
    (``node 'name' type key=value…``: settings and the constants on unlinked inputs) and per link
    (``link 'from'.socket -> 'to'.socket``). Nodes and links are sorted, so a diff shows what changed
    instead of renumbering the file."""
    lines = [f"group '{tree.name}'"]
    lines += [f"input '{s.name}' {s.socket_type}" for s in tree.interface.items_tree if s.in_out == "INPUT"]
    nodes = []
    for n in tree.nodes:
        fields = [f"{prop}={getattr(n, prop)}" for prop in SNAPSHOT_PROPS if hasattr(n, prop)]
        for prop in ("node_tree", "image"):  # which shared group or image a node uses
            if getattr(n, prop, None) is not None:
                fields.append(f"{prop}='{getattr(n, prop).name}'")
        if n.bl_idname in ("ShaderNodeMath", "ShaderNodeVectorMath", "ShaderNodeCombineXYZ"):
            for i, sock in enumerate(n.inputs):
                if sock.enabled and not sock.is_linked and hasattr(sock, "default_value") and i < 4:
                    v = sock.default_value
                    fields.append(f"in{i}=" + (",".join(map(_num, v)) if hasattr(v, "__len__") else _num(v)))
        nodes.append(" ".join([f"node '{n.name}' {n.bl_idname}", *fields]))
    links = [f"link '{lk.from_node.name}'.{lk.from_socket.identifier} -> '{lk.to_node.name}'.{lk.to_socket.identifier}"
             for lk in tree.links]
    return "\n".join(lines + sorted(nodes) + sorted(links)) + "\n"


def _check_golden(got: str, golden: Path) -> None:
    """``got`` against the text golden; ``SOURCE_PHONG_UPDATE_SNAPSHOTS=1`` rewrites it. A missing
    golden fails: a test that writes its own expectation and passes checks nothing."""
    update = f"{UPDATE_SNAPSHOTS}=1 python -m pytest tests/blender/test_nodes.py -k test_sample_group_snapshot"
    if os.environ.get(UPDATE_SNAPSHOTS) == "1":
        golden.parent.mkdir(parents=True, exist_ok=True)
        golden.write_text(got)
    if not golden.exists():
        pytest.fail(f"{golden.name}: no golden; create it with `{update}`, review it and commit it")
    want = golden.read_text()
    if got != want:
        diff = "".join(difflib.unified_diff(want.splitlines(True), got.splitlines(True), f"{golden.name} (golden)",
                                            f"{golden.name} (built)"))
        pytest.fail(f"{golden.name} differs from the built group:\n{diff}\nif the change is intended: `{update}`")


@pytest.mark.parametrize("vmt", sorted(p.name for p in SAMPLE_DIR.rglob("*.vmt")))
def test_sample_group_snapshot(empty_scene, vmt):
    """The specialised group of each sample material (3 lights) matches its text golden
    (snapshots/<stem>.txt). Regenerate with SOURCE_PHONG_UPDATE_SNAPSHOTS=1 after an intended change."""
    import bpy

    from source_phong_addon.blender.nodes import build_group, specialise
    from source_phong_addon.core.resolve import read_material

    path = next(SAMPLE_DIR.rglob(vmt))
    m = read_material(path)
    images = {}
    for role in ("lightwarp", "phongwarp"):
        if m.has(role):
            images[role] = (bpy.data.images.new(role, 4, 4, float_buffer=True), True, True)
    if m.envmap is not None:
        images["envmap"] = (bpy.data.images.new("cube envmap", 4, 24, float_buffer=True), True, True)  # 6 faces
    spec = specialise(m, KINDS, images={r: im[0].name for r, im in images.items()},
                      clamps={r: im[1:] for r, im in images.items()})
    tree = build_group(spec, bpy, images)
    assert not (_idnames(tree) & DEPRECATED)
    _check_golden(_snapshot(tree), SNAPSHOTS / (Path(vmt).stem + ".txt"))


def test_no_deprecated_node_types_anywhere(empty_scene):
    import bpy

    m = _material(roles=("base", "bump", "exponent", "lightwarp", "phongwarp"), rim=Rim(True, 2.0, 1.0, 1.0),
                  exponent=Exponent("texture", 150.0), tint=None, alpha=0.5)
    from source_phong_addon.harness.render import add_frame_aovs

    mat = _build(m, kinds=KINDS, uber=True)
    add_frame_aovs(mat)  # the harness's AOV nodes too
    trees = [mat.node_tree, *bpy.data.node_groups]
    used = set().union(*(_idnames(t) for t in trees))
    assert not used & DEPRECATED, used & DEPRECATED
    assert "ShaderNodeMixShader" in _idnames(mat.node_tree)  # alpha through Transparent


def test_textures_are_filtered_exactly_from_closest_taps(empty_scene):
    """No engine filtering anywhere (EEVEE's differs from the model): 4 Closest taps per texture."""
    import bpy

    m = _material(roles=("base", "bump", "lightwarp"))
    mat = _build(m)
    trees = [mat.node_tree, *bpy.data.node_groups]
    images = [n for t in trees for n in t.nodes if n.bl_idname == "ShaderNodeTexImage"]
    assert images and all(n.interpolation == "Closest" for n in images)
    assert sum(n.image.name == "t/base" for n in images) == 4


def test_a_one_texel_texture_folds_to_a_constant(empty_scene):
    m = _material(roles=("base", "bump"))
    tex = _textures(m)
    tex["bump"] = Texture("t/bump", "bump", "raw", np.full((1, 1, 1, 4), 0.5, np.float32), source_file="t/bump")
    from source_phong_addon.blender.nodes import build_material

    mat = build_material(m, tex, light_kinds=("point",))
    names = {n.image.name for n in mat.node_tree.nodes if n.bl_idname == "ShaderNodeTexImage"}
    assert names == {"t/base"}


def test_envmap_cube_atlas_and_scale(empty_scene):
    from source_phong_addon.core.ingest import load
    from source_phong_addon.core.resolve import read_material

    m, tex, _ = load(SAMPLE_DIR / "envmap.vmt")
    assert read_material(SAMPLE_DIR / "envmap.vmt").envmap.scale == m.envmap.scale
    mat = _build_with(m, tex)
    node = mat.node_tree.nodes["Source Phong"]
    assert node.inputs["Envmap Scale"].default_value == pytest.approx(m.envmap.scale)
    atlas = [n.image for n in node.node_tree.nodes if n.bl_idname == "ShaderNodeTexImage"]
    faces = tex["envmap"].cube_faces[0]
    assert len(atlas) == 4 and tuple(atlas[0].size) == (faces.shape[2], 6 * faces.shape[1])
    px = np.empty(atlas[0].size[0] * atlas[0].size[1] * 4, np.float32)
    atlas[0].pixels.foreach_get(px)
    assert np.array_equal(px.reshape(6, faces.shape[1], faces.shape[2], 4), faces)  # raw (HDR): no decode


def _build_with(m, tex):
    from source_phong_addon.blender.nodes import build_material

    return build_material(m, tex, light_kinds=KINDS)


# --- engine rules, each checked by a small real render against the model or the spec ------------

RES = 32
# Cycles on the CPU evaluates the group in float32 against the model's float64: a few float32
# ulps of values <= 1 through the sRGB encode (slope <= 12.92 * 255), far below this bound.
CYCLES_BOUND = 0.05  # 8-bit sRGB levels


def _plane_frame(result):
    """The engine's per-vertex frame of the canonical plane (N = +Z, S = +X, w = -1: D3D v runs
    down, tests/harness/test_normal_convention.py), so the model applies the normal map itself
    and never reads the group's own shading normal."""
    from source_phong_addon.core.model import GBuffer

    gb = result.gbuffer
    shape = gb.position.shape
    return GBuffer(position=gb.position, uv=gb.uv, coverage=gb.coverage,
                   vertex_normal=np.broadcast_to([0.0, 0.0, 1.0], shape).copy(),
                   tangent=np.broadcast_to([1.0, 0.0, 0.0], shape).copy(),
                   binormal_sign=np.full(shape[:-1], -1.0))


def _render_plane(m, tex, tmp_path, engine="cycles", name="r"):
    from source_phong_addon.harness.render import render_material

    return render_material(m, tex, scene_name="plane", engine=engine, resolution=RES, out=tmp_path / f"{name}.exr")


def _model(m, tex, result):
    """The model on the render's plane; sRGB textures given to it decoded per texel (spec Q5), so
    the expectation is the engine's order whichever order the model itself uses."""
    from source_phong_addon.core.model import evaluate

    s = result.scene
    linear = {role: _decoded(t) for role, t in tex.items()}
    return evaluate(m, linear, _plane_frame(result), s.camera.position, s.lights, s.ambient_cube)


def _decoded(t):
    """An sRGB texture as raw linear texels, each decoded on its own (spec Q5 order), for the
    expectation; other textures unchanged."""
    from source_phong_addon.core.model import srgb_to_linear

    if t.colour_space != "sRGB":
        return t
    px = t.pixels.astype(np.float64)
    px[..., :3] = srgb_to_linear(px[..., :3])
    faces = t.cube_faces
    if faces is not None:  # a cube's faces too: they are what the model samples
        faces = faces.astype(np.float64)
        faces[..., :3] = srgb_to_linear(faces[..., :3])
        faces = faces.astype(np.float32)
    return dataclasses.replace(t, colour_space="raw", pixels=px.astype(np.float32), cube_faces=faces)


def _error(result, rgb, alpha=None, where=None):
    """Max |render - expected| in 8-bit sRGB levels on interior pixels (and ``where``); expected
    straight rgb times ``alpha``."""
    from source_phong_addon.harness.compare import interior, metrics

    cov = result.gbuffer.coverage
    a = np.ones(cov.shape) if alpha is None else np.asarray(alpha)
    expected = np.clip(rgb, 0.0, 1.0) * a[..., None]  # the beauty is premultiplied
    inside = interior(cov) if where is None else interior(cov) & where
    mt = metrics(result.layers["beauty"][..., :3], expected, inside)
    assert mt.pixels > RES * RES // 16, mt
    return mt.max_all


def _smooth_base(alpha_lo=0.0, n=16):
    """A smooth base texture (sRGB values) with alpha running alpha_lo .. 1 across u."""
    u = np.linspace(0.0, 1.0, n)
    base = np.ones((n, n, 4), np.float32)
    base[..., 0] = 0.7 + 0.2 * np.sin(u * 5)[None]
    base[..., 1] = 0.5 + 0.1 * np.cos(u * 3)[:, None]
    base[..., 2] = 0.3
    base[..., 3] = (alpha_lo + (1.0 - alpha_lo) * u)[None]
    return base


def _lit_material(roles=("base",), **kw):
    slots = {r: TextureSlot(r, f"t/{r}", "sRGB" if r == "base" else "raw") for r in roles}
    fields = dict(path="rule.vmt", shader="vertexlitgeneric", profile="sdk2013-mp", phong=True,
                  exponent=Exponent("constant", 12.0), boost=2.0, fresnel_ranges=(0.3, 0.6, 1.0), textures=slots)
    fields.update(kw)
    return SourceMaterial(**fields)


def _tex(role, px, cs="raw", **kw):
    return Texture(f"t/{role}", role, cs, np.asarray(px, np.float32)[None], source_file=f"t/{role}", **kw)


SELFILLUM_CASES = {
    # spec §2.9: mask = base alpha; mask = $selfillummask rgb per channel; $selfillumfresnel
    "alpha": dict(selfillum=SelfIllum((1.0, 0.6, 0.3))),
    "mask": dict(selfillum=SelfIllum((0.8, 1.0, 0.5)), roles=("base", "selfillummask")),
    "fresnel": dict(selfillum=SelfIllum((1.0, 0.7, 0.4), True, (0.2, 2.0, 1.5))),
}


def _selfillum_textures(m):
    tex = {"base": _tex("base", _smooth_base(), "sRGB")}
    if m.has("selfillummask"):
        mask = np.ones((16, 16, 4), np.float32)
        v = np.linspace(0.0, 1.0, 16)
        mask[..., 0], mask[..., 1], mask[..., 2] = v[:, None], 1.0 - v[:, None], v[None] * 0.5
        tex["selfillummask"] = _tex("selfillummask", mask)
    return tex


@pytest.mark.render
@pytest.mark.parametrize("variant", sorted(SELFILLUM_CASES))
def test_selfillum_glows_as_the_model(empty_scene, tmp_path, variant):
    """The "Selfillum" inputs are fed: the render matches the model's §2.9 term, and differs
    clearly from the same material without $selfillum (the known-wrong variant)."""
    kw = dict(SELFILLUM_CASES[variant])
    m = _lit_material(**kw)
    tex = _selfillum_textures(m)
    r = _render_plane(m, tex, tmp_path)
    assert "si" in r.node_group.split()
    want = _model(m, tex, r)
    assert _error(r, want.rgb) <= CYCLES_BOUND
    dark = _model(dataclasses.replace(m, selfillum=None), tex, r)
    assert _error(r, dark.rgb) > 10.0


@pytest.mark.render
def test_skin_path_without_bumpmap_uses_the_flat_normal_texel(empty_scene, tmp_path):
    """spec §1.1, §7 step 2: no $bumpmap binds (127, 127, 255); its decoded normal (-1/255, -1/255,
    1) is tilted by 0.32° from the vertex normal, which a broad bright lobe shows (1.7/255 here). The model applies the
    texel to the per-vertex frame; the exact vertex normal is the known-wrong variant."""
    from source_phong_addon.core.model import GBuffer, evaluate

    m = _lit_material(exponent=Exponent("constant", 4.0), boost=4.0, fresnel_ranges=(1.0, 1.0, 1.0))
    tex = {"base": _tex("base", np.full((2, 2, 4), 0.1), "sRGB")}  # dark: the lobe is not clipped
    r = _render_plane(m, tex, tmp_path)
    assert _error(r, _model(m, tex, r).rgb) <= CYCLES_BOUND
    gb, s = r.gbuffer, r.scene
    exact = GBuffer(position=gb.position, uv=gb.uv, coverage=gb.coverage,
                    normal=np.broadcast_to([0.0, 0.0, 1.0], gb.position.shape).copy())
    assert _error(r, evaluate(m, tex, exact, s.camera.position, s.lights, s.ambient_cube).rgb) > 1.0


def _bump(n=16):
    """A gentle normal map whose alpha (the Phong mask) varies across v."""
    v = np.linspace(0.0, 1.0, n)
    bump = np.ones((n, n, 4), np.float32)
    bump[..., 0] = 0.5 + 0.08 * np.sin(v * 7)[None]
    bump[..., 1] = 0.5 + 0.08 * np.cos(v * 5)[:, None]
    bump[..., 3] = (0.2 + 0.8 * v)[:, None]
    return bump


@pytest.mark.render
@pytest.mark.parametrize("field, value, wrong", [("half_lambert", False, True),
                                                  ("luminance_phong_mask", 0.7, 0.0)])
def test_lambert_and_luminance_mask_follow_the_material(empty_scene, tmp_path, field, value, wrong):
    """spec §0 plain path / §6: half_lambert False is Lambert saturate(N·L) (not squared); the
    luminance Phong mask lerps the mask toward dot(base, (0.3, 0.59, 0.11)). Each is its own
    specialisation, and the render matches the model with the value, not with the wrong one."""
    from source_phong_addon.blender.nodes import specialise

    m = _lit_material(roles=("base", "bump"), **{field: value})
    tex = {"base": _tex("base", _smooth_base(alpha_lo=1.0), "sRGB"), "bump": _tex("bump", _bump())}
    other = dataclasses.replace(m, **{field: wrong})
    assert specialise(m, KINDS).name != specialise(other, KINDS).name
    r = _render_plane(m, tex, tmp_path)
    assert _error(r, _model(m, tex, r).rgb) <= CYCLES_BOUND
    assert _error(r, _model(other, tex, r).rgb) > 3.0


def _warp(role):
    """A warp whose first and last texels differ strongly, so wrapping vs clamping shows."""
    if role == "lightwarp":  # 2 x 1 ramp: u = h wraps into the other texel below 0.25 and above 0.75
        px = np.array([[[0.05, 0.1, 0.2, 1.0], [0.9, 0.8, 0.7, 1.0]]])
    else:  # 4 x 4 (u = s, v = F): bright last column and row against a dark first one
        px = np.full((4, 4, 4), 1.0)
        px[:, 0, :3] = 0.05
        px[0, :, :3] = (1.0, 0.2, 0.2)
        px[:, 3, :3] = (1.5, 1.2, 0.9)
    return px


@pytest.mark.render
@pytest.mark.parametrize("role", ["lightwarp", "phongwarp"])
@pytest.mark.parametrize("clamp", [False, True])
def test_warp_addressing_follows_the_vtf_clamp_flags(empty_scene, tmp_path, role, clamp):
    """spec §2.4/§2.7 warps, §4 item 6: the warp wraps unless the VTF sets CLAMPS/CLAMPT, in the
    group as in the model; the other addressing is the known-wrong variant."""
    m = _lit_material(roles=("base", role), half_lambert=role == "phongwarp", fresnel_ranges=(0.0, 0.5, 1.2))
    tex = {"base": _tex("base", _smooth_base(alpha_lo=1.0), "sRGB"),
           role: _tex(role, _warp(role), clamp_s=clamp, clamp_t=clamp)}
    r = _render_plane(m, tex, tmp_path)
    assert _error(r, _model(m, tex, r).rgb) <= CYCLES_BOUND
    flipped = dict(tex)
    flipped[role] = dataclasses.replace(tex[role], clamp_s=not clamp, clamp_t=not clamp)
    assert _error(r, _model(m, flipped, r).rgb) > 1.0


def _checker(n=4, lo=0.1, hi=0.9):
    i = np.add.outer(np.arange(n), np.arange(n)) % 2
    px = np.ones((n, n, 4), np.float32)
    px[..., :3] = np.where(i[..., None] == 1, hi, lo)
    return px


def _albedo_only(tex_roles=("base",)):
    """Phong boost 0 and $selfillum with an opaque base: the output is the albedo itself (spec
    §2.9: Dc = lerp(Dc, tint · albedo, base.a = 1), tint 1), so a render shows the base lookup."""
    return _lit_material(roles=tex_roles, boost=0.0, selfillum=SelfIllum((1.0, 1.0, 1.0)))


@pytest.mark.render
def test_srgb_texels_are_decoded_before_filtering(empty_scene, tmp_path):
    """spec Q5: each texel decoded, then the bilinear blend. The expectation is computed from the
    spec alone (core.texture.sample of the decoded texels at the render's UVs); decoding after the
    filter (the order of Cycles' own sRGB images) is the known-wrong variant."""
    from source_phong_addon.core.model import srgb_to_linear
    from source_phong_addon.core.texture import sample

    m = _albedo_only()
    tex = {"base": _tex("base", _checker(), "sRGB")}
    r = _render_plane(m, tex, tmp_path)
    uv = r.gbuffer.uv
    assert _error(r, sample(_decoded(tex["base"]), uv)[..., :3]) <= CYCLES_BOUND
    # measured on this 4 x 4 checker (0.1 / 0.9): decoding after the filter is 48.6/255 off (73.2 at 0 / 1)
    assert _error(r, srgb_to_linear(sample(tex["base"], uv)[..., :3])) > 20.0


def _opacity_case(**kw):
    """A base whose alpha runs 0.05 .. 1 across u (the ramp the opacity rules read)."""
    m = _lit_material(**kw)
    return m, {"base": _tex("base", _smooth_base(alpha_lo=0.05), "sRGB")}


def _beauty_alpha(r):
    from source_phong_addon.harness.compare import interior

    return r.layers["beauty"][..., 3], interior(r.gbuffer.coverage)


# mode -> (fields, coverage rule): the engine's blend state (BaseShader.cpp) on a base whose alpha
# runs 0.05 .. 1 (a loose image: translucent when a texel's alpha is below 1). A = the pixel's
# alpha from the shader alpha a (§2.12, base alpha here): blending only with $translucent (or
# $alpha < 1); the alpha test keeps a >= $alphatestreference (0.7 when it is not > 0).
OPACITY_CASES = {
    "opaque": ({}, lambda a: np.ones(a.shape)),
    "translucent": ({"translucent": True}, lambda a: a),
    "alphatest": ({"alpha_test": True, "alpha_test_reference": 0.6}, lambda a: (a >= 0.6) * 1.0),
    "alphatest_default_reference": ({"alpha_test": True, "alpha_test_reference": 0.0}, lambda a: (a >= 0.7) * 1.0),
    "additive": ({"additive": True}, lambda a: np.ones(a.shape)),
    "additive_translucent": ({"additive": True, "translucent": True}, lambda a: a),
}


@pytest.mark.render
@pytest.mark.parametrize("mode", sorted(OPACITY_CASES))
def test_opacity_follows_the_engine(empty_scene, tmp_path, mode):
    """Opaque draws alpha 1 whatever the base alpha; $translucent blends with the §2.12 alpha;
    $alphatest keeps alpha >= its reference, nothing else; $additive adds colour x A and hides
    nothing (alpha 0 on a transparent film)."""
    fields, rule = OPACITY_CASES[mode]
    m, tex = _opacity_case()
    m = _with(m, **fields)
    r = _render_plane(m, tex, tmp_path)
    want = _model(m, tex, r)
    a, inside = _beauty_alpha(r)
    shader_alpha = _shader_alpha(m, tex, r)
    coverage = rule(shader_alpha)
    assert shader_alpha[inside].min() < 0.2  # the base alpha really varies
    if mode.startswith("alphatest"):
        ref = fields["alpha_test_reference"] or 0.7
        inside &= np.abs(shader_alpha - ref) > 1e-3  # away from the threshold, where float32 may flip
        assert coverage[inside].any() and not coverage[inside].all()
    film = np.zeros(a.shape) if mode.startswith("additive") else coverage
    assert np.abs(a - film)[inside].max() < 1e-5
    assert _error(r, want.rgb, coverage, where=inside) <= CYCLES_BOUND


def _shader_alpha(m, tex, r):
    """The §2.12 shader alpha (before the blend state): the model's alpha of the same material
    blended and not alpha-tested (whichever alpha the model reports, that one is the shader's)."""
    return _model(_with(m, translucent=True, alpha_test=False, additive=False), tex, r).alpha


def _with(m, **fields):
    """``m`` with contract fields the resolver may not have yet (read with getattr by the nodes)."""
    try:
        return dataclasses.replace(m, **fields)
    except TypeError:
        m = dataclasses.replace(m)
        for k, v in fields.items():
            object.__setattr__(m, k, v)
        return m


@pytest.mark.render
@pytest.mark.parametrize("nocull", [False, True])
def test_back_faces_are_culled_unless_nocull(empty_scene, render_cycles, nocull):
    """The engine culls back faces unless $nocull: the canonical plane turned over shows only its
    back to the camera, so it is drawn (alpha 1) with $nocull and is absent (alpha 0) without."""
    import math

    from source_phong_addon.blender.nodes import build_material
    from source_phong_addon.harness.scenes import build_scene

    canon = build_scene("plane", empty_scene)
    m = _with(_lit_material(roles=()), nocull=nocull)
    mat = build_material(m, {}, lights=canon.lights, ambient=canon.ambient)
    assert mat.use_backface_culling is not nocull
    canon.obj.data.materials.append(mat)
    canon.obj.rotation_euler = (math.pi, 0.0, 0.0)
    alpha = render_cycles(empty_scene)[..., 3]
    assert alpha.max() == (1.0 if nocull else 0.0)
    assert (alpha == 1.0).sum() > (RES * RES // 8 if nocull else -1)


# --- the same rules in EEVEE (one subprocess renders every case: EEVEE is slow, and may hang) ----

EEVEE_TIMEOUT = 600

# $detail cases (core/detail.py, SDK 2013 common_ps_fxc.h TextureCombine / ...PostLighting), here
# because the EEVEE case list below names two of them; the Cycles test is at the end of the file.

DETAIL_WRONG = {0: 1, 1: 0, 2: 1, 5: 1, 6: 5}  # each mode's known-wrong variant: another mode
UNLIT_DETAIL_WRONG = {**DETAIL_WRONG, 7: 0, 8: 2, 9: 8}  # 7..9: the generic shader only


def _detail_texture(n=8):
    """A smooth, wrapping detail texture (values around the mod2x neutral 0.5) with varying alpha."""
    u = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    px = np.ones((n, n, 4), np.float32)
    px[..., 0] = 0.5 + 0.3 * np.sin(u)[None]
    px[..., 1] = 0.5 + 0.25 * np.cos(u)[:, None]
    px[..., 2] = 0.45
    px[..., 3] = (0.6 + 0.4 * np.sin(u))[:, None]
    return px


def _detail_case(mode, factor=0.7, **kw):
    from source_phong_addon.core.params import Detail

    m = _lit_material(roles=("base", "detail"), detail=Detail(scale=1.5, blend_mode=mode, blend_factor=factor), **kw)
    tex = {"base": _tex("base", _smooth_base(alpha_lo=1.0), "sRGB"), "detail": _tex("detail", _detail_texture())}
    return m, tex


def _cube_texture(n=4):
    """A raw (HDR) envmap cube: each face its own colour ramp across u and v, so the face choice
    and the face coordinates both show."""
    u = (np.arange(n) + 0.5) / n
    faces = np.ones((6, n, n, 4), np.float32)
    for f in range(6):
        faces[f, ..., 0] = 0.2 + 0.15 * f + 0.6 * u[None]
        faces[f, ..., 1] = 0.1 + 1.2 * u[:, None]
        faces[f, ..., 2] = 0.5 + 0.1 * f
    return Texture("t/envmap", "envmap", "raw", faces[:1].copy(), source_file="t/envmap", cube_faces=faces[None])



def _unlit_case(mode=-1, envmap=False):
    """An UnlitGeneric material with $selfillum (so the detail order shows), $detail (``mode`` >=
    0, x $detailtint) and/or $envmap, with its textures."""
    from source_phong_addon.core.params import Detail, EnvMap

    roles = ("base",) + (("detail",) if mode >= 0 else ()) + (("envmap",) if envmap else ())
    m = SourceMaterial(path="u.vmt", shader="unlitgeneric", profile="sdk2013-mp", phong=False,
                       color=(0.4, 0.3, 0.2), selfillum=SelfIllum((2.0, 1.0, 0.5)),
                       detail=Detail(scale=1.5, blend_mode=mode, blend_factor=0.7, tint=(1.2, 0.8, 0.6))
                       if mode >= 0 else None, envmap=EnvMap(tint=(0.8, 0.6, 1.0), scale=0.5) if envmap else None,
                       textures={r: TextureSlot(r, f"t/{r}", "sRGB" if r == "base" else "raw") for r in roles})
    tex = {"base": _tex("base", _smooth_base(alpha_lo=0.0), "sRGB")}
    if mode >= 0:
        tex["detail"] = _tex("detail", _detail_texture())
    if envmap:
        tex["envmap"] = _cube_texture()
    return m, tex


def _srgb_byte_cube(cube: Texture) -> Texture:
    """``cube``'s faces as an 8-bit sRGB envmap (k/255, as vtf.decode gives an RGBA8888 cube)."""
    k = np.rint(np.clip(cube.cube_faces, 0.0, 1.0) * 255.0)
    faces = (k / 255.0).astype(np.float32)
    return Texture("t/envmap8", "envmap", "sRGB", faces[:, 0].copy(), source_file="t/envmap8",
                   format="RGBA8888", cube_faces=faces)


# EEVEE writes its beauty as float16: one half-float step (2^-11 relative) of a value <= 1 is at
# most 255 * (1.055 / 2.4) * 2^-11 = 0.055 sRGB levels; two steps leave room for llvmpipe's
# float32 exp2/log2 in pow (blender_headless.md measured 0.046 against float64).
EEVEE_BOUND = 2 * 255 * (1.055 / 2.4) * 2.0**-11


def _eevee_cases() -> dict:
    """name -> (material, textures): one case per rule above, on the plane."""
    cases = {}
    for variant in ("mask", "fresnel"):
        kw = dict(SELFILLUM_CASES[variant])
        m = _lit_material(**kw)
        cases[f"selfillum_{variant}"] = (m, _selfillum_textures(m))
    lit_tex = {"base": _tex("base", _smooth_base(alpha_lo=1.0), "sRGB"), "bump": _tex("bump", _bump())}
    cases["lambert"] = (_lit_material(roles=("base", "bump"), half_lambert=False), lit_tex)
    cases["luminance_mask"] = (_lit_material(roles=("base", "bump"), luminance_phong_mask=0.7), lit_tex)
    cases["lightwarp_wrap"] = (_lit_material(roles=("base", "lightwarp"), half_lambert=False),
                               {"base": lit_tex["base"], "lightwarp": _tex("lightwarp", _warp("lightwarp"))})
    cases["flat_normal"] = (_lit_material(exponent=Exponent("constant", 4.0), boost=4.0, fresnel_ranges=(1.0,) * 3),
                            {"base": _tex("base", np.full((2, 2, 4), 0.1), "sRGB")})
    cases["srgb_checker"] = (_albedo_only(), {"base": _tex("base", _checker(), "sRGB")})
    for mode in (0, 6):  # $detail: raw mod2x before the lighting, sRGB threshold fade after it
        cases[f"detail_{mode}"] = _detail_case(mode)
    cases["unlit_detail_envmap"] = _unlit_case(5, envmap=True)
    m, tex = _unlit_case(envmap=True)
    cases["unlit_envmap_8bit_srgb"] = (m, dict(tex, envmap=_srgb_byte_cube(tex["envmap"])))
    for mode in ("translucent", "alphatest", "additive_translucent"):
        m, tex = _opacity_case()
        cases[mode] = (_with(m, **OPACITY_CASES[mode][0]), tex)
    return cases


def _expected_alpha(name, m, tex, r):
    """(film alpha, factor on the straight colour) of case ``name`` (OPACITY_CASES), else opaque."""
    if name not in OPACITY_CASES:
        one = np.ones(r.gbuffer.coverage.shape)
        return one, one
    coverage = OPACITY_CASES[name][1](_shader_alpha(m, tex, r))
    return (np.zeros(coverage.shape) if name.startswith("additive") else coverage), coverage


def _render_turned_plane(m, engine: str, path: Path) -> np.ndarray:
    """The canonical plane turned over (only its back faces the camera), rendered; RGBA saved."""
    import math

    import bpy

    from source_phong_addon.blender.nodes import build_material
    from source_phong_addon.harness.render import configure
    from source_phong_addon.harness.scenes import build_scene

    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    canon = build_scene("plane", scene)
    mat = build_material(m, {}, lights=canon.lights, ambient=canon.ambient, engine=engine)
    canon.obj.data.materials.append(mat)
    canon.obj.rotation_euler = (math.pi, 0.0, 0.0)
    configure(scene, engine, 1, RES)
    from source_phong_addon.core.scene import read_exr

    scene.render.filepath = str(path)
    bpy.ops.render.render(write_still=True)
    return read_exr(path)["ViewLayer.Combined.A"]


def _eevee_worker(out: str) -> None:
    from source_phong_addon.harness.render import render_material

    for nocull in (False, True):
        alpha = _render_turned_plane(_with(_lit_material(roles=()), nocull=nocull), "eevee",
                                     Path(out) / f"backface_{nocull}.exr")
        np.save(Path(out) / f"backface_{nocull}.npy", alpha)
    for name, (m, tex) in _eevee_cases().items():
        # a case that is not opaque gets its G-buffer from render_material's second, opaque render
        render_material(m, tex, scene_name="plane", engine="eevee", resolution=RES, out=Path(out) / f"{name}.exr")


@pytest.fixture(scope="module")
def eevee_renders(tmp_path_factory):
    import subprocess
    import sys
    import types

    from source_phong_addon.core.scene import read_gbuffer, read_scene

    out = tmp_path_factory.mktemp("eevee_rules")
    repo = Path(__file__).resolve().parents[2]
    script = f"import sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); import test_nodes; " \
             f"test_nodes._eevee_worker({str(out)!r})"
    proc = subprocess.run([sys.executable, "-c", script], cwd=repo, capture_output=True, text=True,
                          env=dict(os.environ, PYTHONPATH=str(repo)), timeout=EEVEE_TIMEOUT)
    assert proc.returncode == 0, proc.stderr[-3000:]
    results = {f"backface_{nocull}": np.load(out / f"backface_{nocull}.npy") for nocull in (False, True)}
    for name in _eevee_cases():
        scene = read_scene(out / f"{name}.json")
        gb, beauty = read_gbuffer(out / f"{name}.exr", scene.gbuffer)
        results[name] = types.SimpleNamespace(gbuffer=gb, scene=scene, layers={"beauty": beauty})
    return results


@pytest.mark.render
@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(_eevee_cases()))
def test_eevee_follows_the_same_rules(empty_scene, eevee_renders, name):
    """Each rule's case rendered by EEVEE matches the model (sRGB decoded per texel) within the
    half-float bound, with the engine's coverage."""
    from source_phong_addon.harness.compare import interior

    m, tex = _eevee_cases()[name]
    r = eevee_renders[name]
    want = _model(m, tex, r)
    coverage, factor = _expected_alpha(name, m, tex, r)
    inside = interior(r.gbuffer.coverage)
    if name == "alphatest":  # a pixel within 1e-3 of the reference may go either way in half float
        inside &= np.abs(_shader_alpha(m, tex, r) - 0.6) > 1e-3
    assert np.abs(r.layers["beauty"][..., 3] - coverage)[inside].max() <= 2.0**-10  # half float
    assert _error(r, want.rgb, factor, where=inside) <= EEVEE_BOUND


@pytest.mark.render
@pytest.mark.parametrize("translucent", [False, True])
def test_unlitgeneric_gets_its_own_group(empty_scene, tmp_path, translucent):
    """UnlitGeneric is base x M (per-texel decoded base, gamma-table $color), alpha base.a x $alpha
    when it blends, opaque otherwise; no lights, no Phong group. Expected values from those rules."""
    import bpy

    from source_phong_addon.core.texture import sample

    m = SourceMaterial(path="u.vmt", shader="unlitgeneric", profile="sdk2013-mp", phong=False,
                       color=(0.9, 0.5, 0.25), alpha=0.8 if translucent else 1.0, translucent=translucent,
                       textures={"base": TextureSlot("base", "t/base", "sRGB")})
    tex = {"base": _tex("base", _smooth_base(alpha_lo=0.2), "sRGB")}
    r = _render_plane(m, tex, tmp_path)
    assert r.node_group.startswith("Source Unlit")
    assert not [gr for gr in bpy.data.node_groups if gr.name.startswith("Source Phong L")]
    texel = sample(_decoded(tex["base"]), r.gbuffer.uv)
    rgb = texel[..., :3] * np.asarray(m.color)
    alpha = texel[..., 3] * m.alpha if translucent else None
    assert _error(r, rgb, alpha) <= CYCLES_BOUND
    if translucent:
        from source_phong_addon.harness.compare import interior

        inside = interior(r.gbuffer.coverage)
        assert np.abs(r.layers["beauty"][..., 3] - alpha)[inside].max() < 1e-5
    else:
        assert _error(r, texel[..., :3]) > 10.0  # $color is applied


def test_the_number_of_lights_is_a_static_combo(empty_scene):
    """spec §3 NUM_LIGHTS 0..4: one group per light count (and kinds), each with exactly its slots;
    a fifth light is refused (the engine folds it into the ambient cube)."""
    from source_phong_addon.blender.nodes import specialise

    names = set()
    for n in range(5):
        group = _group(_build(_material(), kinds=("point",) * n))
        names.add(group.name)
        slots = {s.name.split(" ")[1] for s in group.interface.items_tree if s.name.startswith("Light ")}
        assert slots == {str(i) for i in range(n)}
    assert len(names) == 5
    with pytest.raises(ValueError, match="at most 4"):
        specialise(_material(), ("point",) * 5)


@pytest.mark.render
@pytest.mark.parametrize("feature", ["selfillum_mask", "selfillum_alpha", "blend_tint"])
def test_unlitgeneric_selfillum_and_blend_tint(empty_scene, tmp_path, feature):
    """UnlitGeneric's albedo (base x M, or the §2.8 $blendtintbybasealpha lerp) lerped toward
    $selfillumtint x albedo by $selfillummask.rgb or base alpha (§2.9, no lighting), values by hand."""
    from source_phong_addon.core.texture import sample

    roles = ("base", "selfillummask") if feature == "selfillum_mask" else ("base",)
    slots = {r: TextureSlot(r, f"t/{r}", "sRGB" if r == "base" else "raw") for r in roles}
    extra = {"blend_tint": dict(blend_tint_by_base_alpha=True, blend_tint_color_over_base=0.3)}.get(
        feature, dict(selfillum=SelfIllum((2.0, 1.0, 0.5))))
    m = SourceMaterial(path="u.vmt", shader="unlitgeneric", profile="sdk2013-mp", phong=False,
                       color=(0.9, 0.5, 0.25), textures=slots, **extra)
    tex = {"base": _tex("base", _smooth_base(alpha_lo=0.0), "sRGB")}
    if feature == "selfillum_mask":
        tex["selfillummask"] = _selfillum_textures(_lit_material(roles=roles))["selfillummask"]
    r = _render_plane(m, tex, tmp_path)
    uv = r.gbuffer.uv
    texel = sample(_decoded(tex["base"]), uv)
    rgb, a, M = texel[..., :3], texel[..., 3:], np.asarray(m.color)
    if feature == "blend_tint":
        want = rgb + ((rgb * M + (M - rgb * M) * 0.3) - rgb) * a
    else:
        albedo = rgb * M
        mask = sample(tex["selfillummask"], uv)[..., :3] if feature == "selfillum_mask" else a
        want = albedo + (np.asarray(m.selfillum.tint) * albedo - albedo) * mask
    assert _error(r, want) <= CYCLES_BOUND
    assert _error(r, rgb * M) > 5.0  # the feature shows


@pytest.mark.render
def test_blender_lit_selfillum_mask_is_per_channel(empty_scene, render_cycles):
    """Blender-lit's self-illumination emission is $selfillumtint x albedo x $selfillummask.rgb,
    per channel (spec §2.9): constant 1x1 textures make it one colour, by hand."""
    from source_phong_addon.blender.nodes.blender_lit import build_blender_lit
    from source_phong_addon.core.model import srgb_to_linear
    from source_phong_addon.harness.scenes import build_scene

    canon = build_scene("plane", empty_scene)
    m = _lit_material(roles=("base", "selfillummask"), selfillum=SelfIllum((1.0, 0.8, 0.5)))
    tex = {"base": _tex("base", np.full((1, 1, 4), 0.8), "sRGB"),
           "selfillummask": _tex("selfillummask", [[[0.2, 0.6, 1.0, 1.0]]])}
    mat = build_blender_lit(m, tex, parts=("selfillum",))
    canon.obj.data.materials.append(mat)
    px = render_cycles(empty_scene)
    covered = px[..., 3] == 1.0
    want = np.asarray(m.selfillum.tint) * srgb_to_linear(np.full(3, 0.8)) * np.array([0.2, 0.6, 1.0])
    assert covered.sum() > RES * RES // 8
    assert np.abs(px[covered][:, :3] - want).max() < 1e-6


@pytest.mark.render
@pytest.mark.slow
@pytest.mark.parametrize("nocull", [False, True])
def test_eevee_culls_back_faces_unless_nocull(eevee_renders, nocull):
    """EEVEE honours use_backface_culling: the turned-over plane is absent without $nocull."""
    alpha = eevee_renders[f"backface_{nocull}"]
    assert alpha.max() == (1.0 if nocull else 0.0)
    assert (alpha == 1.0).sum() > (RES * RES // 8 if nocull else -1)


@pytest.mark.render
@pytest.mark.parametrize("mode, factor", [(mode, 0.7) for mode in sorted(DETAIL_WRONG)] + [(6, 0.3)])
def test_detail_blends_as_the_model(empty_scene, tmp_path, mode, factor):
    """$detail at base UV x $detailscale (v down), raw for mode 0 and sRGB otherwise (spec §2.14),
    combined before the lighting (0-2) or after it (5, 6; factor 0.3 takes mode 6's f < 0.5
    branch): the render matches core.model; the model with another blend mode is the known-wrong
    variant. Without $detail, or without its texture, no detail combo."""
    from source_phong_addon.blender.nodes import specialise

    m, tex = _detail_case(mode, factor)
    r = _render_plane(m, tex, tmp_path)
    assert f"d{mode}" in r.node_group.split()
    assert _error(r, _model(m, tex, r).rgb) <= CYCLES_BOUND
    wrong = dataclasses.replace(m, detail=dataclasses.replace(m.detail, blend_mode=DETAIL_WRONG[mode]))
    assert _error(r, _model(wrong, tex, r).rgb) > 3.0
    plain = dataclasses.replace(m, detail=None)
    assert specialise(plain, KINDS).detail == -1
    assert specialise(m, KINDS, roles=frozenset({"base"})).detail == -1  # no texture: no combo


@pytest.mark.render
@pytest.mark.parametrize("mode", sorted(UNLIT_DETAIL_WRONG))
def test_unlitgeneric_detail_blends_as_the_model(empty_scene, tmp_path, mode):
    """UnlitGeneric's $detail (vertexlit_and_unlit_generic_ps2x.fxc): the detail x $detailtint
    combined with the base before the albedo (0-2, 7-9) or with the albedo before the
    self-illumination lerp (5, 6), here with $selfillum so the order shows and the combined base
    alpha (8, 9) is the self-illumination mask; the render matches core.model (which runs
    core/unlit.py), and the model with another blend mode is the known-wrong variant."""
    m, tex = _unlit_case(mode)
    detail = m.detail
    r = _render_plane(m, tex, tmp_path)
    assert r.node_group.startswith("Source Unlit") and r.node_group.endswith(f" d{mode}")
    assert _error(r, _model(m, tex, r).rgb) <= CYCLES_BOUND
    wrong = dataclasses.replace(m, detail=dataclasses.replace(detail, blend_mode=UNLIT_DETAIL_WRONG[mode]))
    assert _error(r, _model(wrong, tex, r).rgb) > 3.0
    if mode == 9:  # the alpha only (the self-illumination mask here); $detailtint does not show
        assert _error(r, _model(dataclasses.replace(m, detail=None), tex, r).rgb) > 3.0
        return
    untinted = dataclasses.replace(m, detail=dataclasses.replace(detail, tint=(1.0, 1.0, 1.0)))
    assert _error(r, _model(untinted, tex, r).rgb) > 1.0  # $detailtint applies


@pytest.mark.render
def test_unlitgeneric_envmap_as_the_model(empty_scene, tmp_path):
    """UnlitGeneric's envmap (vertexlit_and_unlit_generic_ps2x.fxc): Dc + ENV_MAP_SCALE x cube(R) x
    $envmaptint, R reflected about the interpolated vertex normal; the render matches core.model;
    no envmap, and the +Z face (the one the plane reflects into) turned upside down, are the
    known-wrong variants."""
    m, tex = _unlit_case(envmap=True)
    r = _render_plane(m, tex, tmp_path)
    assert r.node_group.startswith("Source Unlit") and r.node_group.endswith(" si env")
    assert _error(r, _model(m, tex, r).rgb) <= CYCLES_BOUND
    assert _error(r, _model(dataclasses.replace(m, envmap=None), tex, r).rgb) > 10.0
    faces = tex["envmap"].cube_faces.copy()
    faces[0, 4] = faces[0, 4, ::-1]
    flipped = dict(tex, envmap=dataclasses.replace(tex["envmap"], cube_faces=faces))
    assert _error(r, _model(m, flipped, r).rgb) > 1.0


@pytest.mark.render
def test_unlitgeneric_8bit_srgb_envmap_as_the_model(empty_scene, tmp_path):
    """An 8-bit sRGB envmap cube (LDR, spec §2.14) is a byte atlas of the stored texels
    (images.cube_atlas), decoded per texel by the lookup before the bilinear (sampling.cube) as
    core.model decodes the faces: the render matches the model with the faces decoded once; read
    raw, or decoded twice, is wrong."""
    from source_phong_addon.blender import images

    m, tex = _unlit_case(envmap=True)
    env = _srgb_byte_cube(tex["envmap"])
    tex = dict(tex, envmap=env)
    r = _render_plane(m, tex, tmp_path)
    atlas = images.cube_atlas(env)
    assert not atlas.is_float and atlas[images.CUBE_DECODE] == "sRGB"
    assert _error(r, _model(m, tex, r).rgb) <= CYCLES_BOUND  # _model: the faces decoded once
    raw = dataclasses.replace(env, colour_space="raw")
    assert _error(r, _model(m, dict(tex, envmap=raw), r).rgb) > 3.0
    once = _decoded(env)
    twice = dataclasses.replace(once, colour_space="sRGB")
    assert _error(r, _model(m, dict(tex, envmap=twice), r).rgb) > 3.0

