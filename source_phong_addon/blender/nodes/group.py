"""The "Source Phong" node group: the skin shader's per-pixel lighting as math nodes (spec §7).

One group per :class:`Specialisation`; it holds only the nodes its features need, with
constants folded while building (``Graph``). Inputs are the artist-facing parameters, the
per-pixel texture samples (taken by the material around it, which owns the images) and one
slot per local light; outputs are the linear colour and alpha the engine writes (spec §2.12).
"""

from __future__ import annotations

from typing import Any

from . import detail as detail_nodes
from .graph import Graph, Value, is_const
from .sampling import bilinear, cube
from .specialise import Specialisation

# Group input (name, socket type, default); defaults are the SDK runtime defaults (spec §1.1).
_COLOR = "NodeSocketColor"
_FLOAT = "NodeSocketFloat"
_VECTOR = "NodeSocketVector"
AMBIENT_FACES = ("+X", "-X", "+Y", "-Y", "+Z", "-Z")  # spec §2.4 register order


def interface(spec: Specialisation) -> list[tuple[str, str, Any]]:
    """The group's inputs for ``spec``, in order."""
    s: list[tuple[str, str, Any]] = [("Normal", _VECTOR, (0.0, 0.0, 1.0))]
    if spec.base:
        s += [("Base Color", _COLOR, (1.0, 1.0, 1.0, 1.0)), ("Base Alpha", _FLOAT, 1.0)]
    if spec.mask == "input":
        s.append(("Phong Mask", _FLOAT, 1.0))
    if spec.luminance_mask:
        s.append(("Luminance Phong Mask", _FLOAT, 0.0))  # $basemapluminancephongmask (spec §6)
    if spec.exponent_map:
        s += [("Exponent Map", _COLOR, (1.0, 1.0, 1.0, 1.0)), ("Exponent Map Alpha", _FLOAT, 1.0)]
    s.append(("Color", _COLOR, (1.0, 1.0, 1.0, 1.0)))  # M.rgb, linear (spec §2.8)
    if spec.alpha:
        s.append(("Alpha", _FLOAT, 1.0))
    if spec.blend_tint:
        s.append(("Blend Tint Over Base", _FLOAT, 0.0))
    s.append(("Phong Boost", _FLOAT, 1.0))
    if spec.exponent == "constant":
        s.append(("Phong Exponent", _FLOAT, 150.0))
    elif spec.exponent == "factor":
        s.append(("Phong Exponent Factor", _FLOAT, 0.0))
    if spec.fresnel == "ranges":
        s.append(("Fresnel Ranges", _VECTOR, (0.0, 0.5, 1.0)))
    else:
        s.append(("Fresnel", _FLOAT, 0.5))
    if spec.tint == "constant":
        s.append(("Phong Tint", _COLOR, (1.0, 1.0, 1.0, 1.0)))
    if spec.rim:
        s += [("Rim Exponent", _FLOAT, 4.0), ("Rim Boost", _FLOAT, 1.0)]
        if spec.rim_mask:
            s.append(("Rim Mask", _FLOAT, 0.0))
    if spec.envmap:
        s += [("Envmap Tint", _COLOR, (1.0, 1.0, 1.0, 1.0)), ("Envmap Fresnel", _FLOAT, 0.0)]
        s += [("Envmap Mask", _FLOAT, 1.0), ("Envmap Scale", _FLOAT, 1.0)]
    if spec.selfillum:
        s.append(("Selfillum Tint", _COLOR, (1.0, 1.0, 1.0, 1.0)))  # $selfillumtint, raw (spec §2.14)
        if spec.selfillum == "mask":
            s.append(("Selfillum Mask", _COLOR, (1.0, 1.0, 1.0, 1.0)))  # $selfillummask texel, raw rgb
        elif spec.selfillum == "fresnel":
            # spec §2.9 C++ constants of $selfillumfresnelminmaxexp (min, max, exp):
            # bias = min / max (0 if max = 0), scale = 1 - bias, brightness = max
            s.append(("Selfillum Fresnel", _VECTOR, (0.0, 1.0, 1.0)))  # (bias, scale, exponent)
            s.append(("Selfillum Brightness", _FLOAT, 1.0))
    if spec.detail >= 0:
        s += list(detail_nodes.INPUTS)  # the detail texel (decoded by mode) and $detailblendfactor
    for face in AMBIENT_FACES:
        s.append((f"Ambient {face}", _COLOR, (0.0, 0.0, 0.0, 1.0)))
    for i, kind in enumerate(spec.lights):
        s.append((f"Light {i} Color", _COLOR, (0.0, 0.0, 0.0, 1.0)))  # engine units, C_i
        if kind == "sun":
            s.append((f"Light {i} Direction", _VECTOR, (0.0, 0.0, -1.0)))
        else:
            s.append((f"Light {i} Position", _VECTOR, (0.0, 0.0, 0.0)))
            s.append((f"Light {i} Attenuation", _VECTOR, (0.0, 0.0, 1.0)))  # a0, a1, a2
        if kind == "spot":
            s.append((f"Light {i} Direction", _VECTOR, (0.0, 0.0, -1.0)))
            s.append((f"Light {i} Cone", _VECTOR, (0.0, 1.0, 1.0)))  # cos φ/2, 1/(cosθ/2-cosφ/2), falloff
    return s


def build_group(spec: Specialisation, bpy: Any, images: dict[str, tuple[Any, bool, bool]] | None = None) -> Any:
    """The node group for ``spec``: reused when it exists (same specialisation, same datablock).

    ``images``: role -> (bpy image, clamp s, clamp t) for the textures sampled inside the group
    (warps, envmap); their names and the warps' clamp flags are part of ``spec``.
    """
    existing = bpy.data.node_groups.get(spec.name)
    if existing is not None and existing.get("source_phong_spec") == repr(spec):
        return existing
    tree = bpy.data.node_groups.new(spec.name, "ShaderNodeTree")
    tree["source_phong_spec"] = repr(spec)
    for name, socket_type, default in interface(spec):
        item = tree.interface.new_socket(name, in_out="INPUT", socket_type=socket_type)
        item.default_value = default
    tree.interface.new_socket("Color", in_out="OUTPUT", socket_type=_COLOR)
    tree.interface.new_socket("Alpha", in_out="OUTPUT", socket_type=_FLOAT)
    _ShaderBody(tree, spec, images or {}, bpy).build()
    return tree


LUMINANCE = (0.3, 0.59, 0.11)  # spec §6 $basemapluminancephongmask weights


def luminance(g: Graph, rgb: Value) -> Value:
    """dot(rgb, (0.3, 0.59, 0.11)) of the linear base colour (spec §6)."""
    return g.dot(rgb, LUMINANCE)


AMBIENT_GROUP = "Source Phong ambient cube"


def ambient_cube_group(bpy: Any) -> Any:
    """Shared: spec §2.4 AmbientCube(n) = Σ n_a² · (n_a ≥ 0 ? A[+a] : A[−a]) of a unit n and the
    six colours (fewer nodes per specialised group: build time grows with a tree's node count)."""
    tree = bpy.data.node_groups.get(AMBIENT_GROUP)
    if tree is not None and tree.get("source_phong_version") == 1:
        return tree
    if tree is None:
        tree = bpy.data.node_groups.new(AMBIENT_GROUP, "ShaderNodeTree")
        tree.interface.new_socket("Normal", in_out="INPUT", socket_type=_VECTOR)
        for face in AMBIENT_FACES:
            tree.interface.new_socket(face, in_out="INPUT", socket_type=_COLOR)
        tree.interface.new_socket("Color", in_out="OUTPUT", socket_type=_COLOR)
    tree.nodes.clear()
    tree["source_phong_version"] = 1
    g = Graph(tree)
    inp, out = g.node("NodeGroupInput"), g.node("NodeGroupOutput")
    total: Value = (0.0, 0.0, 0.0)
    for axis, c in enumerate(g.separate(inp.outputs[0])):
        side = g.math("GREATER_THAN", c, 0.0)  # n_a = 0 has weight 0, so > equals ≥
        face = g.vlerp(inp.outputs[2 + 2 * axis], inp.outputs[1 + 2 * axis], side)
        total = g.vadd(total, g.vscale(face, g.mul(c, c)))
    g.links.new(total, out.inputs[0])
    return tree


class _ShaderBody:
    def __init__(self, tree: Any, spec: Specialisation, images: dict[str, Any], bpy: Any):
        self.g = Graph(tree)
        self.spec = spec
        self.images = images
        self.bpy = bpy
        self.inp = self.g.node("NodeGroupInput")
        self.out = self.g.node("NodeGroupOutput")
        self.geo = None

    def input(self, name: str) -> Any:
        return self.inp.outputs[name]

    def maybe(self, name: str, fallback: Value) -> Value:
        return self.inp.outputs[name] if name in self.inp.outputs else fallback

    def geometry(self) -> Any:
        if self.geo is None:
            self.geo = self.g.node("ShaderNodeNewGeometry")
        return self.geo

    def ambient_cube(self, n: Value) -> Value:
        """spec §2.4 AmbientCube(n), as one node of the shared cube group (ambient_cube_group)."""
        node = self.g.node("ShaderNodeGroup")
        node.node_tree = ambient_cube_group(self.bpy)
        self.g.feed(node.inputs[0], n)
        for i, face in enumerate(AMBIENT_FACES):
            self.g.links.new(self.input(f"Ambient {face}"), node.inputs[1 + i])
        return node.outputs[0]

    def texture(self, role: str, vector: Value) -> Any:
        """Sample the group's own (warp) image, exactly as core.texture.sample (sampling.py): wrap
        or clamp per axis as the VTF's flags say (spec §4 item 6), which the specialisation records."""
        image = self.images[role][0]
        clamp_s, clamp_t = getattr(self.spec, f"{role}_clamp")
        return bilinear(self.g, image, vector, clamp_s=clamp_s, clamp_t=clamp_t, alpha=False)[0]

    def build(self) -> None:
        """spec §7, in the engine's order: inputs and mask, Fresnel and reflection, exponent, tint,
        local lights, envmap, the specular weight, diffuse and self-illumination, rim, output."""
        g, spec = self.g, self.spec
        geo = self.geometry()
        P = geo.outputs["Position"]
        V = geo.outputs["Incoming"]  # spec §2.1: V = normalize(E - P); Incoming is unit, towards the eye
        N = self.input("Normal")
        base, base_a, mask, e_rgb, e_a = self.surface()
        NdV = g.dot(N, V)
        f2, F = self.fresnel(NdV)
        R = g.vmath("SUBTRACT", g.vscale(N, g.mul(NdV, 2.0)), V)
        k = self.exponent(e_rgb)
        Tn = self.tint(e_rgb, base)
        D, S, Rm = self.local_lights(N, P, R, F, k)
        env = self.envmap(F, R)
        if not spec.phongwarp:  # spec §2.8 mask, Fresnel, boost
            mask = g.mul(mask, F)
        S = g.vscale(S, g.mul(mask, self.input("Phong Boost")))
        Dc = self.diffuse(base, base_a, D, V)
        if spec.rim:
            S = self.rim(S, Rm, f2, e_a, N, V)
        self.output(g.vadd(g.vadd(g.vmul(S, Tn), env), Dc), base_a)

    def surface(self) -> tuple[Value, Value, Value, Value, Value]:
        """spec §7 steps 1-2, §6: (base, base alpha, Phong mask, exponent texel rgb, its alpha)."""
        g, spec = self.g, self.spec
        base, base_a = self.base_colour()
        mask: Value = self.input("Phong Mask") if spec.mask == "input" else 1.0
        e_rgb = self.input("Exponent Map") if spec.exponent_map else (1.0, 1.0, 1.0)
        e_a = self.input("Exponent Map Alpha") if spec.exponent_map else 1.0
        if spec.luminance_mask:
            mask = g.lerp(mask, luminance(g, base), self.input("Luminance Phong Mask"))
        return base, base_a, mask, e_rgb, e_a

    def exponent(self, e_rgb: Value) -> Value:
        """spec §2.5 exponent: the constant, 1 + factor · e.r, or 1 + 149 · e.r."""
        g, spec = self.g, self.spec
        e_r = g.separate(e_rgb)[0] if spec.exponent_map else 1.0
        if spec.exponent == "constant":
            return self.input("Phong Exponent")
        if spec.exponent == "factor":
            return g.add(1.0, g.mul(self.input("Phong Exponent Factor"), e_r))
        return g.add(1.0, g.mul(149.0, e_r))

    def tint(self, e_rgb: Value, base: Value) -> Value:
        """spec §2.6 tint: none, $phongtint, or lerp(1, base, e.g)."""
        g, spec = self.g, self.spec
        if spec.tint == "none":
            return (1.0, 1.0, 1.0)
        if spec.tint == "constant":
            return self.input("Phong Tint")
        e_g = g.separate(e_rgb)[1] if spec.exponent_map else 1.0
        return g.vlerp((1.0, 1.0, 1.0), base, e_g)

    def local_lights(self, N: Value, P: Any, R: Value, F: Value, k: Value) -> tuple[Value, Value, Value]:
        """spec §2.4, §2.7: (ambient cube + diffuse of each light, specular sum, rim sum)."""
        g, spec = self.g, self.spec
        D = self.ambient_cube(N)
        S: Value = (0.0, 0.0, 0.0)
        Rm: Value = (0.0, 0.0, 0.0)
        kr = self.input("Rim Exponent") if spec.rim else 4.0
        for i, kind in enumerate(spec.lights):
            Cl, L = self.light(i, kind, P)
            NL_raw = g.dot(N, L)
            D = g.vadd(D, g.vmul(Cl, self.diffuse_light(NL_raw)))
            LR = g.saturate(g.dot(R, L))
            NL = g.saturate(NL_raw)
            S = g.vadd(S, self.specular_light(Cl, LR, NL, F, k))
            if spec.rim:
                Rm = g.vadd(Rm, g.vscale(Cl, g.mul(g.math("POWER", LR, kr), NL)))
        return D, S, Rm

    def diffuse_light(self, NL_raw: Value) -> Value:
        """spec §2.4 one light's diffuse weight: (half-)Lambert, through the light warp if any."""
        g, spec = self.g, self.spec
        if spec.half_lambert:
            h = g.madd(NL_raw, 0.5, 0.5, clamp=True)  # spec §2.4 half-Lambert, saturated
        else:
            h = g.saturate(NL_raw)  # Lambert: the plain path without $halflambert (spec §0, §6)
        if spec.lightwarp:
            warp = self.texture("lightwarp", g.combine(h, 0.5, 0.0))  # tex1D at u = h
            return g.vscale(warp, 2.0)
        return g.mul(h, h) if spec.half_lambert else h

    def specular_light(self, Cl: Value, LR: Value, NL: Value, F: Value, k: Value) -> Value:
        """spec §2.7 one light's Phong lobe Cl · pow(R·L, k) · N·L, through the phong warp if any."""
        g = self.g
        s = g.math("POWER", LR, k)
        if self.spec.phongwarp:
            # engine v = F, top-down; Blender's v runs bottom-up (core.texture.sample)
            warp = self.texture("phongwarp", g.combine(s, g.sub(1.0, F), 0.0))
            s3 = g.vscale(warp, s)
            return g.vmul(g.vscale(Cl, NL), s3)
        return g.vscale(Cl, g.mul(s, NL))

    def envmap(self, F: Value, R: Value) -> Value:
        """spec §2.11 envmap (mask before Fresnel)."""
        g = self.g
        if not self.spec.envmap:
            return (0.0, 0.0, 0.0)
        em = self.input("Envmap Mask")
        fres = g.lerp(1.0, F, self.input("Envmap Fresnel"))
        cube_rgb = self.environment(R)
        scale = g.mul(self.input("Envmap Scale"), g.mul(fres, em))  # ENV_MAP_SCALE (spec §2.12)
        return g.vmul(g.vmul(cube_rgb, self.input("Envmap Tint")), scale)

    def diffuse(self, base: Value, base_a: Value, D: Value, V: Value) -> Value:
        """spec §2.8-2.9 albedo · lighting, then self-illumination and the post-lighting detail."""
        g, spec = self.g, self.spec
        M = self.input("Color")
        if spec.blend_tint:
            tinted = g.vlerp(g.vmul(base, M), M, self.input("Blend Tint Over Base"))
            albedo = g.vlerp(base, tinted, base_a)
        else:
            albedo = g.vmul(base, M)
        Dc = g.vmul(albedo, D)
        if spec.selfillum:
            Dc = self.selfillum(Dc, albedo, base_a, V)
        return self.detail(Dc, detail_nodes.post_lighting)  # modes 5, 6: after self-illumination

    def rim(self, S: Value, Rm: Value, f2: Value, e_a: Value, N: Value, V: Value) -> Value:
        """spec §2.10 rim: max-fold with specular, plus the ambient cube along V gated by N.z."""
        g = self.g
        F4 = g.mul(f2, f2)
        rim_mask = g.lerp(1.0, e_a, self.input("Rim Mask")) if self.spec.rim_mask else 1.0
        rmul = g.mul(rim_mask, F4)
        S = g.vmath("MAXIMUM", S, g.vscale(Rm, rmul))
        Nz = g.separate(N)[2]
        gate = g.saturate(g.mul(rmul, Nz))
        return g.vadd(S, g.vscale(self.ambient_cube(V), g.mul(self.input("Rim Boost"), gate)))

    def output(self, color: Value, base_a: Value) -> None:
        """spec §2.12 combine: the colour and the alpha the engine writes."""
        g, spec = self.g, self.spec
        if spec.alpha:
            Ma = self.input("Alpha")
            alpha = Ma if (spec.selfillum or spec.blend_tint or spec.bamask_alpha) else g.mul(base_a, Ma)
        else:
            alpha = 1.0
        g.feed(self.out.inputs["Color"], color)
        g.feed(self.out.inputs["Alpha"], alpha)

    def fresnel(self, NdV: Value) -> tuple[Value, Value]:
        """spec §2.3 Fresnel ranges: ((1 - N·V)² saturated, F)."""
        g = self.g
        f = g.sub(1.0, NdV, clamp=True)
        f2 = g.mul(f, f)
        if self.spec.fresnel != "ranges":
            return f2, self.input("Fresnel")
        x, y, z = g.separate(self.input("Fresnel Ranges"))
        gg = g.sub(f2, 0.5)
        lower = g.mul(g.sub(y, x), 2.0)
        upper = g.mul(g.sub(z, y), 2.0)
        slope = g.lerp(lower, upper, g.math("GREATER_THAN", gg, 0.0))
        return f2, g.add(y, g.mul(gg, slope))

    def base_colour(self) -> tuple[Value, Value]:
        """spec §7 step 1: the linear base (white without a texture), then TextureCombine modes
        0..2 (core.model.base_colour; common_ps_fxc.h); the alpha is unchanged by those modes."""
        base: Value = self.input("Base Color") if self.spec.base else (1.0, 1.0, 1.0)
        base_a: Value = self.input("Base Alpha") if self.spec.base else 1.0
        return self.detail(base, detail_nodes.combine), base_a

    def detail(self, rgb: Value, op: Any) -> Value:
        """``op`` (detail.combine or detail.post_lighting) of ``rgb`` with the detail inputs."""
        if self.spec.detail < 0:
            return rgb
        return op(self.g, self.spec.detail, rgb, self.input("Detail"), self.input("Detail Alpha"),
                  self.input("Detail Blend Factor"))

    def selfillum(self, Dc: Value, albedo: Value, base_a: Value, V: Value) -> Value:
        """spec §2.9: Dc lerped toward $selfillumtint x albedo, then max(0, Dc)."""
        g = self.g
        lit = g.vmul(self.input("Selfillum Tint"), albedo)
        if self.spec.selfillum == "fresnel":
            # s = pow(saturate(Nv . V), exp) * scale + bias with Nv the (normalised) vertex normal
            bias, scale, exponent = g.separate(self.input("Selfillum Fresnel"))
            Nv = self.geometry().outputs["Normal"]
            s = g.madd(g.math("POWER", g.saturate(g.dot(Nv, V)), exponent), scale, bias)
            lit = g.vscale(lit, self.input("Selfillum Brightness"))
            Dc = g.vlerp(Dc, lit, g.mul(base_a, g.saturate(s)))
        elif self.spec.selfillum == "mask":
            # the mask texture is read per RGB channel: a per-channel lerp (one Mix node)
            n = g.node("ShaderNodeMix", data_type="VECTOR", factor_mode="NON_UNIFORM", clamp_factor=False)
            g.feed(n.inputs[1], self.input("Selfillum Mask"))
            g.feed(n.inputs[4], Dc)
            g.feed(n.inputs[5], lit)
            Dc = n.outputs[1]
        else:
            Dc = g.vlerp(Dc, lit, base_a)  # m = base.aaa
        return g.vmath("MAXIMUM", Dc, (0.0, 0.0, 0.0))

    def light(self, i: int, kind: str, P: Any) -> tuple[Value, Value]:
        """(C_i · att_i, L_i) for one light slot (spec §3)."""
        g = self.g
        color = self.input(f"Light {i} Color")
        if kind == "sun":
            # spec §3 puts a directional light 10000 units from the lighting origin; at model
            # scale that is L = -dir within 1e-4, and core.lights uses -dir exactly: so do we.
            L = g.vscale(g.vmath("NORMALIZE", self.input(f"Light {i} Direction")), -1.0)
            return color, L  # att = 1 for directional lights
        to_light = g.vmath("SUBTRACT", self.input(f"Light {i} Position"), P)
        d = g.vmath("LENGTH", to_light)
        L = g.vscale(to_light, g.math("DIVIDE", 1.0, d))  # normalize by the d we have (0 at d = 0, as NORMALIZE)
        a0, a1, a2 = g.separate(self.input(f"Light {i} Attenuation"))
        att = g.math("DIVIDE", 1.0, g.madd(g.madd(a2, d, a1), d, a0))  # 1 / (a0 + a1 d + a2 d²), Horner
        if kind == "spot":
            cos_outer, inv_range, falloff = g.separate(self.input(f"Light {i} Cone"))
            cos_angle = g.dot(self.input(f"Light {i} Direction"), g.vscale(L, -1.0))
            t = g.math("MAXIMUM", g.mul(g.sub(cos_angle, cos_outer), inv_range), 1e-4)
            att = g.mul(att, g.saturate(g.math("POWER", t, falloff)))
        return g.vscale(color, att), L

    def environment(self, R: Value) -> Value:
        """cube(R).rgb: the envmap atlas (images.cube_atlas) as core.model.sample_cube."""
        return cube(self.g, self.images["envmap"][0], R)


def node_count(tree: Any) -> int:
    return len(tree.nodes)


def is_constant(v: Value) -> bool:
    return is_const(v)
