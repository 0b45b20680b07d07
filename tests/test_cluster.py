"""source_phong_addon.cluster: batch import on a 2-worker Dask LocalCluster gives the library and the
summary one process gives (shards as subprocesses on the workers, merged by import_cmd.merge_parts)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from source_phong_addon.cli import UsageError

REPO = Path(__file__).resolve().parents[1]
SAMPLE_DIR = REPO / "sample_vmts" / "materials" / "models"

# Everything a library holds that a shard could get wrong: each material with its VMT and the node
# groups it uses, each group's nodes, and each image's size, kind and a hash of its texels.
DESCRIBE_LIBRARY = """
import bpy, hashlib, json, sys
import numpy as np
bpy.ops.wm.open_mainfile(filepath=sys.argv[1])
def groups_of(tree):
    return sorted(n.node_tree.name for n in tree.nodes if n.bl_idname == "ShaderNodeGroup" and n.node_tree)
mats = sorted([m.name, m.get("source_phong_vmt"), groups_of(m.node_tree) if m.node_tree else [],
               sorted(n.image.name for n in m.node_tree.nodes if n.bl_idname == "ShaderNodeTexImage" and n.image)]
              for m in bpy.data.materials)
groups = sorted([g.name, sorted(n.bl_idname for n in g.nodes), groups_of(g)] for g in bpy.data.node_groups)
imgs = []
for im in bpy.data.images:
    px = np.empty(len(im.pixels), np.float32)
    im.pixels.foreach_get(px)
    imgs.append([im.name, list(im.size), im.is_float, im.packed_file is not None, hashlib.sha256(px).hexdigest()])
print("RESULT" + json.dumps([mats, groups, sorted(imgs)]))
"""


def _import(out: Path, *extra: str) -> dict:
    run = subprocess.run([sys.executable, "-m", "source_phong_addon", "import", str(SAMPLE_DIR), "--out", str(out),
                          "--json", "--quiet", *extra], capture_output=True, text=True, cwd=REPO, timeout=600)
    assert "{" in run.stdout, run.stderr[-3000:]
    return json.loads(run.stdout[run.stdout.index("{"):])


def _describe(library: Path) -> list:
    run = subprocess.run([sys.executable, "-c", DESCRIBE_LIBRARY, str(library)], capture_output=True, text=True,
                         cwd=REPO, timeout=300)
    line = [ln for ln in run.stdout.splitlines() if ln.startswith("RESULT")]
    assert line, run.stderr[-3000:]
    return json.loads(line[-1][6:])


@pytest.mark.bpy
def test_two_local_dask_workers_give_the_library_one_process_gives(tmp_path):
    pytest.importorskip("distributed", reason="the 'cluster' extra (dask[distributed]) is not installed")
    one = _import(tmp_path / "one.blend")
    dask = _import(tmp_path / "dask.blend", "--cluster", "local:2", "--shards", "3")
    assert dask["shards"] == 3 and dask["workers"] == 2
    for key in ("total", "imported", "warnings", "failed"):
        assert dask[key] == one[key], key
    assert one["imported"] == one["total"] >= 8 and not one["failed"]
    lib_one, lib_dask = _describe(tmp_path / "one.blend"), _describe(tmp_path / "dask.blend")
    mats, groups, imgs = lib_one
    assert len(mats) == one["imported"] and groups and len(imgs) >= 8
    assert lib_dask == lib_one
    assert not [im[0] for im in imgs if im[0][-4:-3] == "." and im[0][-3:].isdigit()]  # no "x.001" copies


def test_local_cluster_spec_is_checked():
    from source_phong_addon.cluster import parse_local

    assert parse_local("local:3") == 3
    for bad in ("local:0", "local", "remote:2", "local:x", "2"):
        with pytest.raises(UsageError, match="local:N"):
            parse_local(bad)


@pytest.mark.bpy
def test_jobs_and_cluster_together_is_a_usage_error(tmp_path):
    pytest.importorskip("distributed", reason="the 'cluster' extra (dask[distributed]) is not installed")
    run = subprocess.run([sys.executable, "-m", "source_phong_addon", "import", str(SAMPLE_DIR), "--out",
                          str(tmp_path / "x.blend"), "--cluster", "local:2", "--jobs", "2"], capture_output=True,
                         text=True, cwd=REPO, timeout=300)
    assert run.returncode == 2 and "--jobs" in run.stderr
    assert not (tmp_path / "x.blend").exists()


def test_cluster_module_imports_neither_bpy_nor_dask():
    code = ("import sys; import source_phong_addon.cluster; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('bpy', 'dask', 'distributed')))")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "[]"


@pytest.mark.bpy
def test_farm_shards_merged_by_the_merge_step_give_the_one_process_library(tmp_path):
    """What a farm job runs (docs/cluster.md): each task one ``--shard K/N`` import with its summary
    redirected beside the part, then ``python -m source_phong_addon.cluster merge``."""
    one = _import(tmp_path / "one.blend")
    parts = []
    for k in (1, 2):
        part = tmp_path / "parts" / f"part_{k}.blend"
        summary = _import(part, "--shard", f"{k}/2")
        part.with_suffix(".json").write_text(json.dumps(summary))
        parts.append(str(part))
    run = subprocess.run([sys.executable, "-m", "source_phong_addon.cluster", "merge", "--out",
                          str(tmp_path / "merged.blend"), *parts], capture_output=True, text=True, cwd=REPO,
                         timeout=600)
    assert run.returncode == 0, run.stderr[-3000:]
    merged = json.loads(run.stdout[run.stdout.index("{"):])
    for key in ("total", "imported", "warnings", "failed"):
        assert merged[key] == one[key], key
    assert _describe(tmp_path / "merged.blend") == _describe(tmp_path / "one.blend")
    # the same parts as an asset library instead: marked in place, one index linking them
    index = tmp_path / "parts" / "index.blend"
    run = subprocess.run([sys.executable, "-m", "source_phong_addon.cluster", "index", "--out", str(index), *parts],
                         capture_output=True, text=True, cwd=REPO, timeout=600)
    assert run.returncode == 0, run.stderr[-3000:]
    _check_index(index, parts, one["imported"])


def _check_index(index: Path, parts: list[str], imported: int) -> None:
    from source_phong_addon.cluster import CATALOG_ID

    assert CATALOG_ID in (index.parent / "blender_assets.cats.txt").read_text()
    run = subprocess.run([sys.executable, "-c", LIST_INDEX, str(index), parts[0]], capture_output=True, text=True,
                         cwd=REPO, timeout=300)
    line = [ln for ln in run.stdout.splitlines() if ln.startswith("RESULT")]
    assert line, run.stderr[-3000:]
    mats, libs, assets = json.loads(line[-1][6:])
    names = sorted("//" + Path(p).name for p in parts)
    assert len(mats) == imported
    assert all(path in names and tree for _, path, tree in mats)
    assert libs == names
    assert assets and all(cat == CATALOG_ID for _, cat in assets)
    assert not list(index.parent.glob("*.blend1"))  # no backups left in the library


LIST_INDEX = """
import bpy, json, sys
bpy.ops.wm.open_mainfile(filepath=sys.argv[1])
mats = sorted([m.name, m.library.filepath if m.library else None, m.node_tree is not None]
              for m in bpy.data.materials)
libs = sorted(lib.filepath for lib in bpy.data.libraries)
bpy.ops.wm.open_mainfile(filepath=sys.argv[2])
assets = sorted([m.name, m.asset_data.catalog_id if m.asset_data else None] for m in bpy.data.materials)
print("RESULT" + json.dumps([mats, libs, assets]))
"""


@pytest.mark.bpy
def test_asset_library_keeps_the_shards_and_links_them_in_one_index(tmp_path):
    pytest.importorskip("distributed", reason="the 'cluster' extra (dask[distributed]) is not installed")
    lib = tmp_path / "library"
    summary = _import(lib / "index.blend", "--cluster", "local:2", "--parts-dir", str(lib), "--asset-library")
    assert summary["imported"] == summary["total"] >= 8 and not summary["failed"]
    parts = sorted(str(p) for p in lib.glob("part_*.blend"))
    assert [Path(p).name for p in parts] == ["part_1_of_2.blend", "part_2_of_2.blend"]
    _check_index(lib / "index.blend", parts, summary["imported"])
    assert summary["index"]["materials"] == summary["imported"]


@pytest.mark.parametrize("flags", [["--shards", "2"], ["--asset-library"], ["--parts-dir", "x"]])
def test_dask_options_without_a_cluster_are_a_usage_error(tmp_path, flags):
    from source_phong_addon.cli import build_parser
    from source_phong_addon.cluster import requested

    args = build_parser().parse_args(["import", str(SAMPLE_DIR), "--out", str(tmp_path / "x.blend"), *flags])
    with pytest.raises(UsageError, match="--scheduler or --cluster"):
        requested(args)
    assert requested(build_parser().parse_args(["import", "x", "--out", "y", "--cluster", "local:2", *flags]))
