"""ndtree.compare3d: measures (dihedral angles, volumes), the rows, the files and the CLI."""
import csv
import io
import json
import os
import sys

import numpy as np
import pytest

import ndtree
from ndtree.experiment import compare3d as c3
from ndtree.__main__ import build_parser, main as cli_main


def _slow_dihedral(P, t):
    """Oracle: at edge (i, j), pi minus the angle between the outward normals of the two
    facets through it (the facets opposite k and l)."""
    V = P[list(t)]
    centroid = V.mean(axis=0)
    out = []
    for i, j, k, l in c3._EDGES:
        normals = []
        for opp in (k, l):
            f = [m for m in range(4) if m != opp]
            n = np.cross(V[f[1]] - V[f[0]], V[f[2]] - V[f[0]])
            if n @ (V[f[0]] - centroid) < 0:
                n = -n
            normals.append(n / np.linalg.norm(n))
        out.append(180.0 - np.degrees(np.arccos(np.clip(normals[0] @ normals[1], -1, 1))))
    return out


def test_dihedral_angles_match_the_slow_oracle():
    rng = np.random.default_rng(0)
    P = rng.random((40, 3))
    T = np.array([rng.choice(40, 4, replace=False) for _ in range(60)])
    fast = c3.dihedral_angles(P, T)
    assert fast.shape == (60, 6)
    slow = np.array([_slow_dihedral(P, t) for t in T])
    np.testing.assert_allclose(fast, slow, rtol=0, atol=1e-7)
    # the same tetrahedra with their vertices reordered: the same multiset of angles
    perm = T[:, [2, 0, 3, 1]]
    np.testing.assert_allclose(np.sort(c3.dihedral_angles(P, perm), axis=1), np.sort(fast, axis=1),
                               atol=1e-9)


@pytest.mark.parametrize("scale", [1e-150, 1.0, 1e150])
def test_dihedral_angles_and_volumes_are_scale_free(scale):
    P = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]]) * scale
    np.testing.assert_allclose(c3.dihedral_angles(P, [[0, 1, 2, 3]]),
                               [[90, 90, 90] + [np.degrees(np.arccos(1 / np.sqrt(3)))] * 3], atol=1e-10)
    # a sliver: four nearly coplanar points give angles near 0 and 180
    S = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 1e-9]]) * scale
    ang = c3.dihedral_angles(S, [[0, 1, 2, 3]])[0]
    assert ang.min() < 1e-6 and ang.max() > 180 - 1e-6
    assert c3.dihedral_angles(P, np.zeros((0, 4), int)).shape == (0, 6)


def test_tet_volumes_are_signed_determinants():
    rng = np.random.default_rng(1)
    P = rng.standard_normal((10, 3))
    T = np.array([rng.choice(10, 4, replace=False) for _ in range(20)])
    det = np.linalg.det(P[T[:, 1:]] - P[T[:, :1]]) / 6
    np.testing.assert_allclose(c3.tet_volumes(P, T), det, rtol=1e-12, atol=1e-15)


def test_helpers_dedupe_matches_hull():
    P = np.array([[0, 0, 0], [1, 0, 0], [0, 0, 0], [0, 1, 0], [-0.0, 1, 0]], float)
    Q, F, merged = c3._dedupe(P, [[0, 1, 3], [2, 1, 4], [0, 2, 1]])
    assert merged == 2 and Q.tolist() == [[0, 0, 0], [1, 0, 0], [0, 1, 0]]
    assert F.tolist() == [[0, 1, 2], [0, 1, 2]]                      # [0, 2, 1] was degenerate
    assert c3._exact_row_matches(Q, np.array([[1, 0, 0], [0.5, 0, 0], [-0.0, 0, 0]])) == 2
    cube = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    H = c3._hull_faces(cube + [[0.1 * i, 0, 0] for i in range(8)])
    a = (cube + [[0.1 * i, 0, 0] for i in range(8)])[H]
    vol = np.einsum("ij,ij->i", a[:, 0], np.cross(a[:, 1], a[:, 2])).sum() / 6
    assert vol > 0                                                    # outward


@pytest.fixture(scope="module")
def box_run(tmp_path_factory):
    pytest.importorskip("trimesh")
    out = tmp_path_factory.mktemp("box")
    mesh = c3.make_shape("box")
    res = c3.run_compare(mesh.vertices, mesh.faces, name="box", out=str(out), tetwild=False,
                         quiet=True)
    return mesh, res, out


def test_rows_on_the_box(box_run):
    mesh, res, _ = box_run
    rows = {r["method"]: r for r in res["rows"]}
    assert list(rows) == [v[0] for v in c3.NDTREE_VARIANTS] + ["scipy Delaunay"]
    assert all(r["status"] == "ok" for r in rows.values())
    assert res["input"]["mst_length"] == pytest.approx(7.0)           # 7 unit edges
    assert res["input"]["hull_volume"] == pytest.approx(1.0)
    for label, truncate, balance in c3.NDTREE_VARIANTS:
        tri = ndtree.triangulate(mesh.vertices, truncate=truncate, balance=balance)
        r = rows[label]
        assert (r["tetrahedra"], r["steiner"], r["vertices"]) == (len(tri.simplices), tri.n_steiner,
                                                                  len(tri.points))
        assert r["total_edge_length"] == pytest.approx(tri.total_edge_length, rel=1e-12)
        assert r["length_over_mst"] == pytest.approx(tri.total_edge_length / 7.0, rel=1e-12)
        assert r["volume"] == pytest.approx(tri.tree.root_size ** 3, rel=1e-12)
        ang = c3.dihedral_angles(tri.points, tri.simplices)
        assert (r["min_dihedral"], r["max_dihedral"]) == (ang.min(), ang.max())
    d = rows["scipy Delaunay"]
    assert (d["vertices"], d["steiner"], d["volume"]) == (8, 0, pytest.approx(1.0))
    assert 0 < d["min_dihedral"] <= d["max_dihedral"] < 180


def test_files_written(box_run):
    _, res, out = box_run
    assert sorted(os.listdir(out)) == ["compare3d.csv", "compare3d.json", "compare3d.png"]
    with open(out / "compare3d.csv", newline="") as fh:
        table = list(csv.DictReader(fh))
    assert tuple(table[0].keys()) == c3.COLUMNS
    assert [r["method"] for r in table] == [r["method"] for r in res["rows"]]
    assert [int(r["tetrahedra"]) for r in table] == [r["tetrahedra"] for r in res["rows"]]
    data = json.loads((out / "compare3d.json").read_text())
    assert data["rows"] == json.loads(json.dumps(res["rows"]))
    assert data["input"]["points"] == 8 and data["settings"]["tetwild"] is False
    assert (out / "compare3d.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_table_text():
    P = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    rows = [c3.measure("m", P, [[0, 1, 2, 3]], 1.0, 0.5, steiner=0, covers="x"),
            c3._empty_row("skipped one", "skipped", "line one\nline two")]
    assert rows[0]["total_edge_length"] == pytest.approx(3 + 3 * np.sqrt(2))
    assert rows[0]["volume"] == pytest.approx(1 / 6)
    text = c3.format_table(rows)
    lines = text.splitlines()
    assert lines[0].split()[:4] == ["method", "vertices", "steiner", "tets"]
    assert "skipped: line one" in lines[3] and "line two" not in text


def test_tetwild_row_on_a_small_sphere():
    pytest.importorskip("pytetwild")
    trimesh = pytest.importorskip("trimesh")
    mesh = trimesh.creation.icosphere(subdivisions=2)
    res = c3.run_compare(mesh.vertices, mesh.faces, name="ico2", quiet=True,
                         edge_length_fac=0.1)
    r = res["rows"][-1]
    assert r["method"] == "pytetwild (fTetWild)" and r["status"] == "ok", r
    assert r["covers"] == "inside mesh surface"
    assert r["volume"] == pytest.approx(res["input"]["surface_volume"], rel=0.05)
    assert 0 < r["min_dihedral"] < r["max_dihedral"] < 180
    assert 0 <= r["steiner"] <= r["vertices"]
    kept = int(r["note"].split(" of ")[0])
    assert r["vertices"] - r["steiner"] == kept


def test_tetwild_on_points_only_meshes_the_hull():
    pytest.importorskip("pytetwild")
    trimesh = pytest.importorskip("trimesh")
    # points only (no faces): fTetWild meshes their hull (fTetWild is slow on the skinny
    # hull triangles of random points; a sphere's vertices keep this test short)
    P = trimesh.creation.icosphere(subdivisions=2).vertices
    res = c3.run_compare(P, None, quiet=True, edge_length_fac=0.1)
    r = res["rows"][-1]
    assert r["status"] == "ok" and r["covers"] == "inside convex hull"
    assert r["volume"] == pytest.approx(res["input"]["hull_volume"], rel=0.05)


def test_tetwild_missing_is_skipped_with_the_extra_named(monkeypatch):
    monkeypatch.setitem(sys.modules, "pytetwild", None)
    err = io.StringIO()
    P = np.random.default_rng(3).random((12, 3))
    res = c3.run_compare(P, None, stdout=io.StringIO(), stderr=err)
    r = res["rows"][-1]
    assert r["status"] == "skipped" and 'pip install "mwst[tetwild]"' in r["note"]
    assert "mwst[tetwild]" in err.getvalue()
    assert all(x["status"] == "ok" for x in res["rows"][:-1])


def test_a_failing_peer_becomes_a_failed_row():
    P = np.random.default_rng(4).random((20, 3))
    P[:, 2] = 0.25                                        # coplanar: Qhull refuses
    res = c3.run_compare(P, None, tetwild=False, quiet=True)
    rows = {r["method"]: r for r in res["rows"]}
    assert rows["scipy Delaunay"]["status"] == "failed"
    assert "Qhull" in rows["scipy Delaunay"]["note"]
    assert rows["ndtree full/face"]["status"] == "ok"


def test_input_is_checked():
    with pytest.raises(ValueError, match="3-dimensional"):
        c3.run_compare(np.random.default_rng(0).random((10, 2)), quiet=True)
    with pytest.raises(ValueError, match="duplicate"):
        c3.run_compare(np.zeros((5, 3)), quiet=True)
    with pytest.raises(ValueError, match="faces index"):
        c3.run_compare(np.random.default_rng(0).random((5, 3)), [[0, 1, 7]], quiet=True)
    with pytest.raises(ValueError, match="unknown shape"):
        c3.make_shape("teapot")


# ---------------------------------------------------------------------------------------
# command line


def test_cli_is_registered_and_exclusive(capsys):
    parser = build_parser()
    args = parser.parse_args(["compare3d"])
    assert args.func is c3.main and args.mesh is None and args.shape is None
    with pytest.raises(SystemExit):
        parser.parse_args(["compare3d", "x.ply", "--shape", "box"])
    with pytest.raises(SystemExit):
        parser.parse_args(["compare3d", "--shape", "teapot"])


def test_cli_shape_run(tmp_path, capsys):
    pytest.importorskip("trimesh")
    status = cli_main(["compare3d", "--shape", "box", "--subdivide", "1", "--no-tetwild",
                       "--no-plot", "--out", str(tmp_path)])
    assert status == 0
    assert sorted(os.listdir(tmp_path)) == ["compare3d.csv", "compare3d.json"]
    out = capsys.readouterr().out
    assert out.startswith("box-sub1: 26 points, 48 faces")   # 8 corners + 12 edge + 6 face midpoints
    assert "ndtree truncated/full" in out and "scipy Delaunay" in out
    data = json.loads((tmp_path / "compare3d.json").read_text())
    assert data["input"]["subdivide"] == 1 and len(data["rows"]) == 5


def test_cli_mesh_files(tmp_path, capsys):
    trimesh = pytest.importorskip("trimesh")
    mesh = trimesh.creation.icosphere(subdivisions=1)
    ply = tmp_path / "ico.ply"
    mesh.export(ply)
    assert cli_main(["compare3d", str(ply), "--no-tetwild", "--no-plot", "--quiet",
                     "--out", str(tmp_path / "a")]) == 0
    data = json.loads((tmp_path / "a" / "compare3d.json").read_text())
    assert data["input"]["points"] == 42 and data["input"]["faces"] == 80
    # a tetrahedral .vtu (our own export): its points, the tetrahedra's boundary as surface
    pytest.importorskip("meshio")
    tri = ndtree.triangulate(np.random.default_rng(5).random((15, 3)))
    vtu = tri.write(tmp_path / "tri.vtu")
    P, F, info = c3.load_points(vtu)
    assert np.array_equal(P, tri.points) and info["merged_duplicates"] == 0
    np.testing.assert_array_equal(F, ndtree.export.boundary_facets(tri.simplices))
    # a missing file
    assert cli_main(["compare3d", str(tmp_path / "nope.obj"), "--quiet"]) == 1
    assert "no such mesh file" in capsys.readouterr().err
