"""Source Phong: Valve Source VMT/VTF materials rebuilt with the engine's Phong shading.

This module only hands register()/unregister() to Blender; everything that needs bpy is
imported lazily so that ``source_phong_addon.core`` works with plain Python + numpy.
"""

__version__ = "0.1.0"


def register() -> None:
    from . import blender

    blender.register()


def unregister() -> None:
    from . import blender

    blender.unregister()
