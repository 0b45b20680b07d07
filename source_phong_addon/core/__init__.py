"""The bpy-free core: reading VMTs, resolving parameters, textures, the analytic engine model.

Nothing under this package may import bpy (tests/core/test_no_bpy.py enforces it).
"""
