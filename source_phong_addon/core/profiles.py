"""Profiles: which engine (branch, hardware, settings) a material is evaluated and resolved for.

A profile fixes everything the reader and resolver would otherwise have to guess: the DX level
and ps_2_b (fallback blocks, vmt_semantics.md), HDR and sRGB (``hdr?``/``ldr?``/``srgb?`` keys),
the platform (``[$X360]``-style conditionals) and the shader branch's features. A later branch is
a new ``Profile`` with other feature switches, not new code paths in the resolver.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from .errors import SourcePhongError

__all__ = ["DEFAULT_PROFILE", "PROFILES", "Profile", "UnknownProfileError", "get_profile"]


class UnknownProfileError(SourcePhongError, KeyError):
    """A profile name that is not in ``PROFILES`` (a KeyError too, for lookups)."""

    def __str__(self) -> str:  # KeyError would quote the message
        return self.message


@dataclass(frozen=True)
class Profile:
    name: str
    branch: Literal["mp", "sp", "rd"]
    dx_level: int = 95  # a modern PC (vmt_semantics.md "Fallback blocks")
    ps_2_b: bool = True
    hdr: bool = True
    hdr_type: Literal["integer", "float"] = "integer"  # spec §2.12 / Q7: PC default is integer HDR
    platform: Literal["windows", "linux", "osx", "x360"] = "windows"
    srgb: bool = True  # UsesSRGBCorrectBlending (modern PCs)
    reduce_particles: bool = False  # mat_reduceparticles, for "lowfill?" keys
    r_rimlight: bool = True  # the cvar, default 1
    # --- shader features of the branch (spec §0, §6) ---
    phong_exponent_factor: bool = False  # $phongexponentfactor: [MP]/[TF25] only
    luminance_phong_mask: bool = False  # $basemapluminancephongmask: [RD] only (spec §6)
    disable_half_lambert: bool = False  # $phongdisablehalflambert: [RD] only (spec §6)
    description: str = ""

    @property
    def is_pc(self) -> bool:
        return self.platform != "x360"

    @property
    def env_map_scale(self) -> float:
        """ENV_MAP_SCALE (spec §2.12): 16 with integer HDR, else 1."""
        return 16.0 if self.hdr and self.hdr_type == "integer" else 1.0


PROFILES: dict[str, Profile] = {
    p.name: p
    for p in (
        Profile(
            "sdk2013-mp",
            "mp",
            phong_exponent_factor=True,
            description="Source SDK 2013 multiplayer (TF2 lineage), PC, dx level 95, ps_2_b, HDR",
        ),
        Profile(
            "sdk2013-sp",
            "sp",
            description="Source SDK 2013 singleplayer (HL2/EP2 lineage), PC, dx level 95, ps_2_b, HDR",
        ),
        Profile(
            "rd",
            "rd",
            luminance_phong_mask=True,
            disable_half_lambert=True,
            description=(
                "later branch (Alien Swarm: Reactive Drop, spec §6): $basemapluminancephongmask and "
                "$phongdisablehalflambert exist, $phongexponentfactor does not; its equations differ "
                "from SDK 2013 (spec §6), awareness only"
            ),
        ),
    )
}
DEFAULT_PROFILE = "sdk2013-mp"


def get_profile(profile: str | Profile) -> Profile:
    """``profile`` itself, or the profile of that name; ``UnknownProfileError`` for another name."""
    if isinstance(profile, Profile):
        return profile
    try:
        return PROFILES[profile]
    except KeyError:
        raise UnknownProfileError(f"unknown profile {profile!r}; known: {', '.join(PROFILES)}") from None
