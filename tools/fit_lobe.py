"""Fit the Blender-lit lobe (core/lobe_fit.py) against the model by rendering.

For each engine (Cycles GGX, Cycles Multiscatter GGX, EEVEE GGX) it renders the canonical sphere
under its point light (black world, 1 sample at pixel centres; Cycles direct light only) with
a specular-only Blender-lit material for a grid of roughness values, the BSDF colour being the
peak compensation alone (scale 1, N·V power 0). Per exponent k it then picks the roughness,
the N·V power p (grid) and the scale s (closed-form least squares) that minimise the specular
RMSE against the model's specular term, relative to its peak; colour is linear in the node
graph, so s · n^p applied in numpy is what the material computes. The result replaces the
tables between the BEGIN/END markers of core/lobe_fit.py (``--write``).

    .venv-5.0/bin/python tools/fit_lobe.py [--engines cycles-ggx eevee-ggx ...] [--resolution 96] [--write]
"""

from __future__ import annotations

import argparse
import datetime
import math
import re
import sys
import textwrap
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from source_phong_addon.core import lobe_fit  # noqa: E402
from source_phong_addon.core.params import Exponent, SourceMaterial  # noqa: E402

KS = (1.0, 1.5, 2.0, 3.0, 5.0, 8.0, 12.0, 20.0, 35.0, 60.0, 100.0, 150.0, 250.0)
POWERS = tuple(np.round(np.linspace(-1.2, 0.4, 17), 3))
LOBE = SourceMaterial(path="lobe.vmt", shader="vertexlitgeneric", profile="sdk2013-mp", phong=True,
                      exponent=Exponent("constant", 16.0), fresnel_ranges=(1.0, 1.0, 1.0))


def roughness_grid(n: int) -> np.ndarray:
    return np.exp(np.linspace(math.log(0.08), math.log(0.95), n))


def fit(key: str, resolution: int, n_rough: int) -> lobe_fit.LobeTable:
    from source_phong_addon.blender.nodes.blender_lit import build_blender_lit
    from source_phong_addon.harness import report
    from source_phong_addon.harness.compare import interior
    from source_phong_addon.harness.render import add_frame_aovs

    engine, distribution = key.split("-")
    stage = report.Stage("sphere", engine, resolution, n_lights=1)
    stage.set_world((0.0, 0.0, 0.0))
    blender_distribution = {"ggx": "GGX", "multi_ggx": "MULTI_GGX"}[distribution]
    mat = build_blender_lit(LOBE, {}, engine=engine, distribution=blender_distribution, parts=("specular",))
    add_frame_aovs(mat)
    stage.assign(mat, LOBE)
    nodes = mat.node_tree.nodes
    nodes["sp_scale"].outputs[0].default_value = 1.0
    nodes["sp_nv_power"].outputs[0].default_value = 0.0
    grid = roughness_grid(n_rough)
    renders = []
    shot = None
    for r in grid:
        nodes["sp_roughness"].outputs[0].default_value = float(r)
        shot = stage.render(1)
        renders.append(shot.beauty[..., :3].mean(axis=-1).astype(np.float64))
    mask = interior(shot.coverage)
    g = shot.gbuffer
    nrm = report.model_terms(LOBE, {}, shot)["normal"]  # from the mesh's per-vertex frame, never the group's
    view = np.asarray(shot.camera) - np.asarray(g.position)
    view /= np.linalg.norm(view, axis=-1, keepdims=True)
    ndv = np.clip((nrm * view).sum(-1), lobe_fit.MIN_NV, 1.0)[mask]
    rows = []
    for k in KS:
        expected = report.model_terms(report.constant_k(LOBE, k), {}, shot)["specular"].mean(axis=-1)[mask]
        peak = expected.max()
        best = None
        for r, img in zip(grid, renders, strict=True):
            a = img[mask]
            for p in POWERS:
                b = a * ndv**p
                bb = float((b * b).sum())
                if bb <= 0.0:
                    continue
                s = float((b * expected).sum() / bb)
                err = float(np.sqrt(((s * b - expected) ** 2).mean()) / peak)
                if best is None or err < best[0]:
                    best = (err, float(r), s, float(p))
        rows.append((k, *best))
        print(f"{key} k={k:7.2f}: roughness {best[1]:.4f} scale {best[2]:.4f} p {best[3]:+.2f} rel RMSE {best[0]:.4f}")
    # roughness must fall with k; enforce monotonicity (ties from a coarse grid)
    rough = np.minimum.accumulate([r[2] for r in rows])
    stamp = datetime.date.today().isoformat()
    import bpy

    return lobe_fit.LobeTable(
        name=key,
        source=(f"tools/fit_lobe.py: {engine} render, canonical sphere, point light, {resolution} px, 1 sample,"
                f" {n_rough} roughness values, Blender {bpy.app.version_string}, {stamp}"),
        k=tuple(float(r[0]) for r in rows),
        roughness=tuple(round(float(v), 4) for v in rough),
        scale=tuple(round(r[3], 4) for r in rows),
        nv_power=tuple(r[4] for r in rows),
        rel_rmse=tuple(round(r[1], 4) for r in rows),
    )


def table_source(tables: dict[str, lobe_fit.LobeTable]) -> str:
    out = ["TABLES: Mapping[str, LobeTable] = MappingProxyType({"]
    for key, t in tables.items():
        out.append(f"    {key!r}: LobeTable(")
        out.append(f"        name={t.name!r},")
        chunks = [t.source[i:i + 90] for i in range(0, len(t.source), 90)] or [""]
        out.append("        source=(" + "\n                ".join(repr(c) for c in chunks) + "),")
        for col in ("k", "roughness", "scale", "nv_power", "rel_rmse"):
            values = tuple(getattr(t, col))
            body = textwrap.fill(", ".join(repr(v) for v in values), 96, subsequent_indent=" " * 12)
            out.append(f"        {col}=({body}{',' if len(values) == 1 else ''}),")
        out.append("    ),")
    out.append("})")
    return "\n".join(out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--engines", nargs="+", default=["cycles-ggx", "cycles-multi_ggx", "eevee-ggx"])
    ap.add_argument("--resolution", type=int, default=96)
    ap.add_argument("--roughness-steps", type=int, default=40)
    ap.add_argument("--write", action="store_true", help="rewrite the tables in core/lobe_fit.py")
    args = ap.parse_args()
    tables = dict(lobe_fit.TABLES)
    for key in args.engines:
        tables[key] = fit(key, args.resolution, args.roughness_steps)
    text = table_source(tables)
    if args.write:
        write_tables(text)
    else:
        print(text)
    return 0


def write_tables(text: str) -> None:
    """Replace the tables between the BEGIN/END markers of core/lobe_fit.py."""
    path = REPO / "source_phong_addon" / "core" / "lobe_fit.py"
    src = path.read_text()
    new = re.sub(r"(# BEGIN FITTED TABLES\n).*?(\n# END FITTED TABLES)", lambda m: m.group(1) + text + m.group(2),
                 src, flags=re.S)
    path.write_text(new)
    print(f"wrote {path}")


if __name__ == "__main__":
    raise SystemExit(main())
