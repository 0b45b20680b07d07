"""Build and validate the Blender extension zip with Blender's own tool (blender_ext.py).

    python tools/build_extension.py [--out build/]

Downloads the wheels that blender_manifest.toml names into wheels/ (pinned, binary only, for
each platform in the file name), then runs ``blender_ext.py validate`` and ``build`` from the
installed bpy wheel (``bpy/<ver>/scripts/addons_core/bl_pkg/cli/blender_ext.py``).
Prints the zip's path on the last line.
"""

from __future__ import annotations

import argparse
import importlib.util
import re
import subprocess
import sys
import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
WHEEL_NAME = re.compile(r"^(?P<name>[^-]+)-(?P<version>[^-]+)-(?P<py>[^-]+)-(?P<abi>[^-]+)-(?P<plat>[^-]+)\.whl$")


def blender_ext_tool() -> Path:
    spec = importlib.util.find_spec("bpy")
    if spec is None or not spec.origin:
        sys.exit("bpy is not installed in this Python (run scripts/venv.sh first)")
    found = sorted(Path(spec.origin).parent.glob("[0-9]*.[0-9]*/scripts/addons_core/bl_pkg/cli/blender_ext.py"))
    if not found:
        sys.exit(f"blender_ext.py not found under {Path(spec.origin).parent}")
    return found[-1]


def fetch_wheels(manifest: dict) -> None:
    for rel in manifest.get("wheels", []):
        target = (REPO / rel).resolve()
        if target.exists():
            continue
        m = WHEEL_NAME.match(target.name)
        if not m:
            sys.exit(f"blender_manifest.toml: cannot read wheel file name {target.name!r}")
        target.parent.mkdir(parents=True, exist_ok=True)
        platform = m["plat"].split(".")[0]
        cmd = [
            sys.executable,
            "-m",
            "pip",
            "download",
            "-q",
            "--disable-pip-version-check",
            "--no-deps",
            "--only-binary=:all:",
            "--python-version",
            "3.11",
            "--platform",
            platform,
            "-d",
            str(target.parent),
            f"{m['name']}=={m['version']}",
        ]
        subprocess.run(cmd, check=True)
        if not target.exists():
            sys.exit(f"pip did not produce {target.name}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=REPO / "build")
    args = parser.parse_args()
    manifest = tomllib.loads((REPO / "blender_manifest.toml").read_text(encoding="utf-8"))
    fetch_wheels(manifest)
    tool = blender_ext_tool()
    subprocess.run([sys.executable, str(tool), "validate", str(REPO)], check=True)
    args.out.mkdir(parents=True, exist_ok=True)
    zip_path = args.out / f"{manifest['id']}-{manifest['version']}.zip"
    subprocess.run(
        [sys.executable, str(tool), "build", "--source-dir", str(REPO), "--output-filepath", str(zip_path)],
        check=True,
    )
    print(zip_path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
