"""Engine lights (spec §3) and the one mapping between Blender lights and engine light units.

An engine light is a linear colour ``C`` (unbounded, e.g. ``dworldlight_t::intensity``) times an
attenuation ``att`` (spec §3). The skin shader only ever sees ``Cl = C * att``; a Lambert
surface under it would be ``albedo * Cl * cos(theta)`` (the engine has no 1/pi).

Blender lights are radiometric: a point light of power P watts has intensity P/(4 pi) W/sr, and
a diffuse BSDF of albedo a turns irradiance E into radiance a/pi * E. Equal Lambert radiance:

    point, power P, distance d:   a/pi * P/(4 pi d^2) * cos  ==  a * Cl * cos
                                  =>  Cl = P / (4 pi^2 d^2)
                                  =>  C = P/(4 pi^2) * rgb,  attenuation (a0, a1, a2) = (0, 0, 1)
    sun, strength S (W/m^2):      a/pi * S * cos == a * Cl * cos  =>  C = S/pi * rgb (directional)
    spot, power P:                Blender's spot is a point light clipped by a cone (its power is
                                  that of the point light emitting in all directions), so C is
                                  the point light's, times the cone factor below.

Cone: Blender (EEVEE ``light_spot_attenuation``) applies smoothstep(0, 1, (cos a - cos(size/2))
/ ((1 - cos(size/2)) * blend)); the engine applies saturate(max(1e-4, (cos a - cos(phi/2)) /
(cos(theta/2) - cos(phi/2)))^exponent) (spec §3). We map the outer cone to the spot size
(phi = size), the inner cone to where Blender's ramp reaches 1 (cos(theta/2) = cos(size/2) +
(1 - cos(size/2)) * blend) and the exponent to 1: both are then 0 outside, 1 inside the inner
cone and rise over the same cosine interval; in between the engine's ramp is linear where
Blender's is a smoothstep (largest difference 0.096 of the light, at 21% and 79% of the ramp).
No power of a linear ramp equals a smoothstep, so this is the documented approximation; the
Source-exact node group evaluates the engine's ramp, so renders and the model agree exactly.

Area lights have no engine counterpart; one becomes the engine light with the same far field.
A Blender area light of power P is a one-sided Lambertian emitter (radiance P/(pi A) over its
area A, Cycles' ``eval_fac = 1/(pi A)``): seen from d much larger than its size its intensity
is P/pi * max(cos a, 0) W/sr about its normal. The engine's spot with the outer cone at its
largest, phi = pi (the SetLight clamp), the inner cone theta = 0 and exponent 1 has exactly
that falloff, spot = saturate((cos a - cos(pi/2)) / (1 - cos(pi/2))) = max(cos a, 0), so

    area, power P:                C = P/pi^2 * rgb (the point light's P/(4 pi^2) for the
                                  intensity P/pi instead of P/(4 pi)), a spot at its centre
                                  along its -Z axis, phi = pi, theta = 0, exponent 1.

Nearer, the engine's inverse square from the centre overstates the irradiance of the finite
emitter: on the axis of a disk of radius R, E_exact/E_spot = d^2/(d^2 + R^2), an error of
R^2/d^2 (1% at ten radii). Blender's area spread (Cycles) and shape are not followed.

The light colour multiplies (Blender's colour is linear scene-referred, as the engine's is).
Blender's per-light diffuse/specular factors, soft radius and custom distance are not part of
the mapping (keep radius 0 for an exact point light).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from .errors import SourcePhongError
from .params import Vec3, vec3

LightType = Literal["point", "spot", "directional"]
LIGHT_TYPES: tuple[str, ...] = ("point", "spot", "directional")

# spec §3 SetLight: the inner cone is forced at least this far inside the outer one.
MIN_CONE_GAP = 1e-3
# Numerics (not engine behaviour): the attenuation denominator is kept at or above this, so a
# light at the shaded point gives a large finite value instead of 1/0 (docs/formats.md).
MIN_ATTENUATION_DENOMINATOR = 1e-9


@dataclass(frozen=True)
class Light:
    """One of the ≤ 4 local lights in engine units (spec §3)."""

    type: LightType
    color: Vec3 = (1.0, 1.0, 1.0)  # linear, unbounded
    position: Vec3 = (0.0, 0.0, 0.0)  # point and spot
    direction: Vec3 = (0.0, 0.0, -1.0)  # spot axis / directional: the way the light travels
    attenuation: Vec3 = (0.0, 0.0, 1.0)  # (a0, a1, a2): 1/(a0 + a1 d + a2 d^2)
    inner_angle: float = 0.0  # theta, full inner cone angle (radians), spot only
    outer_angle: float = math.pi  # phi, full outer cone angle (radians), spot only
    exponent: float = 1.0  # spot falloff exponent
    name: str = ""
    blender: Mapping[str, Any] | None = field(default=None, compare=False)  # values it came from

    def __post_init__(self) -> None:
        if self.type not in LIGHT_TYPES:
            raise SourcePhongError(f"light {self.name!r}: type {self.type!r}, expected one of {LIGHT_TYPES}")
        for name in ("color", "position", "direction", "attenuation"):
            vector = tuple(float(v) for v in getattr(self, name))
            if len(vector) != 3 or not all(math.isfinite(v) for v in vector):
                raise SourcePhongError(f"light {self.name!r}: {name} must be 3 finite numbers, got {vector}")
            object.__setattr__(self, name, vector)
        for name in ("inner_angle", "outer_angle", "exponent"):
            number = float(getattr(self, name))
            if not math.isfinite(number):
                raise SourcePhongError(f"light {self.name!r}: {name} must be finite, got {number}")
            object.__setattr__(self, name, number)
        if self.type != "point" and not any(self.direction):
            raise SourcePhongError(f"light {self.name!r}: a {self.type} light needs a non-zero direction")
        # spec §3 l_studio: all attenuation terms 0 -> a0 = 1.
        if self.attenuation == (0.0, 0.0, 0.0):
            object.__setattr__(self, "attenuation", (1.0, 0.0, 0.0))

    @property
    def unit_direction(self) -> np.ndarray:
        d = np.asarray(self.direction, dtype=np.float64)
        return d / np.linalg.norm(d)

    def spot_cosines(self) -> tuple[float, float]:
        """(cos(theta/2), cos(phi/2)) after the engine's SetLight clamps (spec §3)."""
        outer = min(max(self.outer_angle, 0.0), math.pi)
        inner = min(max(self.inner_angle, 0.0), outer - MIN_CONE_GAP)
        return math.cos(inner / 2.0), math.cos(outer / 2.0)


def light_vectors(
    light: Light, px: np.ndarray, py: np.ndarray, pz: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Unit vector from the surface to the light and the attenuation, per point (spec §3).

    Components in, components out (structure of arrays, for speed). The engine computes the
    attenuation per vertex and interpolates it; here it is evaluated per pixel. A directional
    light gives L = -direction exactly (the engine uses a point 10000 units away, spec §3).
    A point light at the shaded point has no direction: L = 0 there (no light, finite).
    """
    if light.type == "directional":
        d = -light.unit_direction
        ones = np.ones_like(px)
        return d[0] * ones, d[1] * ones, d[2] * ones, ones
    if np.ndim(px) == 0:  # one point: as a 1-element array (the arithmetic below is in place)
        lx, ly, lz, att = light_vectors(light, *(np.reshape(np.asarray(c, dtype=np.float64), 1) for c in (px, py, pz)))
        return lx[0], ly[0], lz[0], att[0]
    # In place on the temporaries (same values as the plain expressions, fewer passes).
    dx = light.position[0] - px
    dy = light.position[1] - py
    dz = light.position[2] - pz
    d2 = dx * dx
    d2 += dy * dy
    d2 += dz * dz
    d = np.sqrt(d2)
    with np.errstate(divide="ignore"):
        inv = np.divide(1.0, d)
    at_light = ~(d > 0.0)
    if at_light.any():
        inv[at_light] = 0.0
    dx *= inv
    dy *= inv
    dz *= inv
    a0, a1, a2 = light.attenuation
    if a0 == 0.0 and a1 == 0.0:  # the Blender mapping's inverse square: skip the sqrt terms
        denom = np.multiply(a2, d2, out=d2)
    else:
        denom = np.multiply(a1, d, out=d)
        denom += a0
        denom += a2 * d2
    att = np.maximum(denom, MIN_ATTENUATION_DENOMINATOR, out=denom)  # spec §3 dist
    np.divide(1.0, att, out=att)
    lx, ly, lz = dx, dy, dz
    if light.type == "spot":
        att = att * spot_factor(light, -(lx * light.unit_direction[0] + ly * light.unit_direction[1]
                                         + lz * light.unit_direction[2]))
    return lx, ly, lz, att


def spot_factor(light: Light, cos_axis: np.ndarray) -> np.ndarray:
    """spec §3: saturate(pow(max(1e-4, (cos - cos(phi/2)) / (cos(theta/2) - cos(phi/2))), falloff)).

    ``cos_axis`` = dot(spotDir, -Ld), the cosine between the spot axis and the light-to-surface
    direction.
    """
    cos_inner, cos_outer = light.spot_cosines()
    inv_width = 1.0 / (cos_inner - cos_outer) if cos_inner > cos_outer else 0.0
    ramp = np.maximum(1e-4, (cos_axis - cos_outer) * inv_width)
    with np.errstate(over="ignore"):
        return np.clip(np.power(ramp, light.exponent), 0.0, 1.0)


def attenuation(light: Light, position: np.ndarray) -> np.ndarray:
    """spec §3 att for surface points ``position`` (..., 3): dist (× spot), 1 for directional."""
    p = np.asarray(position, dtype=np.float64)
    return light_vectors(light, p[..., 0], p[..., 1], p[..., 2])[3]


def direction_to_light(light: Light, position: np.ndarray) -> np.ndarray:
    """L = normalize(p_light - P) (..., 3) (spec §2.4); -direction for a directional light."""
    p = np.asarray(position, dtype=np.float64)
    lx, ly, lz, _ = light_vectors(light, p[..., 0], p[..., 1], p[..., 2])
    return np.stack([lx, ly, lz], axis=-1)


# --- Blender <-> engine units ----------------------------------------------------------------------

_BLENDER_KINDS = {"point": "point", "spot": "spot", "sun": "directional", "directional": "directional",
                  "area": "spot"}  # area: the spot with its far field (module docstring)


def blender_spot_factor(cos_axis: np.ndarray, spot_size: float, spot_blend: float) -> np.ndarray:
    """Blender's cone mask (EEVEE light_spot_attenuation, unscaled light): smoothstep of the
    cosine over [cos(size/2), cos(size/2) + (1 - cos(size/2)) * blend]."""
    cos_half = math.cos(spot_size / 2.0)
    width = max((1.0 - cos_half) * spot_blend, 1e-4)
    t = np.clip((np.asarray(cos_axis, dtype=np.float64) - cos_half) / width, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def light_from_blender(
    kind: str,
    color: Sequence[float],
    energy: float,
    position: Sequence[float] = (0.0, 0.0, 0.0),
    direction: Sequence[float] = (0.0, 0.0, -1.0),
    spot_size: float = math.radians(45.0),
    spot_blend: float = 0.15,
    name: str = "",
) -> Light:
    """The engine light that gives a Lambert surface the radiance of this Blender light.

    ``kind`` is Blender's ``Light.type`` (POINT, SPOT, SUN; AREA as the spot of its far field),
    ``color`` its linear colour, ``energy`` its power in W (point, spot) or strength in W/m^2
    (sun), ``direction`` the light's -Z axis in world space (where it points), ``spot_size`` and
    ``spot_blend`` as in Blender. See the module docstring for the derivation.
    """
    engine_type = _BLENDER_KINDS.get(str(kind).lower())
    if engine_type is None:
        raise SourcePhongError(f"Blender light type {kind!r} has no engine equivalent (POINT, SPOT, SUN or AREA)")
    rgb = tuple(float(c) for c in color)[:3]
    energy = float(energy)
    record = {
        "kind": str(kind).upper(),
        "color": list(rgb),
        "energy": energy,
        "position": [float(v) for v in position],
        "direction": [float(v) for v in direction],
    }
    if engine_type == "directional":
        scale = energy / math.pi  # sun: C = S/pi
        return Light("directional", vec3(scale * c for c in rgb), direction=vec3(direction),
                     name=name, blender=record)
    if str(kind).lower() == "area":  # C = P/pi^2, the whole half-space with a cosine falloff
        return Light("spot", vec3(energy / math.pi**2 * c for c in rgb), position=vec3(position),
                     direction=vec3(direction), attenuation=(0.0, 0.0, 1.0), inner_angle=0.0,
                     outer_angle=math.pi, exponent=1.0, name=name, blender=record)
    scale = energy / (4.0 * math.pi**2)  # point: C = P/(4 pi^2), a = (0, 0, 1)
    colour = vec3(scale * c for c in rgb)
    if engine_type == "point":
        return Light("point", colour, position=vec3(position), attenuation=(0.0, 0.0, 1.0),
                     name=name, blender=record)
    record.update(spot_size=float(spot_size), spot_blend=float(spot_blend))
    outer = min(max(float(spot_size), 0.0), math.pi)
    cos_outer = math.cos(outer / 2.0)
    cos_inner = min(cos_outer + (1.0 - cos_outer) * min(max(float(spot_blend), 0.0), 1.0), 1.0)
    return Light("spot", colour, position=vec3(position), direction=vec3(direction),
                 attenuation=(0.0, 0.0, 1.0), inner_angle=2.0 * math.acos(cos_inner),
                 outer_angle=outer, exponent=1.0, name=name, blender=record)


def light_to_blender(light: Light) -> dict[str, Any]:
    """The inverse of :func:`light_from_blender`: Blender type, colour (max component 1),
    energy, position, direction and spot size/blend. Only lights the mapping can produce
    (inverse-square attenuation, spot exponent 1) are representable; others raise SourcePhongError.
    """
    peak = max(light.color)
    rgb = [c / peak for c in light.color] if peak > 0 else [1.0, 1.0, 1.0]
    out: dict[str, Any] = {"color": rgb, "position": list(light.position),
                           "direction": list(light.direction)}
    if light.type == "directional":
        out.update(kind="SUN", energy=max(peak, 0.0) * math.pi)
        return out
    if light.attenuation != (0.0, 0.0, 1.0):
        raise SourcePhongError(f"light {light.name!r}: attenuation {light.attenuation} is not inverse-square;"
                         " a Blender light cannot reproduce it")
    out.update(kind="POINT", energy=max(peak, 0.0) * 4.0 * math.pi**2)
    if light.type == "spot":
        if light.exponent != 1.0:
            raise SourcePhongError(f"light {light.name!r}: spot exponent {light.exponent} has no Blender equivalent")
        cos_inner, cos_outer = light.spot_cosines()
        blend = (cos_inner - cos_outer) / (1.0 - cos_outer) if cos_outer < 1.0 else 0.0
        out.update(kind="SPOT", spot_size=min(max(light.outer_angle, 0.0), math.pi),
                   spot_blend=min(max(blend, 0.0), 1.0))
    return out


def light_to_dict(light: Light) -> dict[str, Any]:
    """JSON form used by the scene file (docs/formats.md)."""
    out: dict[str, Any] = {
        "type": light.type,
        "name": light.name,
        "color": list(light.color),
        "position": list(light.position),
        "direction": list(light.direction),
        "attenuation": list(light.attenuation),
    }
    if light.type == "spot":
        out.update(inner_angle=light.inner_angle, outer_angle=light.outer_angle, exponent=light.exponent)
    if light.blender is not None:
        out["blender"] = dict(light.blender)
    return out


def light_from_dict(data: Mapping[str, Any], where: str = "light") -> Light:
    """Parse the JSON form; errors name ``where`` (e.g. 'scene.json: lights[2]')."""
    if not isinstance(data, Mapping):
        raise SourcePhongError(f"{where}: expected an object, got {type(data).__name__}")
    known = {"type", "name", "color", "position", "direction", "attenuation", "inner_angle",
             "outer_angle", "exponent", "blender"}
    extra = set(data) - known
    if extra:
        raise SourcePhongError(f"{where}: unknown keys {sorted(extra)}")
    try:
        return Light(
            type=data.get("type", ""),
            color=tuple(data.get("color", (1.0, 1.0, 1.0))),
            position=tuple(data.get("position", (0.0, 0.0, 0.0))),
            direction=tuple(data.get("direction", (0.0, 0.0, -1.0))),
            attenuation=tuple(data.get("attenuation", (0.0, 0.0, 1.0))),
            inner_angle=data.get("inner_angle", 0.0),
            outer_angle=data.get("outer_angle", math.pi),
            exponent=data.get("exponent", 1.0),
            name=str(data.get("name", "")),
            blender=data.get("blender"),
        )
    except (TypeError, ValueError) as exc:
        raise SourcePhongError(f"{where}: {exc}") from None
