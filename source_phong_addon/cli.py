"""Headless command line: ``source-phong <command>`` and ``python -m source_phong_addon``.

Each subcommand lives in ``source_phong_addon/commands/<name>.py`` and provides
``HELP`` (one line), ``add_arguments(parser)`` and ``run(args) -> int``.
Exit codes: 0 ok, 1 failed, 2 bad usage, 130 interrupted (SIGINT, Ctrl-C), 143 terminated
(SIGTERM), 141 the reader of our output went away (``| head``). Bad input and output errors
(``SourcePhongError``, ``OSError``) end as one ``source-phong CMD: error: ...`` line, never a
traceback; an interruption as one ``interrupted`` line.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import json
import math
import os
import signal
import sys
from collections.abc import Iterator, Sequence
from typing import IO, Any

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2
EXIT_SIGINT, EXIT_PIPE, EXIT_SIGTERM = 128 + 2, 128 + 13, 128 + 15
WORKER_ENV = "SOURCE_PHONG_WORKER"  # set in --jobs workers: the parent reports interruptions

# In the order the pipeline runs; a command whose module does not exist yet is not offered.
COMMANDS = ("inspect", "reference", "render", "compare", "report", "import", "shade")


class UsageError(Exception):
    """Bad command-line usage discovered after parsing (exit code 2)."""


class Terminated(BaseException):
    """SIGTERM, raised in the main thread so that ``finally`` blocks clean up (exit 143).

    A BaseException like KeyboardInterrupt: ``except Exception`` in a batch does not swallow it.
    """


def _on_sigterm(signum, frame) -> None:  # the signal handler signature
    if os.environ.get(WORKER_ENV):
        # a --jobs worker: its part file is the parent's to discard, so nothing needs unwinding
        os._exit(EXIT_SIGTERM)
    if _in_blender_code(frame):
        # Blender catches what Python code it calls raises (handlers, class registration) and
        # prints a traceback: raise once it has returned, from an alarm, without a thread.
        signal.signal(signal.SIGALRM, _on_sigterm)
        signal.setitimer(signal.ITIMER_REAL, 0.05)
        return
    raise Terminated()


def _in_blender_code(frame: Any) -> bool:
    """Whether ``frame`` runs inside Python that Blender called: its own scripts (add-on
    registration, operators' Python) or a function of ``bpy.app.handlers``."""
    bpy = sys.modules.get("bpy")
    if bpy is None:
        return False
    # bpy's Python package is <scripts>/modules/bpy: every script Blender ships is under <scripts>
    root = os.path.dirname(os.path.dirname(os.path.dirname(getattr(bpy, "__file__", None) or ""))) + os.sep
    handlers = getattr(getattr(bpy, "app", None), "handlers", None)
    codes = {getattr(h, "__code__", None) for name in dir(handlers)
             if isinstance(lst := getattr(handlers, name, None), list) for h in lst} if handlers else set()
    while frame is not None:
        if frame.f_code in codes or (root != os.sep and frame.f_code.co_filename.startswith(root)):
            return True
        frame = frame.f_back
    return False


def finite_json(payload: object) -> tuple[object, int]:
    """``payload`` with every non-finite float written as a string ("inf", "-inf", "nan"):
    JSON has no such numbers (``Infinity`` is not JSON). Returns (payload, how many)."""
    count = 0

    def walk(x: object) -> object:
        nonlocal count
        if isinstance(x, float) and not math.isfinite(x):
            count += 1
            return "nan" if x != x else ("inf" if x > 0 else "-inf")
        if isinstance(x, dict):
            return {k: walk(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [walk(v) for v in x]
        return x

    return walk(payload), count


def _command_module(name: str):
    try:
        return importlib.import_module(f"{__package__}.commands.{name.replace('-', '_')}_cmd")
    except ModuleNotFoundError as exc:
        if exc.name and exc.name.endswith(f"{name}_cmd"):
            return None
        raise


def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    parser = argparse.ArgumentParser(
        prog="source-phong",
        description="Valve Source Phong materials for Blender: inspect, model, render, compare.",
    )
    parser.add_argument("--version", action="version", version=f"source-phong {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        module = _command_module(name)
        if module is None:
            continue
        p = sub.add_parser(name, help=module.HELP, description=module.HELP)
        p.add_argument("--json", action="store_true", help="print machine-readable JSON")
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


_JSON_OUT: list[IO[str]] = []  # inside _json_stdout(): the real stdout, where the one JSON document goes


@contextlib.contextmanager
def _json_stdout() -> Iterator[None]:
    """With --json, stdout holds exactly one JSON document: file descriptor 1 points at stderr
    while the command runs (Blender's, Cycles' and Python's log lines all write to it), and
    ``emit`` writes to the saved descriptor."""
    sys.stdout.flush()
    try:
        real = sys.stdout.fileno() == 1
    except (AttributeError, OSError, ValueError):  # io.UnsupportedOperation: a StringIO, pytest's capsys
        real = False
    saved = os.dup(1)
    os.dup2(2, 1)
    # The document goes where stdout went: the process's own (saved) descriptor, or the Python
    # object an in-process caller put in sys.stdout.
    out = os.fdopen(os.dup(saved), "w", encoding="utf-8") if real else sys.stdout
    _JSON_OUT.append(out)
    try:
        yield
    finally:
        _JSON_OUT.remove(out)
        if real:
            out.close()
        sys.stdout.flush()
        _flush_c_stdio()  # C printf buffers (Blender's "Info: Saved ...") belong to stderr too
        os.dup2(saved, 1)
        os.close(saved)


def _flush_c_stdio() -> None:
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError, TypeError):  # no C library to reach (Windows): nothing buffered we own
        pass


def vmt_argument(path: str | os.PathLike) -> None:
    """A command's VMT file argument: not a .vmt, empty, binary or not a material is a usage
    error (exit 2), never read best-effort (core.filesystem.check_vmt_file)."""
    from .core.errors import SourcePhongError
    from .core.filesystem import check_vmt_file

    try:
        check_vmt_file(path)
    except SourcePhongError as exc:
        raise UsageError(str(exc)) from None


def emit(args: argparse.Namespace, payload: object, text: str) -> None:
    """Print ``payload`` as JSON with --json, else the human-readable ``text``."""
    if getattr(args, "json", False):
        payload, bad = finite_json(payload)
        if bad:
            note = f"{bad} non-finite number(s) written as the strings \"inf\", \"-inf\" or \"nan\""
            if isinstance(payload, dict) and isinstance(payload.get("warnings"), list):
                payload["warnings"].append(note)
            else:
                sys.stderr.write(f"source-phong: warning: {note}\n")
        out = _JSON_OUT[-1] if _JSON_OUT else sys.stdout
        json.dump(payload, out, indent=2, sort_keys=False, default=str, allow_nan=False)
        out.write("\n")
        out.flush()
    else:
        sys.stdout.write(text if text.endswith("\n") else text + "\n")


def main(argv: Sequence[str] | None = None) -> int:
    from .core.errors import SourcePhongError

    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "command", None):
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    previous = None
    if signal.getsignal(signal.SIGTERM) in (signal.SIG_DFL, None):
        try:
            previous = signal.signal(signal.SIGTERM, _on_sigterm)
        except ValueError:  # not the main thread (an embedding host): leave signals alone
            previous = None
    worker = bool(os.environ.get(WORKER_ENV))
    try:
        with _json_stdout() if getattr(args, "json", False) else contextlib.nullcontext():
            return int(args._run(args))
    except UsageError as exc:
        if getattr(args, "json", False):  # a pipeline parses stdout whatever happened
            emit(args, {"error": str(exc), "exit_code": EXIT_USAGE}, "")
        parser.exit(EXIT_USAGE, f"source-phong {args.command}: error: {exc}\n")
    except KeyboardInterrupt:
        if not worker:
            _stderr(f"source-phong {args.command}: interrupted\n")
        return EXIT_SIGINT
    except Terminated:
        if not worker:
            _stderr(f"source-phong {args.command}: terminated\n")
        return EXIT_SIGTERM
    except BrokenPipeError:
        _quiet_stdout()
        return EXIT_PIPE
    except (SourcePhongError, OSError) as exc:
        _stderr(f"source-phong {args.command}: error: {exc}\n")
        if getattr(args, "json", False):  # a --json reader gets a parseable failure too
            try:
                emit(args, {"error": str(exc), "path": getattr(exc, "path", "") or getattr(exc, "filename", "")}, "")
            except OSError:
                pass
        return EXIT_FAILED
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    return EXIT_FAILED  # pragma: no cover - parser.exit raises


def _stderr(text: str) -> None:
    try:
        sys.stderr.write(text)
        sys.stderr.flush()
    except (OSError, ValueError):  # stderr closed too: nothing left to tell
        pass


def _quiet_stdout() -> None:
    """After a broken pipe: point stdout at /dev/null so the interpreter's final flush is silent."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError):
        pass


def run() -> None:
    """The ``source-phong`` console script."""
    exit_process(main())


def exit_process(code: int) -> None:
    """Exit the process with ``code``. bpy 4.2 as a module segfaults in its exit teardown once a
    Python class was registered, turning a good run into exit 139: leave before that teardown
    (and after an interruption on every version)."""
    bpy = sys.modules.get("bpy")
    # An interrupted run leaves Blender mid-operation (e.g. inside read_factory_settings), where
    # bpy 4.5's exit teardown was seen to hang: our own clean-up ran in ``finally`` blocks already.
    interrupted = code in (EXIT_SIGINT, EXIT_SIGTERM)
    if bpy is not None and (interrupted or tuple(bpy.app.version) < (4, 3, 0)):
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):
                pass
        os._exit(code)
    try:
        sys.stdout.flush()
    except BrokenPipeError:
        _quiet_stdout()
        code = code or EXIT_PIPE
    except (OSError, ValueError):
        pass
    sys.exit(code)


if __name__ == "__main__":  # pragma: no cover
    exit_process(main())
