"""Material Properties > Source Phong: lights, ambient, live parameters, re-import, report."""

from __future__ import annotations

import json
import os

import bpy

from .lights import BLENDER_KINDS, slot_kinds
from .preferences import MODES

MAX_SLOTS = 4  # spec §3: NUM_LIGHTS 0..4 on ps_2_b


def _is_light(self, obj) -> bool:
    return obj.type == "LIGHT" and obj.data.type in BLENDER_KINDS


class SourcePhongMaterialSettings(bpy.types.PropertyGroup):
    """Per-material choices that survive re-import."""

    mode: bpy.props.EnumProperty(name="Mode", items=MODES, default="SOURCE",
                                 description="Shading mode used when the material is (re)built")

    light_0: bpy.props.PointerProperty(name="Light 1", type=bpy.types.Object, poll=_is_light)
    light_1: bpy.props.PointerProperty(name="Light 2", type=bpy.types.Object, poll=_is_light)
    light_2: bpy.props.PointerProperty(name="Light 3", type=bpy.types.Object, poll=_is_light)
    light_3: bpy.props.PointerProperty(name="Light 4", type=bpy.types.Object, poll=_is_light)

    def chosen_lights(self) -> list:
        return [obj for obj in (self.light_0, self.light_1, self.light_2, self.light_3) if obj is not None]


def _group_node(mat):
    if mat is None or mat.node_tree is None:
        return None
    return mat.node_tree.nodes.get("Source Phong")


REPORT_SECTIONS = (  # title, the material's property (lines), icon
    ("Missing textures", "source_phong_missing", "TEXTURE"),  # role: path, bound as a stand-in
    ("Warnings", "source_phong_warnings", "ERROR"),
    ("Unsupported", "source_phong_unsupported", "CANCEL"),
)


def report_sections(mat) -> list[tuple[str, str, list[str]]]:
    """What the panel lists under the import's report: (title, icon, lines) for each section
    with lines, the missing textures by role first (what the importer recorded)."""
    out = []
    for title, key, icon in REPORT_SECTIONS:
        lines = [ln for ln in str(mat.get(key, "")).splitlines() if ln]
        if lines:
            out.append((title, icon, lines))
    return out


class SOURCEPHONG_OT_reimport(bpy.types.Operator):
    """Read the VMT again and rebuild this material with the chosen lights and the world's ambient"""

    bl_idname = "material.source_phong_reimport"
    bl_label = "Re-import from VMT"
    bl_options = {"REGISTER", "UNDO"}

    use_strongest: bpy.props.BoolProperty(
        name="Strongest lights", description="Feed the up to 4 strongest lights at the object", default=False
    )
    reset: bpy.props.BoolProperty(
        name="Reset edits", default=False,
        description="Drop edited parameters and added nodes: rebuild from the VMT alone",
    )

    @classmethod
    def poll(cls, context):
        return context.material is not None and "source_phong_vmt" in context.material

    def execute(self, context):
        from ..core.errors import SourcePhongError
        from ..core.game_materials import MaterialFinder
        from .importer import SEARCH_KEY, import_from_game, import_vmt, recorded_filesystem, strongest_lights

        mat = context.material
        mode, lights = mat.source_phong.mode, mat.source_phong.chosen_lights()
        path, profile = mat["source_phong_vmt"], mat.get("source_phong_profile")
        engine = mat.get("source_phong_engine_path")
        if self.use_strongest or not lights:
            origin = context.object.matrix_world.translation if context.object else (0.0, 0.0, 0.0)
            lights = strongest_lights(context.scene, tuple(origin))
        try:
            if not engine or (SEARCH_KEY not in mat and os.path.isfile(path)):
                result = import_vmt(path, context=context, lights=lights, profile=profile, mode=mode,
                                    into=mat, reset=self.reset)
            else:  # found in the game's files (perhaps inside a VPK): found there again
                result = import_from_game(engine, MaterialFinder(recorded_filesystem(mat, context)), context=context,
                                          lights=lights, profile=profile, mode=mode, into=mat, reset=self.reset)
        except (SourcePhongError, OSError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        new = result.material.source_phong
        new.mode = mode
        for i, obj in enumerate(lights[:MAX_SLOTS]):
            setattr(new, f"light_{i}", obj)
        self.report({"INFO"}, f"Rebuilt {result.material.name} with {len(lights[:MAX_SLOTS])} light(s)")
        return {"FINISHED"}


class SOURCEPHONG_PT_material(bpy.types.Panel):
    bl_label = "Source Phong"
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "material"

    @classmethod
    def poll(cls, context):
        return context.material is not None

    def draw(self, context):
        mat = context.material
        layout = self.layout
        vmt = mat.get("source_phong_vmt")
        if not vmt:
            layout.label(text="Not a Source Phong material")
            layout.operator("import_scene.source_phong_vmt", icon="IMPORT")
            layout.operator("object.source_phong_shade_from_game", icon="MATERIAL")
            return
        layout.label(text=bpy.path.basename(vmt), icon="MATERIAL")
        layout.label(text=f"Profile: {mat.get('source_phong_profile', '')}")
        row = layout.row()
        row.prop(mat.source_phong, "mode", expand=True)
        if mat.get("source_phong_mode", "SOURCE") != mat.source_phong.mode:
            layout.label(text="Re-import to switch the mode", icon="INFO")

        box = layout.box()
        box.label(text="Lights feeding Source-exact (up to 4)", icon="LIGHT")
        node = _group_node(mat)
        kinds = slot_kinds(node) if node is not None else []
        for i in range(MAX_SLOTS):
            kind = f" ({kinds[i]})" if i < len(kinds) else " (no slot: Apply lights)"
            box.prop(mat.source_phong, f"light_{i}", text=f"Slot {i + 1}{kind}")
        for line in str(mat.get("source_phong_light_notes", "")).splitlines():
            box.label(text=line, icon="INFO")
        row = box.row()
        row.operator(SOURCEPHONG_OT_reimport.bl_idname, text="Apply lights").use_strongest = False
        row.operator(SOURCEPHONG_OT_reimport.bl_idname, text="Strongest at object").use_strongest = True

        node = _group_node(mat)
        if node is not None:
            box = layout.box()
            box.label(text="Parameters (live)", icon="NODETREE")
            for socket in node.inputs:
                if socket.is_linked or socket.name.startswith(("Light ", "Normal")):
                    continue
                if hasattr(socket, "default_value"):
                    box.prop(socket, "default_value", text=socket.name)

        row = layout.row()
        row.operator(SOURCEPHONG_OT_reimport.bl_idname, text="Re-import from VMT", icon="FILE_REFRESH")
        row.operator(SOURCEPHONG_OT_reimport.bl_idname, text="Reset edits", icon="LOOP_BACK").reset = True
        row.operator("object.source_phong_shade_from_game", icon="MATERIAL")
        layout.operator("material.source_phong_export_vmt", icon="EXPORT")
        for title, icon, lines in report_sections(mat):
            box = layout.box()
            box.label(text=f"{title} ({len(lines)})", icon=icon)
            for line in lines:
                box.label(text=line)
        params = json.loads(mat.get("source_phong_params", "{}") or "{}")
        if params:
            box = layout.box()
            box.label(text="Resolved parameters", icon="PROPERTIES")
            for key, value in sorted(params.items()):
                box.label(text=f"{key} = {value}")


CLASSES = [SourcePhongMaterialSettings, SOURCEPHONG_OT_reimport, SOURCEPHONG_PT_material]

_LIGHTS_SEEN: dict[str, tuple] = {}  # scene name -> the light signature last rebound for


def _light_signature(scene) -> tuple:
    from .lights import light_visible

    return tuple((o.as_pointer(), o.name, o.data.type if o.data is not None else "", light_visible(o))
                 for o in scene.objects if o.type == "LIGHT")


def rebind_scene(scene) -> None:
    """Follow light add / delete / hide / type changes in every Source-exact material: its slots
    are re-pointed (drivers only, no rebuild, spec §3 at most 4) and the panel's slots updated."""
    from .lights import rebind

    for mat in bpy.data.materials:
        node = _group_node(mat)
        if node is None or mat.get("source_phong_mode", "SOURCE") != "SOURCE" or "source_phong_vmt" not in mat:
            continue
        settings = mat.source_phong
        chosen, notes = rebind(node, scene, wanted=settings.chosen_lights())
        for i in range(MAX_SLOTS):
            obj = chosen[i] if i < len(chosen) else None
            if getattr(settings, f"light_{i}") != obj:
                setattr(settings, f"light_{i}", obj)
        text = "\n".join(notes)
        if mat.get("source_phong_light_notes", "") != text:
            mat["source_phong_light_notes"] = text


def _touches_lights(depsgraph) -> bool:
    """Whether an update may have changed the scene's lights: a light object or datablock, or
    the scene / a collection (objects added, deleted, hidden). Moving a mesh does not."""
    for update in depsgraph.updates:
        block = update.id
        if isinstance(block, (bpy.types.Light, bpy.types.Collection, bpy.types.Scene)):
            return True
        if isinstance(block, bpy.types.Object) and block.type == "LIGHT":
            return True
    return False


@bpy.app.handlers.persistent
def _on_depsgraph_update(scene, depsgraph=None) -> None:
    if depsgraph is not None and scene.name in _LIGHTS_SEEN and not _touches_lights(depsgraph):
        return
    signature = _light_signature(scene)
    if _LIGHTS_SEEN.get(scene.name) == signature:
        return  # nothing about the lights changed: the common case, checked cheaply
    _LIGHTS_SEEN[scene.name] = signature
    rebind_scene(scene)


def register_hooks() -> None:
    bpy.types.Material.source_phong = bpy.props.PointerProperty(type=SourcePhongMaterialSettings)
    bpy.app.handlers.depsgraph_update_post.append(_on_depsgraph_update)


def unregister_hooks() -> None:
    if _on_depsgraph_update in bpy.app.handlers.depsgraph_update_post:
        bpy.app.handlers.depsgraph_update_post.remove(_on_depsgraph_update)
    _LIGHTS_SEEN.clear()
    del bpy.types.Material.source_phong
