"""Bitwise-stable outputs: every builder, on fixed inputs, hashed.

A refactor must leave every output bitwise identical; this test proves it.  The
hashes in ``tests/golden/hashes.json`` cover the points, the simplices, the edges and
the total edge length (its float64 bits) of each case.  A deliberate change of
output updates them with ``python tests/test_golden.py --update`` and says why in
its commit message.
"""
import hashlib
import json
import pathlib
import sys

import numpy as np
import pytest

import ndtree
import planar

HASHES = pathlib.Path(__file__).with_name("golden") / "hashes.json"


def _points(n, d, seed):
    return np.random.default_rng(seed).random((n, d))


def _cases():
    """name -> zero-argument builder returning a triangulation."""
    c = {}
    for d, n in ((1, 60), (2, 80), (3, 40), (4, 8)):
        for trunc in (False, True):
            c[f"ndtree-d{d}-n{n}-truncate{trunc}"] = (
                lambda d=d, n=n, trunc=trunc: ndtree.triangulate(_points(n, d, 10 + d), truncate=trunc))
    c["ndtree-d2-full-balance"] = lambda: ndtree.triangulate(_points(50, 2, 3), balance="full")
    c["ndtree-d3-segment"] = lambda: ndtree.triangulate(
        np.sort(_points(40, 1, 4), axis=0) * [1.0, 0.6180339887, 0.4142135623], truncate=True)
    for v in planar.VARIANTS:
        n = 25 if v in ("angle-bounded", "nonobtuse") else 120
        c[f"planar-{v}-n{n}"] = lambda v=v, n=n: planar.triangulate(_points(n, 2, 7), v)
    c["planar-truncated-clustered"] = lambda: planar.triangulate(
        np.concatenate([_points(40, 2, 8) * 1e-3, _points(40, 2, 9) + 5]), "truncated")
    c["planar-delaunay"] = lambda: planar.delaunay(_points(200, 2, 11))
    c["planar-greedy"] = lambda: planar.greedy(_points(200, 2, 11))
    ang = np.sort(np.random.default_rng(12).random(14)) * 2 * np.pi
    poly = np.c_[np.cos(ang), 0.6 * np.sin(ang)]
    c["planar-mwt-polygon"] = lambda: planar.mwt_polygon(poly)
    c["planar-convex-polygon"] = lambda: planar.triangulate_convex_polygon(poly)
    c["planar-theorem7-mwt"] = lambda: planar.constructions.theorem7_mwt(12)
    c["planar-theorem8-boundary-steiner"] = lambda: planar.constructions.theorem8_boundary_steiner(
        planar.constructions.theorem8(10))
    return c


def digest(tri) -> str:
    h = hashlib.sha256()
    P = np.ascontiguousarray(tri.points, dtype=np.float64)
    S = np.ascontiguousarray(tri.simplices, dtype=np.int64)
    E = np.ascontiguousarray(tri.edges, dtype=np.int64)
    for a in (P, S, E, np.float64(tri.total_edge_length)):
        h.update(np.asarray(a).tobytes())
        h.update(str(np.shape(a)).encode())
    return h.hexdigest()


CASES = _cases()


@pytest.mark.parametrize("name", sorted(CASES))
def test_output_unchanged(name):
    want = json.loads(HASHES.read_text())
    assert name in want, f"no stored hash for {name}: run python tests/test_golden.py --update"
    tri = CASES[name]()
    assert digest(tri) == want[name], f"{name}: output changed"


def test_every_stored_case_still_runs():
    assert set(json.loads(HASHES.read_text())) == set(CASES)


if __name__ == "__main__":
    if "--update" not in sys.argv:
        sys.exit("usage: python tests/test_golden.py --update")
    HASHES.parent.mkdir(exist_ok=True)
    HASHES.write_text(json.dumps({k: digest(CASES[k]()) for k in sorted(CASES)}, indent=1) + "\n")
    print(f"wrote {len(CASES)} hashes to {HASHES}")
