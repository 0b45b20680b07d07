"""Add-on preferences: where to look for game content, default profile and mode."""

from __future__ import annotations

import os

import bpy

PROFILES = (
    ("sdk2013-mp", "SDK 2013 MP", "Team Fortress 2 lineage (PC, DX 9.5, ps_2_b, HDR)"),
    ("sdk2013-sp", "SDK 2013 SP", "Half-Life 2 lineage (PC, DX 9.5, ps_2_b, HDR)"),
)
MODES = (
    ("SOURCE", "Source-exact", "The node group evaluates the engine's lighting itself"),
    ("BLENDER", "Blender-lit", "Blender BSDFs fitted to the engine's lobe"),
)
MISSING_TEXTURES = (
    ("ERROR", "Engine error texture",
     "What the engine binds for a texture it cannot find: its magenta and black checker (core.textures)"),
    ("NEUTRAL", "Neutral stand-in",
     "What an unset slot binds (spec §1.1): white, a flat normal, no reflection"),
)


def addon_key() -> str:
    """The preferences key: the extension's package (bl_ext.<repo>.source_phong) or plain name."""
    return __package__.rsplit(".", 2)[0]


def addon_preferences(context=None):
    """The add-on's preferences, or None where it runs without being enabled (bpy as a module)."""
    context = context or bpy.context
    addon = context.preferences.addons.get(addon_key())
    return addon.preferences if addon else None


def missing_mode(context=None) -> str:
    """What a missing texture binds on import, as ``core.textures`` names it: "error" (the
    engine's error texture, also without the add-on enabled) or "neutral" (the preference)."""
    prefs = addon_preferences(context)
    return "neutral" if prefs is not None and prefs.missing_textures == "NEUTRAL" else "error"


class SourcePhongGameFolder(bpy.types.PropertyGroup):
    """One game folder to search (a folder with gameinfo.txt, a materials root, or a VPK)."""

    path: bpy.props.StringProperty(name="Folder", subtype="DIR_PATH", default="")
    title: bpy.props.StringProperty(name="Game", default="", description="The game's title (from gameinfo.txt)")
    enabled: bpy.props.BoolProperty(name="Search", default=True, description="Search this folder")


class SOURCEPHONG_UL_game_folders(bpy.types.UIList):
    def draw_item(self, context, layout, data, item, icon, active_data, active_propname, index):
        row = layout.row(align=True)
        row.prop(item, "enabled", text="")
        row.label(text=item.title or bpy.path.basename(item.path.rstrip("/\\")) or "(folder)")
        row.prop(item, "path", text="")


class SOURCEPHONG_OT_game_folder_add(bpy.types.Operator):
    """Add a game folder (with gameinfo.txt), a materials root or a folder of VPKs to search"""

    bl_idname = "preferences.source_phong_game_folder_add"
    bl_label = "Add Game Folder"
    directory: bpy.props.StringProperty(subtype="DIR_PATH")

    def invoke(self, context, event):
        context.window_manager.fileselect_add(self)
        return {"RUNNING_MODAL"}

    def execute(self, context):
        prefs = addon_preferences(context)
        if prefs is None or not self.directory:
            return {"CANCELLED"}
        prefs.add_game_folder(self.directory)
        return {"FINISHED"}


class SOURCEPHONG_OT_game_folder_remove(bpy.types.Operator):
    """Remove the selected game folder from the list"""

    bl_idname = "preferences.source_phong_game_folder_remove"
    bl_label = "Remove Game Folder"

    def execute(self, context):
        prefs = addon_preferences(context)
        if prefs is None or not (0 <= prefs.game_folder_index < len(prefs.game_folders)):
            return {"CANCELLED"}
        prefs.game_folders.remove(prefs.game_folder_index)
        prefs.game_folder_index = max(0, prefs.game_folder_index - 1)
        return {"FINISHED"}


class SOURCEPHONG_OT_find_steam_games(bpy.types.Operator):
    """List the Source games installed through Steam (its libraryfolders.vdf) as game folders"""

    bl_idname = "preferences.source_phong_find_steam_games"
    bl_label = "Find Steam Games"
    steam_root: bpy.props.StringProperty(
        name="Steam folder", subtype="DIR_PATH", default="",
        description="Steam's own folder; empty: Steam's default locations on this system",
    )

    def execute(self, context):
        from ..core.steam import find_source_games

        prefs = addon_preferences(context)
        if prefs is None:
            self.report({"ERROR"}, "The add-on is not enabled")
            return {"CANCELLED"}
        games = find_source_games([self.steam_root] if self.steam_root else None)
        added = sum(prefs.add_game_folder(str(g.folder), g.name) for g in games)
        self.report({"INFO"} if games else {"WARNING"},
                    f"Found {len(games)} Source game(s) in Steam's libraries, {added} new" if games
                    else "No Source games found in Steam's libraries")
        return {"FINISHED"}


class SourcePhongPreferences(bpy.types.AddonPreferences):
    bl_idname = addon_key()

    game_folders: bpy.props.CollectionProperty(type=SourcePhongGameFolder)
    game_folder_index: bpy.props.IntProperty(default=0)
    game_paths: bpy.props.StringProperty(
        name="More paths",
        description="More game folders, gameinfo.txt files or *_dir.vpk archives, separated by ';' "
        "(searched after the list)",
        default="",
    )
    profile: bpy.props.EnumProperty(name="Default profile", items=PROFILES, default="sdk2013-mp")
    mode: bpy.props.EnumProperty(name="Default mode", items=MODES, default="SOURCE")
    missing_textures: bpy.props.EnumProperty(
        name="Missing textures", items=MISSING_TEXTURES, default="ERROR",
        description="What a texture the VMT names but the game's files lack is bound as (every import path)",
    )

    def search_paths(self) -> list[str]:
        """The game folders, gameinfo.txt files and VPKs to search, in order: the enabled ones of
        the list, then the ';'-separated field."""
        listed = [bpy.path.abspath(f.path).strip() for f in self.game_folders if f.enabled and f.path.strip()]
        return listed + [p.strip() for p in self.game_paths.split(";") if p.strip()]

    def add_game_folder(self, path: str, title: str = "") -> bool:
        """Add ``path`` to the list unless it is there; True when added."""
        norm = os.path.normcase(os.path.normpath(path))
        if any(os.path.normcase(os.path.normpath(f.path)) == norm for f in self.game_folders):
            return False
        item = self.game_folders.add()
        item.path, item.title = path, title
        return True

    def draw(self, context):
        layout = self.layout
        layout.label(text="Game folders (searched in this order)")
        row = layout.row()
        row.template_list("SOURCEPHONG_UL_game_folders", "", self, "game_folders", self, "game_folder_index", rows=3)
        col = row.column(align=True)
        col.operator(SOURCEPHONG_OT_game_folder_add.bl_idname, text="", icon="ADD")
        col.operator(SOURCEPHONG_OT_game_folder_remove.bl_idname, text="", icon="REMOVE")
        layout.operator(SOURCEPHONG_OT_find_steam_games.bl_idname, icon="VIEWZOOM")
        if 0 <= self.game_folder_index < len(self.game_folders):
            item = self.game_folders[self.game_folder_index]
            info = os.path.join(bpy.path.abspath(item.path), "gameinfo.txt")
            layout.label(text=info if os.path.isfile(info) else "no gameinfo.txt: searched as a folder",
                         icon="FILE_TEXT" if os.path.isfile(info) else "FILE_FOLDER")
        layout.prop(self, "game_paths")
        row = layout.row()
        row.prop(self, "profile")
        row.prop(self, "mode")
        layout.prop(self, "missing_textures")


CLASSES = [SourcePhongGameFolder, SOURCEPHONG_UL_game_folders, SOURCEPHONG_OT_game_folder_add,
           SOURCEPHONG_OT_game_folder_remove, SOURCEPHONG_OT_find_steam_games, SourcePhongPreferences]
