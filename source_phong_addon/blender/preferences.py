"""Add-on preferences: where to look for game content, default profile and mode."""

from __future__ import annotations

import bpy

PROFILES = (
    ("sdk2013-mp", "SDK 2013 MP", "Team Fortress 2 lineage (PC, DX 9.5, ps_2_b, HDR)"),
    ("sdk2013-sp", "SDK 2013 SP", "Half-Life 2 lineage (PC, DX 9.5, ps_2_b, HDR)"),
)
MODES = (
    ("SOURCE", "Source-exact", "The node group evaluates the engine's lighting itself"),
    ("BLENDER", "Blender-lit", "Blender BSDFs fitted to the engine's lobe"),
)


def addon_key() -> str:
    """The preferences key: the extension's package (bl_ext.<repo>.source_phong) or plain name."""
    return __package__.rsplit(".", 2)[0]


def addon_preferences(context=None):
    """The add-on's preferences, or None where it runs without being enabled (bpy as a module)."""
    context = context or bpy.context
    addon = context.preferences.addons.get(addon_key())
    return addon.preferences if addon else None


class SourcePhongPreferences(bpy.types.AddonPreferences):
    bl_idname = addon_key()

    game_paths: bpy.props.StringProperty(
        name="Game folders",
        description="Game folders, gameinfo.txt files or *_dir.vpk archives, separated by ';'",
        default="",
    )
    profile: bpy.props.EnumProperty(name="Default profile", items=PROFILES, default="sdk2013-mp")
    mode: bpy.props.EnumProperty(name="Default mode", items=MODES, default="SOURCE")

    def search_paths(self) -> list[str]:
        """The game folders, gameinfo.txt files and VPKs to search, in order."""
        return [p.strip() for p in self.game_paths.split(";") if p.strip()]

    def draw(self, context):
        layout = self.layout
        layout.prop(self, "game_paths")
        row = layout.row()
        row.prop(self, "profile")
        row.prop(self, "mode")


CLASSES = [SourcePhongPreferences]
