"""Install the built extension zip into a fresh Blender and run its operator.

    python ext_install_check.py ZIP      (run by test_extension.py in a subprocess)

A separate process, because the legacy add-on loaded by the other tests registers
the same operator, and so that ``ndtree`` / ``planar`` are imported from the wheel the
extension installed, not from the source tree.  Prints one JSON object; exits non-zero
(with a traceback) if a check fails.
"""
import atexit
import json
import os
import shutil
import sys
import tempfile


def main(zip_path: str) -> dict:
    user = tempfile.mkdtemp(prefix="mwst-blender-ext-")
    atexit.register(shutil.rmtree, user, ignore_errors=True)
    os.environ["BLENDER_USER_RESOURCES"] = user
    import bpy
    import numpy as np

    out = {"user": user}
    res = bpy.ops.extensions.package_install_files(filepath=zip_path, repo="user_default",
                                                   enable_on_install=True)
    assert res == {"FINISHED"}, res
    module = "bl_ext.user_default.mwst_quadtree"
    assert module in bpy.context.preferences.addons, list(bpy.context.preferences.addons.keys())
    out["module"] = module

    import ndtree
    out["ndtree"] = ndtree.__file__
    out["numpy"] = np.__version__
    try:
        import planar
        out["planar"] = planar.__file__
        variants = list(getattr(planar, "VARIANTS", ()))
    except ImportError:
        out["planar"] = None
        variants = []
    out["variants"] = variants

    def read(obj):
        co = np.empty(3 * len(obj.data.vertices), dtype=np.float32)
        obj.data.vertices.foreach_get("co", co)
        e = np.empty(2 * len(obj.data.edges), dtype=np.int32)
        obj.data.edges.foreach_get("vertices", e)
        return co.reshape(-1, 3), np.sort(e.reshape(-1, 2), axis=1)

    def world(obj):
        co, _ = read(obj)
        M = np.array(obj.matrix_world)
        return co.astype(np.float64) @ M[:3, :3].T + M[:3, 3]

    def sorted_rows(a):
        a = np.asarray(a)
        return a[np.lexsort(a.T[::-1])]

    runs = []
    bpy.ops.wm.read_homefile(app_template="")
    src = bpy.context.active_object
    pts = world(src)
    res = bpy.ops.object.mwst_triangulate(mode="SPATIAL", output="WIRE")
    assert res == {"FINISHED"}, res
    obj = bpy.context.active_object
    tri = ndtree.triangulate(pts)
    co, edges = read(obj)
    assert np.array_equal(co, tri.points.astype(np.float32))
    assert np.array_equal(sorted_rows(edges), sorted_rows(tri.edges))
    assert obj["mwst_steiner"] == tri.n_steiner
    runs.append(["cube", "SPATIAL", obj["mwst_n"], obj["mwst_steiner"], obj["mwst_ratio"]])

    bpy.ops.wm.read_homefile(app_template="")
    bpy.ops.mesh.primitive_monkey_add()
    src = bpy.context.active_object
    pts = world(src)
    res = bpy.ops.object.mwst_triangulate(mode="SPATIAL", truncate=True, merge_duplicates=True)
    assert res == {"FINISHED"}, res
    obj = bpy.context.active_object
    _, first = np.unique(pts + 0.0, axis=0, return_index=True)
    tri = ndtree.triangulate(pts[np.sort(first)], truncate=True)
    co, edges = read(obj)
    assert np.array_equal(co, tri.points.astype(np.float32))
    assert np.array_equal(sorted_rows(edges), sorted_rows(tri.edges))
    runs.append(["suzanne", "SPATIAL truncated", obj["mwst_n"], obj["mwst_steiner"], obj["mwst_ratio"]])

    for variant in variants:
        bpy.context.view_layer.objects.active = src
        res = bpy.ops.object.mwst_triangulate(mode="PLANAR", variant=variant, plane="XY",
                                              merge_duplicates=True)
        assert res == {"FINISHED"}, res
        obj = bpy.context.active_object
        runs.append(["suzanne", f"PLANAR {variant}", obj["mwst_n"], obj["mwst_steiner"],
                     obj["mwst_ratio"]])
    out["runs"] = runs
    return out


if __name__ == "__main__":
    print(json.dumps(main(sys.argv[1])))
