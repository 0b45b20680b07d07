"""Blender lights -> the group's light slots, through drivers (live in the viewport).

The unit conversion is core.lights.light_from_blender (THE mapping, shared with the model);
drivers only apply its linear scale factors, which are read from that function, not
re-derived. Driver expressions are Blender "simple expressions" (no Python, so they evaluate
with auto-run scripts off, headless and in renders).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from ..core import lights as core_lights
from ..core.ambient_cube import AmbientCube

BLENDER_KINDS = {"POINT": "point", "SPOT": "spot", "SUN": "sun"}


def colour_scale(kind: str) -> float:
    """Engine colour per unit of Blender energy × colour, from the shared mapping."""
    return core_lights.light_from_blender(kind, (1.0, 1.0, 1.0), 1.0).color[0]


def slot_kind(obj: Any) -> str:
    return BLENDER_KINDS[obj.data.type]


def scene_lights(scene: Any, limit: int = 4) -> list[Any]:
    """The Blender lights that feed the group: up to 4 point/spot/sun lights, by name."""
    found = [o for o in scene.objects if o.type == "LIGHT" and o.data.type in BLENDER_KINDS]
    return sorted(found, key=lambda o: o.name)[:limit]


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
    if kind == "spot":
        cone = inputs[f"Light {slot} Cone"]
        sb = [("s", "PROP", data, "spot_size"), ("b", "PROP", data, "spot_blend")]
        _driver(cone, 0, _COS_OUTER, sb)
        _driver(cone, 1, f"1/max(({_COS_INNER}) - ({_COS_OUTER}), 1e-9)", sb)
        cone.default_value[2] = engine_light(obj).exponent


def world_ambient(scene: Any) -> AmbientCube:
    """A uniform cube of the world's background radiance (a white Lambert surface under a
    uniform world of radiance Lw shows Lw in both Blender and the engine, spec §2.4)."""
    world = scene.world
    if world is None:
        return AmbientCube.black()
    rgb = tuple(world.color)
    if world.node_tree is not None:
        for node in world.node_tree.nodes:
            if node.bl_idname == "ShaderNodeBackground" and not node.inputs["Color"].is_linked:
                c = node.inputs["Color"].default_value
                s = node.inputs["Strength"].default_value
                rgb = (c[0] * s, c[1] * s, c[2] * s)
                break
    return AmbientCube.uniform(rgb[:3])


def set_ambient(group_node: Any, cube: AmbientCube) -> None:
    from .nodes.group import AMBIENT_FACES

    for face, rgb in zip(AMBIENT_FACES, cube.colors, strict=True):
        group_node.inputs[f"Ambient {face}"].default_value = (*rgb, 1.0)
