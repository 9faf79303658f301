"""The integer-key primitives of the hot paths, against numpy and brute force."""
import numpy as np
import pytest

from ndtree._input import first_duplicate_pair
from ndtree._keys import (argsort, dilate, dilated_add, lexsort2, morton_add, morton_fits, morton_keys,
                          morton_max_bits, morton_rows, undilate, unique)


def _arrays(rng):
    for n in (0, 1, 5, 1500, 40000):
        for hi in (1, 3, 2 ** 20, 2 ** 40, 2 ** 62):
            yield rng.integers(-hi, hi, n) if hi > 1 else np.zeros(n, dtype=np.int64)


def test_argsort_is_numpys_stable_argsort():
    rng = np.random.default_rng(0)
    for a in _arrays(rng):
        assert np.array_equal(argsort(a), np.argsort(a, kind="stable"))
        assert np.array_equal(argsort(a.astype(np.int32) if a.size and np.abs(a).max() < 2 ** 31 else a),
                              np.argsort(a, kind="stable"))


def test_argsort_of_wide_keys_resolves_ties_below_the_kept_bits():
    """62-bit keys (2-D Morton codes) are sorted by their top bits packed with the
    index; keys equal there but not below are ordered by a second, full-key pass."""
    rng = np.random.default_rng(1)
    for n in (1025, 3000, 70000):
        wide = rng.integers(0, 2 ** 62, n)
        near = (rng.integers(0, 40, n) << 56) + rng.integers(0, 5, n)      # ties above bit 56
        runs = np.repeat(rng.integers(0, 2 ** 62, n // 7 + 1), 7)[:n] + rng.integers(0, 3, n)
        for a in (wide, near, runs, rng.integers(-2 ** 61, 2 ** 61, n)):
            assert np.array_equal(argsort(a), np.argsort(a, kind="stable"))


def test_lexsort2_is_numpys_lexsort():
    rng = np.random.default_rng(1)
    for a in _arrays(rng):
        for hi in (1, 7, 2 ** 30):
            b = rng.integers(0, hi, len(a))
            assert np.array_equal(lexsort2(b, a), np.lexsort((b, a)))
            assert np.array_equal(lexsort2(a, b), np.lexsort((a, b)))


def test_unique_is_numpys_unique():
    rng = np.random.default_rng(2)
    for a in _arrays(rng):
        got = unique(a, return_index=True, return_inverse=True, return_counts=True)
        want = np.unique(a, return_index=True, return_inverse=True, return_counts=True)
        for g, w in zip(got, want):
            assert np.array_equal(np.ravel(g), np.ravel(w))


@pytest.mark.parametrize("d", [1, 2, 3])
def test_morton_keys_interleave_bits(d):
    bits = morton_max_bits(d)
    assert morton_fits(d, bits) and not morton_fits(d, bits + 1)
    rng = np.random.default_rng(d)
    for b in (1, 5, bits):
        x = rng.integers(0, 1 << b, (300, d))
        key = morton_keys(x, b)
        assert np.all(key >= 0)
        want = [sum(((int(row[i]) >> k) & 1) << (d * k + d - 1 - i) for k in range(b) for i in range(d))
                for row in x]
        assert key.tolist() == want
        assert np.array_equal(morton_rows(key, d), x)
        for i in range(d):
            assert np.array_equal(undilate(dilate(x[:, i], d), d), x[:, i])


@pytest.mark.parametrize("d", [1, 2, 3])
def test_dilated_and_morton_addition_carry(d):
    bits = morton_max_bits(d)
    rng = np.random.default_rng(10 + d)
    x = rng.integers(0, 1 << (bits - 1), (2000, d))
    s = rng.integers(0, 1 << (bits - 1), 2000)
    s[:10] = (1 << (bits - 1)) - x[:10, 0]          # carries all the way up
    for i in range(d):
        assert np.array_equal(dilated_add(dilate(x[:, i], d), dilate(s, d), d), dilate(x[:, i] + s, d))
        y = x.copy()
        y[:, i] += s
        assert np.array_equal(morton_add(morton_keys(x, bits), dilate(s, d) << (d - 1 - i), d, i),
                              morton_keys(y, bits))


def _first_duplicate_slow(a):
    seen = {}
    for j, row in enumerate(map(tuple, a + 0.0)):
        if row in seen:
            return seen[row], j
        seen[row] = j
    return None


def test_first_duplicate_pair_against_brute_force():
    rng = np.random.default_rng(3)
    for trial in range(2000):
        n, d = int(rng.integers(2, 60)), int(rng.integers(1, 4))
        a = rng.integers(0, 4, (n, d)).astype(float)
        if trial % 2:
            a = rng.random((n, d))
            a[rng.integers(0, n)] = a[rng.integers(0, n)]
        if trial % 3 == 0:
            a[:, 0] = np.where(rng.random(n) < 0.5, 0.0, -0.0)     # -0.0 and 0.0 are one point
        assert first_duplicate_pair(a) == _first_duplicate_slow(a)
    big = rng.random((200000, 2))
    assert first_duplicate_pair(big) is None
    big[123] = big[150000]
    assert first_duplicate_pair(big) == (123, 150000)


@pytest.mark.parametrize("d", [1, 2, 3])
def test_padded_cellset_answers_like_contains(d):
    """CellSet.contains_near (a bitmap with a one-cell margin) agrees with contains on
    every cell of [-1, 2**level]^d, for dense and sparse sets."""
    from ndtree._keys import CellSet
    rng = np.random.default_rng(d)
    for level in (1, 3, 5):
        side = 1 << level
        for k in (1, 7, max(1, side ** d // 3)):
            cells = rng.integers(0, side, (k, d))
            cs = CellSet(cells, level)
            assert cs.padded() is not None
            grid = np.stack(np.meshgrid(*[np.arange(-1, side + 1)] * d, indexing="ij"), -1).reshape(-1, d)
            assert np.array_equal(cs.contains_near(grid), cs.contains(grid))
            inside = np.all((grid >= 0) & (grid < side), axis=1)
            member = {tuple(r) for r in cells.tolist()}
            assert cs.contains(grid).tolist() == [inside[i] and tuple(g) in member for i, g in enumerate(grid.tolist())]


def test_ranges_is_concatenated_aranges():
    from ndtree._keys import ranges
    rng = np.random.default_rng(4)
    for _ in range(300):
        k = int(rng.integers(0, 9))
        start = rng.integers(-20, 50, k)
        count = rng.integers(0, 5, k) * (rng.random(k) < 0.7)
        ref = np.concatenate([np.arange(s, s + c) for s, c in zip(start, count)] + [np.zeros(0, np.int64)])
        np.testing.assert_array_equal(ranges(start, count), ref.astype(np.int64))
