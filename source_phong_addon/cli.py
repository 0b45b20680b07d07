"""Headless command line: ``source-phong <command>`` and ``python -m source_phong_addon``.

Each subcommand lives in ``source_phong_addon/commands/<name>.py`` and provides
``HELP`` (one line), ``add_arguments(parser)`` and ``run(args) -> int``.
Exit codes: 0 ok, 1 failed, 2 bad usage.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import json
import os
import sys
from collections.abc import Iterator, Sequence
from typing import IO

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2

# In the order the pipeline runs; a command whose module does not exist yet is not offered.
COMMANDS = ("inspect", "reference", "render", "compare", "report", "import", "shade")


class UsageError(Exception):
    """Bad command-line usage discovered after parsing (exit code 2)."""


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
        out = _JSON_OUT[-1] if _JSON_OUT else sys.stdout
        json.dump(payload, out, indent=2, sort_keys=False, default=str)
        out.write("\n")
        out.flush()
    else:
        sys.stdout.write(text if text.endswith("\n") else text + "\n")


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "command", None):
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    try:
        with _json_stdout() if getattr(args, "json", False) else contextlib.nullcontext():
            return int(args._run(args))
    except UsageError as exc:
        if getattr(args, "json", False):  # a pipeline parses stdout whatever happened
            emit(args, {"error": str(exc), "exit_code": EXIT_USAGE}, "")
        parser.exit(EXIT_USAGE, f"source-phong {args.command}: error: {exc}\n")
    return EXIT_FAILED  # pragma: no cover - parser.exit raises


def run() -> None:
    """The ``source-phong`` console script."""
    exit_process(main())


def exit_process(code: int) -> None:
    """Exit the process with ``code``. bpy 4.2 as a module segfaults in its exit teardown once a
    Python class was registered, turning a good run into exit 139: leave before that teardown."""
    bpy = sys.modules.get("bpy")
    if bpy is not None and tuple(bpy.app.version) < (4, 3, 0):
        import os

        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    sys.exit(code)


if __name__ == "__main__":  # pragma: no cover
    exit_process(main())
