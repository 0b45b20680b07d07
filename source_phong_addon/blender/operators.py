"""Operators: File > Import > Valve Material (.vmt)."""

from __future__ import annotations

from pathlib import Path

import bpy
from bpy_extras.io_utils import ImportHelper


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

    def invoke(self, context, event):
        # Drag and drop (the FileHandler) fills directory + files: import at once, no browser.
        if self.directory and any(f.name for f in self.files):
            return self.execute(context)
        return super().invoke(context, event)

    def execute(self, context):
        from .importer import import_vmt

        paths = [Path(self.directory, f.name) for f in self.files if f.name] or [Path(self.filepath)]
        failed = 0
        for path in paths:
            try:
                result = import_vmt(path, context=context)
            except Exception as exc:  # a batch goes on past a bad file
                failed += 1
                self.report({"WARNING"}, f"{path}: {exc}")
                continue
            for warning in result.warnings:
                self.report({"INFO"}, f"{path.name}: {warning}")
        self.report({"INFO"}, f"Imported {len(paths) - failed} material(s), {failed} failed")
        return {"FINISHED"} if failed < len(paths) else {"CANCELLED"}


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


def register_hooks() -> None:
    bpy.types.TOPBAR_MT_file_import.append(menu_func_import)


def unregister_hooks() -> None:
    bpy.types.TOPBAR_MT_file_import.remove(menu_func_import)


CLASSES = [SOURCEPHONG_OT_import_vmt, SOURCEPHONG_FH_vmt]
