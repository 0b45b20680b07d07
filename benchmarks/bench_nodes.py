"""Node compiler benchmark: ratios measured side by side in one run (issue 5).

    .venv-5.0/bin/python benchmarks/bench_nodes.py [--resolution 96] [--samples 16] [--no-eevee]

1. Cycles time per sample, Source Phong (Source-exact) vs a Principled BSDF material with the same
   textures on the same scene (target <= 0.5x).
2. EEVEE shader compile time (first render minus a re-render), Source Phong vs Principled
   (target <= 1.0x) and specialised vs uber group.
3. Node count of the specialised vs the uber group.
4. Material build time per corpus material (median; textures decoded and cached first; target <= 5 ms).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "tests"))

CORPUS = REPO.parent / "shared" / "corpus" / "vmt"


def _scene(material_factory):
    import bpy

    from source_phong_addon.harness.scenes import build_scene

    bpy.ops.wm.read_factory_settings(use_empty=True)
    canon = build_scene("sphere", bpy.context.scene)
    mat = material_factory(canon)
    canon.obj.data.materials.append(mat)
    return canon, mat


def _principled(tex):
    def make(canon):
        import bpy

        from source_phong_addon.blender.images import texture_image

        mat = bpy.data.materials.new("principled")
        mat.use_nodes = True
        nt = mat.node_tree
        bsdf = nt.nodes["Principled BSDF"]
        img = nt.nodes.new("ShaderNodeTexImage")
        img.image = texture_image(tex["base"])
        nt.links.new(img.outputs["Color"], bsdf.inputs["Base Color"])
        nimg = nt.nodes.new("ShaderNodeTexImage")
        nimg.image = texture_image(tex["bump"])
        nmap = nt.nodes.new("ShaderNodeNormalMap")
        nt.links.new(nimg.outputs["Color"], nmap.inputs["Color"])
        nt.links.new(nmap.outputs["Normal"], bsdf.inputs["Normal"])
        bsdf.inputs["Roughness"].default_value = 0.3
        return mat
    return make


def _source(m, tex, uber=False, exact=True):
    def make(canon):
        from source_phong_addon.blender.nodes import build_material, sampling

        sampling.EXACT = exact
        try:
            return build_material(m, tex, lights=canon.lights, ambient=canon.ambient, uber=uber)
        finally:
            sampling.EXACT = True
    return make


def _time_render(engine, resolution, samples):
    import bpy

    from source_phong_addon.harness.render import configure

    scene = bpy.context.scene
    configure(scene, engine, samples, resolution)
    if engine == "cycles":
        scene.cycles.max_bounces = 4  # the Principled material needs real light transport
    t = time.perf_counter()
    bpy.ops.render.render()
    return time.perf_counter() - t


def cycles_per_sample(factory, resolution, low=4, high=36, repeats=3):
    """Seconds per sample: (t(high) - t(low)) / (high - low), so scene sync and output cancel."""
    _scene(factory)
    _time_render("cycles", resolution, 1)  # warm-up (scene sync, kernels)
    t_low = min(_time_render("cycles", resolution, low) for _ in range(repeats))
    t_high = min(_time_render("cycles", resolution, high) for _ in range(repeats))
    return max(t_high - t_low, 1e-9) / (high - low)


def cycles_ratio(m, tex, resolution, samples):
    factories = {"principled": _principled(tex), "source": _source(m, tex),
                 "source, engine filtering": _source(m, tex, exact=False)}
    return {label: cycles_per_sample(f, resolution, high=max(samples, 8)) for label, f in factories.items()}


EEVEE_ONE = """
import sys, time
sys.path.insert(0, {repo!r}); sys.path.insert(0, {tests!r})
import bench_nodes as b
from harness.test_render import textured_material
m, tex = textured_material()
f = {{"principled": b._principled(tex), "source": b._source(m, tex), "uber": b._source(m, tex, uber=True)}}[{label!r}]
b._scene(f)
first = b._time_render("eevee", {res}, 1)
again = min(b._time_render("eevee", {res}, 1) for _ in range(2))
print("EEVEE", first, again)
"""


def eevee_compile(resolution, timeout=300):
    """Shader compile time per material, each in a fresh process (no shader cache carried over):
    the first render minus the best of two re-renders."""
    import subprocess

    out = {}
    for label in ("principled", "source", "uber"):
        code = EEVEE_ONE.format(repo=str(REPO / "benchmarks"), tests=str(REPO / "tests"), label=label,
                                res=resolution)
        proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout,
                              cwd=REPO, env={**__import__("os").environ, "PYTHONPATH": str(REPO)})
        line = [ln for ln in proc.stdout.splitlines() if ln.startswith("EEVEE ")]
        if not line:
            raise RuntimeError(f"EEVEE {label}: {proc.stderr[-1500:]}")
        first, again = (float(v) for v in line[0].split()[1:])
        out[label] = (max(first - again, 0.0), first, again)
    return out


def build_times(limit=60):
    import bpy

    from source_phong_addon.blender.nodes import build_material
    from source_phong_addon.harness.materials import load

    loaded = []
    for vmt in sorted(CORPUS.rglob("*.vmt"))[: limit * 3]:
        try:
            m, tex, _ = load(vmt)
        except Exception:  # noqa: BLE001 - the corpus has deliberately broken files
            continue
        if m.phong:
            loaded.append((m, tex))
        if len(loaded) >= limit:
            break
    bpy.ops.wm.read_factory_settings(use_empty=True)
    for m, tex in loaded:  # textures -> images once (cached), groups once
        build_material(m, tex, light_kinds=("point", "sun"))
    times = []
    for m, tex in loaded:
        t = time.perf_counter()
        build_material(m, tex, light_kinds=("point", "sun"))
        times.append(time.perf_counter() - t)
    return len(loaded), times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resolution", type=int, default=96)
    parser.add_argument("--samples", type=int, default=16)
    parser.add_argument("--no-eevee", action="store_true")
    args = parser.parse_args()
    import bpy
    from harness.test_render import textured_material

    from source_phong_addon.blender.nodes import build_group, specialise

    m, tex = textured_material()
    print(f"bpy {bpy.app.version_string}; scene sphere {args.resolution}px, 3 lights")
    cyc = cycles_ratio(m, tex, args.resolution, args.samples)
    p = cyc["principled"]
    print(f"Cycles time/sample ({args.resolution}px): principled {p * 1e3:.3f} ms; source {cyc['source'] * 1e3:.3f} ms,"
          f" ratio {cyc['source'] / p:.3f} (target <= 0.5); with the engines' own Linear filtering"
          f" {cyc['source, engine filtering'] * 1e3:.3f} ms, ratio {cyc['source, engine filtering'] / p:.3f}")
    kinds = ("point", "sun", "spot")
    bpy.ops.wm.read_factory_settings(use_empty=True)
    special = build_group(specialise(m, kinds), bpy)
    uber = build_group(specialise(m, kinds, uber=True), bpy)
    print(f"nodes: specialised {len(special.nodes)}, uber {len(uber.nodes)}"
          f" (ratio {len(special.nodes) / len(uber.nodes):.2f})")
    if not args.no_eevee:
        ee = eevee_compile(32)
        src, pri, ub = ee["source"][0], ee["principled"][0], ee["uber"][0]
        print(f"EEVEE compile (own process each; first render - re-render, 32px): source {src:.2f} s,"
              f" principled {pri:.2f} s, ratio {src / max(pri, 1e-9):.2f} (target <= 1.0); uber {ub:.2f} s"
              f" (specialised/uber {src / max(ub, 1e-9):.2f}); first renders"
              f" {', '.join(f'{k} {v[1]:.2f} s' for k, v in ee.items())}")
    n, times = build_times()
    if times:
        print(f"material build (textures cached), {n} corpus Phong materials: median"
              f" {statistics.median(times) * 1e3:.2f} ms, max {max(times) * 1e3:.2f} ms (target <= 5 ms)")


if __name__ == "__main__":
    main()
