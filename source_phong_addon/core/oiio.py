"""Find OpenImageIO without importing bpy.

Blender ships OpenImageIO (4.5 and later) inside the bpy wheel, under
``bpy/<version>/python/lib/python3.11/site-packages``, which the ``bpy`` module does not put on
``sys.path``. Inside Blender it is importable directly. Returns None where there is none
(bpy 4.2 ships no Python OpenImageIO); callers fall back to other decoders.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from functools import cache
from pathlib import Path
from types import ModuleType


def bundled_site_packages() -> list[Path]:
    """Blender's bundled site-packages folders next to an installed bpy module."""
    spec = importlib.util.find_spec("bpy")
    if spec is None or not spec.origin:
        return []
    bpy_dir = Path(spec.origin).parent
    return sorted(bpy_dir.glob("[0-9]*.[0-9]*/python/lib/python3.*/site-packages"))


@cache
def openimageio() -> ModuleType | None:
    try:
        return importlib.import_module("OpenImageIO")
    except ImportError:
        pass
    for site in bundled_site_packages():
        if (site / "OpenImageIO").exists():
            sys.path.append(str(site))
            try:
                return importlib.import_module("OpenImageIO")
            except ImportError:
                sys.path.remove(str(site))
    return None
