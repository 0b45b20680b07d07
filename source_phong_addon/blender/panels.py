"""Material Properties > Source Phong."""

from __future__ import annotations

import bpy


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
            return
        layout.label(text=f"VMT: {vmt}")
        for line in str(mat.get("source_phong_warnings", "")).splitlines():
            layout.label(text=line, icon="ERROR")


CLASSES = [SOURCEPHONG_PT_material]
