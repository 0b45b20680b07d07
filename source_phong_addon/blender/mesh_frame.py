"""The engine's per-vertex tangent frame as mesh corner attributes (spec §2.1).

The engine's vertex shader outputs, per vertex, the unit world normal N, tangent S and binormal
T = normalize(cross(N, S) * w) (``common_vs_fxc.h`` SkinPositionNormalAndTangentSpace), and the
rasteriser interpolates the three without renormalising; the pixel shader then builds
N = normalize(S n.x + T n.y + N n.z) (spec §2.2). Blender's shader nodes cannot take a cross
product per vertex: the Normal Map node builds the bitangent per pixel from the interpolated
normal and tangent. Written as corner attributes, the renderer interpolates the engine's own
per-vertex vectors, and a material built with ``engine_frame=True`` (nodes/material.py) reads
them; the render harness reads the same attributes for its G-buffer.
"""

from __future__ import annotations

from typing import Any

VERTEX_NORMAL_ATTRIBUTE = "source_phong_vertex_normal"
TANGENT_ATTRIBUTE = "source_phong_tangent"
TANGENT_W_ATTRIBUTE = "source_phong_tangent_w"
BINORMAL_ATTRIBUTE = "source_phong_binormal"
FRAME_ATTRIBUTES = (VERTEX_NORMAL_ATTRIBUTE, TANGENT_ATTRIBUTE, TANGENT_W_ATTRIBUTE, BINORMAL_ATTRIBUTE)


def write_engine_frame(mesh: Any, uv_map: str | None = None) -> None:
    """Store each corner's vertex normal, MikkTSpace tangent S, the engine's tangent w and its
    binormal normalize(cross(N, S) * w) as corner attributes (object space). w is the binormal
    sign in D3D texture space, where v grows downward: w = -(Blender's bitangent_sign)
    (docs/formats.md §5). ``uv_map``: the UV map the tangents follow (default: the active one)."""
    import numpy as np

    from ..core.errors import SourcePhongError

    if uv_map is None:
        if mesh.uv_layers.active is None:
            raise SourcePhongError(f"mesh {mesh.name!r} has no UV map: the tangent frame follows one")
        uv_map = mesh.uv_layers.active.name
    mesh.calc_tangents(uvmap=uv_map)
    n = len(mesh.loops)
    normal = np.empty(3 * n, dtype=np.float32)
    mesh.corner_normals.foreach_get("vector", normal)
    tangent = np.empty(3 * n, dtype=np.float32)
    mesh.loops.foreach_get("tangent", tangent)
    sign = np.empty(n, dtype=np.float32)
    mesh.loops.foreach_get("bitangent_sign", sign)
    mesh.free_tangents()
    w = -sign
    binormal = engine_binormal(normal.reshape(-1, 3), tangent.reshape(-1, 3), w).astype(np.float32).ravel()
    for name, kind, key, data in ((VERTEX_NORMAL_ATTRIBUTE, "FLOAT_VECTOR", "vector", normal),
                                  (TANGENT_ATTRIBUTE, "FLOAT_VECTOR", "vector", tangent),
                                  (TANGENT_W_ATTRIBUTE, "FLOAT", "value", w),
                                  (BINORMAL_ATTRIBUTE, "FLOAT_VECTOR", "vector", binormal)):
        if name in mesh.attributes:
            mesh.attributes.remove(mesh.attributes[name])
        mesh.attributes.new(name, kind, "CORNER").data.foreach_set(key, data)


def engine_binormal(normal: Any, tangent: Any, w: Any) -> Any:
    """spec §2.1: T = normalize(cross(N, S) * w) per vertex, rows (n, 3) in float64 (0 where the
    cross product has no length: N parallel to S)."""
    import numpy as np

    t = np.cross(np.asarray(normal, np.float64), np.asarray(tangent, np.float64)) * np.asarray(w, np.float64)[:, None]
    length = np.linalg.norm(t, axis=1, keepdims=True)
    return np.divide(t, length, out=np.zeros_like(t), where=length > 0.0)


def has_engine_frame(mesh: Any) -> bool:
    """Whether ``mesh`` carries every attribute of :func:`write_engine_frame`."""
    return all(name in mesh.attributes for name in FRAME_ATTRIBUTES)
