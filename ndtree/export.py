"""Conversions of a :class:`~ndtree.Triangulation` to trimesh and meshio objects and files.

This module is the package's only door to trimesh and meshio; both are imported
lazily, inside the functions that need them, and a missing one raises
``ImportError`` naming the extra to install (``pip install "mwst[mesh]"``).

What each dimension becomes
---------------------------
``d == 2``
    The triangles themselves, counter-clockwise, on the plane ``z = 0``; or, when
    the triangulation carries a ``plane`` attribute ``(origin (3,), basis (2, 3))``
    (set by :func:`planar.projection.to_plane` for input that came from 3-D), back
    on that plane: ``origin + p @ basis``.  Triangles then face along
    ``cross(basis[0], basis[1])``.
``d == 3``
    The boundary surface of the tetrahedra: the triangles that are a facet of
    exactly one tetrahedron, oriented so that their normals point out of the
    tetrahedra (:func:`boundary_facets`).  For a tree triangulation this is the
    surface of the root cube, subdivided where leaves meet it.
``d == 1`` or ``d > 3``
    ``ValueError``: there is no surface to show.

Every conversion keeps *all* points in their order, so vertex ``i`` of the
result is ``tri.points[i]`` (lifted to 3-D in the 2-D case); in 3-D the interior
points are simply referenced by no face.  trimesh objects are built with
``process=False`` so trimesh neither merges nor drops any of them, and carry
:attr:`~ndtree.Triangulation.metadata` in their ``.metadata``.

File formats (:func:`write`, chosen by the extension)
-----------------------------------------------------
``.vtu``  meshio, VTK XML unstructured grid: triangle or tetra cells, float64
          points, point data ``steiner`` (1 for Steiner points, 0 for input);
``.msh``  meshio, Gmsh MSH 2.2: the same cells and point data, physical and
          geometrical tag 1 on every cell;
``.ply``  trimesh, binary PLY of the surface; trimesh stores vertices as
          float32 (about 7 significant digits), all points kept;
``.obj``  trimesh, Wavefront OBJ of the surface with enough decimals for 17
          significant digits of the largest coordinate.  OBJ readers, trimesh's
          included, drop vertices that no face uses, so a 3-D OBJ read back
          has lost the interior points and renumbered the rest; use ``.ply`` or
          ``.vtu`` where indices matter.
"""
from __future__ import annotations

import math
import os

import numpy as np

__all__ = ["surface", "lifted_points", "boundary_facets", "oriented_simplices",
           "to_trimesh", "to_path", "to_meshio", "write", "WRITE_FORMATS"]

#: extension -> (library, description), the formats :func:`write` understands.
WRITE_FORMATS = {
    ".vtu": ("meshio", "VTK XML unstructured grid (triangle or tetra cells)"),
    ".msh": ("meshio", "Gmsh MSH 2.2 (triangle or tetra cells)"),
    ".ply": ("trimesh", "PLY surface (float32 vertices)"),
    ".obj": ("trimesh", "Wavefront OBJ surface"),
}

_MESH_EXTRA = 'pip install "mwst[mesh]"'


def _require(module: str):
    """Import trimesh or meshio, or raise ImportError naming the extra."""
    try:
        return __import__(module)
    except ImportError as exc:
        raise ImportError(f"{module} is needed for this conversion but is not installed; "
                          f"install the mesh extra: {_MESH_EXTRA}  ({exc})") from exc


def _dim(tri) -> int:
    d = int(np.asarray(tri.points).shape[1])
    if d not in (2, 3):
        raise ValueError(f"only 2-D and 3-D triangulations can be exported as meshes; this one "
                         f"is {d}-dimensional")
    return d


def _plane(tri):
    """The ``(origin (3,), basis (2, 3))`` of a 2-D triangulation lifted from 3-D, or None."""
    plane = getattr(tri, "plane", None)
    if plane is None:
        return None
    origin = np.asarray(plane[0], dtype=np.float64).reshape(-1)
    basis = np.asarray(plane[1], dtype=np.float64)
    if origin.shape != (3,) or basis.shape != (2, 3):
        raise ValueError(f"tri.plane must be (origin (3,), basis (2, 3)), got shapes "
                         f"{origin.shape} and {basis.shape}")
    return origin, basis


def lifted_points(tri) -> np.ndarray:
    """All points of ``tri`` as ``(N, 3) float64``, in order.

    3-D points are returned as they are; 2-D points go to ``z = 0``, or to
    ``origin + p @ basis`` when ``tri.plane`` is set.

    Parameters
    ----------
    tri : Triangulation
        A 2-D or 3-D triangulation; ``points`` is ``(N, d) float64``, and a 2-D one
        may carry ``plane = (origin (3,), basis (2, 3))``.

    Returns
    -------
    (N, 3) float64
        A new array; row ``i`` is point ``i`` of ``tri``.

    Raises
    ------
    ValueError
        ``tri`` is not 2-D or 3-D, or ``tri.plane`` does not have those shapes.
    """
    d = _dim(tri)
    P = np.asarray(tri.points, dtype=np.float64)
    if d == 3:
        return np.array(P, copy=True)
    plane = _plane(tri)
    if plane is None:
        return np.column_stack([P, np.zeros(len(P))])
    origin, basis = plane
    return origin + P @ basis


def oriented_simplices(points, simplices) -> np.ndarray:
    """``simplices`` with every row positively oriented (decided exactly).

    Rows with ``det(p1 - p0, ..., pd - p0) < 0`` get their first two vertices
    swapped; degenerate (zero-volume) rows raise ``ValueError`` naming them.

    Parameters
    ----------
    points : (N, d) array_like of float64
        The vertex coordinates.
    simplices : (m, d+1) array_like of int
        Vertex ids into ``points``; not modified.

    Returns
    -------
    (m, d+1) intp
        A copy of ``simplices`` with every row positively oriented.

    Raises
    ------
    ValueError
        Some simplices have zero volume (their rows are named).
    """
    from .predicates import simplex_orientation

    S = np.array(simplices, dtype=np.intp, copy=True)
    if len(S) == 0:
        return S
    sign = simplex_orientation(np.asarray(points, dtype=np.float64)[S])
    flat = np.flatnonzero(sign == 0)
    if flat.size:
        from ._input import format_rows
        raise ValueError(f"degenerate (zero-volume) simplices in rows {format_rows(flat)}")
    neg = sign < 0
    S[neg, 0], S[neg, 1] = S[neg, 1], S[neg, 0].copy()
    return S


#: For a positively oriented tetrahedron (0, 1, 2, 3), its four facets ordered
#: so that each normal (right-hand rule) points away from the opposite vertex.
_OUTWARD_FACETS = np.array([[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]])


def boundary_facets(tets) -> np.ndarray:
    """The facets of exactly one tetrahedron, ``(F, 3) intp``, oriented outward.

    ``tets`` must be positively oriented (:func:`oriented_simplices`); the
    facets are then wound so that their right-hand normals point out of their
    tetrahedron.  In a proper tetrahedral complex these facets form a closed
    surface (every edge in an even number of them): the boundary of a boundary
    is empty.

    Parameters
    ----------
    tets : (m, 4) array_like of int
        Positively oriented tetrahedra, vertex ids.

    Returns
    -------
    (F, 3) intp
        The facets that belong to exactly one tetrahedron, in tetrahedron order
        (within a tetrahedron, the facet opposite its vertex 0 first, then those
        opposite vertices 1, 2, 3), each wound outward.

    Examples
    --------
    >>> boundary_facets(np.array([[0, 1, 2, 3]])).tolist()
    [[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]]
    >>> boundary_facets(np.array([[0, 1, 2, 3], [1, 0, 2, 4]])).tolist()  # facet 0 1 2 is shared
    [[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 4], [1, 4, 2], [1, 0, 4]]
    """
    T = np.asarray(tets, dtype=np.intp).reshape(-1, 4)
    if len(T) == 0:
        return np.empty((0, 3), dtype=np.intp)
    F = T[:, _OUTWARD_FACETS].reshape(-1, 3)          # (4m, 3), tet-major
    key = np.sort(F, axis=1)
    # group equal vertex sets; a facet shared by two tets appears twice
    order = np.lexsort(key.T[::-1])
    k = key[order]
    new = np.concatenate([[True], np.any(k[1:] != k[:-1], axis=1)])
    group = np.cumsum(new) - 1
    counts = np.bincount(group)
    once = np.zeros(len(F), dtype=bool)
    once[order] = counts[group] == 1
    return F[once]


def surface(tri):
    """``(vertices (N, 3) float64, faces (F, 3) intp)``: what the meshes show.

    2-D: all triangles, counter-clockwise (lifted as in :func:`lifted_points`);
    3-D: :func:`boundary_facets` of the tetrahedra.  ``vertices`` holds every
    point of ``tri`` in order.

    Parameters
    ----------
    tri : Triangulation
        A 2-D or 3-D triangulation.

    Returns
    -------
    vertices : (N, 3) float64
        All points of ``tri`` (:func:`lifted_points`).
    faces : (F, 3) intp, C-contiguous
        The triangles (2-D) or the outward boundary facets (3-D), ids into ``vertices``.

    Raises
    ------
    ValueError
        ``tri`` is not 2-D or 3-D, ``tri.plane`` has the wrong shapes, or
        ``tri`` has zero-volume simplices.
    """
    d = _dim(tri)
    V = lifted_points(tri)
    S = oriented_simplices(tri.points, tri.simplices)
    faces = S if d == 2 else boundary_facets(S)
    return V, np.ascontiguousarray(faces, dtype=np.intp)


def _metadata(tri) -> dict:
    meta = getattr(tri, "metadata", None)
    return dict(meta) if meta is not None else {}


def to_trimesh(tri):
    """A ``trimesh.Trimesh`` of :func:`surface`, built with ``process=False``.

    Vertex ``i`` is point ``i`` of ``tri``; ``.metadata`` holds ``tri.metadata``.

    Parameters
    ----------
    tri : Triangulation
        A 2-D or 3-D triangulation.

    Returns
    -------
    trimesh.Trimesh
        Vertices and faces as :func:`surface` gives them.

    Raises
    ------
    ImportError
        trimesh is not installed (``pip install "mwst[mesh]"``).
    ValueError
        As :func:`surface`.
    """
    trimesh = _require("trimesh")
    V, F = surface(tri)
    return trimesh.Trimesh(vertices=V, faces=F, process=False, metadata=_metadata(tri))


def to_path(tri):
    """The edges of ``tri`` as one ``Line`` entity each, in ``tri.edges`` order.

    A ``trimesh.path.Path2D`` for a 2-D triangulation (its own coordinates), a
    ``trimesh.path.Path3D`` in 3-D and for a 2-D triangulation with a ``plane``
    (lifted back onto it).  Built with ``process=False``: all points kept, in order.

    Parameters
    ----------
    tri : Triangulation
        A 2-D or 3-D triangulation; ``tri.edges`` is ``(E, 2) intp``.

    Returns
    -------
    trimesh.path.Path2D or trimesh.path.Path3D
        ``E`` ``Line`` entities; ``.metadata`` holds ``tri.metadata``.

    Raises
    ------
    ImportError
        trimesh is not installed (``pip install "mwst[mesh]"``).
    ValueError
        ``tri`` is not 2-D or 3-D, or ``tri.plane`` has the wrong shapes.
    """
    _require("trimesh")
    from trimesh.path import Path2D, Path3D
    from trimesh.path.entities import Line

    d = _dim(tri)
    E = np.asarray(tri.edges, dtype=np.intp)
    entities = [Line(points=e) for e in E]
    if d == 2 and _plane(tri) is None:
        return Path2D(entities=entities, vertices=np.array(tri.points, dtype=np.float64),
                      process=False, metadata=_metadata(tri))
    return Path3D(entities=entities, vertices=lifted_points(tri), process=False,
                  metadata=_metadata(tri))


def to_meshio(tri):
    """A ``meshio.Mesh``: ``"triangle"`` cells in 2-D, ``"tetra"`` cells in 3-D.

    Points are all points of ``tri`` as ``(N, 3)`` (2-D lifted as in
    :func:`lifted_points`), cells are ``tri.simplices`` positively oriented, and
    point data ``steiner`` is 1 on Steiner points and 0 on input points.

    Parameters
    ----------
    tri : Triangulation
        A 2-D or 3-D triangulation.

    Returns
    -------
    meshio.Mesh
        Points ``(N, 3) float64``, one cell block of ``(m, d+1) intp``, point data
        ``steiner`` ``(N,) uint8``.

    Raises
    ------
    ImportError
        meshio is not installed (``pip install "mwst[mesh]"``).
    ValueError
        ``tri`` is not 2-D or 3-D, or has zero-volume simplices.
    """
    meshio = _require("meshio")
    d = _dim(tri)
    S = oriented_simplices(tri.points, tri.simplices)
    steiner = np.zeros(len(tri.points), dtype=np.uint8)
    steiner[int(tri.n_input):] = 1
    return meshio.Mesh(lifted_points(tri), [("triangle" if d == 2 else "tetra", S)],
                       point_data={"steiner": steiner})


def _obj_digits(V) -> int:
    """Decimals for OBJ's fixed-point text: 17 significant digits of the largest coordinate."""
    big = float(np.abs(V).max()) if V.size else 0.0
    if not big > 0:
        return 17
    return int(min(340, max(8, 16 - math.floor(math.log10(big)))))


def write(tri, path) -> str:
    """Write ``tri`` to ``path``; the format follows the extension (:data:`WRITE_FORMATS`).

    ``.vtu`` and ``.msh`` (meshio) hold the simplices; ``.ply`` and ``.obj``
    (trimesh) hold :func:`surface`.  Returns the path written.  An unknown
    extension raises ``ValueError`` listing the supported ones.

    Parameters
    ----------
    tri : Triangulation
        A 2-D or 3-D triangulation.
    path : str or os.PathLike
        The file to write; its extension (any case) picks the format.

    Returns
    -------
    str
        ``path`` as a string.

    Raises
    ------
    ValueError
        An unknown extension (the supported ones are listed), a triangulation
        that is not 2-D or 3-D, or zero-volume simplices.
    ImportError
        The library the format needs (meshio or trimesh) is not installed.
    """
    path = os.fspath(path)
    ext = os.path.splitext(path)[1].lower()
    if ext not in WRITE_FORMATS:
        raise ValueError(f"cannot write {path!r}: unknown extension {ext!r}; supported: "
                         + ", ".join(f"{e} ({lib}: {what})"
                                     for e, (lib, what) in WRITE_FORMATS.items()))
    _dim(tri)
    if ext in (".vtu", ".msh"):
        meshio = _require("meshio")
        mesh = to_meshio(tri)
        if ext == ".msh":
            ones = [np.ones(len(c.data), dtype=np.int32) for c in mesh.cells]
            mesh.cell_data = {"gmsh:physical": ones, "gmsh:geometrical": [o.copy() for o in ones]}
            meshio.write(path, mesh, file_format="gmsh22")
        else:
            meshio.write(path, mesh, file_format="vtu")
        return path
    mesh = to_trimesh(tri)
    if ext == ".obj":
        mesh.export(path, file_type="obj", digits=_obj_digits(mesh.vertices),
                    include_normals=False)
    else:
        mesh.export(path, file_type="ply")
    return path
