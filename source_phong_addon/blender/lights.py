"""Blender lights -> the group's light slots, through drivers (live in the viewport).

The unit conversion is core.lights.light_from_blender (THE mapping, shared with the model);
drivers only apply its linear scale factors, which are read from that function, not
re-derived. Driver expressions are Blender "simple expressions" (no Python, so they evaluate
with auto-run scripts off, headless and in renders).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from ..core import lights as core_lights
from ..core.ambient_cube import AmbientCube

BLENDER_KINDS = {"POINT": "point", "SPOT": "spot", "SUN": "sun",
                 "AREA": "spot"}  # its far field: core.lights (a 180° spot with a cosine falloff)
AREA_CONE = (math.cos(math.pi / 2.0), 1.0, 1.0)  # the Cone input of that spot: cos(phi/2), 1/(1 - cos(phi/2)), exponent


def colour_scale(kind: str) -> float:
    """Engine colour per unit of Blender energy × colour, from the shared mapping."""
    return core_lights.light_from_blender(kind, (1.0, 1.0, 1.0), 1.0).color[0]


def slot_kind(obj: Any) -> str:
    return BLENDER_KINDS[obj.data.type]


def light_visible(obj: Any) -> bool:
    """A light that lights the render: not hidden (render, viewport or in the view layer)."""
    if obj.hide_render or obj.hide_viewport:
        return False
    try:
        return not obj.hide_get()
    except RuntimeError:  # not in the current view layer
        return False


def scene_lights(scene: Any, limit: int = 4) -> list[Any]:
    """The Blender lights that can feed the group: visible point/spot/sun lights, by name."""
    found = [o for o in scene.objects if o.type == "LIGHT" and o.data.type in BLENDER_KINDS and light_visible(o)]
    return sorted(found, key=lambda o: o.name)[:limit]


def unsupported_lights(scene: Any) -> list[str]:
    """A line for every visible light the engine has no kind for."""
    return [f"light {o.name!r} ({o.data.type.lower()}) is left out: the engine's local lights are point, spot "
            "and directional (spec §3)" for o in sorted(scene.objects, key=lambda o: o.name)
            if o.type == "LIGHT" and o.data.type not in BLENDER_KINDS and light_visible(o)]


def approximated_lights(lights: Sequence[Any]) -> list[str]:
    """A line for each of ``lights`` (those fed to a material) that the engine can only
    approximate: area lights, fed as the spot of their far field (core.lights)."""
    return [f"light {o.name!r} (area) is approximated by the engine's spot at its centre along its normal, "
            "180° cone with a cosine falloff and the same power (exact far away, R²/d² too bright at distance d "
            "from an area of radius R; shape and spread not followed)"
            for o in lights if o.type == "LIGHT" and o.data.type == "AREA"]


def slot_kinds(group_node: Any) -> list[str]:
    """The kind each light slot of a built group was specialised for, from its inputs."""
    inputs = group_node.inputs
    kinds = []
    for slot in range(4):
        if f"Light {slot} Color" not in inputs:
            break
        if f"Light {slot} Cone" in inputs:
            kinds.append("spot")
        elif f"Light {slot} Position" in inputs:
            kinds.append("point")
        else:
            kinds.append("sun")
    return kinds


_SLOT_INPUTS = ("Color", "Direction", "Position", "Cone")


def unbind_slot(group_node: Any, slot: int) -> None:
    """Drop slot ``slot``'s drivers and darken it: a light that is gone lights nothing."""
    for what in _SLOT_INPUTS:
        socket = group_node.inputs.get(f"Light {slot} {what}")
        if socket is not None:
            socket.driver_remove("default_value")
    colour = group_node.inputs[f"Light {slot} Color"]
    colour.default_value = (0.0, 0.0, 0.0, 1.0)[: len(colour.default_value)]


BOUND = "source_phong_light_{}"  # on the group node: the light object slot {} is bound to


def bound_lights(group_node: Any) -> list[Any | None]:
    """The light object each slot is bound to (None: dark, or its light was deleted)."""
    return [group_node.get(BOUND.format(s)) for s in range(len(slot_kinds(group_node)))]


def rebind(group_node: Any, scene: Any, wanted: Sequence[Any] = ()) -> tuple[list[Any | None], list[str]]:
    """Re-point the group's light slots at the scene's lights without rebuilding anything (the
    group was specialised for its slots' kinds): a slot keeps its light while that light exists,
    is visible and still of the slot's kind; a free slot takes a visible unbound light of its
    kind (``wanted`` first, then the strongest order the caller gave, then by name); a slot
    left without one goes dark. Returns the light per slot and a line per visible light left out."""
    kinds = slot_kinds(group_node)
    visible = [o for o in scene.objects if o.type == "LIGHT" and o.data.type in BLENDER_KINDS and light_visible(o)]
    order = [o for o in wanted if o in visible]
    order += sorted((o for o in visible if o not in order), key=lambda o: o.name)
    current = bound_lights(group_node)
    chosen: list[Any | None] = []
    for slot, kind in enumerate(kinds):
        obj = current[slot]
        keep = obj is not None and obj in visible and slot_kind(obj) == kind and obj not in chosen
        chosen.append(obj if keep else None)
    for slot, kind in enumerate(kinds):
        if chosen[slot] is None:
            chosen[slot] = next((o for o in order if slot_kind(o) == kind and o not in chosen), None)
    for slot, obj in enumerate(chosen):
        if obj is None:
            if BOUND.format(slot) in group_node:
                del group_node[BOUND.format(slot)]
            unbind_slot(group_node, slot)
        elif obj is not current[slot]:
            bind_light(group_node, slot, obj)
    notes = []
    for o in order:
        if o in chosen:
            continue
        if len(visible) > 4 and len(kinds) == 4:
            notes.append(f"light {o.name!r} is left out: the engine feeds at most 4 lights (spec §3), the "
                         "strongest at the object; the rest only reach its ambient cube")
        else:
            notes.append(f"light {o.name!r} ({o.data.type.lower()}) has no free {slot_kind(o)} slot in this "
                         f"material's group (slots: {', '.join(kinds) or 'none'}): Apply lights rebuilds it")
    return chosen, notes


def engine_light(obj: Any) -> core_lights.Light:
    """The engine light of a Blender light object now (for the model / scene JSON)."""
    m = obj.matrix_world
    direction = -m.col[2].xyz.normalized()
    data = obj.data
    return core_lights.light_from_blender(
        data.type,
        tuple(data.color),
        data.energy,
        position=tuple(m.translation),
        direction=tuple(direction),
        spot_size=getattr(data, "spot_size", 0.785398),
        spot_blend=getattr(data, "spot_blend", 0.15),
        name=obj.name,
    )


def _driver(socket: Any, index: int, expression: str, variables: Sequence[tuple]) -> None:
    fcurve = socket.driver_add("default_value", index) if index >= 0 else socket.driver_add("default_value")
    driver = fcurve.driver
    driver.type = "SCRIPTED"
    for var in list(driver.variables):
        driver.variables.remove(var)
    for name, kind, target_id, what in variables:
        var = driver.variables.new()
        var.name = name
        if kind == "PROP":
            var.type = "SINGLE_PROP"
            var.targets[0].id_type = "LIGHT" if target_id.__class__.__name__.endswith("Light") else "OBJECT"
            var.targets[0].id = target_id
            var.targets[0].data_path = what
        else:
            var.type = "TRANSFORMS"
            var.targets[0].id = target_id
            var.targets[0].transform_type = what
            var.targets[0].transform_space = "WORLD_SPACE"
            if what.startswith("ROT"):
                var.targets[0].rotation_mode = "XYZ"
    driver.expression = expression
    # A driver on a node socket: remember it belongs to the material's node tree.


# The light's -Z axis from its world XYZ Euler angles: R = Rz·Ry·Rx, dir = -R·e_z.
_DIRECTION = (
    "-(cos(z)*sin(y)*cos(x) + sin(z)*sin(x))",
    "-(sin(z)*sin(y)*cos(x) - cos(z)*sin(x))",
    "-(cos(y)*cos(x))",
)
# core.lights: cos φ/2 of the spot size, cos θ/2 where Blender's blend ramp reaches 1, with the
# engine's SetLight clamp θ <= φ - 1e-3 (spec §3); the third component is the falloff (1).
_COS_OUTER = "cos(min(max(s, 0), pi)/2)"
_COS_INNER = (
    f"cos(min(2*acos(min({_COS_OUTER} + (1 - {_COS_OUTER})*clamp(b, 0, 1), 1)),"
    f" min(max(s, 0), pi) - {core_lights.MIN_CONE_GAP})/2)"
)


def bind_light(group_node: Any, slot: int, obj: Any) -> None:
    """Drive ``Light <slot> ...`` inputs of ``group_node`` from light object ``obj``."""
    group_node[BOUND.format(slot)] = obj  # cleared by Blender when the object is deleted
    kind = slot_kind(obj)
    data = obj.data
    scale = colour_scale(data.type)
    inputs = group_node.inputs
    colour = inputs[f"Light {slot} Color"]
    for c in range(3):
        _driver(colour, c, f"c*e*{scale!r}", [("c", "PROP", data, f"color[{c}]"), ("e", "PROP", data, "energy")])
    if kind in ("spot", "sun"):
        direction = inputs[f"Light {slot} Direction"]
        rot = [(a, "TRANSFORMS", obj, f"ROT_{a.upper()}") for a in "xyz"]
        for c in range(3):
            _driver(direction, c, _DIRECTION[c], rot)
    if kind in ("point", "spot"):
        position = inputs[f"Light {slot} Position"]
        for c, axis in enumerate("XYZ"):
            _driver(position, c, "p", [("p", "TRANSFORMS", obj, f"LOC_{axis}")])
        inputs[f"Light {slot} Attenuation"].default_value = engine_light(obj).attenuation
    if kind == "spot" and data.type == "AREA":  # no cone to follow: the far field's constants
        cone = inputs[f"Light {slot} Cone"]
        cone.driver_remove("default_value")
        cone.default_value = AREA_CONE
    elif kind == "spot":
        cone = inputs[f"Light {slot} Cone"]
        sb = [("s", "PROP", data, "spot_size"), ("b", "PROP", data, "spot_blend")]
        _driver(cone, 0, _COS_OUTER, sb)
        _driver(cone, 1, f"1/max(({_COS_INNER}) - ({_COS_OUTER}), 1e-9)", sb)
        cone.default_value[2] = engine_light(obj).exponent


def world_ambient_notes(scene: Any) -> tuple[AmbientCube, list[str]]:
    """The engine's ambient cube for the scene's world, and a line for what it could not follow.

    Each face colour is the world's cosine-weighted radiance about that axis,
    ``C_d = (1/pi) * integral of L(w) max(0, d.w) dw`` (what a white Lambert surface facing ``d``
    shows under the world, spec §2.4): a uniform world of radiance Lw gives Lw on every face
    (Blender and the engine agree there). A Background fed by an Environment Texture (an
    equirectangular image or HDRI) is integrated texel by texel (``equirect_ambient``); any
    other linked colour falls back to the world's viewport colour, reported."""
    world = scene.world
    if world is None:
        return AmbientCube.black(), []
    rgb = tuple(world.color)[:3]
    if world.node_tree is None:
        return AmbientCube.uniform(rgb), []
    background = next((n for n in world.node_tree.nodes if n.bl_idname == "ShaderNodeBackground"), None)
    if background is None:
        return AmbientCube.uniform(rgb), [f"world {world.name!r}: no Background node; the ambient cube uses the "
                                          "world colour"]
    strength = float(background.inputs["Strength"].default_value)
    colour = background.inputs["Color"]
    if not colour.is_linked:
        c = colour.default_value
        return AmbientCube.uniform((c[0] * strength, c[1] * strength, c[2] * strength)), []
    source = colour.links[0].from_node
    if source.bl_idname == "ShaderNodeTexEnvironment" and source.image is not None and \
            source.projection == "EQUIRECTANGULAR":
        notes = []
        if source.inputs["Vector"].is_linked:
            notes.append(f"world {world.name!r}: the environment's mapping (rotation) is not followed; the "
                         "ambient cube uses the image as unrotated")
        try:
            cube = equirect_ambient(image_radiance(source.image), strength)
        except (ValueError, RuntimeError) as exc:
            return AmbientCube.uniform(rgb), [f"world {world.name!r}: {exc}; the ambient cube uses the world colour"]
        return cube, notes
    return AmbientCube.uniform(rgb), [f"world {world.name!r}: its colour comes from a {source.bl_label} node, "
                                      "which the ambient cube does not integrate; it uses the world colour"]


def image_radiance(image: Any) -> Any:
    """An image's linear RGB (H, W, 3), row 0 at the bottom as Blender stores it; byte images
    in sRGB are decoded (their ``pixels`` hold the stored values)."""
    import numpy as np

    from ..core.model import srgb_to_linear

    w, h = image.size
    if w == 0 or h == 0:
        raise ValueError(f"image {image.name!r} has no pixels")
    px = np.empty(w * h * image.channels, dtype=np.float32)
    image.pixels.foreach_get(px)
    px = px.reshape(h, w, image.channels)
    rgb = px[..., :3] if image.channels >= 3 else np.repeat(px[..., :1], 3, axis=-1)
    if not image.is_float and image.colorspace_settings.name == "sRGB":
        rgb = srgb_to_linear(rgb.astype(np.float64))
    return rgb


def equirect_ambient(rgb: Any, strength: float = 1.0) -> AmbientCube:
    """The six cosine-weighted integrals of an equirectangular radiance image (H, W, 3; row 0 at
    the bottom, Blender's mapping: u = 0.5 - atan2(y, x) / 2pi, v = 0.5 + latitude / pi), by
    the midpoint rule over texels (solid angle cos(lat) * 2pi/W * pi/H)."""
    import numpy as np

    h, w, _ = rgb.shape
    lat = ((np.arange(h) + 0.5) / h - 0.5) * np.pi
    phi = (0.5 - (np.arange(w) + 0.5) / w) * 2.0 * np.pi
    cl, sl = np.cos(lat)[:, None], np.sin(lat)[:, None]
    x, y, z = cl * np.cos(phi)[None, :], cl * np.sin(phi)[None, :], np.broadcast_to(sl, (h, w))
    d_omega = cl * (2.0 * np.pi / w) * (np.pi / h)
    radiance = np.asarray(rgb, dtype=np.float64)
    faces = []
    for axis in (x, -x, y, -y, z, -z):  # +X, -X, +Y, -Y, +Z, -Z (AMBIENT_FACES)
        weight = np.maximum(axis, 0.0) * d_omega / np.pi
        faces.append(tuple(float(strength * v) for v in np.tensordot(weight, radiance, axes=([0, 1], [0, 1]))))
    return AmbientCube(tuple(faces))


def set_ambient(group_node: Any, cube: AmbientCube) -> None:
    from .nodes.group import AMBIENT_FACES

    for face, rgb in zip(AMBIENT_FACES, cube.colors, strict=True):
        group_node.inputs[f"Ambient {face}"].default_value = (*rgb, 1.0)
