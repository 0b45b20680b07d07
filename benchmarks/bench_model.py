"""The analytic engine model: pixel evaluations per second per light on one core (target >= 5 M/s).

    .venv-5.0/bin/python benchmarks/bench_model.py [--pixels N] [--repeat N] [--gbuffer random|sphere|both]
                                                   [--baseline COMMIT | --no-baseline]

Evaluates ``core.model.evaluate`` (float64, vectorised, no per-pixel Python) for three materials
(constant exponent and no textures; base + bump + per-texel exponent through the tangent frame;
that plus rim, light warp, phong warp and an envmap cube) with 1 and 4 lights, on two G-buffers:

* random: N pixels with random positions, normals, tangents and UVs. Every texture lookup lands
  somewhere else, so the texel gathers miss the caches: the worst case.
* sphere: ``core.scene.analytic_sphere`` at a size with about N covered pixels (the rest is
  background, left out by the coverage), seen from its camera, textures on its UVs: what the
  render harness evaluates (coherent lookups, a coverage mask, the shading normal given).

One core: the BLAS/OpenMP pools are set to one thread before numpy is imported and the process is
pinned to one CPU (``os.sched_setaffinity``, as ``taskset -c``). Rates count the evaluated
(covered) pixels. Prints, side by side from this run: pixels x lights per second with 1 and 4
lights, the marginal rate of one more light ((t4 - t1)/3 per light) and the verdict per row: the
4-light rate against the 5 M/s target (the 1-light rate against it is shown beside it).

Side by side in the same run, the model of an earlier commit (``--baseline``, by default the last
commit before core/model.py was split by engine step, loaded from ``git show COMMIT:...`` into a
temporary module): its 4-light rate and the ratio new / baseline time, old and new runs
interleaved so that load on the machine affects both alike. On a shared machine the numbers are
noisy; compare the ratio, and rerun.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"  # one core: before numpy is imported
if hasattr(os, "sched_setaffinity"):  # and one CPU (Linux), so nothing runs beside the thread
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})

import argparse  # noqa: E402
import importlib.util  # noqa: E402
import math  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import replace  # noqa: E402
from pathlib import Path  # noqa: E402
from types import MappingProxyType  # noqa: E402

import numpy as np  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from source_phong_addon.core.lights import Light  # noqa: E402
from source_phong_addon.core.model import GBuffer, evaluate  # noqa: E402
from source_phong_addon.core.params import (  # noqa: E402
    ROLE_COLOUR_SPACE,
    EnvMap,
    Exponent,
    Rim,
    SourceMaterial,
    TextureSlot,
)
from source_phong_addon.core.scene import analytic_sphere  # noqa: E402
from source_phong_addon.core.texture import Texture  # noqa: E402

TARGET = 5e6
UNSPLIT = "1e38e7b"  # the last commit with the unsplit core/model.py
MODEL_PATH = "source_phong_addon/core/model.py"


def baseline_evaluate(commit: str):
    """``evaluate`` of core/model.py as of ``commit``, as a temporary module of the package (its
    relative imports resolve to today's modules beside it)."""
    source = subprocess.run(["git", "-C", str(REPO), "show", f"{commit}:{MODEL_PATH}"], check=True,
                            capture_output=True, text=True).stdout
    name = "source_phong_addon.core._bench_baseline_model"
    spec = importlib.util.spec_from_loader(name, loader=None)
    module = importlib.util.module_from_spec(spec)
    module.__package__ = "source_phong_addon.core"
    sys.modules[name] = module  # dataclasses look their module up here
    exec(compile(source, f"{commit}:{MODEL_PATH}", "exec"), module.__dict__)
    return module.evaluate
SPHERE_COVERAGE = math.pi * (1.0 / math.sqrt(15.0) / math.tan(math.radians(20.0))) ** 2 / 4.0  # of the square


def materials(rng: np.random.Generator):
    def slots(*roles):
        return MappingProxyType({r: TextureSlot(r, f"bench/{r}", ROLE_COLOUR_SPACE[r]) for r in roles})

    def tex(role, h, w):
        pixels = rng.uniform(0, 1, (1, h, w, 4)).astype(np.float32)
        return Texture(f"bench/{role}", role, ROLE_COLOUR_SPACE[role], pixels)

    plain = SourceMaterial(path="bench.vmt", shader="vertexlitgeneric", profile="sdk2013-mp", phong=True,
                           exponent=Exponent("constant", 20.0), fresnel_ranges=(0.2, 0.6, 1.0))
    textured = replace(plain, exponent=Exponent("texture", 150.0), tint=None,
                       textures=slots("base", "bump", "exponent"))
    full = replace(textured, rim=Rim(True, 4.0, 2.0, 0.5), envmap=EnvMap(fresnel=0.5),
                   textures=slots("base", "bump", "exponent", "lightwarp", "phongwarp"))
    textures = {"base": tex("base", 256, 256), "bump": tex("bump", 256, 256), "exponent": tex("exponent", 256, 256),
                "lightwarp": tex("lightwarp", 1, 256), "phongwarp": tex("phongwarp", 32, 256)}
    cube = [rng.uniform(0, 1, (64, 64, 3)) for _ in range(6)]
    return [("constant exponent, no textures", plain, {}, None),
            ("base + bump + exponent texture", textured, textures, None),
            ("+ rim, light/phong warp, envmap", full, textures, cube)]


def random_gbuffer(rng: np.random.Generator, n: int) -> tuple[GBuffer, tuple[float, float, float], int]:
    g = GBuffer(position=rng.uniform(-1, 1, (n, 3)), uv=rng.uniform(0, 1, (n, 2)),
                vertex_normal=rng.normal(size=(n, 3)), tangent=rng.normal(size=(n, 3)), binormal_sign=np.ones(n))
    return g, (0.0, -5.0, 1.0), n


def sphere_gbuffer(n: int) -> tuple[GBuffer, tuple[float, float, float], int]:
    side = round(math.sqrt(n / SPHERE_COVERAGE))  # the default camera: the sphere covers ~39% of the image
    g, camera = analytic_sphere(side, side)
    return g, camera.position, int((g.coverage > 0.5).sum())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pixels", type=int, default=1 << 19, help="evaluated pixels per G-buffer")
    ap.add_argument("--repeat", type=int, default=5, help="best of this many runs")
    ap.add_argument("--gbuffer", choices=("random", "sphere", "both"), default="both")
    ap.add_argument("--baseline", default=UNSPLIT, help="commit whose core/model.py is timed beside (default: "
                    "the unsplit model)")
    ap.add_argument("--no-baseline", action="store_true", help="time only today's model")
    args = ap.parse_args()
    old = None if args.no_baseline else baseline_evaluate(args.baseline)
    rng = np.random.default_rng(0)
    lights = [Light("point", (3.0, 3.0, 3.0), position=(3.0, -2.0, 2.0)),
              Light("spot", (2.0, 2.0, 2.0), position=(-2.0, -3.0, 3.0), direction=(0.5, 0.6, -0.6),
                    inner_angle=0.4, outer_angle=1.0),
              Light("directional", (0.5, 0.5, 0.6), direction=(0.0, 0.3, -1.0)),
              Light("point", (1.0, 0.5, 0.2), position=(0.0, 4.0, -1.0), attenuation=(1.0, 0.1, 0.05))]
    cube = rng.uniform(0, 0.3, (6, 3))
    gbuffers = []
    if args.gbuffer in ("random", "both"):
        gbuffers.append(("random",) + random_gbuffer(rng, args.pixels))
    if args.gbuffer in ("sphere", "both"):
        gbuffers.append(("sphere",) + sphere_gbuffer(args.pixels))
    mats = materials(rng)
    cpus = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else "?"
    print(f"core.model.evaluate, float64, one thread on CPU {cpus}, best of {args.repeat}; "
          f"M = million pixel-light evaluations per second")
    if old is not None:
        print(f"baseline: core/model.py of {args.baseline}, timed interleaved with today's; "
              "ratio = today's time / baseline time, 4 lights (noisy on a shared machine)")
    print(f"{'G-buffer':8s} {'material':34s} {'1 light':>10s} {'4 lights':>10s} {'marginal':>10s}   "
          f"verdict: 4 lights vs {TARGET / 1e6:.0f} M/s (1 light)" + ("   baseline 4 l.  ratio" if old else ""))
    ratios = []
    worst = {}
    for gname, g, eye, n in gbuffers:
        for name, mat, textures, env in mats:
            times, old_times = {}, {}
            for count in (1, 4):
                best = old_best = float("inf")
                for _ in range(args.repeat):
                    t = time.perf_counter()
                    evaluate(mat, textures, g, eye, lights[:count], cube, envmap=env)
                    best = min(best, time.perf_counter() - t)
                    if old is not None:
                        t = time.perf_counter()
                        old(mat, textures, g, eye, lights[:count], cube, envmap=env)
                        old_best = min(old_best, time.perf_counter() - t)
                times[count], old_times[count] = best, old_best
            r1, r4 = n / times[1], 4 * n / times[4]
            marginal = 3 * n / max(times[4] - times[1], 1e-12)
            worst[gname] = min(worst.get(gname, math.inf), r4)
            v4 = "meets" if r4 >= TARGET else "MISSES"
            v1 = "meets" if r1 >= TARGET else "misses"
            side = ""
            if old is not None:
                ratios.append(times[4] / old_times[4])
                side = f"   {4 * n / old_times[4] / 1e6:10.2f} M  {ratios[-1]:5.3f}"
            print(f"{gname:8s} {name:34s} {r1 / 1e6:8.2f} M {r4 / 1e6:8.2f} M {marginal / 1e6:8.2f} M   "
                  f"{v4} ({v1} with 1 light){side}")
        print(f"{'':8s} {n} evaluated pixels")
    for gname, value in worst.items():
        verdict = "meets" if value >= TARGET else "MISSES"
        print(f"slowest material on the {gname} G-buffer, 4 lights: {value / 1e6:.2f} M pixel-light evaluations/s "
              f"per core: {verdict} the {TARGET / 1e6:.0f} M/s target")
    if ratios:
        print(f"today's model vs the baseline, 4 lights: time ratio {min(ratios):.3f} .. {max(ratios):.3f}, "
              f"geometric mean {math.exp(sum(map(math.log, ratios)) / len(ratios)):.3f} (1.10 = 10% slower)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
