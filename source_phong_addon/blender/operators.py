"""Operators: File > Import > Valve Material (.vmt)."""

from __future__ import annotations

from pathlib import Path

import bpy
from bpy_extras.io_utils import ExportHelper, ImportHelper

from ..core.errors import SourcePhongError
from .preferences import MODES, PROFILES


class SOURCEPHONG_OT_import_vmt(bpy.types.Operator, ImportHelper):
    """Import Valve Source materials (.vmt) with the engine's Phong shading"""

    bl_idname = "import_scene.source_phong_vmt"
    bl_label = "Import Valve Material (.vmt)"
    bl_options = {"REGISTER", "UNDO", "PRESET"}

    filename_ext = ".vmt"
    filter_glob: bpy.props.StringProperty(default="*.vmt", options={"HIDDEN"})
    files: bpy.props.CollectionProperty(
        type=bpy.types.OperatorFileListElement, options={"HIDDEN", "SKIP_SAVE"}
    )
    directory: bpy.props.StringProperty(subtype="DIR_PATH", options={"HIDDEN", "SKIP_SAVE"})

    assign: bpy.props.BoolProperty(
        name="Assign to selected",
        description="Put the (last) imported material in the active slot of the selected mesh objects",
        default=False,
    )
    mode: bpy.props.EnumProperty(
        name="Mode", items=(("PREFS", "From preferences", "The default mode of the add-on preferences"),
                            *MODES), default="PREFS",
    )
    profile: bpy.props.EnumProperty(
        name="Profile", items=(("PREFS", "From preferences", "The default profile of the add-on preferences"),
                               *PROFILES), default="PREFS",
    )

    def invoke(self, context, event):
        # Drag and drop (the FileHandler) fills directory + files: import at once, no browser.
        if self.directory and any(f.name for f in self.files):
            return self.execute(context)
        return super().invoke(context, event)

    def selected_paths(self) -> list[Path]:
        """The chosen files; a chosen folder (no file names) means every .vmt below it. Raises
        ``SourcePhongError`` for a missing path, a folder without VMTs or a file that is not a VMT:
        an empty ``directory`` or ``filepath`` is never read as the working directory."""
        from ..core.filesystem import vmt_files

        names = [f.name for f in self.files if f.name]
        if names:
            if not self.directory:
                raise SourcePhongError("file names given without their folder")
            return vmt_files([Path(self.directory, n) for n in names])
        if self.filepath:
            return vmt_files([self.filepath])
        return vmt_files([self.directory])

    def execute(self, context):
        from . import images
        from .importer import import_vmt

        try:
            paths = self.selected_paths()
        except SourcePhongError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        wm = context.window_manager
        wm.progress_begin(0, len(paths))
        failed, approximated = [], 0
        try:
            with images.batch():  # PNGs are encoded on other cores while the nodes are built
                for i, path in enumerate(paths):
                    wm.progress_update(i)
                    try:
                        result = import_vmt(
                            path, context=context, assign=self.assign,
                            mode=None if self.mode == "PREFS" else self.mode,
                            profile=None if self.profile == "PREFS" else self.profile,
                        )
                    except (SourcePhongError, OSError) as exc:  # a bad file is listed; a bug stops the batch
                        failed.append(path)
                        self.report({"WARNING"}, f"{path.name}: {exc}")
                        continue
                    approximated += bool(result.warnings or result.source.unsupported)
                    for line in (*result.warnings, *(f"unsupported: {u}" for u in result.source.unsupported)):
                        self.report({"INFO"}, f"{path.name}: {line}")
        finally:
            wm.progress_end()
        summary = (f"Imported {len(paths) - len(failed)} material(s), {approximated} with warnings or "
                   f"unsupported parameters (see the Source Phong panel), {len(failed)} failed")
        self.report({"WARNING"} if failed else {"INFO"}, summary)
        return {"FINISHED"} if len(failed) < len(paths) else {"CANCELLED"}


class SOURCEPHONG_OT_import_engine_path(bpy.types.Operator):
    """Import a material by its engine path, found through the game's files (folders, VPKs, custom/)"""

    bl_idname = "import_scene.source_phong_engine_path"
    bl_label = "Import Valve Material by Engine Path"
    bl_options = {"REGISTER", "UNDO"}

    engine_path: bpy.props.StringProperty(
        name="Engine path", default="", description="e.g. materials/models/player/hvyweapon/heavy_head_red.vmt",
    )
    game: bpy.props.StringProperty(
        name="Game folder", subtype="DIR_PATH", default="",
        description="A game folder with gameinfo.txt; empty: the game folders of the add-on preferences",
    )
    engine_name: bpy.props.BoolProperty(
        name="Name by engine path", default=False,
        description="Name the material models/x/y (as SourceIO and Blender Source Tools do), not by the file's stem",
    )
    assign: bpy.props.BoolProperty(name="Assign to selected", default=False,
                                   description="Put the material in the active slot of the selected mesh objects")

    def invoke(self, context, event):
        return context.window_manager.invoke_props_dialog(self)

    def execute(self, context):
        from ..core.game_materials import MaterialFinder
        from .importer import game_filesystem, import_from_game

        if not self.engine_path.strip():
            self.report({"ERROR"}, "No engine path given")
            return {"CANCELLED"}
        try:
            fs = game_filesystem(context, self.game or None)
            result = import_from_game(self.engine_path, MaterialFinder(fs), context=context,
                                      engine_name=self.engine_name, assign=self.assign)
        except (SourcePhongError, OSError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self.report({"INFO"}, f"Imported {result.material.name} from {result.material['source_phong_vmt']}")
        return {"FINISHED"}


class SOURCEPHONG_OT_shade_from_game(bpy.types.Operator):
    """Rebuild each material slot in place from its VMT in the game's files (found by the slot's name)"""

    bl_idname = "object.source_phong_shade_from_game"
    bl_label = "Shade from Game Files"
    bl_options = {"REGISTER", "UNDO"}

    scope: bpy.props.EnumProperty(
        name="Objects", default="SELECTED",
        items=(("SELECTED", "Selected", "The selected objects"), ("SCENE", "Whole scene", "Every object of the scene")),
    )
    game: bpy.props.StringProperty(
        name="Game folder", subtype="DIR_PATH", default="",
        description="A game folder with gameinfo.txt; empty: the game folders of the add-on preferences",
    )

    def execute(self, context):
        from ..core.game_materials import FOUND, MaterialFinder
        from .importer import game_filesystem, shade_objects, shade_summary

        objects = context.selected_objects if self.scope == "SELECTED" else context.scene.objects
        objects = [o for o in objects if getattr(o, "material_slots", None)]
        if not objects:
            self.report({"ERROR"}, "No objects with material slots to shade")
            return {"CANCELLED"}
        try:
            fs = game_filesystem(context, self.game or None)
        except (SourcePhongError, OSError) as exc:
            self.report({"ERROR"}, f"Game files: {exc}")
            return {"CANCELLED"}
        if not fs.mounts:
            self.report({"ERROR"}, "No game folder: set one here or in the add-on preferences")
            return {"CANCELLED"}
        entries = shade_objects(objects, MaterialFinder(fs), context=context)
        for e in entries:
            where = f"{e.object} slot {e.slot + 1} ({e.material or 'empty'})"
            if e.status == FOUND:
                self.report({"INFO"}, f"{where}: {e.path} ({e.via})")
            elif e.status == "ambiguous":
                self.report({"WARNING"}, f"{where}: ambiguous, one of {', '.join(e.candidates)}")
            elif e.status != "empty slot":
                self.report({"WARNING"}, f"{where}: {e.status}{': ' + e.error if e.error else ''}")
        counts = shade_summary(entries)
        text = ", ".join(f"{n} {status}" for status, n in sorted(counts.items()))
        self.report({"INFO"} if counts.get(FOUND) == len(entries) else {"WARNING"}, f"Shaded slots: {text}")
        return {"FINISHED"} if counts.get(FOUND) else {"CANCELLED"}


class SOURCEPHONG_OT_write_tangent_frame(bpy.types.Operator):
    """Store the engine's per-vertex tangent frame on the selected meshes and make their Source-exact
    materials apply the normal map in it (spec §2.1: the binormal per vertex, not per pixel)"""

    bl_idname = "object.source_phong_write_tangent_frame"
    bl_label = "Write Source Tangent Frame"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        from .mesh_frame import write_engine_frame
        from .nodes.material import use_engine_frame

        meshes = [o for o in context.selected_objects if o.type == "MESH"]
        if not meshes:
            self.report({"ERROR"}, "No mesh objects selected")
            return {"CANCELLED"}
        switched = 0
        for obj in meshes:
            try:
                write_engine_frame(obj.data)
            except SourcePhongError as exc:
                self.report({"WARNING"}, f"{obj.name}: {exc}")
                continue
            switched += sum(use_engine_frame(slot.material) for slot in obj.material_slots if slot.material)
        self.report({"INFO"}, f"Tangent frame written on {len(meshes)} mesh(es); {switched} material(s) now read it")
        return {"FINISHED"}


class SOURCEPHONG_OT_export_vmt(bpy.types.Operator, ExportHelper):
    """Write this material's VMT with its edited parameters (the Source-exact group's inputs);
    everything else the VMT says (textures, proxies, unknown keys) is kept as written"""

    bl_idname = "material.source_phong_export_vmt"
    bl_label = "Export VMT"
    bl_options = {"REGISTER"}

    filename_ext = ".vmt"
    filter_glob: bpy.props.StringProperty(default="*.vmt", options={"HIDDEN"})

    @classmethod
    def poll(cls, context):
        mat = getattr(context, "material", None)
        return mat is not None and "source_phong_vmt" in mat

    def invoke(self, context, event):
        if not self.filepath:  # beside the original, as <name>_edited.vmt (never overwritten unasked)
            src = Path(str(context.material["source_phong_vmt"]))
            folder = src.parent if src.parent.is_dir() else Path(bpy.path.abspath("//") or ".")
            self.filepath = str(folder / f"{src.stem}_edited.vmt")
        context.window_manager.fileselect_add(self)
        return {"RUNNING_MODAL"}

    def execute(self, context):
        from .export import export_material

        try:
            written = export_material(context.material, self.filepath, context)
        except (SourcePhongError, OSError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        for note in written.notes:
            self.report({"WARNING"}, note)
        names = ", ".join(sorted(written.values)) or "nothing edited"
        self.report({"INFO"}, f"Wrote {self.filepath}: {names}")
        return {"FINISHED"}


class SOURCEPHONG_FH_vmt(bpy.types.FileHandler):
    """Drop .vmt files into the 3D viewport to import them."""

    bl_idname = "SOURCEPHONG_FH_vmt"
    bl_label = "Valve Material"
    bl_import_operator = SOURCEPHONG_OT_import_vmt.bl_idname
    bl_file_extensions = ".vmt"

    @classmethod
    def poll_drop(cls, context):
        return context.area is not None and context.area.type in {"VIEW_3D", "NODE_EDITOR", "PROPERTIES"}


def menu_func_import(self, context):
    self.layout.operator(SOURCEPHONG_OT_import_vmt.bl_idname, text="Valve Material (.vmt)")
    self.layout.operator(SOURCEPHONG_OT_import_engine_path.bl_idname, text="Valve Material by Engine Path")


def menu_func_object(self, context):
    self.layout.separator()
    self.layout.operator(SOURCEPHONG_OT_shade_from_game.bl_idname, icon="MATERIAL")
    self.layout.operator(SOURCEPHONG_OT_write_tangent_frame.bl_idname)


def register_hooks() -> None:
    bpy.types.TOPBAR_MT_file_import.append(menu_func_import)
    bpy.types.VIEW3D_MT_object.append(menu_func_object)


def unregister_hooks() -> None:
    bpy.types.VIEW3D_MT_object.remove(menu_func_object)
    bpy.types.TOPBAR_MT_file_import.remove(menu_func_import)


CLASSES = [SOURCEPHONG_OT_import_vmt, SOURCEPHONG_OT_import_engine_path, SOURCEPHONG_OT_shade_from_game,
           SOURCEPHONG_OT_write_tangent_frame, SOURCEPHONG_FH_vmt]
CLASSES.append(SOURCEPHONG_OT_export_vmt)  # material panel: Export VMT
