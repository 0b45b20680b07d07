"""The analytic engine model: pixel evaluations per second per light on one core (target >= 5 M/s).

    .venv-5.0/bin/python benchmarks/bench_model.py [--pixels N] [--repeat N]

Evaluates ``core.model.evaluate`` (float64, vectorised, no per-pixel Python) on a random G-buffer
of N pixels for three materials (constant exponent and no textures; base + bump + per-texel
exponent through the tangent frame; that plus rim, light warp, phong warp and an envmap cube)
with 1 and 4 lights, on one core: the BLAS/OpenMP pools are set to one thread before numpy is
imported and the process is pinned to one CPU (``os.sched_setaffinity``, as ``taskset -c``).
Prints, side by side from this run: pixels × lights per second, the marginal rate of one more
light ((t4 − t1)/3 per light) and, per material, the verdict against the 5 M/s target at 4 lights.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"  # one core: before numpy is imported
if hasattr(os, "sched_setaffinity"):  # and one CPU (Linux), so nothing runs beside the thread
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})

import argparse  # noqa: E402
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
from source_phong_addon.core.texture import Texture  # noqa: E402

TARGET = 5e6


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


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pixels", type=int, default=1 << 19)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    n = args.pixels
    normal = rng.normal(size=(n, 3))
    g = GBuffer(position=rng.uniform(-1, 1, (n, 3)), uv=rng.uniform(0, 1, (n, 2)), vertex_normal=normal,
                tangent=rng.normal(size=(n, 3)), binormal_sign=np.ones(n))
    lights = [Light("point", (3.0, 3.0, 3.0), position=(3.0, -2.0, 2.0)),
              Light("spot", (2.0, 2.0, 2.0), position=(-2.0, -3.0, 3.0), direction=(0.5, 0.6, -0.6),
                    inner_angle=0.4, outer_angle=1.0),
              Light("directional", (0.5, 0.5, 0.6), direction=(0.0, 0.3, -1.0)),
              Light("point", (1.0, 0.5, 0.2), position=(0.0, 4.0, -1.0), attenuation=(1.0, 0.1, 0.05))]
    cube = rng.uniform(0, 0.3, (6, 3))
    cpus = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else "?"
    print(f"core.model.evaluate, {n} pixels, float64, one thread on CPU {cpus} (best of {args.repeat})")
    print(f"{'material':34s} {'1 light':>12s} {'4 lights':>12s} {'marginal':>12s}   (pixel-light evaluations/s)"
          f"   4 lights vs {TARGET / 1e6:.0f} M/s")
    headline = []
    for name, mat, textures, env in materials(rng):
        times = {}
        for count in (1, 4):
            best = float("inf")
            for _ in range(args.repeat):
                t = time.perf_counter()
                evaluate(mat, textures, g, (0.0, -5.0, 1.0), lights[:count], cube, envmap=env)
                best = min(best, time.perf_counter() - t)
            times[count] = best
        r1, r4 = n / times[1], 4 * n / times[4]
        marginal = 3 * n / max(times[4] - times[1], 1e-12)
        headline.append(r4)
        verdict = "meets" if r4 >= TARGET else "MISSES"
        print(f"{name:34s} {r1 / 1e6:10.2f} M {r4 / 1e6:10.2f} M {marginal / 1e6:10.2f} M   {verdict}")
    typical, worst = headline[1], min(headline)
    for label, value in (("typical skin material (base + bump + exponent texture)", typical),
                         ("slowest material (every per-light lookup: light warp, phong warp, rim)", worst)):
        verdict = "meets" if value >= TARGET else "MISSES"
        print(f"{label}, 4 lights: {value / 1e6:.2f} M pixel-light evaluations/s per core: {verdict} the "
              f"{TARGET / 1e6:.0f} M/s target")
    return 0


if __name__ == "__main__":
    sys.exit(main())
