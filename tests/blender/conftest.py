"""Fixtures for the tests that run the add-on inside the real Blender module (``bpy``).

They need ``.venv-blender`` (``make blender-venv``: Python 3.11, ``bpy==5.0.1``,
``numpy<2``); run them with ``make test-blender``.  In any other environment the
test modules skip themselves (``pytest.importorskip("bpy")``).

Blender's user folders (preferences, add-ons, extensions) are redirected to a
temporary folder *before* ``bpy`` is imported, so nothing outside it is touched.
The add-on is loaded the legacy way: ``blender_addon/`` is linked into that
folder's ``scripts/addons/mwst_quadtree`` and enabled with ``addon_utils``.
"""
import atexit
import os
import shutil
import tempfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
ADDON_SRC = ROOT / "blender_addon"
MODULE = "mwst_quadtree"

_USER = tempfile.mkdtemp(prefix="mwst-blender-user-")
os.environ["BLENDER_USER_RESOURCES"] = _USER
atexit.register(shutil.rmtree, _USER, ignore_errors=True)
# Blender puts scripts/addons on sys.path at start-up only if it exists then.
_ADDONS = Path(_USER) / "scripts" / "addons"
_ADDONS.mkdir(parents=True)
(_ADDONS / MODULE).symlink_to(ADDON_SRC, target_is_directory=True)

try:
    import bpy
except ImportError:  # not the Blender venv: the test modules skip
    bpy = None


@pytest.fixture(scope="session")
def addon():
    """The add-on module, enabled as a legacy add-on (``bl_info``) from the source tree."""
    import addon_utils
    assert Path(bpy.utils.user_resource("SCRIPTS", path="addons")) == _ADDONS
    mod = addon_utils.enable(MODULE, default_set=True, handle_error=_raise)
    assert mod is not None, "addon_utils.enable returned None"
    assert MODULE in bpy.context.preferences.addons
    yield mod
    addon_utils.disable(MODULE, default_set=True)


def _raise(exc):
    raise exc


@pytest.fixture(autouse=True)
def fresh_scene(request):
    """Blender's factory scene (Cube, Camera, Light; the cube active) for every test."""
    if bpy is None:
        yield
        return
    bpy.ops.wm.read_homefile(app_template="")
    yield
