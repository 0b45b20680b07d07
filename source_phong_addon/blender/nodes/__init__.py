"""The node compiler: SourceMaterial -> a material around a specialised "Source Phong" group.

``specialise`` picks the static-combo features (specialise.py), ``build_group`` makes (or
reuses) the group that evaluates the engine's lighting (group.py, spec §7), ``build_material``
wires textures, normal map, parameters, and light drivers around it (material.py).
"""

from __future__ import annotations

from .group import AMBIENT_FACES, build_group, interface
from .material import build_material, exponent_constant, set_parameters
from .specialise import MAX_LIGHTS, Specialisation, specialise

__all__ = [
    "AMBIENT_FACES",
    "MAX_LIGHTS",
    "Specialisation",
    "build_group",
    "build_material",
    "exponent_constant",
    "interface",
    "set_parameters",
    "specialise",
]
