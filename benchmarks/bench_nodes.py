"""Node compiler benchmark: ratios measured side by side in one run.

    .venv-5.0/bin/python benchmarks/bench_nodes.py [--resolution 96] [--repeats 5] [--no-eevee]

1. Cycles time per sample, Source Phong (Source-exact, built for Cycles) vs a Principled BSDF
   material with the same textures on the same scene and Cycles settings (target <= 0.5x); also the
   exact 4-tap build (what EEVEE needs) and a constant Emission (the floor of any material).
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


def _source(m, tex, uber=False, exact=True, engine=None):
    def make(canon):
        from source_phong_addon.blender.nodes import build_material, sampling

        sampling.EXACT = exact
        try:
            return build_material(m, tex, lights=canon.lights, ambient=canon.ambient, uber=uber, engine=engine)
        finally:
            sampling.EXACT = True
    return make


def _emission(canon):
    """The floor: a constant Emission (what every camera ray costs before any shading)."""
    import bpy

    mat = bpy.data.materials.new("emission floor")
    mat.use_nodes = True
    nt = mat.node_tree
    nt.nodes.clear()
    nt.links.new(nt.nodes.new("ShaderNodeEmission").outputs[0], nt.nodes.new("ShaderNodeOutputMaterial").inputs[0])
    mat.cycles.emission_sampling = "NONE"
    return mat


# Cycles settings for the per-sample comparison, the same for every material: the render
# harness's comparison settings (CPU, adaptive sampling and denoising off, fixed seed, pixel-centre
# filter), with the light transport a user renders a Principled material with: Blender's defaults
# for the bounce limits, light tree and caustics (configure() sets max_bounces = 0 for our
# emission-only material, which would not be the same scene for the Principled one).
CYCLES_DEFAULTS = ("max_bounces", "diffuse_bounces", "glossy_bounces", "transmission_bounces",
                   "transparent_max_bounces", "use_light_tree", "caustics_reflective", "caustics_refractive")


def _time_render(engine, resolution, samples):
    """(wall, process CPU) seconds of one render. CPU time (all render threads) is what the
    comparison uses: this machine is shared, and wall time swings with other jobs."""
    import bpy

    from source_phong_addon.harness.render import configure

    scene = bpy.context.scene
    configure(scene, engine, samples, resolution)
    if engine == "cycles":
        props = scene.cycles.bl_rna.properties
        for name in CYCLES_DEFAULTS:
            if name in props:
                setattr(scene.cycles, name, props[name].default)
    t, c = time.perf_counter(), time.process_time()
    bpy.ops.render.render()
    return time.perf_counter() - t, time.process_time() - c


def cycles_settings() -> str:
    import bpy

    c = bpy.context.scene.cycles
    return (f"CPU {bpy.context.scene.render.threads} threads, adaptive sampling {c.use_adaptive_sampling},"
            f" denoise {c.use_denoising}, max bounces {c.max_bounces} (diffuse {c.diffuse_bounces}, glossy"
            f" {c.glossy_bounces}, transparent {c.transparent_max_bounces}), light tree"
            f" {getattr(c, 'use_light_tree', '-')}, filter width {c.filter_width}")


def cycles_per_sample(factories, resolution, low=16, high=144, repeats=5):
    """Seconds per sample of each material on one canonical scene (the same object, camera, lights
    and world; only the object's material is swapped): the slope (t(high) - t(low)) / (high - low),
    so scene sync, shader compile, kernel load and output cancel. Materials are interleaved in
    every repeat (the machine's load drifts); the median of the repeats, CPU and wall time."""
    canon, _ = _scene(_emission)
    mats = {label: f(canon) for label, f in factories.items()}
    slopes: dict[str, list[tuple[float, float]]] = {label: [] for label in mats}
    for _ in range(repeats):
        for label, mat in mats.items():
            canon.obj.data.materials[0] = mat
            _time_render("cycles", resolution, 1)  # shader compile for this material
            w0, c0 = _time_render("cycles", resolution, low)
            w1, c1 = _time_render("cycles", resolution, high)
            slopes[label].append(((w1 - w0) / (high - low), (c1 - c0) / (high - low)))
    settings = cycles_settings()
    return {label: (statistics.median(w for w, _ in v), statistics.median(c for _, c in v))
            for label, v in slopes.items()}, settings


def cycles_ratio(m, tex, resolution, repeats=5):
    factories = {"principled": _principled(tex), "source": _source(m, tex, engine="cycles"),
                 "source, 4-tap": _source(m, tex), "emission": _emission}
    return cycles_per_sample(factories, resolution, repeats=repeats)


EEVEE_ONE = """
import sys, time
sys.path.insert(0, {repo!r}); sys.path.insert(0, {tests!r})
import bench_nodes as b
from harness.test_render import textured_material
m, tex = textured_material()
f = {{"principled": b._principled(tex), "source": b._source(m, tex), "uber": b._source(m, tex, uber=True)}}[{label!r}]
b._scene(f)
first = b._time_render("eevee", {res}, 1)[0]
again = min(b._time_render("eevee", {res}, 1)[0] for _ in range(2))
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
    from source_phong_addon.core.errors import SourcePhongError
    from source_phong_addon.core.ingest import load

    loaded = []
    for vmt in sorted(CORPUS.rglob("*.vmt"))[: limit * 3]:
        try:
            m, tex, _ = load(vmt)
        except (SourcePhongError, OSError):  # the corpus has deliberately broken files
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
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--no-eevee", action="store_true")
    args = parser.parse_args()
    import bpy
    from harness.test_render import textured_material

    from source_phong_addon.blender.nodes import build_group, specialise

    m, tex = textured_material()
    print(f"bpy {bpy.app.version_string}; scene sphere {args.resolution}px, 3 lights")
    cyc, settings = cycles_ratio(m, tex, args.resolution, args.repeats)
    p = cyc["principled"]
    print(f"Cycles ({settings}); time per sample, slope 16 -> 144 samples, median of {args.repeats}:")
    for label, (wall, cpu) in cyc.items():
        print(f"  {label:14s} CPU {cpu * 1e3:6.3f} ms (ratio {cpu / p[1]:.3f}), wall {wall * 1e3:6.3f} ms"
              f" (ratio {wall / p[0]:.3f})")
    print(f"Cycles source / principled: {cyc['source'][1] / p[1]:.3f} CPU, {cyc['source'][0] / p[0]:.3f} wall"
          " (target <= 0.5); a constant Emission alone is"
          f" {cyc['emission'][1] / p[1]:.3f}")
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
