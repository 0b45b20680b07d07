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


def _source(m, tex, uber=False):
    def make(canon):
        from source_phong_addon.blender.nodes import build_material

        return build_material(m, tex, lights=canon.lights, ambient=canon.ambient, uber=uber)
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


def cycles_ratio(m, tex, resolution, samples):
    out = {}
    for label, factory in (("principled", _principled(tex)), ("source", _source(m, tex))):
        _scene(factory)
        _time_render("cycles", resolution, 1)  # warm-up (scene sync, kernels)
        out[label] = min(_time_render("cycles", resolution, samples) for _ in range(2)) / samples
    return out


def eevee_compile(m, tex, resolution):
    out = {}
    for label, factory in (("principled", _principled(tex)), ("source", _source(m, tex)),
                           ("uber", _source(m, tex, uber=True))):
        _scene(factory)
        first = _time_render("eevee", resolution, 1)
        again = _time_render("eevee", resolution, 1)
        out[label] = max(first - again, 0.0)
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
    print(f"Cycles time/sample: source {cyc['source'] * 1e3:.2f} ms, principled {cyc['principled'] * 1e3:.2f} ms,"
          f" ratio {cyc['source'] / cyc['principled']:.3f} (target <= 0.5)")
    kinds = ("point", "sun", "spot")
    bpy.ops.wm.read_factory_settings(use_empty=True)
    special = build_group(specialise(m, kinds), bpy)
    uber = build_group(specialise(m, kinds, uber=True), bpy)
    print(f"nodes: specialised {len(special.nodes)}, uber {len(uber.nodes)}"
          f" (ratio {len(special.nodes) / len(uber.nodes):.2f})")
    if not args.no_eevee:
        ee = eevee_compile(m, tex, 32)
        print(f"EEVEE compile: source {ee['source']:.2f} s, principled {ee['principled']:.2f} s,"
              f" ratio {ee['source'] / max(ee['principled'], 1e-9):.2f} (target <= 1.0);"
              f" uber {ee['uber']:.2f} s (specialised/uber {ee['source'] / max(ee['uber'], 1e-9):.2f})")
    n, times = build_times()
    if times:
        print(f"material build (textures cached), {n} corpus Phong materials: median"
              f" {statistics.median(times) * 1e3:.2f} ms, max {max(times) * 1e3:.2f} ms (target <= 5 ms)")


if __name__ == "__main__":
    main()
