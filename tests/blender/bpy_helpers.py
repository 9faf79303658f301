"""Reading Blender meshes back with ``foreach_get``, for the add-on tests (no bpy import here:
the objects passed in carry it)."""
import numpy as np


def mesh_co(obj) -> np.ndarray:
    co = np.empty(3 * len(obj.data.vertices), dtype=np.float32)
    obj.data.vertices.foreach_get("co", co)
    return co.reshape(-1, 3)


def mesh_edges(obj) -> np.ndarray:
    e = np.empty(2 * len(obj.data.edges), dtype=np.int32)
    obj.data.edges.foreach_get("vertices", e)
    return e.reshape(-1, 2)


def mesh_faces(obj) -> np.ndarray:
    """Triangles ``(F, 3)``; fails if a polygon is not a triangle."""
    me = obj.data
    total = np.empty(len(me.polygons), dtype=np.int32)
    me.polygons.foreach_get("loop_total", total)
    assert np.all(total == 3), "the add-on writes triangles only"
    start = np.empty(len(me.polygons), dtype=np.int32)
    me.polygons.foreach_get("loop_start", start)
    idx = np.empty(len(me.loops), dtype=np.int32)
    me.loops.foreach_get("vertex_index", idx)
    return idx[start[:, None] + np.arange(3)]


def world_points(obj) -> np.ndarray:
    """World coordinates of ``obj``'s vertices, float64, by the formula the add-on documents
    (``co @ M[:3, :3].T + M[:3, 3]``), checked against mathutils' ``matrix_world @ co``."""
    co = mesh_co(obj).astype(np.float64)
    M = np.array(obj.matrix_world, dtype=np.float64)
    pts = co @ M[:3, :3].T + M[:3, 3]
    mw = obj.matrix_world
    ref = np.array([tuple(mw @ v.co) for v in obj.data.vertices], dtype=np.float64).reshape(-1, 3)
    scale = max(1.0, float(np.abs(pts).max()))
    np.testing.assert_allclose(pts, ref, rtol=0, atol=1e-6 * scale)
    return pts


def snapshot(obj) -> dict:
    """Everything of a source object the operator must leave alone."""
    me = obj.data
    sel = np.zeros(len(me.vertices), dtype=bool)
    me.vertices.foreach_get("select", sel)
    return {
        "name": obj.name, "data": me.name, "users": me.users,
        "matrix": np.array(obj.matrix_world), "co": mesh_co(obj).copy(),
        "edges": mesh_edges(obj).copy(), "n_polygons": len(me.polygons), "n_loops": len(me.loops),
        "select": sel, "keys": sorted(obj.keys()), "modifiers": len(obj.modifiers),
    }


def assert_unchanged(obj, before: dict) -> None:
    after = snapshot(obj)
    for key, value in before.items():
        if isinstance(value, np.ndarray):
            np.testing.assert_array_equal(after[key], value, err_msg=key)
        else:
            assert after[key] == value, key


def edge_set(edges) -> set:
    e = np.sort(np.asarray(edges, dtype=np.int64), axis=1)
    return set(map(tuple, e.tolist()))


def tri_set(faces) -> set:
    f = np.sort(np.asarray(faces, dtype=np.int64), axis=1)
    return set(map(tuple, f.tolist()))
