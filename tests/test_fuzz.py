"""Property-based fuzzing of every triangulation entry point (hypothesis).

Inputs are recipes (``datasets.compose``): random points plus exact dyadic
fractions on grid lines and root faces, ulp neighbours, nested clusters at
scales 1e-1 .. 1e-12, points 10^-1 .. 10^-17 from others, points just off the
segments between others (1e-1 .. 1e-300), separations of 1e-300, duplicates;
scaled by powers of two into subnormals or near overflow, scaled and offset by
arbitrary floats, mirrored;
handed over as float64, float32 or int64, in C, Fortran, strided, read-only or
list form.  Each output is judged by the validator.

The property (:func:`judge`): the call either returns a triangulation with
``check(tri, pts) == []``, input rows ``tri.points[:n]`` bitwise equal to the input
as float64, the input itself unchanged bitwise (values and flags), and ``edges``,
``edge_lengths`` and ``total_edge_length`` equal to what the simplices give; or it
raises a ``ValueError`` whose message is one of the documented refusals, for an
input that truly is invalid or unrepresentable:

=================  ====================================================================
refusal            accepted only when
=================  ====================================================================
duplicate          two rows are equal as float64 (-0.0 == 0.0); the message must name
                   the first such pair ``rows i and j`` (smallest j, then its i)
non-finite         a row holds inf or nan (float32 overflow of a finite float64)
at least k points  fewer than k rows: k = 2, and 3 for Delaunay and greedy (a
                   triangulation without Steiner points needs a triangle)
overflow           the root box does not fit float64: an extent, or lowest corner plus
                   side, beyond the largest float (planar: lowest corner plus four
                   diameters, room for the rotated root row)
too close          without truncation, two points whose Chebyshev distance is below
                   2^12 ulps of the largest coordinate magnitude M (the deepest cell
                   float64 resolves, ``ndtree.tree.max_resolvable_level``, spans 2^4
                   ulps times 2^(template resolution <= 5) and the pair may need two
                   levels more); the named pair must be within 2^14 ulps.  planar
                   allows a factor n more (angle-bounded's rows of n squares need
                   ceil(log2 n) levels more, Theorem 4)
too small          the side of the root box is below 2^(12 + ceil(log2 n)) ulps of M:
                   float64 cannot resolve the truncation floor (Section 3.1) there
collinear          planar basic, Delaunay and greedy only: all points on one line
                   (exact rational test), or, for "nearly collinear", hull area below
                   1e-7 squared diameters (so the hull's width is below 2e-7 of the
                   diameter, against the documented 1e-7)
memory             ValueError or MemoryError stating a need of at least 1 GiB (these
                   inputs are small)
subnormal          Steiner points "below float64's normal range": every coordinate is
                   below 2^(-1022 + 64 + ceil(log2 n)) in magnitude, so grid points a
                   few dozen levels down need bits below 2^-1074 (``ndtree._scale``
                   builds exactly at a power-of-two scale and refuses what it cannot
                   map back)
=================  ====================================================================

Any other exception, a wrong result, or more than ``TIMEOUT`` seconds (SIGALRM) is a
failure.  Profiles (tests/conftest.py): ``ci`` derandomised and short, ``fuzz`` long
(``make fuzz``); ``--hypothesis-show-statistics`` prints the per-category counts
(hypothesis ``event``), and ``FUZZ_STATS=path`` writes them as JSON.  The minimised
failures found so far are fixed examples (:func:`test_fuzz_finding`).
"""
from __future__ import annotations

import collections
import contextlib
import copy
import json
import math
import os
import re
import signal
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import (HealthCheck, Phase, currently_in_test_context, event, given, reject, settings,
                        strategies as st)

import datasets
import ndtree
import planar

#: per-category example counts of this session (written to $FUZZ_STATS after each test)
COUNTS = collections.Counter()

FMAX = np.longdouble(np.finfo(np.float64).max)
#: seconds an example may run before it counts as a hang
TIMEOUT = 120
#: examples per test, as fractions of the profile's ``max_examples``
WEIGHT = {"nd": 0.5, "nd_high": 0.3, "planar": 1.0, "planar_slow": 0.3, "baseline": 0.5, "improve": 0.3,
          "improve_slow": 0.05}
#: leaves a tree in d dimensions may have before the example is outside the time budget
#: (d = 5 leaves carry ~300 simplices each; the ``fuzz`` profile raises this fourfold)
LEAF_BUDGET = {1: 10**6, 2: 20000, 3: 3000, 4: 300, 5: 60}
BUDGET_FACTOR = 4 if settings.default.max_examples > 100 else 1


def examples(kind):
    return max(1, int(round(settings.default.max_examples * WEIGHT[kind])))


def fuzz_settings(kind, deadline):
    # no explain phase: it reruns the failing example line by line (minutes in 5-D)
    return settings(max_examples=examples(kind), deadline=deadline * 1000,
                    phases=[Phase.explicit, Phase.reuse, Phase.generate, Phase.target, Phase.shrink],
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much,
                                           HealthCheck.data_too_large])


def count(label):
    """hypothesis ``event`` (shown by --hypothesis-show-statistics) and a session counter."""
    if currently_in_test_context():
        event(label)
    COUNTS[f"{CASE[0]} | {label}"] += 1


CASE = ["?"]   # the entry point and options the current example runs


@pytest.fixture(autouse=True)
def _write_counts():
    """After every test (so an interrupted long run keeps what it counted)."""
    yield
    path = os.environ.get("FUZZ_STATS")
    if path:
        with open(path, "w", encoding="utf-8") as fh:
            json.dump(dict(sorted(COUNTS.items())), fh, indent=1)


# --- strategies --------------------------------------------------------------------------

seeds = st.integers(0, 2**16)
COMPONENTS = st.one_of(
    st.tuples(st.just("uniform"), st.integers(1, 8), seeds),
    st.tuples(st.just("dyadic"), st.integers(1, 6), st.integers(0, 12), seeds),
    st.tuples(st.just("faces"), st.integers(1, 4), seeds),
    st.tuples(st.just("ulp"), st.integers(1, 4), st.integers(1, 3), seeds),
    st.tuples(st.just("cluster"), st.integers(1, 2), st.integers(1, 12), seeds),
    st.tuples(st.just("near"), st.integers(1, 3), st.integers(1, 17), seeds),
    st.tuples(st.just("edge"), st.integers(1, 3), st.sampled_from([1, 5, 10, 14, 17, 20, 300]), seeds),
    st.tuples(st.just("sep300"), st.integers(1, 3)),
    st.tuples(st.just("dup"), st.integers(1, 2), seeds),
)
TRANSFORMS = st.one_of(
    st.tuples(st.just("scale2"), st.sampled_from([-1074, -1060, -1040, -1022, -600, -40, 40, 600,
                                                  1000, 1020, 1022, 1023])),
    st.tuples(st.just("scale"), st.sampled_from([1e-7, 3.7e5, 1e-300, 1.7e308, 0.1, 3.0])),
    st.tuples(st.just("offset"), st.sampled_from([0.5, -1.0, 1e5, -1e15, 1e-300, 1e300])),
    st.tuples(st.just("mirror"), st.integers(1, 31)),
)


@st.composite
def inputs(draw, d, max_rows=None):
    """(raw input as handed over, its float64 rows, recipe)."""
    base = draw(st.tuples(st.just("uniform"), st.integers(2, 8), seeds))
    comps = draw(st.lists(COMPONENTS, max_size=3))
    trans = draw(st.lists(TRANSFORMS, max_size=2))
    recipe = tuple([base] + comps + trans)
    P = datasets.compose(recipe, d)
    if max_rows is not None and len(P) > max_rows:
        P = P[:max_rows]
    dtype = draw(st.sampled_from(["float64"] * 6 + ["float32", "int64"]))
    layout = draw(st.sampled_from(["C", "C", "C", "F", "strided", "readonly", "list"]))
    raw = datasets.as_input(P, dtype, layout)
    for c in recipe:
        count(f"component {c[0]}")
    count(f"dtype {dtype}")
    count(f"layout {layout}")
    with np.errstate(all="ignore"):
        as64 = np.asarray(raw).astype(np.float64) if len(P) else np.zeros((0, d))
    return raw, as64.reshape(-1, d), recipe


# --- what the input truly is -------------------------------------------------------------

def first_duplicate(P):
    """Smallest j with an equal earlier row, and the first such row i; None if none."""
    Q = P + 0.0
    for j in range(1, len(Q)):
        eq = np.flatnonzero(np.all(Q[:j] == Q[j], axis=1))
        if len(eq):
            return int(eq[0]), j
    return None


def spacing_of(P, extra=0.0):
    """ulp of the largest magnitude the root box reaches (as float64)."""
    L = P.astype(np.longdouble)
    side = (L.max(0) - L.min(0)).max()
    M = min(float(np.abs(L).max() + side + extra), float(FMAX))
    with np.errstate(over="ignore"):           # the ulp of the largest float is inf
        return float(np.spacing(M))


def chebyshev_closest(P):
    L = P.astype(np.longdouble)
    D = np.abs(L[:, None, :] - L[None, :, :]).max(axis=2)
    D[np.diag_indices(len(P))] = np.inf
    return float(D.min()) if len(P) > 1 else math.inf


def facts(P, planar_input=False, min_points=2):
    """Which refusals the float64 rows ``P`` justify (see the module docstring)."""
    n = len(P)
    out = {"few": n < min_points, "min_points": min_points, "nonfinite": not np.isfinite(P).all()}
    out["dup"] = first_duplicate(P) if not out["nonfinite"] else None
    if out["few"] or out["nonfinite"]:
        return out
    L = P.astype(np.longdouble)
    lo, hi = L.min(0), L.max(0)
    side = (hi - lo).max()
    reach = np.abs(lo).max() + side
    if planar_input:
        diam = np.sqrt(((L[:, None, :] - L[None, :, :]) ** 2).sum(axis=2)).max()
        reach = np.abs(L).max() + 4 * diam
    out["overflow"] = bool(side > FMAX or reach > FMAX)
    out["scale_rounds"] = scale_rounds(P)
    out["subnormal"] = bool(np.abs(L).max() < np.ldexp(np.longdouble(1), -1022 + 64 + max(0, (n - 1).bit_length())))
    ulp = spacing_of(P)
    levels = max(0, (n - 1).bit_length())
    out["ulp"] = ulp
    out["closest"] = chebyshev_closest(P)
    factor = 2.0 ** levels if planar_input else 1.0
    out["too_close"] = out["closest"] < 2.0**12 * ulp * factor
    out["too_small"] = float(side) < 2.0 ** (12 + levels) * ulp
    if planar_input:
        # planar's Steiner points on the hull are rounded by ulps of the magnitude: where
        # 64 of them exceed 2**-30 of the extent the result is validated, and refused
        out["far"] = bool(64 * float(np.spacing(float(np.abs(L).max()))) > 2.0**-30 * float(side))
        out["collinear"] = exactly_collinear(P)
        out["nearly_collinear"] = out["collinear"] or thin_hull(P)
    return out


def scale_rounds(P):
    """Whether bringing the largest magnitude down to 2**128 (the documented safe range)
    takes some nonzero coordinate below float64's normal range, where it may round."""
    mag = float(np.abs(P).max())
    if not mag > 2.0**128:
        return False
    e = 128 - math.frexp(mag)[1]
    tiny = np.abs(P[P != 0])
    return bool(tiny.size and tiny.min() < 2.0 ** (-1022 - e))


def exactly_collinear(P):
    F = [[Fraction(float(x)) for x in row] for row in P]
    (x0, y0) = F[0]
    far = max(F, key=lambda r: abs(r[0] - x0) + abs(r[1] - y0))
    ux, uy = far[0] - x0, far[1] - y0
    return all(ux * (y - y0) - uy * (x - x0) == 0 for x, y in F)


def thin_hull(P):
    """Hull area below 1e-7 squared diameters (exact hull, long-double area)."""
    L = P.astype(np.longdouble)
    scale = np.abs(L).max()
    L = L / scale
    diam2 = ((L[:, None, :] - L[None, :, :]) ** 2).sum(axis=2).max()
    H = L[planar.convex_hull_ccw(P)]
    if len(H) < 3:
        return True
    area = 0.5 * abs(np.sum(H[:, 0] * np.roll(H[:, 1], -1) - np.roll(H[:, 0], -1) * H[:, 1]))
    return bool(area < 1e-7 * diam2)


REFUSALS = [  # (reason, pattern) in the order messages are classified
    ("dup", r"duplicate"),
    ("nonfinite", r"non-finite"),
    ("few", r"at least \d+ points"),
    ("memory", r"GiB|bytes|memory"),
    ("scale_rounds", r"exact scale would round"),
    ("far", r"too far from the origin for their extent"),
    ("overflow", r"overflow|beyond float64's largest"),
    ("subnormal", r"below float64's normal range"),
    ("too_close", r"too close"),
    ("too_small", r"too small relative|cannot resolve|resolve even one split"),
    ("nearly_collinear", r"nearly collinear"),
    ("collinear", r"collinear"),
]


def judge_refusal(exc, f, *, truncate):
    """Assert that ValueError/MemoryError ``exc`` is a documented refusal the input justifies."""
    msg = str(exc)
    for reason, pattern in REFUSALS:
        if re.search(pattern, msg):
            break
    else:
        raise AssertionError(f"undocumented refusal {type(exc).__name__}: {msg}")
    if isinstance(exc, MemoryError) and reason != "memory":
        raise AssertionError(f"MemoryError for a small input: {msg}")
    count(f"refused: {reason}")
    if reason == "memory":
        units = {"": 1, "k": 2**10, "m": 2**20, "g": 2**30, "t": 2**40, "p": 2**50}
        m = re.search(r"([0-9.]+(?:e[+-]?\d+)?)\s*([kmgtp]?)i?b(?:ytes)?\b", msg, re.I)
        assert m and float(m.group(1)) * units[m.group(2).lower()] >= 2**30, \
            f"refused a small output: {msg}"
        return
    if reason == "few":
        k = int(re.search(r"at least (\d+) points", msg).group(1))
        assert k == f["min_points"] and len(f["P"]) < k, f"refused {len(f['P'])} points: {msg}"
        return
    if reason == "dup":
        i, j = f["dup"] or (None, None)
        assert f["dup"] is not None, f"no duplicate rows, yet: {msg}"
        assert f"rows {i} and {j}" in msg, f"expected rows {i} and {j} named: {msg}"
        return
    if reason == "too_close" and truncate:
        # the truncated tree (Section 3.1, Theorem 3) never splits below root / n
        assert f.get("too_small"), f"truncated tree refused as too close: {msg}"
        return
    assert f.get(reason), f"refused ({reason}) an input that does not justify it: {msg}"
    if reason == "too_close":
        pair = [int(x) for x in re.findall(r"\d+", msg.split("too close")[0])[-2:]]
        if len(pair) == 2 and "points" in msg:
            P = f["P"]
            i, j = pair
            assert i != j and max(i, j) < len(P), f"bad rows named: {msg}"
            dist = float(np.abs(P[i].astype(np.longdouble) - P[j]).max())
            assert dist < 2.0**14 * f["ulp"] * 2.0 ** max(0, (len(P) - 1).bit_length()), \
                f"rows {i}, {j} are {dist:g} apart, not too close: {msg}"


# --- the property --------------------------------------------------------------------------

@contextlib.contextmanager
def time_limit(seconds):
    def fire(signum, frame):
        raise TimeoutError(f"no answer within {seconds} s")
    old = signal.signal(signal.SIGALRM, fire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def snapshot(raw):
    if isinstance(raw, np.ndarray):
        return (raw.copy(order="K"), raw.dtype, raw.shape, raw.strides,
                {k: raw.flags[k] for k in ("C_CONTIGUOUS", "F_CONTIGUOUS", "WRITEABLE", "OWNDATA")})
    return copy.deepcopy(raw)


def assert_unchanged(raw, snap):
    if isinstance(raw, np.ndarray):
        data, dtype, shape, strides, flags = snap
        assert raw.dtype == dtype and raw.shape == shape and raw.strides == strides
        assert {k: raw.flags[k] for k in flags} == flags, "input flags changed"
        assert np.ascontiguousarray(raw).tobytes() == np.ascontiguousarray(data).tobytes(), \
            "input modified in place"
    else:
        assert raw == snap and all(repr(a) == repr(b) for a, b in zip(raw, snap)), \
            "input list modified"


def ref_lengths(P, E):
    L = P.astype(np.longdouble)
    return np.sqrt(((L[E[:, 0]] - L[E[:, 1]]) ** 2).sum(axis=1))


def assert_edges(tri, f):
    S = np.asarray(tri.simplices)
    k = S.shape[1]
    ia, ib = np.triu_indices(k, 1)
    E = np.sort(np.stack([S[:, ia].ravel(), S[:, ib].ravel()], axis=1), axis=1)
    E = np.unique(E, axis=0)
    got = np.asarray(tri.edges)
    assert got.shape == E.shape, f"edges: {got.shape[0]} listed, the simplices have {E.shape[0]}"
    order = np.lexsort(np.sort(got, axis=1).T[::-1])
    assert np.array_equal(np.sort(got, axis=1)[order], E), "edges differ from the simplices'"
    ref = ref_lengths(np.asarray(tri.points), E)
    ulp = float(np.spacing(np.abs(np.asarray(tri.points)).max()))
    lengths = np.asarray(tri.edge_lengths)[order]
    ref = np.where(ref > FMAX, np.inf, ref)     # an edge longer than float64 reaches is inf
    tol = np.where(np.isinf(ref), 0, 1e-12 * ref + 4 * ulp)
    with np.errstate(invalid="ignore"):
        bad = np.flatnonzero(~((lengths == ref) | (np.abs(lengths - ref) <= tol)))
    assert not len(bad), f"edge_lengths wrong for {len(bad)} edges, e.g. {E[bad[0]].tolist()}: " \
                         f"{lengths[bad[0]]!r} vs {float(ref[bad[0]])!r}"
    total = ref.sum()
    if total > FMAX:        # the true sum is beyond float64: IEEE overflow gives inf
        assert tri.total_edge_length == np.inf, f"total_edge_length {tri.total_edge_length!r} " \
                                                f"for a sum of {total!r}"
        return
    assert abs(tri.total_edge_length - total) <= 1e-11 * total + 4 * len(E) * ulp, \
        f"total_edge_length {tri.total_edge_length!r} vs {float(total)!r}"


def judge(call, raw, P, *, truncate, planar_input, validator, collinear=(), min_points=2):
    """Run ``call(raw)`` and assert the property of the module docstring; ``collinear``
    names the collinearity refusals the entry point may give."""
    snap = snapshot(raw)
    f = facts(P, planar_input, min_points)
    f["P"] = P
    for reason in ("collinear", "nearly_collinear"):
        if reason in f:
            f[reason] = f[reason] and reason in collinear
    try:
        with time_limit(TIMEOUT):
            try:
                tri = call(raw)
            except (ValueError, MemoryError) as exc:
                judge_refusal(exc, f, truncate=truncate)
                return None
            must = [r for r in ("few", "nonfinite") if f[r]] + (["dup"] if f["dup"] else [])
            assert not must, f"accepted an invalid input ({must})"
            count("result")
            n = len(P)
            assert tri.n_input == n, f"n_input {tri.n_input}, the input has {n} rows"
            assert np.asarray(tri.points)[:n].tobytes() == np.ascontiguousarray(P).tobytes(), \
                "input rows changed in tri.points"
            defects = validator(tri, P)
            assert defects == [], f"validator: {defects[:3]}"
            assert_edges(tri, f)
            return tri
    finally:
        assert_unchanged(raw, snap)


def leaves_over_budget(P, d, **kw):
    """True when the tree is too big for the profile's time budget (the example is rejected)."""
    try:
        tree = ndtree.build(P, **kw)
    except (ValueError, MemoryError):
        return False
    return tree.n_leaves > LEAF_BUDGET[d] * BUDGET_FACTOR


# --- ndtree --------------------------------------------------------------------------------

def _nd_case(data, d, truncate, balance):
    CASE[0] = f"ndtree d={d} truncate={truncate} balance={balance}"
    count("example")
    raw, P, recipe = data.draw(inputs(d, max_rows={4: 10, 5: 8}.get(d)), label="input")
    if d >= 3 and len(P) >= 2 and np.isfinite(P).all() and first_duplicate(P) is None \
            and leaves_over_budget(P, d, truncate=truncate, balance=balance):
        count("over the time budget (rejected)")
        reject()
    judge(lambda x: ndtree.triangulate(x, truncate=truncate, balance=balance), raw, P,
          truncate=truncate, planar_input=False, validator=ndtree.check)


@pytest.mark.parametrize("balance", ["face", "full"])
@pytest.mark.parametrize("truncate", [False, True])
@pytest.mark.parametrize("d", [1, 2, 3])
@fuzz_settings("nd", deadline=60)
@given(data=st.data())
def test_fuzz_ndtree(d, truncate, balance, data):
    _nd_case(data, d, truncate, balance)


@pytest.mark.parametrize("balance", ["face", "full"])
@pytest.mark.parametrize("truncate", [False, True])
@pytest.mark.parametrize("d", [4, 5])
@fuzz_settings("nd_high", deadline=90)
@given(data=st.data())
def test_fuzz_ndtree_high(d, truncate, balance, data):
    _nd_case(data, d, truncate, balance)


# --- planar --------------------------------------------------------------------------------

def _planar_case(data, call, name, max_rows=None):
    CASE[0] = f"planar {name}"
    count("example")
    raw, P, recipe = data.draw(inputs(2, max_rows=max_rows), label="input")
    truncate = name == "truncated"
    collinear = {"basic": ("collinear", "nearly_collinear"), "delaunay": ("collinear",),
                 "greedy": ("collinear",)}.get(name, ())
    # a triangle needs three points: the baselines (no Steiner points) refuse two
    min_points = 3 if name in ("delaunay", "greedy") else 2
    judge(call, raw, P, truncate=truncate, planar_input=True, validator=planar.check,
          collinear=collinear, min_points=min_points)


@pytest.mark.parametrize("variant", ["basic", "aligned", "truncated"])
@fuzz_settings("planar", deadline=60)
@given(data=st.data())
def test_fuzz_planar(variant, data):
    _planar_case(data, lambda x: planar.triangulate(x, variant), variant)


@pytest.mark.parametrize("variant", ["angle-bounded", "nonobtuse"])
@fuzz_settings("planar_slow", deadline=90)
@given(data=st.data())
def test_fuzz_planar_angles(variant, data):
    _planar_case(data, lambda x: planar.triangulate(x, variant), variant, max_rows=10)


@pytest.mark.parametrize("baseline", ["delaunay", "greedy"])
@fuzz_settings("baseline", deadline=60)
@given(data=st.data())
def test_fuzz_planar_baselines(baseline, data):
    _planar_case(data, getattr(planar, baseline), baseline)


def _improved(build):
    """``build`` then :func:`planar.improve`; the improved result is what ``judge`` judges,
    and it is never longer than what it improved."""
    def call(x):
        tri = build(x)
        out = planar.improve(tri)
        assert out.total_edge_length <= tri.total_edge_length, "improve made the mesh longer"
        return out
    return call


@pytest.mark.parametrize("name", ["basic", "truncated", "delaunay"])
@fuzz_settings("improve", deadline=120)
@given(data=st.data())
def test_fuzz_improve(name, data):
    build = planar.delaunay if name == "delaunay" else (lambda x: planar.triangulate(x, name))
    _planar_case(data, _improved(build), name)


@fuzz_settings("improve_slow", deadline=120)
@given(data=st.data())
def test_fuzz_improve_nonobtuse(data):
    _planar_case(data, _improved(lambda x: planar.triangulate(x, "nonobtuse")), "nonobtuse", max_rows=6)


def test_variants_covered():
    """Every planar variant is fuzzed (a new one must be added above)."""
    assert set(planar.VARIANTS) == {"basic", "aligned", "truncated", "angle-bounded", "nonobtuse"}


# --- the minimised failures the fuzzing found, kept as fixed examples -----------------------
# (entry point, points); the same property as above.  Inputs are exact Python literals.
SUB3 = [[5.156e-320, 2.184e-320], [3.315e-321, 1.34e-321], [6.5834e-320, 7.3888e-320]]
BIG3 = [[4.600491104988641e+307, 8.543210309104974e+307], [1.2957737305524788e+307, 8.526902992547774e+307],
        [2.802886302566987e+307, 3.8050552556182087e+307]]
BIG3B = [[5.725308262340477e+307, 2.4249686160518717e+307], [7.310051628990816e+307, 8.204272175397252e+307],
         [5.452724847292673e+307, 6.557054797933013e+307]]
OFF2 = [[-999999999999999.4, -999999999999999.8], [-1000000000000000.0, -1000000000000000.0]]
OFF4 = [[-999999999999999.4, -999999999999999.8], [-999999999999999.1, -999999999999999.1],
        [-999999999999999.4, -999999999999999.2], [-999999999999999.5, -999999999999999.1]]
ULP3 = [[0.6369616873214543, 0.2697867137638703], [0.04097352393619469, 0.016527635528529094],
        [0.04097352393619468, 0.01652763552852909]]
ULP8 = [[0.8139124659736627, 0.3187013695626256], [0.0025037132871748025, 0.5717403752847331],
        [0.345223800140011, 0.5903841584077582], [0.5035681814240742, 0.9567435177964857],
        [0.26274938388839486, 0.9073818813779307], [0.9191386973310748, 0.5956495032744789],
        [0.6222107135414439, 0.8579172470696854], [0.0025037132871748025, 0.5717403752847332]]
SEP300A = [[-0.9527729274559502, 0.9407079026446861], [-2e-300, 0.0], [-3e-300, 0.0],
           [-0.0, 0.7040842465223761]]
SEP300B = [[0.5491637582486801, -0.5652013028913122], [0.017066387993202037, -0.9590740345274325],
           [2e-300, -0.0], [3e-300, -0.0]]
NEAR16 = [[0.11034282423204878, 0.07608466755874188], [0.6103481615776258, 0.9653679022176835],
          [0.8091976928075523, 0.7175966154678504], [0.17386932510518405, 0.6479864525308529],
          [0.7449004323817461, 0.54200056580894], [0.4023425388535824, 0.3318339482215483],
          [0.23453433129187817, 0.6066975009697861], [0.6723716923511242, 0.8287339259693148],
          [0.11034282423204878, 0.07608466755874198]]
BIGLINE = [[1.1303455515035723e+308, 1.5718848524359058e+308], [340000000.0, 0.0], [510000000.0, 0.0]]
ULP4 = [[0.07015452159011319, 0.06228356221668192], [0.07136488129521056, 0.06399473217152193],
        [0.07136488129521058, 0.06399473217152195], [0.07015452159011316, 0.0622835622166819]]
FINDINGS = {
    "angle-bounded-too-close-wrong-rows": ("angle-bounded", ULP4),
    "nonobtuse-too-close-wrong-rows": ("nonobtuse", ULP4),
    "truncated-ulp-dropped": ("truncated", [[0.05076238785327203, 0.8544774132084763],
                                            [0.7601334388536873, 0.1651283947658592],
                                            [0.7601334388536871, 0.16512839476585914]]),
    "truncated-offset-1e5-duplicate": ("truncated", [[100000.96123073048, -100000.0779677632],
                                                     [100000.76770771116, -100000.77262678562],
                                                     [100000.76770771116, -100000.77262678563]]),
    "truncated-near-overflow-overflowerror": ("truncated", [[5.948635251918481e+307, 1.5109039934505192e+308],
                                                            [340000000.0, 0.0]]),
    "aligned-near-overflow-no-triangulation": ("aligned", [
        [-1.1762055960892835e+307, 1.3509449551287168e+308], [-1.6324894887276307e+308, 7.051633112435855e+307],
        [-9.665961324926905e+307, 5.720213233212352e+307], [-1.1379676594469657e+308, 1.0691161349494109e+308]]),
    "delaunay-sep300-outside": ("delaunay", SEP300A),
    "delaunay-sep300-inward": ("delaunay", SEP300B),
    "greedy-sep300-outside": ("greedy", SEP300A),
    "greedy-sep300-inward": ("greedy", SEP300B),
    "delaunay-near-1e-16": ("delaunay", NEAR16),
    "delaunay-near-overflow-line": ("delaunay", BIGLINE),
    "greedy-near-overflow-line": ("greedy", BIGLINE),
    "basic-subnormal": ("basic", SUB3),
    "aligned-subnormal": ("aligned", SUB3[:2]),
    "truncated-subnormal": ("truncated", SUB3[:2]),
    "angle-bounded-subnormal": ("angle-bounded", SUB3[:2]),
    "nonobtuse-subnormal": ("nonobtuse", SUB3[:2]),
    "nonobtuse-subnormal-1ulp": ("nonobtuse", [[5e-324, 0.0], [0.0, 0.0]]),
    "basic-near-overflow": ("basic", BIG3),
    "aligned-near-overflow": ("aligned", BIG3),
    "truncated-near-overflow": ("truncated", BIG3),
    "angle-bounded-near-overflow": ("angle-bounded", BIG3B),
    "nonobtuse-near-overflow": ("nonobtuse", BIG3B),
    "aligned-offset-1e15": ("aligned", OFF2),
    "truncated-offset-1e15": ("truncated", OFF2),
    "aligned-offset-1e15-repair": ("aligned", OFF4),
    "delaunay-ulp": ("delaunay", ULP3),
    "greedy-ulp": ("greedy", ULP8),
    "greedy-ulp-hull-edge-missed": ("greedy", [
        [0.23784109669365272, 0.7628505926824719], [0.030015022037544803, 0.6826172307684143],
        [0.02872529039184446, 0.0624950961727474], [0.0300150220375448, 0.6826172307684142],
        [0.030015022037544806, 0.6826172307684144], [0.02872529039184446, 0.06249509617274741]]),
    "greedy-ulp-short-hull-edges": ("greedy", [
        [0.4706700050654423, 0.7732647882168813], [0.005457627303522283, 0.08328263276880032],
        [0.0054576273035222824, 0.08328263276880031], [0.47067000506544227, 0.7732647882168812]]),
    "ndtree-d1-tiny-leaf-boxes": ("ndtree", [[8.085607460644256e-308], [4.778150950848353e-308],
                                             [7.785272117800061e-308], [5.81367969934936e-308],
                                             [5.972466531677499e-308]]),
    "truncated-subnormal-pair": ("truncated", [[4.3443333334e-314, 8.0675198523e-314],
                                               [1.2236243656e-314, 8.0521205356e-314]]),
    # 1e-300 among coordinates of 1e180: the prescale by 2**-472 rounded it to 0, the root
    # face moved onto the point's row and two boundary facets left the domain
    # two ulp-close pairs became cluster proxies that float64 cannot separate: the
    # refusal named rows of the proxies' point set ([2, 3], 1 apart), not the input's
    "nonobtuse-proxies-too-close-wrong-rows": ("nonobtuse", [
        [0.6369616873214543, 0.2697867137638703], [0.04097352393619469, 0.016527635528529094],
        [1.0, 1.0], [1.0, 0.0], [1.0000000000000002, 5e-324], [1.0000000000000002, 1.0000000000000002],
        [1.0000000000000002, 1.0000100000000003]]),
    # an extent of 9e-8 at an offset of 1e5: the refusal ("too far from the origin")
    # is documented, and the aligned variants triangulate it
    "basic-far-offset-refusal": ("basic", [[100000.00000006, 100000.00000003], [100000.0, 100000.0],
                                           [100000.00000008, 100000.00000009]]),
    # a point 2e-15 inside a hull edge, in a square 1.3e-14 across, was taken onto the
    # hull line: a reflex vertex of its piece, and a hole beside it (boundary-inward)
    "basic-near-hull-snap-hole": ("basic", [
        [0.049661638398052155, -0.5682790119333985], [0.32746329062047264, -0.4113911552905245],
        [0.9771170858639592, -0.9701810934326154], [0.5096454752735878, -0.9695969724238765],
        [0.7750834371000879, -0.12335746754882315], [0.5557811442046048, -0.29530974851306924],
        [0.28435633971075347, -0.9835999876727278], [0.6912019625089703, -0.21742982016980505],
        [0.5096454752735878, -0.9695969724238865], [0.7750834371000879, -0.12335746754883316]]),
    # a hull vertex 1e-17 off the line of its neighbours: the domain's float shoelace
    # area rounded to <= 0 ("polygon vertices must be counter-clockwise")
    # an ulp pair within rounding of the rotated row's side, across it: back in input
    # coordinates the pair came in the opposite order along the side and the boundary
    # folded (boundary-inward); found by the fuzzing of planar.improve
    "truncated-ulp-pair-folds-the-row-side": ("truncated", [
        [0.6369616873214543, 0.2697867137638703], [0.04097352393619469, 0.016527635528529094],
        [0.8132702392002724, 0.9127555772777217], [0.8132702392002723, 0.9127555772777216]]),
    # Qhull's triangulation of a subset folded by rounding (ulp pairs, points 1e-17 off
    # segments): a missing point outside it saw two chains of its boundary (RuntimeError)
    "delaunay-qhull-region-not-convex": ("delaunay", [
        [0.004923929267925953, 0.9366379257058602], [0.5495135210092812, 0.7993352124562672],
        [0.755624807834261, 0.5567533024202368], [0.5848490995878164, 0.5084148449573478],
        [0.4710579183562267, 0.6220581325065484], [0.47105791835622673, 0.6220581325065485],
        [0.5848490995878164, 0.5084148449573479], [0.755624807834261, 0.5567533024202367],
        [0.7381715927811564, 0.5518131297100894], [0.6189109548354998, 0.5180561315191414]]),
    # three points a few ulps apart at 1e8: the centroid of the hull rounds onto a hull
    # vertex and the angular windows divided by its distance, zero (ZeroDivisionError)
    "greedy-centroid-on-a-hull-vertex": ("greedy", [
        [-99999999.99999994, -99999999.99999994], [-99999999.99999996, -99999999.99999993],
        [-99999999.99999994, -99999999.99999997]]),
    "delaunay-nearly-flat-hull-area": ("delaunay", [
        [0.2616121342493164, 0.2984911434141233], [0.8142257405942803, 0.0919159421350969],
        [0.8050923443205047, 0.0953301417710692]]),
    "ndtree-d3-scale-rounds-tiny-coordinate": ("ndtree", [
        [2.64308244e+180, 1.11948417e+180, 1.70020275e+179],
        [6.85816809e+178, 3.37467752e+180, 3.78749348e+180],
        [1e-300, 1.11948417e+180, 1.70020275e+179]]),
}


@pytest.mark.parametrize("name", sorted(FINDINGS))
def test_fuzz_finding(name):
    entry, points = FINDINGS[name]
    CASE[0] = f"finding {name}"
    P = np.array(points, dtype=np.float64)
    if entry == "ndtree":
        for balance in ndtree.BALANCE_MODES:
            tri = ndtree.triangulate(P, balance=balance)
            assert ndtree.check(tri, P) == []
        return
    if entry in ("delaunay", "greedy"):
        call, collinear, min_points = getattr(planar, entry), ("collinear",), 3
    else:
        call = lambda x: planar.triangulate(x, entry)   # noqa: E731
        collinear = ("collinear", "nearly_collinear") if entry == "basic" else ()
        min_points = 2
    judge(call, P, P, truncate=entry == "truncated", planar_input=True, validator=planar.check,
          collinear=collinear, min_points=min_points)
