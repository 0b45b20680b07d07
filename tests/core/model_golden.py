"""Bit-identity goldens of ``core.model.evaluate``: the cases, and how their outputs are stored.

Each case is a material (a sample VMT or one built here to exercise one term of spec §7), its
textures, a small G-buffer (random pixels with a random tangent frame, or the analytic sphere),
the camera, 0..4 lights, the ambient cube and an envmap cube. The outputs (rgb, alpha, the
shading normal, every term; covered pixels only) are stored float64 in one compressed npz per
G-buffer kind under tests/core/golden/model/, and compared with np.array_equal: a refactor of
the model must not change one bit (where numpy's version or SIMD dispatch differs from the
goldens', see PORTABLE_RTOL).

Regenerate (then explain the change in the commit message: which rule changed, which spec
section):
    SOURCE_PHONG_UPDATE_GOLDENS=1 .venv-5.0/bin/python -m pytest tests/core/test_model_golden.py -q
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Iterator
from dataclasses import MISSING, asdict, dataclass, fields, replace
from pathlib import Path
from types import MappingProxyType, SimpleNamespace
from typing import Any

import numpy as np

from source_phong_addon.core.ambient_cube import AmbientCube
from source_phong_addon.core.lights import Light
from source_phong_addon.core.model import TERMS, GBuffer, ModelResult
from source_phong_addon.core.params import (
    ROLE_COLOUR_SPACE,
    EnvMap,
    Exponent,
    Rim,
    SelfIllum,
    SourceMaterial,
    TextureSlot,
)
from source_phong_addon.core.scene import analytic_sphere
from source_phong_addon.core.texture import Texture

HERE = Path(__file__).resolve().parent
GOLDEN_DIR = HERE / "golden" / "model"
REPO = HERE.parents[1]
SAMPLES = REPO / "sample_vmts" / "materials" / "models" / "sample"
UPDATE_ENV = "SOURCE_PHONG_UPDATE_GOLDENS"
GBUFFERS = ("random", "sphere")
RANDOM_SIDE = 16  # 256 pixels, every one covered except a random few
SPHERE_SIDE = 24  # ~40% covered

LIGHTS = (
    Light("point", (3.0, 3.0, 3.0), position=(3.0, -2.0, 2.0)),
    Light("spot", (2.0, 2.0, 2.0), position=(-2.0, -3.0, 3.0), direction=(0.5, 0.6, -0.6),
          inner_angle=0.4, outer_angle=1.0),
    Light("directional", (0.5, 0.5, 0.6), direction=(0.0, 0.3, -1.0)),
    Light("point", (1.0, 0.5, 0.2), position=(0.0, 4.0, -1.0), attenuation=(1.0, 0.1, 0.05)),
)
CUBE = AmbientCube(((0.05, 0.05, 0.06), (0.04, 0.04, 0.04), (0.02, 0.02, 0.03), (0.03, 0.03, 0.03),
                    (0.10, 0.10, 0.12), (0.01, 0.01, 0.01)))


@dataclass(frozen=True)
class Case:
    name: str
    material: SourceMaterial
    textures: dict[str, Texture]
    lights: int = 2  # LIGHTS[:lights]
    envmap: list[np.ndarray] | None = None
    inputs: str = ""  # what the case was built from (sample VMTs: the resolved fields, texture digests)


def gbuffer(kind: str) -> tuple[GBuffer, tuple[float, float, float]]:
    """The two G-buffers: ``random`` (random positions, unnormalised vertex normals and tangents,
    binormal signs ±1, a few uncovered pixels) and ``sphere`` (the analytic sphere's per-vertex
    frame, without the shading normal, so the model applies the normal map)."""
    if kind == "random":
        rng = np.random.default_rng(1234)
        n = RANDOM_SIDE
        g = GBuffer(position=rng.uniform(-1, 1, (n, n, 3)), uv=rng.uniform(-0.5, 1.5, (n, n, 2)),
                    vertex_normal=rng.normal(size=(n, n, 3)), tangent=rng.normal(size=(n, n, 3)),
                    binormal_sign=np.where(rng.uniform(size=(n, n)) < 0.3, -1.0, 1.0),
                    coverage=(rng.uniform(size=(n, n)) > 0.05).astype(np.float64))
        return g, (0.0, -5.0, 1.0)
    if kind == "sphere":
        s, camera = analytic_sphere(SPHERE_SIDE, SPHERE_SIDE)
        g = GBuffer(position=s.position, uv=s.uv, vertex_normal=s.vertex_normal, tangent=s.tangent,
                    binormal_sign=s.binormal_sign, coverage=s.coverage)
        return g, camera.position
    raise ValueError(kind)


def _slots(*roles: str) -> MappingProxyType:
    return MappingProxyType({r: TextureSlot(r, f"golden/{r}", ROLE_COLOUR_SPACE[r]) for r in roles})


def _textures(seed: int) -> dict[str, Texture]:
    rng = np.random.default_rng(seed)

    def tex(role: str, h: int, w: int, clamp: bool = False, lo: float = 0.0, hi: float = 1.0) -> Texture:
        px = rng.uniform(lo, hi, (1, h, w, 4)).astype(np.float32)
        return Texture(f"golden/{role}", role, ROLE_COLOUR_SPACE[role], px, clamp_s=clamp, clamp_t=clamp)

    return {"base": tex("base", 16, 16), "bump": tex("bump", 16, 16), "exponent": tex("exponent", 8, 16),
            "lightwarp": tex("lightwarp", 1, 32, clamp=True), "phongwarp": tex("phongwarp", 8, 32),
            "selfillummask": tex("selfillummask", 16, 16),
            "detail": tex("detail", 8, 8)}  # drawn last: the others keep their texels


def _cube(seed: int, side: int = 8) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [rng.uniform(0.0, 1.0, (side, side, 3)) for _ in range(6)]


def _with_detail(material: SourceMaterial, mode: int) -> SourceMaterial:
    """$detail (scale 3, blend factor 0.6) as the resolver's Detail, set as an attribute until
    SourceMaterial has the field."""
    detail = SimpleNamespace(scale=3.0, blend_mode=mode, blend_factor=0.6, tint=(1.0, 0.8, 0.6))
    if "detail" in SourceMaterial.__dataclass_fields__:
        return replace(material, detail=detail)
    object.__setattr__(material, "detail", detail)
    return material


def synthetic_cases() -> Iterator[Case]:
    """Materials built in code, each exercising one term or choice of spec §7."""
    t = _textures(7)
    plain = SourceMaterial(path="golden.vmt", shader="vertexlitgeneric", profile="sdk2013-mp", phong=True,
                           exponent=Exponent("constant", 20.0), fresnel_ranges=(0.2, 0.6, 1.0))
    textured = replace(plain, exponent=Exponent("texture", 150.0), tint=None,
                       textures=_slots("base", "bump", "exponent"))
    full = replace(textured, rim=Rim(True, 4.0, 2.0, 0.5), envmap=EnvMap(fresnel=0.5),
                   textures=_slots("base", "bump", "exponent", "lightwarp", "phongwarp", "envmap"))
    cube = _cube(3)
    yield Case("plain constant exponent", plain, {}, lights=4)
    yield Case("textured, texture exponent, albedo tint", textured, t, lights=3)
    for count in range(5):
        yield Case(f"full: rim, warps, envmap, {count} lights", full, t, lights=count, envmap=cube)
    yield Case("constant exponent ignores the texture", replace(textured, exponent=Exponent("constant", 7.5),
                                                                tint=(1.0, 0.5, 0.25)), t)
    yield Case("non-integer constant exponent", replace(plain, exponent=Exponent("constant", 33.3)), {})
    yield Case("exponent factor (MP)", replace(textured, exponent=Exponent("factor", 150.0, 40.0)), t)
    yield Case("negative exponent factor", replace(textured, exponent=Exponent("factor", 150.0, -3.0)), t)
    yield Case("fastpath with exponent", replace(plain, fastpath=True, exponent=Exponent("fastpath", 12.0),
                                                 textures=_slots("base")), t)
    yield Case("fastpath without exponent (pow(0, 0))",
               replace(plain, fastpath=True, exponent=Exponent("fastpath", 0.0),
                       textures=_slots("base", "exponent")), t)
    yield Case("bamask, envmap, invert", replace(textured, basemap_alpha_phong_mask=True, invert_phong_mask=True,
                                                 envmap=EnvMap(tint=(0.5, 0.7, 1.0), fresnel=0.3, scale=2.0),
                                                 textures=_slots("base", "bump", "exponent", "envmap")), t,
               envmap=cube)
    yield Case("normalmap alpha envmap mask", replace(textured, envmap=EnvMap(normalmap_alpha_mask=True, fresnel=1.0),
                                                      textures=_slots("base", "bump", "envmap")), t, envmap=cube)
    yield Case("selfillum by base alpha", replace(textured, selfillum=SelfIllum(tint=(2.0, 1.0, 0.5))), t)
    yield Case("selfillum mask texture", replace(textured, selfillum=SelfIllum(),
                                                 textures=_slots("base", "bump", "exponent", "selfillummask")), t)
    yield Case("selfillumfresnel + nmae envmap", replace(
        textured, selfillum=SelfIllum(fresnel=True, fresnel_min_max_exp=(0.2, 0.9, 2.0)),
        envmap=EnvMap(normalmap_alpha_mask=True), textures=_slots("base", "bump", "exponent", "envmap")), t,
        envmap=cube)
    yield Case("constant tint, boost, colour, alpha", replace(plain, tint=(0.2, 0.9, 0.4), boost=-2.5,
                                                               color=(0.8, 0.6, 0.4), alpha=0.7,
                                                               textures=_slots("base", "bump")), t)
    yield Case("negative tint red selects albedo tint", replace(textured, tint=(-1.0, 0.5, 0.5)), t)
    yield Case("blendtintbybasealpha", replace(textured, blend_tint_by_base_alpha=True, blend_tint_color_over_base=0.3,
                                               color=(0.3, 0.6, 0.9)), t)
    yield Case("luminance mask, no half-lambert", replace(textured, luminance_phong_mask=0.6, half_lambert=False), t)
    yield Case("not the skin path", replace(textured, phong=False, textures=_slots("base", "bump", "lightwarp")), t)
    yield Case("rim without mask, lightwarp only", replace(plain, rim=Rim(True, 2.5, 1.5, 0.0),
                                                           textures=_slots("base", "lightwarp")), t)
    yield Case("rim mask from exponent alpha", replace(plain, rim=Rim(True, 4.0, 1.0, 1.0),
                                                       textures=_slots("base", "bump", "exponent")), t)
    yield Case("phongwarp without rim", replace(textured, textures=_slots("base", "bump", "exponent", "phongwarp")), t)
    yield Case("unclamped fresnel ranges", replace(plain, fresnel_ranges=(-1.0, 3.0, 8.0),
                                                   textures=_slots("base", "bump")), t)
    rng = np.random.default_rng(11)
    odd = {"base": Texture("golden/base", "base", "sRGB", rng.uniform(0, 1, (1, 5, 7, 4)).astype(np.float32),
                           clamp_s=True),
           "bump": Texture("golden/bump", "bump", "raw", rng.uniform(0, 1, (1, 6, 3, 4)).astype(np.float32),
                           clamp_t=True),
           "exponent": Texture("golden/exponent", "exponent", "raw",
                               rng.uniform(0, 1, (1, 5, 7, 4)).astype(np.float32), clamp_s=True)}
    yield Case("non-power-of-two, clamped textures", textured, odd)
    hdr = rng.uniform(-2.0, 3.0, (1, 8, 8, 4)).astype(np.float32)
    hdr[0, 0, 0, 0] = np.nan
    hdr[0, 1, 1, 1] = np.inf
    bump = np.full((1, 4, 4, 4), 0.5, np.float32)  # (128,128,128)-ish: zero-length normals, the fallback
    bump[0, :2] = rng.uniform(0, 1, (2, 4, 4))
    yield Case("HDR, non-finite texels, zero-length normals",
               replace(textured, textures=_slots("base", "bump", "exponent")),
               {"base": Texture("golden/base", "base", "raw", hdr), "bump": Texture("golden/bump", "bump", "raw", bump),
                "exponent": t["exponent"]})
    for mode in (0, 2, 4, 5, 6):
        yield Case(f"detail mode {mode}", _with_detail(replace(textured, textures=_slots("base", "bump", "exponent",
                                                                                      "detail")), mode), t)
    unlit = SourceMaterial(path="golden.vmt", shader="unlitgeneric", profile="sdk2013-mp", phong=False,
                           color=(0.9, 0.7, 0.5), envmap=EnvMap(tint=(0.5, 0.6, 0.7)),
                           textures=_slots("base", "detail", "envmap"))
    yield Case("unlitgeneric, detail mode 1, envmap", _with_detail(unlit, 1), t, envmap=cube)
    yield Case("stand-ins: slots without textures", replace(full, selfillum=SelfIllum(),
                                                            textures=_slots("base", "bump", "exponent",
                                                                            "selfillummask")), {})


def _jsonable(value: object) -> object:
    return json.loads(json.dumps(asdict(value) if hasattr(value, "__dataclass_fields__") else value, default=str))


def _fingerprint(material: SourceMaterial, textures: dict[str, Texture]) -> str:
    """The resolved fields and texture texels a sample case was built from: when these change,
    the resolver or the texture loader changed, not the model (the test says so)."""
    skip = {"path", "params", "warnings", "unsupported", "proxies", "textures"}  # path: where the clone is
    known = {f.name: _jsonable(getattr(material, f.name)) for f in fields(material) if f.name not in skip}
    tex = {role: hashlib.sha256(np.ascontiguousarray(t.pixels).tobytes()).hexdigest()[:16]
           for role, t in sorted(textures.items())}
    return json.dumps({"material": known, "textures": tex}, sort_keys=True)


def inputs_changed(stored: str, case: Case) -> str | None:
    """Why a sample case's inputs differ from those its golden was made from, else None. A
    SourceMaterial field added since (another part of the project) counts only when it is not at
    its default."""
    if stored == case.inputs:
        return None
    if not stored or not case.inputs:
        return "the case's kind changed"
    old, new = json.loads(stored), json.loads(case.inputs)
    old["material"].pop("path", None)  # goldens made before the path was left out
    if old["textures"] != new["textures"]:
        return f"texture texels changed: {old['textures']} -> {new['textures']}"
    defaults = {f.name: f for f in fields(SourceMaterial)}
    for name, value in new["material"].items():
        if name in old["material"]:
            if old["material"][name] != value:
                return f"field {name}: {old['material'][name]!r} -> {value!r}"
            continue
        f = defaults[name]
        default = f.default if f.default is not MISSING else f.default_factory()  # type: ignore[misc]
        if _jsonable(default) != value:
            return f"new field {name} = {value!r} (not its default)"
    missing = set(old["material"]) - set(new["material"])
    return f"fields removed: {sorted(missing)}" if missing else None


def sample_cases() -> Iterator[Case]:
    """Every sample VMT as read and resolved (core.ingest.load), its envmap from its own VTF."""
    from source_phong_addon.core.ingest import load

    for i, path in enumerate(sorted(SAMPLES.rglob("*.vmt"))):
        material, textures, _ = load(path, roots=[REPO / "sample_vmts"])
        name = "sample " + path.relative_to(SAMPLES).as_posix()
        yield Case(name, material, textures, lights=(i % 4) + 1, inputs=_fingerprint(material, textures))


def cases() -> list[Case]:
    return [*synthetic_cases(), *sample_cases()]


def key(name: str) -> str:
    return hashlib.sha1(name.encode()).hexdigest()[:12]


def run(case: Case, kind: str, evaluate: Callable[..., ModelResult] | None = None) -> dict[str, np.ndarray]:
    """The case's outputs on one G-buffer, covered pixels only (all float64 but the mask)."""
    if evaluate is None:
        from source_phong_addon.core.model import evaluate
    g, eye = gbuffer(kind)
    r = evaluate(case.material, case.textures, g, eye, list(LIGHTS[:case.lights]), CUBE, envmap=case.envmap,
                 terms=True)
    covered = r.coverage
    out = {"coverage": np.packbits(covered.reshape(-1)), "rgb": r.rgb[covered], "alpha": r.alpha[covered],
           "normal": r.normal[covered]}
    for term in TERMS:
        out[term] = r.terms[term][covered]
    plain = evaluate(case.material, case.textures, g, eye, list(LIGHTS[:case.lights]), CUBE, envmap=case.envmap)
    out["rgb without terms"] = plain.rgb[covered]
    return out


# Off the machine the goldens were made on, numpy may run pow/exp/log through other SIMD code
# (e.g. AVX-512 SVML instead of libm): each within 4 ulp, which pow(x, k) turns into k * 4 ulp
# relative; the cases' largest exponent is 150 (the texture's 1 + 149 e.r). There the outputs
# are compared within 1024 ulp of each array's largest magnitude instead of bit for bit.
PORTABLE_RTOL = 1024 * float(np.finfo(np.float64).eps)


def compare(got: np.ndarray, want: np.ndarray, exact: bool) -> str | None:
    """None when ``got`` is ``want`` bit for bit, or (not ``exact``) within PORTABLE_RTOL of the
    array's largest magnitude; else what differs."""
    if got.shape != want.shape:
        return f"shape {got.shape} != {want.shape}"
    if np.array_equal(got, want):
        return None
    diff = float(np.abs(got.astype(np.float64) - want).max())
    bound = 0.0 if exact else PORTABLE_RTOL * max(1.0, float(np.abs(want).max()))
    return None if diff <= bound else f"differs by {diff:.3g} (bound {bound:.3g})"


def platform() -> str:
    """What decides the last bits of numpy's transcendental functions: its version, the SIMD
    extensions it dispatches to."""
    try:
        from numpy._core._multiarray_umath import __cpu_features__ as features
    except ImportError:  # numpy 1.x
        from numpy.core._multiarray_umath import __cpu_features__ as features
    return f"numpy {np.__version__}; " + " ".join(sorted(k for k, on in features.items() if on))


def path(kind: str) -> Path:
    return GOLDEN_DIR / f"{kind}.npz"


def write(kind: str, results: dict[str, dict[str, np.ndarray]], inputs: dict[str, str]) -> None:
    GOLDEN_DIR.mkdir(parents=True, exist_ok=True)
    flat: dict[str, Any] = {f"{k}/{name}": v for k, arrays in results.items() for name, v in arrays.items()}
    flat["inputs"] = np.array(json.dumps(inputs, sort_keys=True))
    flat["platform"] = np.array(platform())
    np.savez_compressed(path(kind), **flat)


def read(kind: str) -> tuple[dict[str, dict[str, np.ndarray]], dict[str, str], str]:
    """(results by case key, inputs by case key, the platform they were made on)."""
    with np.load(path(kind)) as data:
        results: dict[str, dict[str, np.ndarray]] = {}
        inputs = json.loads(str(data["inputs"]))
        made_on = str(data["platform"]) if "platform" in data.files else ""
        for name in data.files:
            if name in ("inputs", "platform"):
                continue
            k, _, array = name.partition("/")
            results.setdefault(k, {})[array] = data[name]
    return results, inputs, made_on


def update_all() -> None:
    all_cases = cases()
    for kind in GBUFFERS:
        write(kind, {key(c.name): run(c, kind) for c in all_cases},
              {key(c.name): f"{c.name}\n{c.inputs}" for c in all_cases})


if __name__ == "__main__":
    update_all()
    print("wrote " + ", ".join(str(path(k).relative_to(REPO)) for k in GBUFFERS))
