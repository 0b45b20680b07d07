"""Every function of the package reads in one screen: at most MAX_LINES lines (def line to last
line, decorators not counted), and the two modules that carry the spec's equations stay short.

ALLOWED lists the functions of blender/ and harness/ that were longer when this test was added,
with their length then: each may not grow, and an entry whose function is split (or gone) must
be removed, so the list only shrinks. core/ has no entries.
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "source_phong_addon"
MAX_LINES = 80
MAX_MODULE_LINES = {"core/model.py": 699, "core/resolve.py": 699}  # "under 700 lines each"

# (module relative to the package, qualified name) -> its length when it was allowed
ALLOWED: dict[tuple[str, str], int] = {}
ALLOWED_LAYERS = ("blender", "harness")  # the only folders an entry may name


def function_lengths(path: Path) -> dict[str, int]:
    """Qualified name ("Class.method", "outer.inner") -> lines of every function in ``path``."""
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    out: dict[str, int] = {}

    def visit(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                name = f"{prefix}{child.name}"
                if not isinstance(child, ast.ClassDef):
                    assert child.end_lineno is not None
                    out[name] = child.end_lineno - child.lineno + 1
                visit(child, name + ".")
            else:
                visit(child, prefix)

    visit(tree, "")
    return out


def package_functions() -> dict[tuple[str, str], int]:
    found = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).as_posix()
        for name, lines in function_lengths(path).items():
            found[(rel, name)] = lines
    return found


def test_the_measure_counts_def_to_last_line(tmp_path):
    src = tmp_path / "m.py"
    src.write_text("def f():\n    x = 1\n\n    return x\n\n\nclass C:\n    def g(self):\n        def h():\n"
                   "            pass\n        return h\n")
    assert function_lengths(src) == {"f": 4, "C.g": 4, "C.g.h": 2}


def test_no_function_over_the_limit():
    found = package_functions()
    assert found, f"no functions found under {PACKAGE}"
    too_long = {
        key: lines for key, lines in found.items() if lines > MAX_LINES and lines > ALLOWED.get(key, MAX_LINES)
    }
    assert not too_long, (
        f"functions over {MAX_LINES} lines (or grown past their allowed length): "
        + ", ".join(f"{rel}: {name} ({lines})" for (rel, name), lines in sorted(too_long.items()))
    )


def test_the_allow_list_only_shrinks():
    found = package_functions()
    for rel, name in ALLOWED:
        assert rel.split("/")[0] in ALLOWED_LAYERS, f"{rel}: only blender/ and harness/ may have entries"
        lines = found.get((rel, name))
        assert lines is not None and lines > MAX_LINES, (
            f"{rel}: {name} is now {lines} lines (or gone): remove its ALLOWED entry"
        )


def test_the_model_and_the_resolver_stay_short():
    for rel, limit in MAX_MODULE_LINES.items():
        lines = len((PACKAGE / rel).read_text(encoding="utf-8").splitlines())
        assert lines <= limit, f"{rel} has {lines} lines (at most {limit})"
