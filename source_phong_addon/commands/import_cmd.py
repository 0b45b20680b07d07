"""``source-phong import PATHS... --out library.blend``: batch import into a .blend library.

Outputs are atomic: the library and every saved texture are written to a hidden temporary file
in the target folder (``.NAME.PID.tmp...``) and renamed into place, so a kill at any point leaves
the previous outputs intact; temporaries of a process that died are removed by the next run.
``--out`` is checked before the batch runs: it must name a ``.blend`` file that is not an input,
is either new or a library this command wrote (``LIBRARY_MARKER`` in the file), in a folder we can
write to. ``--jobs`` is capped at the CPU count; workers die with the parent.
"""

from __future__ import annotations

import argparse
import itertools
import mmap
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from .. import cluster
from ..cli import EXIT_FAILED, EXIT_OK, WORKER_ENV, UsageError, emit
from ..core.errors import SourcePhongError

# A scene property on every library this command writes: --out overwrites only files holding it.
LIBRARY_MARKER = "source_phong_library"
MIN_FREE_BYTES = 16 << 20  # less free space than this in the --out folder is refused up front
_KILL_AT = "SOURCE_PHONG_TEST_KILL_AT"  # tests: "stage[:SIGNAL]" makes this process signal itself there
_KILL_WORKER = "SOURCE_PHONG_TEST_KILL_WORKER"  # the same, for the --jobs workers


class OutputError(SourcePhongError):
    """The library or its textures cannot be written (named with the path and the reason)."""


def _stage(name: str) -> None:
    """A point the kill-at-stage tests can stop the process at (``SOURCE_PHONG_TEST_KILL_AT``)."""
    want = os.environ.get(_KILL_AT)
    if not want:
        return
    stage, _, sig = want.partition(":")
    if stage == name:
        os.kill(os.getpid(), getattr(signal, sig or "SIGKILL"))
        time.sleep(5)  # a handled signal is delivered between bytecodes; a fatal one never returns


def cpu_count() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # macOS, Windows
        return max(1, os.cpu_count() or 1)


def is_library(path: Path) -> bool:
    """A .blend this command wrote: an uncompressed .blend holding ``LIBRARY_MARKER``."""
    try:
        with open(path, "rb") as f:
            if f.read(7) != b"BLENDER":
                return False  # not a .blend, or compressed (re-saved by hand): not ours to replace
            if os.fstat(f.fileno()).st_size == 0:
                return False
            with mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as m:
                return m.find(LIBRARY_MARKER.encode()) >= 0
    except (OSError, ValueError):
        return False


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def clean_stale(folder: Path, prefix: str, suffixes: tuple[str, ...] = ()) -> None:
    """Remove our ``.NAME.PID.tmp*`` temporaries (names starting ``prefix``, ending in one of
    ``suffixes`` if given) left by processes that no longer run (a kill -9, a power cut)."""
    try:
        names = os.listdir(folder)
    except OSError:
        return
    for name in names:
        if not name.startswith(prefix) or (suffixes and not name.endswith(suffixes)):
            continue
        parts = name[len(prefix):].split(".")
        pid = next((int(parts[i]) for i in range(len(parts) - 1)
                    if parts[i].isdigit() and len(parts[i]) <= 10 and parts[i + 1].startswith("tmp")), None)
        if pid is None or pid == os.getpid() or _pid_alive(pid):
            continue
        target = folder / name
        try:
            if target.is_dir() and not target.is_symlink():
                shutil.rmtree(target)
            else:
                target.unlink()
        except OSError:
            pass


def _temp_name(target: Path, suffix: str = "") -> Path:
    return target.with_name(f".{target.name}.{os.getpid()}.tmp{suffix or target.suffix}")


def write_atomic(target: Path, data: bytes) -> None:
    """``target`` gets ``data`` whole or keeps what it had: a temporary beside it, renamed."""
    tmp = _temp_name(target)
    try:
        with open(tmp, "wb") as f:
            f.write(data)
        _stage("texture-written")
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def check_out(out: Path, inputs: list[Path], textures: str = "pack") -> None:
    """Everything about ``--out`` that can be checked before the batch runs."""
    raw = str(out)
    if not raw.strip() or raw == ".":
        raise UsageError("--out is empty: name the .blend file to write")
    if out.is_dir():
        raise UsageError(f"--out {out} names a folder: name the .blend file to write in it")
    if out.suffix.lower() != ".blend":
        raise UsageError(f"--out {out}: the library is a .blend file (name it NAME.blend)")
    target = out.resolve()
    for f in inputs:
        if f.resolve() == target:
            raise UsageError(f"--out {out} is one of the input files; refusing to overwrite it")
    if out.exists() or out.is_symlink():
        if not out.is_file():
            raise UsageError(f"--out {out} exists and is not a regular file; refusing to overwrite it")
        if not is_library(out):
            raise UsageError(
                f"--out {out} exists and is not a library this command wrote; refusing to overwrite it "
                "(remove it or choose another name)"
            )
    folder = target.parent
    if textures == "save":
        tex_folder = folder / f"{out.stem}_textures"
        if tex_folder.exists() and not tex_folder.is_dir():
            raise UsageError(f"--textures save writes into {tex_folder}, which exists and is not a folder")
        for f in inputs:
            if f.resolve().parent == tex_folder:
                raise UsageError(f"--textures save writes into {tex_folder}, which holds the input {f}")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create the folder for --out: {exc.strerror or exc}", str(folder)) from None
    if not folder.is_dir():
        raise OutputError("the folder for --out is not a folder", str(folder))
    try:
        fd, probe = tempfile.mkstemp(prefix=f".{out.name}.{os.getpid()}.tmp", dir=folder)
        try:
            os.write(fd, b"\0")
        finally:
            os.close(fd)
            os.unlink(probe)
    except OSError as exc:
        raise OutputError(f"cannot write in the folder of --out: {exc.strerror or exc}", str(folder)) from None
    try:
        free = shutil.disk_usage(folder).free
    except OSError:
        free = MIN_FREE_BYTES
    if free < MIN_FREE_BYTES:
        raise OutputError(f"only {free} bytes free in the folder of --out (at least {MIN_FREE_BYTES} needed)",
                          str(folder))
    clean_stale(folder, f".{out.name}.")
    if textures == "save":
        clean_stale(folder / f"{out.stem}_textures", ".", (".tmp.png", ".tmp.exr"))


def _mark_library() -> None:
    import bpy

    for scene in bpy.data.scenes:
        scene[LIBRARY_MARKER] = 1


def _diagnose(folder: Path, exc: BaseException) -> str:
    """Why a write failed, in plain words: Blender's own message often names the wrong cause
    (a full disk or a file-size limit reported as "No such file or directory")."""
    said = str(exc).strip().splitlines()[-1] if str(exc).strip() else type(exc).__name__
    try:
        import resource

        soft = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
        if soft != resource.RLIM_INFINITY:
            return f"the file-size limit (ulimit -f) is {soft} bytes (Blender said: {said})"
    except (ImportError, OSError, ValueError):
        pass
    try:
        free = shutil.disk_usage(folder).free
        if free < MIN_FREE_BYTES:
            return f"the disk is full ({free} bytes free) (Blender said: {said})"
    except OSError:
        pass
    if not os.access(folder, os.W_OK):
        return f"the folder {folder} is read-only (Blender said: {said})"
    return said


def _rescue(out: Path) -> str:
    """Save the batch's work, every image packed, in the system temporary folder; say where
    ("" if that fails too)."""
    import bpy

    for image in bpy.data.images:
        if image.packed_file is None and image.type == "IMAGE":
            try:
                image.pack()
            except RuntimeError:  # its file is gone: the material keeps the reference
                pass
    rescue = Path(tempfile.gettempdir()) / f"{out.stem}-recovered-{os.getpid()}.blend"
    try:
        bpy.ops.wm.save_as_mainfile(filepath=str(rescue), compress=False)
    except (OSError, RuntimeError):
        return ""
    return f"; the batch's work is saved in {rescue}"


def write_outputs(out: Path, textures: str) -> None:
    """The textures (packed, or saved beside ``out``), then the library; on failure the work is
    kept in a recovered file that the error names."""
    try:
        _store_images(out, textures)
    except OutputError as exc:
        raise OutputError(exc.message + _rescue(out), exc.path) from None
    save_library(out)


def save_library(out: Path) -> None:
    """Save the open session as ``out``: a temporary .blend in the same folder (so relative image
    paths stay right), renamed into place. If it cannot be written, the batch's work is saved in
    the system temporary folder instead and the error names that file."""
    import bpy

    _mark_library()
    tmp = _temp_name(out)
    try:
        try:
            _stage("library-start")
            # relative_remap off: image paths are already relative to out (_store_images), and after a
            # --jobs merge the open file is the first part, elsewhere
            result = bpy.ops.wm.save_as_mainfile(filepath=str(tmp), compress=False, relative_remap=False)
            if "FINISHED" not in result or not tmp.is_file():
                raise OSError(f"Blender did not write the file ({', '.join(result)})")
            _stage("library-written")
            os.replace(tmp, out)
        except (OSError, RuntimeError) as exc:
            reason = _diagnose(out.resolve().parent, exc)
            raise OutputError(f"cannot write the library: {reason}{_rescue(out)}", str(out)) from None
    finally:
        tmp.unlink(missing_ok=True)
        Path(str(tmp) + "@").unlink(missing_ok=True)  # Blender's own temporary, if a failure left it

HELP = "import VMT files or whole folders into a .blend library (materials, shared node groups, images)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    # str, not Path: Path("") is ".", which would import the working directory
    p.add_argument("paths", nargs="+", help="VMT files or folders (searched recursively); with --game or --root "
                   "also engine paths (materials/models/x.vmt) found through the game's files and VPKs")
    p.add_argument("--out", type=Path, required=True, help="the .blend file to write")
    p.add_argument("--root", action="append", default=[], type=Path, help="extra game/material root (repeatable)")
    p.add_argument("--game", type=Path, help="a game folder with gameinfo.txt")
    p.add_argument("--profile", default="sdk2013-mp")
    p.add_argument("--textures", choices=("pack", "save"), default="pack",
                   help="pack images into the .blend, or save them as PNG/EXR beside it")
    p.add_argument("--jobs", type=int, default=1, help="worker processes (each imports a shard)")
    p.add_argument("--shard", default="1/1", help="K/N: import only the K-th of N equal shares (1-based)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    cluster.add_arguments(p)


def parse_shard(text: str) -> tuple[int, int]:
    try:
        k, n = (int(x) for x in text.split("/"))
    except ValueError:
        raise UsageError(f"--shard expects K/N (e.g. 2/4), got {text!r}") from None
    if not (n >= 1 and 1 <= k <= n):
        raise UsageError(f"--shard {text}: need 1 <= K <= N")
    return k, n


def collect(paths: list[Path]) -> list[Path]:
    """The VMTs to import; a missing path, a folder without VMTs or a named file that is not a
    VMT is a usage error (exit 2), never an import of something else (core.filesystem.vmt_files)."""
    from ..core.errors import SourcePhongError
    from ..core.filesystem import vmt_files

    try:
        return vmt_files(paths)
    except SourcePhongError as exc:
        raise UsageError(str(exc)) from None


def engine_names(args: argparse.Namespace) -> list[str]:
    """The arguments that name a material by engine path, to be found through --game/--root:
    with a game given, a path that does not exist on disk."""
    if not (args.game or args.root):
        return []
    return [p for p in args.paths if p.strip() and not Path(p).exists()]


def shard_of(files: list[Path], k: int, n: int) -> list[Path]:
    """Round-robin shares: stable for a given file list, so a farm's shards never overlap."""
    return [f for i, f in enumerate(files) if i % n == k - 1]


def progress(i: int, total: int, name: str, quiet: bool) -> None:
    if quiet or total == 0:
        return
    if not sys.stderr.isatty():  # a log file gets a line per tenth, not a stream of \r
        if i == total or (i * 10 // total) != ((i - 1) * 10 // total):
            sys.stderr.write(f"[{i}/{total}] {name}\n")
        return
    width = 30
    done = int(width * i / total)
    sys.stderr.write(f"\r[{'#' * done}{'.' * (width - done)}] {i}/{total} {name[:40]:<40}")
    if i == total:
        sys.stderr.write("\n")
    sys.stderr.flush()


def run(args: argparse.Namespace) -> int:
    k, n = parse_shard(args.shard)
    if args.jobs < 1:
        raise UsageError("--jobs must be >= 1")
    if args.jobs > cpu_count():
        if not args.quiet:
            sys.stderr.write(f"--jobs {args.jobs} capped at {cpu_count()} (the CPU count)\n")
        args.jobs = cpu_count()
    engine = engine_names(args)
    all_files = collect([p for p in args.paths if p not in engine]) if len(engine) < len(args.paths) else []
    check_out(args.out, all_files, args.textures)
    files = shard_of(all_files, k, n)
    if engine and args.jobs > 1:
        raise UsageError("engine paths are imported with --jobs 1")
    if cluster.requested(args):
        summary = cluster.run_import(args, files)
    elif args.jobs > 1 and len(files) > 1:
        summary = _run_parallel(args, files)
    else:
        summary = import_files(files, args, engine=engine if k == 1 else [])
    text = [f"imported {summary['imported']} of {summary['total']} material(s) into {args.out}",
            f"{summary['warnings']} warning(s), {len(summary['failed'])} failed",
            f"{summary['seconds']:.2f} s ({summary['materials_per_s']:.1f} materials/s)"]
    for f in summary["files"]:  # what each file lost on the way: warnings, missing textures, unsupported
        notes = ([f"warning: {w}" for w in f["warnings"]] + [f"missing texture: {m}" for m in f["missing_textures"]]
                 + [f"unsupported: {u}" for u in f["unsupported"]])
        if notes:
            text.append(f"  {f['path']} ({f['material']}):")
            text += [f"    {line}" for line in notes]
    text += [f"  FAILED {f['path']}: {f['error']}" for f in summary["failed"]]
    emit(args, summary, "\n".join(text))
    return EXIT_OK if not summary["failed"] else EXIT_FAILED


def import_files(files: list[Path], args: argparse.Namespace, engine: list[str] = ()) -> dict:
    import bpy

    from ..blender import images
    from ..blender.importer import import_from_game, import_vmt, prefetch

    t0 = time.perf_counter()
    bpy.ops.wm.read_factory_settings(use_empty=True)
    failed, warnings, imported, per_file = [], 0, 0, []
    # The next files are read and decoded, and PNGs encoded, on other cores while the nodes are built.
    ahead = prefetch(files, roots=args.root, game=args.game, profile=args.profile)
    if engine:
        from ..core.filesystem import GameFileSystem
        from ..core.game_materials import MaterialFinder

        finder = MaterialFinder(GameFileSystem(roots=args.root, game=args.game))
        ahead = itertools.chain(ahead, ((name, None) for name in engine))
    with images.batch():
        for i, (path, loading) in enumerate(ahead):
            progress(i, len(files) + len(engine), getattr(path, "name", path), args.quiet)
            try:
                if loading is None:  # an engine path, found through the game's files (VPKs too)
                    result = import_from_game(path, finder, profile=args.profile, lights=[])
                else:
                    result = import_vmt(path, roots=args.root, game=args.game, profile=args.profile, lights=[],
                                        loaded=loading.result())
            except (SourcePhongError, OSError) as exc:  # a bad file is listed; a bug stops the batch
                failed.append({"path": str(path), "error": f"{type(exc).__name__}: {exc}"})
                continue
            result.material.use_fake_user = True  # a library keeps materials nobody uses yet
            imported += 1
            warnings += len(result.warnings)
            per_file.append({"path": str(path), "material": result.material.name, "warnings": list(result.warnings),
                             "missing_textures": result.missing, "unsupported": list(result.source.unsupported)})
            if imported == 1:
                _stage("batch")
    progress(len(files) + len(engine), len(files) + len(engine), "", args.quiet)
    write_outputs(args.out, args.textures)
    seconds = time.perf_counter() - t0
    return {"out": str(args.out), "total": len(files) + len(engine), "imported": imported, "warnings": warnings,
            "failed": failed, "seconds": seconds, "materials_per_s": imported / seconds if seconds else 0.0,
            "files": per_file}


def _store_images(out: Path, how: str) -> None:
    """Pack every image, or save each beside ``out``: the packed PNGs (blender.images) as they
    are, float images as OpenEXR."""
    import bpy

    folder = out.parent / f"{out.stem}_textures"
    for image in bpy.data.images:
        if image.type not in {"IMAGE", "UV_TEST"}:
            continue  # leave render results and viewers alone
        if how == "pack":
            if image.packed_file is None:
                image.pack()
            continue
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"cannot create the textures folder: {exc.strerror or exc}", str(folder)) from None
        name = bpy.path.clean_name(image.name)
        try:
            if image.packed_file is not None and image.source == "FILE":  # packed (blender.images, a worker)
                data = image.packed_file.data
                # a worker's packed float image is OpenEXR: named for what it holds, not ".png"
                target = folder / (name + (".exr" if data[:4] == b"v/1\x01" else ".png"))
                write_atomic(target, data)
                image.unpack(method="REMOVE")
            else:
                is_float = image.is_float
                image.file_format = "OPEN_EXR" if is_float else "PNG"
                target = folder / (name + (".exr" if is_float else ".png"))
                tmp = _temp_name(target)
                image.filepath_raw = str(tmp)
                try:
                    image.save()
                    _stage("texture-written")
                    os.replace(tmp, target)
                finally:
                    tmp.unlink(missing_ok=True)
        except (OSError, RuntimeError) as exc:
            raise OutputError(f"cannot save texture {image.name!r}: {_diagnose(folder, exc)}", str(folder)) from None
        image.filepath = bpy.path.relpath(str(target), start=str(out.parent.resolve()))


def _run_parallel(args: argparse.Namespace, files: list[Path]) -> dict:
    """Each worker imports one shard into its own .blend; the parent appends and de-duplicates."""
    import json

    t0 = time.perf_counter()
    jobs = min(args.jobs, len(files))
    # the shards live beside the library (same disk; a dead run's folder is cleaned by the next)
    tmp = tempfile.mkdtemp(prefix=f".{args.out.name}.{os.getpid()}.tmp", dir=args.out.resolve().parent)
    procs: list[tuple[Path, subprocess.Popen]] = []
    try:
        for j in range(jobs):
            part = Path(tmp) / f"part{j}.blend"
            cmd = shard_command(args, files, j + 1, jobs, part)
            env = {k: v for k, v in os.environ.items() if k not in (_KILL_AT, _KILL_WORKER)}
            if os.environ.get(_KILL_WORKER):
                env[_KILL_AT] = os.environ[_KILL_WORKER]
            procs.append((part, subprocess.Popen(
                cmd, stdout=subprocess.PIPE, text=True, env={**env, WORKER_ENV: "1"},
                start_new_session=True,  # Ctrl-C reaches the parent only; it stops the workers
                preexec_fn=_die_with_parent if sys.platform.startswith("linux") else None)))
        _stage("workers")
        parts = []
        for j, (part, proc) in enumerate(procs):
            out, _ = proc.communicate()
            try:
                summary = json.loads(out)  # --json: stdout is exactly one document
            except ValueError:
                summary = None
            if summary is None:  # died, not a bad input: its share is unknown, keep the old library
                how = f"signal {-proc.returncode}" if proc.returncode < 0 else f"exit status {proc.returncode}"
                raise SourcePhongError(f"worker {j + 1} of {jobs} stopped ({how}); the library was not written",
                                       str(args.out))
            parts.append((part, summary))
        return merge_parts(args, files, parts, t0)
    finally:
        _stop(procs)
        shutil.rmtree(tmp, ignore_errors=True)


def shard_command(args: argparse.Namespace, files: list[Path], k: int, n: int, part: Path) -> list[str]:
    """The command line that imports shard ``k``/``n`` of ``files`` into ``part`` (a JSON summary on stdout)."""
    cmd = [sys.executable, "-m", __package__.rsplit(".", 1)[0], "import", *map(str, files),
           "--out", str(part), "--shard", f"{k}/{n}", "--profile", args.profile,
           "--textures", "pack", "--json", "--quiet"]
    for r in args.root:
        cmd += ["--root", str(r)]
    if args.game:
        cmd += ["--game", str(args.game)]
    return cmd


def merge_parts(args: argparse.Namespace, files: list[Path], parts: list[tuple[Path, dict | None]],
                t0: float) -> dict:
    """Append the materials of each shard's .blend (``parts``: path and its JSON summary, None for a
    worker that failed), map shared groups and images back onto one, save ``args.out``."""
    import bpy

    # The first part is opened, not appended: Blender's append slows with every datablock Main
    # already holds, so the largest share of the work is the one that costs nothing.
    present = [part for part, _ in parts if part.exists()]
    if present:
        bpy.ops.wm.open_mainfile(filepath=str(present[0].resolve()))
    else:
        bpy.ops.wm.read_factory_settings(use_empty=True)
    for part in present[1:]:
        with bpy.data.libraries.load(str(part), link=False) as (src, dst):
            dst.materials = list(src.materials)
    _merge_duplicates()
    for mat in bpy.data.materials:
        mat.use_fake_user = True
    write_outputs(args.out, args.textures)
    return summarise_parts(args.out, files, parts, t0)


def summarise_parts(out: Path, files: list[Path], parts: list[tuple[Path, dict | None]], t0: float) -> dict:
    """The shards' JSON summaries as one, for the batch of ``files`` begun at ``t0``."""
    seconds = time.perf_counter() - t0
    summaries = [s for _, s in parts if s]
    failed = [f for s in summaries for f in s["failed"]]
    failed += [{"path": str(p), "error": "worker failed"} for p, s in parts if s is None]
    imported = sum(s["imported"] for s in summaries)
    return {"out": str(out), "total": len(files), "imported": imported,
            "warnings": sum(s["warnings"] for s in summaries), "failed": failed, "seconds": seconds,
            "materials_per_s": imported / seconds if seconds else 0.0,
            "files": sorted((f for s in summaries for f in s["files"]), key=lambda f: f["path"])}


def _die_with_parent() -> None:  # pragma: no cover - runs in the forked child
    """Linux: the worker gets SIGTERM when the parent dies, however it dies (prctl PDEATHSIG)."""
    import ctypes

    try:
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _stop(procs: list[tuple[Path, subprocess.Popen]]) -> None:
    """Workers still running (the parent was interrupted or failed): SIGTERM, then SIGKILL."""
    running = [p for _, p in procs if p.poll() is None]
    for p in running:
        p.terminate()
    deadline = time.monotonic() + 10
    for p in running:
        try:
            p.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
    for _, p in procs:
        if p.stdout is not None:
            p.stdout.close()


def _merge_duplicates() -> None:
    """Appending shards duplicates the datablocks they share: map each copy back onto one.

    Images are the same image when their key is (source file, colour space, size:
    blender.images.image_key), whatever their names (two textures may share a name); node groups when
    their names are, 'Name.001' being the appended copy of 'Name' (a group is named by what it
    computes). The copies' users are the materials' and groups' nodes: those are re-pointed in one
    pass and the copies removed together (ID.user_remap per copy scans all of Main each time)."""
    import bpy

    from ..blender.images import KEY

    remap: dict = {}
    first: dict = {}
    for image in bpy.data.images:
        key = image.get(KEY)
        if key is not None and first.setdefault(key, image) != image:
            remap[image] = first[key]
    by_name = {group.name: group for group in bpy.data.node_groups}
    for group in bpy.data.node_groups:
        stem, _, suffix = group.name.rpartition(".")
        if stem and suffix.isdigit() and len(suffix) == 3 and stem in by_name:
            remap[group] = by_name[stem]
    if not remap:
        return
    trees = [mat.node_tree for mat in bpy.data.materials if mat.node_tree] + list(bpy.data.node_groups)
    for tree in trees:
        for node in tree.nodes:
            image = getattr(node, "image", None)
            if image is not None and image in remap:
                node.image = remap[image]
            if node.bl_idname == "ShaderNodeGroup" and node.node_tree is not None and node.node_tree in remap:
                node.node_tree = remap[node.node_tree]
    for block, keep in remap.items():
        if block.users > int(block.use_fake_user):  # a user the pass above does not know
            block.user_remap(keep)
    bpy.data.batch_remove(list(remap))
