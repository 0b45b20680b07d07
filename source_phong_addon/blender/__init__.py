"""Everything that touches bpy: operators, panels, preferences, the node compiler."""

from __future__ import annotations

from . import operators, panels, preferences

_MODULES = (preferences, operators, panels)


def classes() -> list[type]:
    """Every bpy class this add-on registers, in registration order."""
    return [cls for module in _MODULES for cls in module.CLASSES]


def register() -> None:
    import bpy

    for cls in classes():
        bpy.utils.register_class(cls)
    for module in _MODULES:
        hook = getattr(module, "register_hooks", None)
        if hook:
            hook()


def unregister() -> None:
    import bpy

    for module in reversed(_MODULES):
        hook = getattr(module, "unregister_hooks", None)
        if hook:
            hook()
    for cls in reversed(classes()):
        bpy.utils.unregister_class(cls)
