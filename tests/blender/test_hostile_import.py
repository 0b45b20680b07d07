"""``import`` under hostile conditions: killed at every stage, bad ``--out``, limits, failing
materials. Each run asserts the exit status, the message, the child's peak memory and that the
previous outputs are intact (byte for byte) with no stray files.

A run is stopped at a named stage by ``SOURCE_PHONG_TEST_KILL_AT=stage:SIGNAL`` (the process
signals itself there: deterministic, no sleeps). Peak memory is ``getrusage(RUSAGE_CHILDREN)``
of a fresh parent (workers of ``--jobs`` included); a stopped run may not cost more than a
complete one: at most the complete run's peak plus a quarter (allocator and import-order noise).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SAMPLE_DIR = REPO / "sample_vmts" / "materials" / "models" / "sample"

MEASURE = """
import resource, subprocess, sys
r = subprocess.run(sys.argv[1:], capture_output=True, text=True, env=None)
sys.stdout.write(r.stdout)
sys.stderr.write(r.stderr)
print("PEAK_KB", resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, r.returncode, file=sys.stderr)
"""


def run_import(args: list[str], env: dict[str, str] | None = None) -> tuple[int, str, str, int]:
    """``python -m source_phong_addon import ARGS`` under a fresh parent: (rc, stdout, stderr, peak bytes)."""
    run = subprocess.run([sys.executable, "-c", MEASURE, sys.executable, "-m", "source_phong_addon", "import",
                          *args, "--quiet"], capture_output=True, text=True, cwd=REPO, timeout=600,
                         env={**os.environ, "PYTHONPATH": str(REPO), **(env or {})})
    last = [ln for ln in run.stderr.splitlines() if ln.startswith("PEAK_KB")][-1].split()
    return int(last[2]), run.stdout, run.stderr.rsplit("PEAK_KB", 1)[0], int(last[1]) * 1024


def snapshot(folder: Path) -> dict[str, str]:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def previous(tmp_path_factory) -> tuple[Path, int]:
    """A library from one earlier run (one material, its textures saved), and the peak of a
    complete run of the whole sample folder."""
    lib = tmp_path_factory.mktemp("previous") / "lib"
    rc, _, err, _ = run_import([str(SAMPLE_DIR / "constant_exponent.vmt"), "--out", str(lib / "library.blend"),
                                "--textures", "save"])
    assert rc == 0, err
    full = tmp_path_factory.mktemp("full") / "library.blend"
    rc, _, err, peak = run_import([str(SAMPLE_DIR), "--out", str(full), "--textures", "save", "--jobs", "2"])
    assert rc == 0, err
    return lib, peak


STAGES = [
    # (stage, signal, jobs, textures)
    ("batch", "SIGINT", 1, "pack"),
    ("library-written", "SIGKILL", 1, "save"),
    ("workers", "SIGTERM", 2, "pack"),
]
SLOW_STAGES = [
    (stage, sig, jobs, "save")
    for stage in ("batch", "texture-written", "library-start", "library-written")
    for sig in ("SIGINT", "SIGTERM", "SIGKILL")
    for jobs in ((1,) if stage == "batch" else (1, 2))  # with --jobs the parent runs no batch itself
    if (stage, sig, jobs, "save") not in STAGES
] + [("workers", sig, 2, "save") for sig in ("SIGINT", "SIGKILL")]
EXIT = {"SIGINT": 130, "SIGTERM": 143, "SIGKILL": -signal.SIGKILL}
MESSAGE = {"SIGINT": "source-phong import: interrupted\n", "SIGTERM": "source-phong import: terminated\n"}


def _killed_run(tmp_path: Path, previous, stage: str, sig: str, jobs: int, textures: str) -> None:
    old, full_peak = previous
    lib = tmp_path / "lib"
    shutil.copytree(old, lib)
    before = snapshot(lib)
    out = lib / "library.blend"
    rc, _, err, peak = run_import([str(SAMPLE_DIR), "--out", str(out), "--textures", textures, "--jobs", str(jobs)],
                                  env={"SOURCE_PHONG_TEST_KILL_AT": f"{stage}:{sig}"})
    assert rc == EXIT[sig], err[-2000:]
    assert "Traceback" not in err
    if sig in MESSAGE:
        assert err.count(MESSAGE[sig]) == 1 and err.endswith(MESSAGE[sig]), err[-2000:]
    assert peak <= full_peak * 5 // 4, (peak, full_peak)
    after = snapshot(lib)
    assert after["library.blend"] == before["library.blend"]  # the old library, byte for byte
    for name in before:  # every old texture still there, whole (or replaced whole)
        assert name in after and (lib / name).stat().st_size > 0
    new = set(after) - set(before)
    stray = {n for n in new if any(part.startswith(".") for part in Path(n).parts)}
    assert not new - stray - {n for n in new if n.startswith("library_textures/")}
    for name in new - stray:  # textures that were renamed into place are complete files
        head = (lib / name).read_bytes()[:8]
        assert head.startswith((b"\x89PNG", b"v/1\x01")), name
    if sig != "SIGKILL":
        assert not stray, stray  # handled signals clean up after themselves
    # a complete run afterwards succeeds and removes what a kill -9 left
    rc, _, err, _ = run_import([str(SAMPLE_DIR), "--out", str(out), "--textures", textures])
    assert rc == 0, err[-2000:]
    assert not [p for p in lib.rglob(".*")], list(lib.rglob(".*"))


@pytest.mark.parametrize("stage, sig, jobs, textures", STAGES)
def test_killed_import_keeps_the_previous_outputs(tmp_path, previous, stage, sig, jobs, textures):
    _killed_run(tmp_path, previous, stage, sig, jobs, textures)


@pytest.mark.slow
@pytest.mark.parametrize("stage, sig, jobs, textures", SLOW_STAGES)
def test_killed_import_at_every_stage(tmp_path, previous, stage, sig, jobs, textures):
    _killed_run(tmp_path, previous, stage, sig, jobs, textures)


@pytest.mark.parametrize("sig", ["SIGKILL", "SIGTERM"])
def test_a_dead_worker_keeps_the_previous_library(tmp_path, previous, sig):
    """A worker killed mid-batch: its share is unknown, so the parent writes nothing and says so."""
    old, full_peak = previous
    lib = tmp_path / "lib"
    shutil.copytree(old, lib)
    before = snapshot(lib)
    rc, _, err, peak = run_import([str(SAMPLE_DIR), "--out", str(lib / "library.blend"), "--jobs", "2",
                                   "--textures", "save"], env={"SOURCE_PHONG_TEST_KILL_WORKER": f"batch:{sig}"})
    assert rc == 1 and "Traceback" not in err, err[-2000:]
    how = f"signal {int(getattr(signal, sig))}" if sig == "SIGKILL" else "exit status 143"
    assert f"library.blend: worker 1 of 2 stopped ({how}); the library was not written" in err, err[-2000:]
    assert snapshot(lib) == before and peak <= full_peak * 5 // 4


def test_workers_die_with_the_parent(tmp_path):
    """kill -9 of the parent of --jobs 2: its workers get SIGTERM (PDEATHSIG) and stop."""
    if not sys.platform.startswith("linux"):
        pytest.skip("PR_SET_PDEATHSIG is Linux-only")
    out = tmp_path / "library.blend"
    rc, _, _, _ = run_import([str(SAMPLE_DIR), "--out", str(out), "--jobs", "2"],
                             env={"SOURCE_PHONG_TEST_KILL_AT": "workers:SIGKILL"})
    assert rc == -signal.SIGKILL
    # the measuring parent has reaped everything it started; workers were re-parented and
    # signalled: none still names our output folder after they had time to stop
    import time

    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        ps = subprocess.run(["ps", "-eo", "args"], capture_output=True, text=True).stdout
        if str(tmp_path) not in ps:
            break
        time.sleep(0.5)
    assert str(tmp_path) not in ps


@pytest.mark.parametrize(
    "make_out, message",
    [
        (lambda d: d, "names a folder"),
        (lambda d: Path(""), "--out is empty"),
        (lambda d: d / "notes.txt", "the library is a .blend file"),
        (lambda d: (d / "user.blend").write_bytes(b"BLENDER-v405 someone else's work") and d / "user.blend",
         "is not a library this command wrote"),
        (lambda d: (d / "x.vmt.blend").write_bytes(b"VertexLitGeneric { }") and d / "x.vmt.blend",
         "not a .vmt file"),  # an input is a .vmt and --out a .blend: never the same file
    ],
    ids=["folder", "empty", "not_blend", "foreign_blend", "input_file"],
)
def test_bad_out_is_refused_before_the_batch(tmp_path, make_out, message):
    out = make_out(tmp_path)
    before = snapshot(tmp_path)
    inputs = [str(SAMPLE_DIR)] + ([str(out)] if str(out).endswith("x.vmt.blend") else [])
    rc, _, err, _ = run_import([*inputs, "--out", str(out)])
    assert rc == 2 and message in err and "Traceback" not in err, err[-2000:]
    assert snapshot(tmp_path) == before


@pytest.mark.parametrize(
    "limit, textures, message",
    [(200_000, "pack", "cannot write the library: the file-size limit (ulimit -f) is 200000 bytes"),
     (20_000, "save", "cannot save texture")],
    ids=["library", "texture"],
)
def test_file_size_limit_is_named_and_leaves_nothing(tmp_path, limit, textures, message):
    out = tmp_path / "library.blend"
    setlimit = f"import resource; resource.setrlimit(resource.RLIMIT_FSIZE, ({limit}, {limit}))"
    run = subprocess.run([sys.executable, "-c", f"{setlimit}\nimport runpy, sys\nsys.argv = ['source_phong_addon', "
                          f"'import', {str(SAMPLE_DIR)!r}, '--out', {str(out)!r}, '--textures', {textures!r}, "
                          "'--quiet']\nrunpy.run_module('source_phong_addon', run_name='__main__')"],
                         capture_output=True, text=True, cwd=REPO, timeout=600,
                         env={**os.environ, "PYTHONPATH": str(REPO)})
    assert run.returncode == 1, run.stderr[-2000:]
    assert message in run.stderr and "Traceback" not in run.stderr, run.stderr[-2000:]
    left = [p for p in tmp_path.rglob("*") if p.is_file()]
    assert all(p.stat().st_size <= limit and not p.name.startswith(".") for p in left), left
    assert not out.exists()


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="root writes into read-only folders")
def test_read_only_folder_is_refused_before_the_batch(tmp_path):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    try:
        rc, _, err, _ = run_import([str(SAMPLE_DIR), "--out", str(folder / "library.blend")])
    finally:
        folder.chmod(0o755)
    assert rc == 1 and "cannot write in the folder of --out" in err and "Traceback" not in err


def test_jobs_are_capped_at_the_cpu_count(tmp_path):
    from source_phong_addon.commands.import_cmd import cpu_count

    run = subprocess.run([sys.executable, "-m", "source_phong_addon", "import", str(SAMPLE_DIR / "envmap.vmt"),
                          "--out", str(tmp_path / "l.blend"), "--jobs", "1000"], capture_output=True, text=True,
                         cwd=REPO, timeout=600, env={**os.environ, "PYTHONPATH": str(REPO)})
    assert run.returncode == 0, run.stderr[-2000:]
    assert f"--jobs 1000 capped at {cpu_count()} (the CPU count)" in run.stderr


def test_a_failing_material_leaves_nothing_behind(empty_scene, tmp_path):
    """All or nothing: a proxy refused after the nodes and images were built removes them all."""
    import bpy

    from source_phong_addon.blender.importer import import_vmt
    from source_phong_addon.core.errors import SourcePhongError

    folder = tmp_path / "materials" / "models" / "sample"
    shutil.copytree(SAMPLE_DIR, folder)
    good = folder / "constant_exponent.vmt"
    import_vmt(good, lights=[], roots=[])
    before = {n: sorted(b.name for b in getattr(bpy.data, n)) for n in ("materials", "node_groups", "images")}
    bad = folder / "bad_proxy.vmt"
    # a texture the good material does not use: the failed import creates an image, then removes it
    proxy = '\t"$color2" "[1 1 1]"\n\tProxies { Sine { resultVar "$color2[100000000]" sinePeriod 1 } }\n}\n'
    bad.write_text(good.read_text().replace("base_checker", "exponent").rstrip().rstrip("}") + proxy)
    with pytest.raises(SourcePhongError, match=r"bad_proxy.vmt:\d+: proxy Sine: resultvar \$color2\[100000000\]"):
        import_vmt(bad, lights=[], roots=[])
    after = {n: sorted(b.name for b in getattr(bpy.data, n)) for n in ("materials", "node_groups", "images")}
    assert after == before
    # the good material, imported again, is rebuilt in place; a failing re-import puts back a copy
    # taken before it (same name, nodes and users), and leaves nothing else behind
    name = before["materials"][0]
    nodes = sorted(n.name for n in bpy.data.materials[name].node_tree.nodes)
    good_text = good.read_text()
    good.write_text(bad.read_text())
    with pytest.raises(SourcePhongError):
        import_vmt(good, lights=[], roots=[])
    good.write_text(good_text)
    assert sorted(n.name for n in bpy.data.materials[name].node_tree.nodes) == nodes
    assert {n: sorted(b.name for b in getattr(bpy.data, n)) for n in ("materials", "node_groups", "images")} == before


def test_saved_textures_are_named_for_what_they_hold(tmp_path):
    """--jobs 2 --textures save: images packed by the workers (float ones as OpenEXR) are saved
    under the extension of their content."""
    out = tmp_path / "library.blend"
    rc, _, err, _ = run_import([str(SAMPLE_DIR), "--out", str(out), "--textures", "save", "--jobs", "2"])
    assert rc == 0, err[-2000:]
    files = sorted((tmp_path / "library_textures").iterdir())
    assert files and any(f.suffix == ".exr" for f in files)
    for f in files:
        assert f.read_bytes()[:4] == {".png": b"\x89PNG", ".exr": b"v/1\x01"}[f.suffix], f.name


SIGTERM_IN_HANDLER = """
import os, signal, sys
import bpy
from source_phong_addon import cli

def handler(*_):  # SIGTERM arrives while Blender runs one of its handlers, which swallow exceptions
    os.kill(os.getpid(), signal.SIGTERM)
    sum(range(100000))  # bytecodes: the Python-level signal handler runs in here

bpy.app.handlers.load_factory_startup_post.append(bpy.app.handlers.persistent(handler))
cli.exit_process(cli.main(["import", sys.argv[1], "--out", sys.argv[2], "--quiet"]))
"""


def test_sigterm_inside_a_blender_handler_still_stops_cleanly(tmp_path):
    """A signal handled inside a bpy.app.handlers function is sent again once it returns: the
    import stops with 143 and one line, no traceback, and writes nothing."""
    out = tmp_path / "library.blend"
    run = subprocess.run([sys.executable, "-c", SIGTERM_IN_HANDLER, str(SAMPLE_DIR), str(out)],
                         capture_output=True, text=True, cwd=REPO, timeout=600,
                         env={**os.environ, "PYTHONPATH": str(REPO)})
    assert run.returncode == 143, run.stderr[-2000:]
    assert "Traceback" not in run.stderr and "terminated" in run.stderr, run.stderr[-2000:]
    assert not out.exists() and not list(tmp_path.glob(".library.blend.*"))


def test_sigterm_inside_blender_s_own_python_is_recognised():
    """Blender's own scripts (add-on registration, operator wrappers) count as Blender's code, where
    a raised Terminated would be swallowed; this module's code does not."""
    import sys

    import bpy  # noqa: F401 - the check looks at bpy's location

    from source_phong_addon import cli

    scripts = __import__("addon_utils")
    frame = type("F", (), {"f_code": scripts.reset_all.__code__, "f_back": None})()
    assert cli._in_blender_code(frame)
    assert not cli._in_blender_code(sys._getframe())
