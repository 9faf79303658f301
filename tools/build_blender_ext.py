#!/usr/bin/env python3
"""Build the Blender extension zip of ``blender_addon/`` with its wheels.

    .venv-blender/bin/python tools/build_blender_ext.py      (what ``make blender-ext`` runs)

Steps (each one a plain command, printed as it runs):

1. copy ``blender_addon/`` to ``<out>/src/mwst_quadtree/`` (the source tree stays clean);
2. ``pip wheel --no-deps .`` -- this project's wheel (``ndtree``, ``planar``) into ``wheels/``;
3. ``pip download scipy==V --only-binary=:all: --python-version 3.11 --platform ...`` --
   the scipy wheel for Blender's Python (CPython 3.11, linux-x64).  ``V`` defaults to the
   scipy installed next to this interpreter, which pip resolved against ``numpy<2`` as
   Blender ships it; numpy itself is not bundled (Blender has it);
4. write ``platforms`` and ``wheels = [...]`` into the copied ``blender_manifest.toml``;
5. ``blender_ext.py build`` and ``blender_ext.py validate`` -- Blender's own tool, found at
   ``bpy.utils.system_resource('SCRIPTS')/addons_core/bl_pkg/cli/blender_ext.py`` of the
   ``bpy`` module installed for ``--python``.

Prints the path of the zip as its last line.
"""
from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import zipfile
from importlib import metadata
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ADDON = ROOT / "blender_addon"
EXT_ID = "mwst_quadtree"
# Blender 4.2 - 5.x on Linux: CPython 3.11, glibc >= 2.28 (manylinux_2_28); older
# manylinux2014 wheels are accepted too.
PYTHON_VERSION = "3.11"
PLATFORM_TAGS = ("manylinux_2_28_x86_64", "manylinux2014_x86_64")
BLENDER_PLATFORM = "linux-x64"


def sh(cmd, **kw):
    print("+", " ".join(str(c) for c in cmd), flush=True)
    subprocess.run([str(c) for c in cmd], check=True, **kw)


def blender_ext_tool(python: str) -> Path:
    """Path of ``blender_ext.py`` inside the ``bpy`` module that ``python`` imports."""
    with tempfile.TemporaryDirectory(prefix="mwst-bpy-") as tmp:
        env = dict(os.environ, BLENDER_USER_RESOURCES=tmp)
        out = subprocess.run(
            [python, "-c", "import bpy; print(bpy.utils.system_resource('SCRIPTS'))"],
            check=True, capture_output=True, text=True, env=env)
    scripts = Path(out.stdout.strip().splitlines()[-1])
    tool = scripts / "addons_core" / "bl_pkg" / "cli" / "blender_ext.py"
    if not tool.is_file():
        raise SystemExit(f"blender_ext.py not found at {tool}")
    return tool


def default_scipy_version(python: str) -> str:
    if Path(python).resolve() == Path(sys.executable).resolve():
        return metadata.version("scipy")
    out = subprocess.run([python, "-c", "import importlib.metadata as m; print(m.version('scipy'))"],
                         check=True, capture_output=True, text=True)
    return out.stdout.strip()


def manifest_with_wheels(text: str, wheels: list[str], platforms: list[str]) -> str:
    """``text`` with ``platforms`` and ``wheels`` inserted before the first table header
    (TOML top-level keys must precede tables)."""
    if re.search(r"^\s*(wheels|platforms)\s*=", text, flags=re.M):
        raise SystemExit("blender_manifest.toml already sets wheels/platforms; the build writes them")
    block = ("platforms = [" + ", ".join(f'"{p}"' for p in platforms) + "]\n"
             "wheels = [\n" + "".join(f'  "{w}",\n' for w in wheels) + "]\n\n")
    m = re.search(r"^\[", text, flags=re.M)
    at = m.start() if m else len(text)
    return text[:at] + block + text[at:]


def check_project_wheel(path: Path) -> None:
    names = zipfile.ZipFile(path).namelist()
    if "ndtree/__init__.py" not in names:
        raise SystemExit(f"{path.name} does not contain ndtree/: check [tool.setuptools] in pyproject.toml")
    if "planar/__init__.py" not in names:
        print(f"warning: {path.name} does not contain planar/ (pyproject.toml [tool.setuptools] packages); "
              "the extension's 2-D modes will report that planar is missing", flush=True)


def build(out: Path, python: str, scipy_version: str | None) -> Path:
    src = out / "src" / EXT_ID
    if (out / "src").exists():
        shutil.rmtree(out / "src")
    shutil.copytree(ADDON, src, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.zip"))
    wheels = src / "wheels"
    wheels.mkdir()

    sh([python, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w", wheels, ROOT])
    own = sorted(wheels.glob("mwst-*.whl"))
    if len(own) != 1:
        raise SystemExit(f"expected one mwst wheel in {wheels}, found {[p.name for p in own]}")
    check_project_wheel(own[0])

    version = scipy_version or default_scipy_version(python)
    cmd = [python, "-m", "pip", "download", f"scipy=={version}", "--only-binary=:all:", "--no-deps",
           "--python-version", PYTHON_VERSION, "--implementation", "cp",
           "--abi", "cp" + PYTHON_VERSION.replace(".", ""), "--quiet", "-d", wheels]
    for tag in PLATFORM_TAGS:
        cmd += ["--platform", tag]
    sh(cmd)
    found = sorted(p.name for p in wheels.glob("*.whl"))
    if not any(n.startswith("scipy-") for n in found):
        raise SystemExit(f"no scipy wheel downloaded into {wheels}")

    manifest = src / "blender_manifest.toml"
    manifest.write_text(manifest_with_wheels(manifest.read_text(), [f"./wheels/{n}" for n in found],
                                             [BLENDER_PLATFORM]))

    tool = blender_ext_tool(python)
    for old in out.glob(f"{EXT_ID}-*.zip"):
        old.unlink()
    sh([python, tool, "build", "--source-dir", src, "--output-dir", out])
    zips = sorted(out.glob(f"{EXT_ID}-*.zip"))
    if len(zips) != 1:
        raise SystemExit(f"expected one {EXT_ID}-*.zip in {out}, found {[z.name for z in zips]}")
    sh([python, tool, "validate", zips[0]])
    return zips[0]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "build" / "blender_ext",
                    help="output folder (default build/blender_ext)")
    ap.add_argument("--python", default=sys.executable,
                    help="interpreter with bpy installed, used for pip and blender_ext.py "
                         "(default: this one)")
    ap.add_argument("--scipy-version", default=None,
                    help="scipy version to bundle (default: the one installed for --python)")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    zip_path = build(args.out.resolve(), args.python, args.scipy_version)
    print(zip_path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
