"""Converged frame, Cycles: Source-exact against the Principled material the anchors build
(SourceIO's roughness formula), side by side in one run.

    .venv-5.0/bin/python benchmarks/bench_render.py [--vmt FILE] [--resolution 64]
        [--reference-samples 4096] [--lights 3] [--slope-lights 0 1 2 4] [--repeats 3]

1. Time to a finished frame. The scene: the canonical sphere (harness/scenes.py) on a floor, before
   a backdrop that fills the rest of the frame, all three with one corpus Phong material (base, bump
   and exponent textures). Source-exact is exact at 1 sample (the group evaluates the engine's
   lighting analytically, spec §2; the pixel-centre filter of harness/render.configure makes the
   1-sample frame the frame): its time is that of a 1-sample render. The Principled anchor
   (blender_lit.build_anchor, SourceIO's sqrt(2 / (k + 2)) with the base texture) is path traced:
   the sample count N (doubling from 1) at which its frame is within 1/255 p99 (8-bit sRGB levels,
   harness/compare.metrics) of its own ``--reference-samples`` image, rendered with another seed so
   its noise is independent, and the time of that N-sample frame. The reference's own noise is in
   that difference too (it is 1/sqrt(R/N) of the N-sample noise), so a smaller reference makes N
   come out larger, never smaller: a reference below 4096 (the issue's count) is a cheaper,
   conservative reading. Printed: the ratio of the two times (target <= 0.05x).
2. Cycles time per sample above the Emission floor (a constant Emission, what every camera ray
   costs before shading) for 0, 1, 2 and 4 lights, Source-exact and Principled: the slope
   (t(144) - t(16)) / 128 of process CPU time (bench_nodes.cycles_per_sample's method), median of
   the repeats, materials interleaved. Target at 1 light: Source-exact <= 0.5x Principled.

Every render uses the same settings: harness/render.configure (CPU, adaptive sampling and
denoising off, pixel-centre filter) with Blender's default light transport (bench_nodes.CYCLES_DEFAULTS).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))
from bench_import import default_corpus  # noqa: E402
from bench_nodes import CYCLES_DEFAULTS, _emission, _time_render  # noqa: E402

# A 4th light for the 4-light reading (the canonical scene has three): a second warm point.
EXTRA_POINT = ((0.9, 1.0, 0.9), 300.0, (-2.5, -2.5, 1.5))


def pick_material(corpus: Path, vmt: Path | None):
    """(path, material, textures): ``vmt``, else the first corpus Phong material whose base, bump
    and exponent textures all load."""
    from source_phong_addon.core.ingest import load

    candidates = [vmt] if vmt else sorted(corpus.rglob("*.vmt"))
    for path in candidates:
        try:
            m, tex, _ = load(path)
        except Exception:
            continue
        if vmt or (m.phong and {"base", "bump", "exponent"} <= set(tex)):
            return path, m, tex
    raise SystemExit(f"no Phong material with base, bump and exponent textures under {corpus}")


def build_stage(n_lights: int):
    """The canonical sphere scene with ``n_lights`` lights (0..4), a floor and a backdrop."""
    import bpy

    from source_phong_addon.harness.scenes import _plane, build_scene

    bpy.ops.wm.read_factory_settings(use_empty=True)
    canon = build_scene("sphere", bpy.context.scene, n_lights=min(n_lights, 3))
    if n_lights > 3:
        colour, energy, loc = EXTRA_POINT
        data = bpy.data.lights.new("extra_point", "POINT")
        data.color, data.energy, data.shadow_soft_size = colour, energy, 0.0
        ob = bpy.data.objects.new("extra_point", data)
        ob.location = loc
        canon.scene.collection.objects.link(ob)
        canon.lights.append(ob)
    floor = _plane(canon.scene)
    floor.scale = (4.0, 4.0, 1.0)
    floor.location = (0.0, 0.0, -1.0)
    backdrop = _plane(canon.scene)  # 8 x 8 upright at y = 3: the camera's 40 degree view ends on it
    backdrop.scale = (4.0, 4.0, 1.0)
    backdrop.rotation_euler = (np.pi / 2, 0.0, 0.0)
    backdrop.location = (0.0, 3.0, 2.0)
    bpy.context.view_layer.update()
    return canon, (canon.obj, floor, backdrop)


def assign(objects, mat) -> None:
    for ob in objects:
        if ob.data.materials:
            ob.data.materials[0] = mat
        else:
            ob.data.materials.append(mat)


def source_material(m, tex, canon):
    from source_phong_addon.blender.nodes import build_material

    return build_material(m, tex, lights=canon.lights, ambient=canon.ambient, engine="cycles")


def principled_material(m, tex):
    """The anchor's Principled BSDF (SourceIO's roughness), lit by Blender, with the base texture
    on Base Color as SourceIO wires it."""
    from source_phong_addon.blender.images import texture_image
    from source_phong_addon.blender.nodes.blender_lit import build_anchor

    mat = build_anchor(m, tex, "sourceio", specular_only=False, name="principled (sourceio)")
    if "base" in tex:
        nt = mat.node_tree
        img = nt.nodes.new("ShaderNodeTexImage")
        img.image = texture_image(tex["base"])
        nt.links.new(img.outputs["Color"], nt.nodes["sp_principled"].inputs["Base Color"])
    return mat


def render_image(resolution: int, samples: int, seed: int) -> tuple[np.ndarray, float, float]:
    """One Cycles render with the benchmark's settings: (linear RGBA row 0 on top, wall s, CPU s)."""
    import bpy

    from source_phong_addon.core.scene import read_exr
    from source_phong_addon.harness.render import configure

    scene = bpy.context.scene
    configure(scene, "cycles", samples, resolution)
    props = scene.cycles.bl_rna.properties
    for name in CYCLES_DEFAULTS:
        if name in props:
            setattr(scene.cycles, name, props[name].default)
    scene.cycles.seed = seed
    with tempfile.TemporaryDirectory() as tmp:
        scene.render.filepath = f"{tmp}/frame.exr"
        t, c = time.perf_counter(), time.process_time()
        bpy.ops.render.render(write_still=True)
        wall, cpu = time.perf_counter() - t, time.process_time() - c
        ch = read_exr(f"{tmp}/frame.exr")
    image = np.stack([ch[f"ViewLayer.Combined.{c}"] for c in "RGBA"], axis=-1).astype(np.float32)
    return image, wall, cpu


def p99_levels(a: np.ndarray, b: np.ndarray) -> float:
    from source_phong_addon.harness.compare import metrics

    mask = (a[..., 3] > 0.5) & (b[..., 3] > 0.5)
    return max(metrics(a, b, mask).p99)


def converged_frame(m, tex, args) -> None:
    canon, objects = build_stage(args.lights)
    res = args.resolution
    src = source_material(m, tex, canon)
    assign(objects, src)
    render_image(res, 1, 0)  # shader compile and kernel load, for both materials alike
    one, src_wall, src_cpu = render_image(res, 1, 0)
    many, _, _ = render_image(res, 16, 1)
    print(f"Source-exact: 1-sample frame {src_wall:.3f} s wall ({src_cpu:.3f} s CPU); "
          f"vs its own 16-sample frame (other seed) p99 {p99_levels(one, many):.3f}/255")
    pri = principled_material(m, tex)
    assign(objects, pri)
    render_image(res, 1, 0)
    t = time.perf_counter()
    reference, ref_wall, _ = render_image(res, args.reference_samples, 1)
    print(f"Principled (SourceIO anchor): reference {args.reference_samples} samples (seed 1) "
          f"{ref_wall:.1f} s")
    found = None
    n = 1
    while n < args.reference_samples:
        image, wall, cpu = render_image(res, n, 0)
        p99 = p99_levels(image, reference)
        print(f"  {n:5d} samples: p99 {p99:7.3f}/255, {wall:.3f} s wall ({cpu:.3f} s CPU)")
        if p99 <= 1.0:
            found = (n, wall, cpu)
            break
        n *= 2
    print(f"  (search {time.perf_counter() - t:.0f} s)")
    if found is None:
        print(f"Principled did not reach 1/255 p99 below {args.reference_samples} samples: the ratio is at "
              f"most {src_wall / ref_wall:.4f}x (Source 1 sample / Principled at the reference count)")
        return
    n, wall, cpu = found
    ratio = src_wall / wall
    print(f"converged frame: Source-exact 1 sample {src_wall:.3f} s vs Principled {n} samples {wall:.3f} s: "
          f"{ratio:.4f}x wall ({src_cpu / cpu:.4f}x CPU), target <= 0.05x: {'MET' if ratio <= 0.05 else 'MISSED'}")


def per_sample(m, tex, args) -> None:
    low, high = 16, 144
    print(f"time per sample above the Emission floor (CPU, slope {low} -> {high}, median of {args.repeats}):")
    for n_lights in args.slope_lights:
        canon, objects = build_stage(n_lights)
        mats = {"emission": _emission(canon), "source": source_material(m, tex, canon),
                "principled": principled_material(m, tex)}
        slopes: dict[str, list[float]] = {k: [] for k in mats}
        for _ in range(args.repeats):
            for label, mat in mats.items():  # interleaved: the machine's load drifts
                assign(objects, mat)
                _time_render("cycles", args.resolution, 1)
                _, c0 = _time_render("cycles", args.resolution, low)
                _, c1 = _time_render("cycles", args.resolution, high)
                slopes[label].append((c1 - c0) / (high - low))
        med = {k: statistics.median(v) for k, v in slopes.items()}
        s, p = med["source"] - med["emission"], med["principled"] - med["emission"]
        ratio = s / p if p > 0 else float("nan")
        verdict = f", target <= 0.5: {'MET' if ratio <= 0.5 else 'MISSED'}" if n_lights == 1 else ""
        print(f"  {n_lights} light(s): emission {med['emission'] * 1e3:.3f} ms; above it source "
              f"{s * 1e3:.3f} ms, principled {p * 1e3:.3f} ms: ratio {ratio:.3f}{verdict}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--corpus", type=Path, default=default_corpus())
    ap.add_argument("--vmt", type=Path, default=None, help="the material (default: the corpus's first with "
                    "base, bump and exponent textures)")
    ap.add_argument("--resolution", type=int, default=64)
    ap.add_argument("--reference-samples", type=int, default=4096,
                    help="the Principled reference's samples (the issue's 4096; fewer is cheaper and conservative)")
    ap.add_argument("--lights", type=int, default=3, choices=range(5), help="lights for the converged frame")
    ap.add_argument("--slope-lights", type=int, nargs="*", default=[0, 1, 2, 4])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--skip-converged", action="store_true")
    args = ap.parse_args()
    import bpy

    path, m, tex = pick_material(args.corpus, args.vmt)
    print(f"bpy {bpy.app.version_string}; {path.name} (exponent {m.exponent.source}); {args.resolution}px; "
          f"sphere + floor + backdrop; {args.lights} light(s) for the converged frame")
    if not args.skip_converged:
        converged_frame(m, tex, args)
    if args.slope_lights:
        per_sample(m, tex, args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
