"""Material proxies as drivers on an imported material (core/proxies.py does the translation).

- Values (Sine, LinearRamp, Add ... on $phongboost, $color, $selfillumtint[1], ...): a SCRIPTED
  driver with a *simple expression* in ``frame`` on the "Source Phong" group input; it runs
  without Python auto-exec. Sub-expressions too long for one driver (255 characters) are
  driven custom properties ``mat["sp_proxy_vN"]`` read through driver variables.
- TextureScroll of $basetexturetransform / $bumptransform: a Mapping node (Point) between the
  UV Map node and that role's Image Texture node, its Location (and Scale) driven.
- AnimatedTexture ($frame / $bumpframe): the VTF's frames as one atlas image (an image pointer
  cannot be driven or keyframed) and the texture's lookup replaced by the exact 4-tap one of
  ``sampling.bilinear`` with ``frames``, whose taps wrap or clamp inside the frame the driven
  "frame" Value node picks, so nothing bleeds between frames. Cost: one lookup, whatever the
  number of frames.
- $color/$color2 go through the gamma table (spec §2.8) as an expression (round -> floor(x+.5)).
Drivers of a material only run while an object in the view layer uses the material.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any

from ..core import proxies as core
from ..core.params import SourceMaterial
from ..core.texture import Texture
from . import images as images_mod
from .nodes.graph import Graph
from .nodes.sampling import TAPS, bilinear

PROP = "sp_proxy_{}"
_NAME = re.compile(r"\bv\d+\b")


def apply_proxies(
    mat: Any, material: SourceMaterial, fps: float, textures: Mapping[str, Texture] | None = None
) -> list[str]:
    """Add the drivers of ``material``'s proxies to ``mat``; return warnings (what was not done)."""
    if not material.proxies:
        return []
    textures = dict(textures or {})
    counts = {var: textures[role].frames for var, role in core.TEXTURE_VARS.items() if role in textures}
    time = core.time_expr(fps)
    chain = core.translate(material, fps, counts)
    tg = core.targets(material, chain, time)
    warnings = list(tg.notes)
    tree = mat.node_tree
    node = tree.nodes.get("Source Phong")
    if node is None:
        return warnings + [f"{material.path}: no 'Source Phong' group node: proxies not applied"]
    o = core._Ops(time)
    o.bindings = list(tg.bindings)
    drive = _Driver(mat, warnings)

    for name, comps in tg.inputs.items():
        sock = node.inputs.get(name)
        if sock is None:
            warnings.append(f"proxies drive {name!r}, which this material's group has no input for")
            continue
        vector = hasattr(sock.default_value, "__len__")
        for i, c in enumerate(comps if vector else comps[:1]):
            drive.put(sock, "default_value", i if vector else -1, c)

    g = Graph(tree)
    for role, (scale, s_off, t_off) in tg.transforms.items():
        nodes = _image_nodes(tree, textures.get(role))
        if not nodes:
            warnings.append(f"TextureScroll of the {role} texture: no {role} image node to scroll")
            continue
        uv_links = _uv_links_to(tree, nodes)
        if uv_links is None:
            warnings.append(f"TextureScroll of the {role} texture: its UVs are shared with other "
                            "textures or not from a UV Map node: not scrolled")
            continue
        mapping = g.node("ShaderNodeMapping", vector_type="POINT")
        mapping.label = f"Source {role} transform"
        tree.links.new(uv_links[0].from_socket, mapping.inputs["Vector"])
        for link in uv_links:
            tree.links.new(mapping.outputs["Vector"], link.to_socket)
        # Source UV (s, t) with t down the image -> Blender v = 1 - t (images are flipped on load):
        # t' = scale * t + off_t  =>  v' = scale * v + (1 - scale - off_t)
        drive.put(mapping.inputs["Location"], "default_value", 0, s_off)
        drive.put(mapping.inputs["Location"], "default_value", 1, o.sub(o.sub(1.0, scale), t_off))
        drive.put(mapping.inputs["Scale"], "default_value", 0, scale)
        drive.put(mapping.inputs["Scale"], "default_value", 1, scale)

    for role, frame in tg.frames.items():
        tex = textures.get(role)
        nodes = _image_nodes(tree, tex)
        if tex is None or not nodes:
            warnings.append(f"{role} frame is animated but there is no {role} image node")
            continue
        if tex.frames < 2:
            continue  # the one frame is already shown (the engine clamps the index)
        sel = g.node("ShaderNodeValue")
        sel.label = f"Source {role} frame"
        # GetIntValue truncates; the texture clamps an out-of-range frame
        drive.put(sel.outputs[0], "default_value", -1,
                  o.fn("min", o.fn("max", o.fn("trunc", frame), 0.0), float(tex.frames - 1)))
        _animate(g, nodes, tex, sel.outputs[0])
    drive.bindings(o.bindings)
    return warnings


class _Driver:
    def __init__(self, mat: Any, warnings: list[str]):
        self.mat = mat
        self.warnings = warnings
        self.used: set[str] = set()

    def put(self, owner: Any, path: str, index: int, value: core.Scalar) -> None:
        if isinstance(value, float):
            if index >= 0:
                owner.default_value[index] = value
            else:
                setattr(owner, path, value)
            return
        fc = owner.driver_add(path, index) if index >= 0 else owner.driver_add(path)
        self._script(fc.driver, value)

    def _script(self, driver: Any, expr: str) -> None:
        driver.type = "SCRIPTED"
        for name in dict.fromkeys(_NAME.findall(expr)):
            var = driver.variables.new()
            var.name = name
            var.type = "SINGLE_PROP"
            var.targets[0].id_type = "MATERIAL"
            var.targets[0].id = self.mat
            var.targets[0].data_path = f'["{PROP.format(name)}"]'
            self.used.add(name)
        driver.expression = expr
        if len(expr) > core.MAX_EXPR or not driver.is_simple_expression:
            self.warnings.append(f"driver expression is not a simple expression (needs Python): {expr[:80]}")

    def bindings(self, bindings: list[tuple[str, str]]) -> None:
        """The named sub-expressions, as driven custom properties of the material."""
        needed = set(self.used)
        for name, expr in reversed(bindings):  # a binding only refers to earlier ones
            if name in needed:
                needed.update(_NAME.findall(expr))
        for name, expr in bindings:
            if name in needed:
                key = PROP.format(name)
                self.mat[key] = 0.0
                self._script(self.mat.driver_add(f'["{key}"]').driver, expr)


def _image_nodes(tree: Any, tex: Texture | None) -> list[Any]:
    if tex is None:
        return []
    key = images_mod.image_key(tex)
    return [n for n in tree.nodes if n.bl_idname == "ShaderNodeTexImage" and n.image is not None
            and n.image.get(images_mod.KEY) == key]


def _upstream(node: Any) -> set[Any]:
    seen, todo = set(), [node]
    while todo:
        n = todo.pop()
        for sock in n.inputs:
            for link in sock.links:
                if link.from_node not in seen:
                    seen.add(link.from_node)
                    todo.append(link.from_node)
    return seen


def _uv_links_to(tree: Any, nodes: list[Any]) -> list[Any] | None:
    """The links out of the UV Map node that lead only to ``nodes`` (the texture's lookups,
    e.g. the taps of an exact bilinear); None when none do or they also feed other images."""
    uv = [n for n in tree.nodes if n.bl_idname == "ShaderNodeUVMap"]
    if len(uv) != 1:
        return None
    ours = set().union(*(_upstream(n) | {n} for n in nodes))
    others = [n for n in tree.nodes if n.bl_idname == "ShaderNodeTexImage" and n not in nodes]
    theirs = set().union(*(_upstream(n) | {n} for n in others)) if others else set()
    links = [lk for lk in uv[0].outputs["UV"].links if lk.to_node in ours]
    if not links or any(lk.to_node in theirs for lk in links):
        return None
    return links


def _animate(g: Graph, nodes: list[Any], tex: Texture, sel: Any) -> None:
    """Replace each lookup of ``tex`` (4 taps between a taps group and a bilinear mix group, or one
    Linear image node) by the exact lookup of its frame atlas at frame ``sel``."""
    tree = g.tree
    atlas = images_mod.frame_atlas(tex)
    lookups: dict[str, tuple[Any, list[Any], Any]] = {}  # name -> (vector source node, nodes, outputs node)
    for img in nodes:
        src = img.inputs["Vector"].links[0].from_node if img.inputs["Vector"].is_linked else None
        if src is not None and src.bl_idname == "ShaderNodeGroup" and src.node_tree.name.startswith(TAPS):
            mix = img.outputs["Color"].links[0].to_node
            entry = lookups.setdefault(src.name, (src, [src, mix], mix))
            entry[1].append(img)
        else:
            lookups[img.name] = (img, [img], img)
    for head, members, outputs in lookups.values():
        vector = head.inputs[0]
        uv = vector.links[0].from_socket if vector.is_linked else tuple(vector.default_value)
        alpha = outputs.outputs[1].is_linked
        rgb, a = bilinear(g, atlas, uv, clamp_s=tex.clamp_s, clamp_t=tex.clamp_t, alpha=alpha,
                          frames=tex.frames, frame=sel, srgb=tex.colour_space == "sRGB")  # per texel
        for out, new in zip(outputs.outputs[:2], (rgb, a), strict=True):
            for link in list(out.links):
                g.feed(link.to_socket, new)
        for node in members:
            tree.nodes.remove(node)
