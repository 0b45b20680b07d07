"""Corpus materials with golden resolved-material JSON, and how the goldens are (re)generated.

Regenerate (then READ the diff against the spec before committing):
    SOURCE_PHONG_REGEN_GOLDEN=1 .venv-5.0/bin/python -m pytest tests/core/test_inspect.py -q
or  .venv-5.0/bin/python tests/core/golden_cases.py
"""

from __future__ import annotations

import json
import re
from pathlib import Path

HERE = Path(__file__).resolve().parent
GOLDEN = HERE / "golden"
FIXTURES = HERE.parent / "fixtures" / "corpus"  # the shipped subset (tests/fixtures/SOURCES.md)

CASES = [
    "tpan496__Horde/content/materials/models/weapons/w_stickybomb/w_stickybomb_red.vmt",
    "tpan496__Horde/content/materials/models/weapons/welder/glass.vmt",
    "tpan496__Horde/content/materials/effects/medicbeam_curl.vmt",
    "tpan496__Horde/content/materials/models/weapons/bat/weapon_vm_me_t9bat_v3.vmt",
    "tpan496__Horde/content/materials/models/horde/grenade/emp_grenade.vmt",
    "tpan496__Horde/content/materials/models/horde/gargantua/garg_eye_chrome.vmt",
    "redsunservers__VSH-Rewrite/materials/models/player/boss/yeti/yeti_face_invun.vmt",
    "redsunservers__VSH-Rewrite/materials/models/player/boss/uber_ranger/uberranger_body_v2.vmt",
    "redsunservers__VSH-Rewrite/materials/models/player/graymann/hwm/graymann_head.vmt",
    "redsunservers__VSH-Rewrite/materials/models/player/administrator/admin_head.vmt",
    "redsunservers__VSH-Rewrite/materials/models/player/hwm_saxton_hale/saxton_body.vmt",
    "gemidyne__microtf2/assets/datapacks/warioware_general/materials/custom/dodgeball/nuke/nuke_blu.vmt",
    "gemidyne__microtf2/assets/datapacks/warioware_general/materials/models/props_spytech/computer_screen_01.vmt",
    "gemidyne__microtf2/assets/datapacks/warioware_mapassets/materials/materials/stsv/particle/smoke2.vmt",
    "gemidyne__microtf2/assets/datapacks/warioware_overlay/materials/gemidyne/warioware/overlays/minigame_blank.vmt",
    "momentum-mod__game/mp/game/momentum/materials/models/weapons/w_models/w_mom_l12g/l12gmetal.vmt",
    "momentum-mod__game/mp/game/momentum/materials/models/weapons/w_models/w_mom_sniper/mom_sniper.vmt",
    "momentum-mod__game/mp/game/momentum/materials/models/weapons/w_models/w_mom_shotgun/shotgun_remake.vmt",
    "momentum-mod__game/mp/game/momentum/materials/particle/vistasmokev1/vistasmokev1_nearcull_nodepth.vmt",
    "StyledStrike__gmod-glide/materials/models/gta5/vehicles/body_paint.vmt",
    "wiremod__wire/materials/improvedrt_screen/monitor_hl2_combineholo.vmt",
    "lasa01__plumber_core/plumber_fs/tests/test_filesystem/game/materials/props/de_test/table.vmt",
    "TeamSpen210__srctools/tests/test_vmt/test_export.vmt",
]


def golden_name(case: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "__", case.removesuffix(".vmt")) + ".json"


def case_root(case: str) -> Path | None:
    """The folder holding ``case``: the shipped fixtures, else the full corpus where present."""
    from source_phong_addon.harness.corpus import corpus_root

    for root in (FIXTURES, corpus_root(HERE.parents[1])):
        if root is not None and (root / case).is_file():
            return root
    return None


def render(case: str) -> str:
    """The resolved-material JSON of one corpus case (inspect's schema, textures not looked up)."""
    from source_phong_addon.commands.inspect_cmd import material_payload
    from source_phong_addon.core.resolve import read_material

    root = case_root(case)
    if root is None:
        raise FileNotFoundError(f"{case}: in neither the fixtures nor the corpus")
    data = material_payload(read_material(root / case))
    text = json.dumps(data, indent=1, sort_keys=False)
    return text.replace(str(root.resolve()), "<corpus>").replace(str(root), "<corpus>") + "\n"


def regenerate() -> None:
    GOLDEN.mkdir(exist_ok=True)
    for case in CASES:
        (GOLDEN / golden_name(case)).write_text(render(case))


if __name__ == "__main__":
    import sys

    sys.path.insert(0, str(HERE.parents[1]))
    regenerate()
    print(f"wrote {len(CASES)} goldens to {GOLDEN}")
