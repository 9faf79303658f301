"""Blender meshes <-> numpy arrays, with ``foreach_get`` / ``foreach_set`` only.

No per-vertex Python loops: every array crosses the boundary in one call, in the
dtype Blender stores (float32 coordinates, int32 indices, bool selection), so
that ``foreach_set`` takes the buffer directly.
"""
from __future__ import annotations

import bpy
import numpy as np

__all__ = ["vertex_coordinates", "vertex_selection", "new_mesh", "new_object"]


def vertex_coordinates(mesh) -> np.ndarray:
    """Local vertex coordinates ``(n, 3) float32`` of a mesh datablock."""
    co = np.empty(3 * len(mesh.vertices), dtype=np.float32)
    mesh.vertices.foreach_get("co", co)
    return co.reshape(-1, 3)


def vertex_selection(mesh) -> np.ndarray:
    """Vertex selection flags ``(n,) bool`` (as stored in Object mode)."""
    sel = np.zeros(len(mesh.vertices), dtype=bool)
    mesh.vertices.foreach_get("select", sel)
    return sel


def new_mesh(name: str, vertices, *, edges=None, faces=None):
    """A new mesh datablock from ``vertices (N, 3)``, ``edges (E, 2)`` and triangles ``faces (F, 3)``.

    Edges of the faces are derived by Blender (``update(calc_edges=True)``); explicit
    ``edges`` are for wireframes without faces.
    """
    V = np.ascontiguousarray(vertices, dtype=np.float32).reshape(-1, 3)
    mesh = bpy.data.meshes.new(name)
    mesh.vertices.add(len(V))
    mesh.vertices.foreach_set("co", V.ravel())
    if edges is not None and len(edges):
        E = np.ascontiguousarray(edges, dtype=np.int32).reshape(-1, 2)
        mesh.edges.add(len(E))
        mesh.edges.foreach_set("vertices", E.ravel())
    if faces is not None and len(faces):
        F = np.ascontiguousarray(faces, dtype=np.int32).reshape(-1, 3)
        mesh.loops.add(F.size)
        mesh.loops.foreach_set("vertex_index", F.ravel())
        mesh.polygons.add(len(F))
        mesh.polygons.foreach_set("loop_start", np.arange(0, F.size, 3, dtype=np.int32))
    mesh.update(calc_edges=faces is not None and len(faces) > 0)
    return mesh


def new_object(context, name: str, mesh, parent=None):
    """Link a new object holding ``mesh`` into the active collection (identity transform)."""
    obj = bpy.data.objects.new(name, mesh)
    context.collection.objects.link(obj)
    if parent is not None:
        obj.parent = parent
    return obj
