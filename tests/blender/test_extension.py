"""The extension as built by ``make blender-ext``: manifest, zip contents, and the operator
run from the installed zip (``bpy.ops.extensions.package_install_files``)."""
import json
import os
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

bpy = pytest.importorskip("bpy")

ROOT = Path(__file__).resolve().parents[2]
MANIFEST = ROOT / "blender_addon" / "blender_manifest.toml"


def built_zip() -> Path:
    """The zip named by ``MWST_BLENDER_EXT_ZIP`` (set by ``make test-blender``: then it must
    exist), else the one in build/blender_ext/ if any."""
    named = os.environ.get("MWST_BLENDER_EXT_ZIP")
    if named:
        path = Path(named).resolve()
        assert path.is_file(), f"MWST_BLENDER_EXT_ZIP={named} does not exist"
        return path
    found = sorted((ROOT / "build" / "blender_ext").glob("mwst_quadtree-*.zip"))
    if not found:
        pytest.skip("no extension zip: run `make blender-ext` (or `make test-blender`)")
    return found[-1]


def blender_ext_tool() -> Path:
    return Path(bpy.utils.system_resource("SCRIPTS")) / "addons_core" / "bl_pkg" / "cli" / "blender_ext.py"


def test_source_manifest():
    m = tomllib.loads(MANIFEST.read_text())
    assert m["schema_version"] == "1.0.0"
    assert m["id"] == "mwst_quadtree" and m["type"] == "add-on"
    assert tuple(int(x) for x in m["blender_version_min"].split(".")) >= (4, 2, 0)
    assert "wheels" not in m          # written by the build into its copy
    # the same tool that packs the zip accepts the source folder
    r = subprocess.run([sys.executable, str(blender_ext_tool()), "validate", str(MANIFEST.parent)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


def test_zip_contents():
    z = zipfile.ZipFile(built_zip())
    names = set(z.namelist())
    m = tomllib.loads(z.read("blender_manifest.toml").decode())
    assert m["platforms"] == ["linux-x64"]
    wheels = [w.removeprefix("./") for w in m["wheels"]]
    assert all(w in names for w in wheels), (wheels, sorted(names))
    base = [Path(w).name for w in wheels]
    assert any(b.startswith("mwst-") and b.endswith("-py3-none-any.whl") for b in base), base
    assert any(b.startswith("scipy-") and "-cp311-cp311-" in b and "x86_64" in b for b in base), base
    assert not any(b.startswith("numpy-") for b in base), "numpy comes with Blender"
    for module in ("__init__.py", "core.py", "mesh_io.py", "operators.py", "panel.py"):
        assert module in names
    assert not any("__pycache__" in n or n.endswith(".pyc") for n in names)
    own = next(w for w in wheels if Path(w).name.startswith("mwst-"))
    inner = zipfile.ZipFile(z.open(own))
    assert "ndtree/__init__.py" in inner.namelist()
    r = subprocess.run([sys.executable, str(blender_ext_tool()), "validate", str(built_zip())],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


def test_installed_zip_runs(tmp_path):
    zip_path = built_zip()
    assert zip_path.is_absolute()
    env = {k: v for k, v in os.environ.items() if k != "BLENDER_USER_RESOURCES"}
    r = subprocess.run([sys.executable, str(Path(__file__).with_name("ext_install_check.py")),
                        str(zip_path)], capture_output=True, text=True, cwd=tmp_path, env=env,
                       timeout=600)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["module"] == "bl_ext.user_default.mwst_quadtree"
    # the core runs from the wheel the extension installed, on Blender's numpy 1.x
    assert out["ndtree"].startswith(out["user"]), out["ndtree"]
    assert out["numpy"].startswith("1.")
    if out["planar"] is not None:
        assert out["planar"].startswith(out["user"]), out["planar"]
    kinds = [run[1] for run in out["runs"]]
    assert kinds[:2] == ["SPATIAL", "SPATIAL truncated"]
    assert len(kinds) == 2 + len(out["variants"])
    for _, _, n, steiner, ratio in out["runs"]:
        assert n >= 4 and steiner >= 0 and ratio > 1
