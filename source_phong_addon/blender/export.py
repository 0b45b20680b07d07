"""Export VMT: a material's edited Source-exact parameters written back to VMT text.

The edits are the "Source Phong" group inputs that differ from what the last build set
(``importer.INPUTS_KEY``), not counting inputs a proxy drives; ``core.vmt_writer`` maps them
back to ``$parameters`` and patches the material's own VMT text, so that importing the written
file sets the same inputs (``$color`` to within its gamma table's step, spec §2.14).
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path
from typing import Any

from ..core.errors import SourcePhongError

_DRIVEN = re.compile(r'^nodes\["Source Phong"\]\.inputs\[(\d+)\]\.default_value$')


def driven_inputs(mat: Any) -> set[str]:
    """Names of the group inputs a driver sets (proxies, light bindings): not the user's edits."""
    node = mat.node_tree.nodes.get("Source Phong") if mat.node_tree is not None else None
    anim = mat.node_tree.animation_data if mat.node_tree is not None else None
    if node is None or anim is None:
        return set()
    out = set()
    for fc in anim.drivers:
        m = _DRIVEN.match(fc.data_path)
        if m is not None and int(m.group(1)) < len(node.inputs):
            out.add(node.inputs[int(m.group(1))].name)
    return out


def edited_inputs(mat: Any) -> dict[str, Any]:
    """The group inputs set to other values since the material was built (socket name -> value)."""
    from .importer import INPUTS_KEY, _group_inputs

    try:
        as_built = json.loads(mat.get(INPUTS_KEY, ""))
    except (TypeError, ValueError):
        raise SourcePhongError("not built by this add-on's importer (no record of its inputs)", mat.name) from None
    driven = driven_inputs(mat)
    return {k: v for k, v in _group_inputs(mat).items() if k in as_built and as_built[k] != v and k not in driven}


def _source(mat: Any, context: Any) -> tuple[str, bytes, Any]:
    """(path as read, its bytes, the file system for its includes) of ``mat``'s VMT: the loose
    file, or the entry found again through the recorded game file system (a VPK)."""
    from ..core.filesystem import GameFileSystem
    from .importer import recorded_filesystem, search_roots

    key = str(mat.get("source_phong_vmt", ""))
    if os.path.isfile(key):
        return key, Path(key).read_bytes(), GameFileSystem.for_vmt(key, roots=search_roots(context))
    engine = mat.get("source_phong_engine_path")
    fs = recorded_filesystem(mat, context)
    data = fs.read(engine) if engine else None
    if data is None:
        raise SourcePhongError("its VMT is no longer found", key or mat.name)
    return engine, data, fs


def export_material(mat: Any, filepath: str | Path, context: Any = None) -> Any:
    """Write ``mat``'s VMT with its edited parameters to ``filepath``; returns what was written
    (``core.vmt_writer.VMTPatch``: the $parameters, and a note per edit no parameter carries)."""
    import bpy

    from ..core.vmt_writer import export_vmt

    context = context or bpy.context
    if mat.node_tree is None or mat.node_tree.nodes.get("Source Phong") is None:
        raise SourcePhongError("no Source Phong group to export (Blender-lit: re-import as Source-exact)", mat.name)
    edits = edited_inputs(mat)
    path, data, fs = _source(mat, context)
    text, written = export_vmt(path, edits, fs=fs, profile=str(mat.get("source_phong_profile", "sdk2013-mp")),
                               data=data)
    Path(filepath).write_text(text, encoding="utf-8", newline="")
    return written
