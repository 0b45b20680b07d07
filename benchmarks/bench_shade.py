"""Shading a model scene from a game folder with a VPK: time per slot and the share spent finding
files (target: <= 20 ms per slot median with textures cached; SourceIO is quoted at 260 ms per
material, most of it in path lookups).

    .venv-5.0/bin/python benchmarks/bench_shade.py [--objects 100] [--slots 3]

Builds a game in a temporary folder: ``gameinfo.txt`` mounting ``custom/*``, the mod folder and
an hl2-style VPK that holds every VMT (the sample materials under ``objects × slots`` distinct
names) and the sample textures. Each object's slots are named by basename (found by searching
every VMT of the search paths: the slowest lookup) and, for every third slot, by engine path.
Every object is shaded on its own (``blender.importer.shade_objects``), twice: cold (first
decode of every texture, the basename index built on the first slot) and warm (textures in the
``TextureCache``, images already in the .blend). Per slot = per object / slots. "finding" is the
slot's VMT lookup (``MaterialFinder.find``); "reading" is reading the VMT from the VPK, resolving
it and looking up + loading its textures (``load_located``); the rest builds the node tree.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
SAMPLE_DIR = REPO / "sample_vmts" / "materials" / "models" / "sample"
SOURCEIO_MS_PER_MATERIAL = 260.0  # SourceIO's import cost as quoted when this was planned; not re-measured here
GAMEINFO = """"GameInfo"
{
    game "Bench"
    FileSystem
    {
        SearchPaths
        {
            game+mod        bench/custom/*
            game+mod        |gameinfo_path|.
            game            "|all_source_engine_paths|hl2\\\\hl2_misc.vpk"
        }
    }
}
"""


def make_game(tmp: Path, names: list[str]) -> Path:
    from sourcepp import vpkpp

    mod = tmp / "bench"
    (mod / "custom").mkdir(parents=True)
    (mod / "gameinfo.txt").write_text(GAMEINFO)
    (tmp / "hl2").mkdir()
    vmts = sorted(p for p in SAMPLE_DIR.glob("*.vmt"))
    pack = vpkpp.VPK.create(str(tmp / "hl2" / "hl2_misc_dir.vpk"))
    for p in SAMPLE_DIR.glob("*.vtf"):
        pack.add_entry_from_mem(f"materials/models/sample/{p.name}", p.read_bytes())
    for i, name in enumerate(names):
        pack.add_entry_from_mem(f"materials/models/bench/g{i % 10}/{name}.vmt", vmts[i % len(vmts)].read_bytes())
    pack.bake()
    return mod


def scene(bpy, n_objects: int, n_slots: int) -> tuple[list, list[str]]:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    objects, names = [], []
    for o in range(n_objects):
        obj = bpy.data.objects.new(f"obj{o}", bpy.data.meshes.new(f"mesh{o}"))
        bpy.context.scene.collection.objects.link(obj)
        for s in range(n_slots):
            i = o * n_slots + s
            names.append(f"mat{i}")
            slot = f"models/bench/g{i % 10}/mat{i}" if i % 3 == 2 else f"mat{i}"
            obj.data.materials.append(bpy.data.materials.new(slot))
        objects.append(obj)
    return objects, names


def shade_each(objects, finder, timers: dict[str, list[float]]) -> list[float]:
    from source_phong_addon.blender.importer import shade_objects

    per_object = []
    for obj in objects:
        t, c = time.perf_counter(), time.process_time()
        entries = shade_objects([obj], finder, lights=[])
        per_object.append(time.perf_counter() - t)
        timers["cpu"].append(time.process_time() - c)
        assert all(e.status == "found" for e in entries), [(e.material, e.status) for e in entries]
    return per_object


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--objects", type=int, default=100)
    ap.add_argument("--slots", type=int, default=3)
    args = ap.parse_args()

    import bpy

    from source_phong_addon.core import game_materials
    from source_phong_addon.core.filesystem import GameFileSystem

    timers: dict[str, list[float]] = {"find": [], "read": [], "cpu": []}
    real_find, real_load = game_materials.MaterialFinder.find, game_materials.load_located

    def timed_find(self, *a, **k):
        t = time.perf_counter()
        try:
            return real_find(self, *a, **k)
        finally:
            timers["find"].append(time.perf_counter() - t)

    def timed_load(*a, **k):
        t = time.perf_counter()
        try:
            return real_load(*a, **k)
        finally:
            timers["read"].append(time.perf_counter() - t)

    game_materials.MaterialFinder.find = timed_find  # measurement only: the same calls, timed
    game_materials.load_located = timed_load
    with tempfile.TemporaryDirectory() as tmp:
        objects, names = scene(bpy, args.objects, args.slots)
        game = make_game(Path(tmp), names)
        finder = game_materials.MaterialFinder(GameFileSystem(game=game))
        slots = args.objects * args.slots
        print(f"{args.objects} objects x {args.slots} slots = {slots} slots; VMTs and textures in a VPK "
              f"(noisy, under contention)")
        for run in ("cold", "warm"):
            for v in timers.values():
                v.clear()
            per_object = shade_each(objects, finder, timers)
            per_slot = [t / args.slots for t in per_object]
            total = sum(per_object)
            find, read = sum(timers["find"]), sum(timers["read"])
            median = statistics.median(per_slot) * 1e3
            p90 = sorted(per_slot)[int(0.9 * len(per_slot))] * 1e3
            print(f"{run:5s}: median {median:6.2f} ms/slot (p90 {p90:6.2f}),"
                  f" total {total:6.2f} s; finding the VMT {100 * find / total:4.1f}%, reading + textures "
                  f"{100 * read / total:4.1f}%, nodes {100 * (total - find - read) / total:4.1f}%"
                  f"; CPU median {statistics.median(timers['cpu']) / args.slots * 1e3:.2f} ms/slot"
                  f"  [target <= 20 ms warm: {'met' if median <= 20 else 'MISSED'};"
                  f" {SOURCEIO_MS_PER_MATERIAL / median:.0f}x SourceIO's quoted 260 ms]")


if __name__ == "__main__":
    main()
