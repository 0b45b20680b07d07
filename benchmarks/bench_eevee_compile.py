"""EEVEE shader compile for a scene full of materials: 50 different corpus materials on 50 objects,
time to the first finished EEVEE frame, Source-exact against SourceIO-style Principled materials
(and the uber group), side by side in one run, on whichever Blender this Python has.

    .venv-5.0/bin/python benchmarks/bench_eevee_compile.py [--count 50] [--resolution 64] [--per-material]
    .venv-4.5/bin/python benchmarks/bench_eevee_compile.py ...   (and .venv-4.2)

Each variant runs in a fresh process (no compiled shader carried over; Mesa's on-disk shader cache
is switched off with MESA_SHADER_CACHE_DISABLE, or a second run would read the first one's). In
each: the canonical lights and ambient (harness/scenes.py), the same 50 small UV spheres in a 10 x 5
grid, one material each; then the first EEVEE render (1 sample: every shader compiled before the
frame finishes) and a re-render. First frame minus re-render is the compile time of
the 50 materials. ``--per-material``: the objects are then made renderable one at a time, each
render compiling one more material: the median and max of those increments are the per-material
compile time. Targets: Source-exact first frame <= 1.0x Principled's; specialised groups compile
measurably below the uber group.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))
from bench_import import REPO, default_corpus  # noqa: E402

VARIANTS = ("source", "principled", "uber")


def load_materials(corpus: Path, count: int) -> list:
    """``count`` different materials (distinct VMT files) that load, Phong ones first."""
    from source_phong_addon.core.ingest import load

    found = []
    for vmt in sorted(corpus.rglob("*.vmt")):
        try:
            m, tex, _ = load(vmt)
        except Exception:
            continue
        found.append((vmt, m, tex))
    found.sort(key=lambda f: not f[1].phong)  # stable: Phong first, each group in path order
    return found[:count]


def build(variant: str, materials: list, resolution: int):
    import bpy
    from bench_render import principled_material

    from source_phong_addon.blender.nodes import build_material
    from source_phong_addon.harness.render import configure
    from source_phong_addon.harness.scenes import _look_at, build_scene

    bpy.ops.wm.read_factory_settings(use_empty=True)
    canon = build_scene("sphere", bpy.context.scene)
    sphere_mesh = canon.obj.data
    bpy.data.objects.remove(canon.obj)
    canon.camera.location = (0.0, -8.0, 0.0)
    _look_at(canon.camera, (0.0, 0.0, 0.0))
    objects = []
    for i, (vmt, m, tex) in enumerate(materials):
        if variant == "principled":
            mat = principled_material(m, tex)
        else:
            mat = build_material(m, tex, lights=canon.lights, ambient=canon.ambient, uber=variant == "uber",
                                 name=f"{i:02d} {vmt.stem}")
        ob = bpy.data.objects.new(f"obj{i:02d}", sphere_mesh.copy())
        ob.data.materials.append(mat)
        ob.scale = (0.2, 0.2, 0.2)
        ob.location = (-2.25 + 0.5 * (i % 10), 0.0, 1.0 - 0.5 * (i // 10))
        canon.scene.collection.objects.link(ob)
        objects.append(ob)
    configure(canon.scene, "eevee", 1, resolution)
    return canon.scene, objects


def render_seconds(cpu: list | None = None) -> float:
    """Wall seconds of one render; its process CPU seconds (Mesa's llvmpipe threads included: less
    swayed by other jobs on a shared machine) appended to ``cpu``."""
    import bpy

    t, c = time.perf_counter(), time.process_time()
    bpy.ops.render.render()
    if cpu is not None:
        cpu.append(time.process_time() - c)
    return time.perf_counter() - t


def child(args) -> None:
    import bpy

    materials = load_materials(args.corpus, args.count)
    t = time.perf_counter()
    _, objects = build(args.child, materials, args.resolution)
    built = time.perf_counter() - t
    nodes = [sum(len(n.node_tree.nodes) for n in ob.active_material.node_tree.nodes
                 if n.bl_idname == "ShaderNodeGroup" and n.node_tree) + len(ob.active_material.node_tree.nodes)
             for ob in objects]
    first = again = 0.0
    per, cpu = [], []
    if not args.per_material:
        first = render_seconds(cpu)
        again = render_seconds(cpu)
    else:  # its own process: no shader of the first frame is cached (GPU passes are shared by source)
        for ob in objects:
            ob.hide_render = True
        base = min(render_seconds() for _ in range(2))
        for ob in objects:
            ob.hide_render = False
            per.append(render_seconds() - base)
    print("RESULT " + json.dumps({"variant": args.child, "materials": len(materials), "build": built,
                                  "first": first, "again": again, "cpu": cpu, "per_material": per,
                                  "nodes_median": statistics.median(nodes) if nodes else 0,
                                  "bpy": bpy.app.version_string}))


def run_child(variant: str, args, per_material: bool = False) -> dict:
    cmd = [sys.executable, __file__, "--child", variant, "--count", str(args.count), "--resolution",
           str(args.resolution), "--corpus", str(args.corpus)] + (["--per-material"] if per_material else [])
    env = {**os.environ, "PYTHONPATH": str(REPO), "MESA_SHADER_CACHE_DISABLE": "true"}
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO, env=env, timeout=args.timeout)
    line = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")]
    if not line:
        raise SystemExit(f"EEVEE {variant} failed:\n{proc.stderr[-3000:]}")
    return json.loads(line[-1][7:])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--corpus", type=Path, default=default_corpus())
    ap.add_argument("--count", type=int, default=50)
    ap.add_argument("--resolution", type=int, default=64)
    ap.add_argument("--per-material", action="store_true", help="also one render per added material")
    ap.add_argument("--variants", nargs="+", choices=VARIANTS, default=list(VARIANTS))
    ap.add_argument("--timeout", type=int, default=1800)
    ap.add_argument("--child", choices=VARIANTS, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        child(args)
        return 0
    results = {v: run_child(v, args) for v in args.variants}
    if args.per_material:
        for v in args.variants:
            results[v]["per_material"] = run_child(v, args, per_material=True)["per_material"]
    any_r = next(iter(results.values()))
    print(f"bpy {any_r['bpy']}; {any_r['materials']} materials on as many objects; EEVEE {args.resolution}px, "
          "1 sample; each variant in a fresh process, Mesa shader cache off")
    for v, r in results.items():
        compile_s = max(r["first"] - r["again"], 0.0)
        line = (f"  {v:10s} first frame {r['first']:7.2f} s, re-render {r['again']:.2f} s, compile "
                f"{compile_s:6.2f} s ({1e3 * compile_s / max(r['materials'], 1):.0f} ms/material); "
                f"nodes/material median {r['nodes_median']:.0f}; build {r['build']:.2f} s; CPU first "
                f"{r['cpu'][0]:.2f} s, re-render {r['cpu'][1]:.2f} s")
        if r["per_material"]:
            per = r["per_material"]
            line += f"; one at a time: median {1e3 * statistics.median(per):.0f} ms, max {1e3 * max(per):.0f} ms"
        print(line)
    if "source" in results and "principled" in results:
        ratio = results["source"]["first"] / results["principled"]["first"]
        cpu = results["source"]["cpu"][0] / results["principled"]["cpu"][0]
        print(f"first frame source / principled: {ratio:.2f}x wall, {cpu:.2f}x CPU, target <= 1.0x: "
              f"{'MET' if max(ratio, cpu) <= 1.0 else 'MISSED'}")
    if "source" in results and "uber" in results:
        s = results["source"]["first"] - results["source"]["again"]
        u = results["uber"]["first"] - results["uber"]["again"]
        print(f"compile specialised / uber: {s / u if u > 0 else float('nan'):.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
