"""ndtree._threads: results in task order, the same output on any number of threads."""
import numpy as np
import pytest

from ndtree import _threads


@pytest.fixture
def restore_threads():
    yield
    _threads.set_threads(None)


def test_run_keeps_task_order(restore_threads):
    _threads.set_threads(3)
    assert _threads.threads() == 3
    assert _threads.run(lambda t: t * t, range(50)) == [t * t for t in range(50)]
    _threads.set_threads(1)
    assert _threads.run(lambda t: -t, [4, 5]) == [-4, -5]


def test_bad_settings(monkeypatch, restore_threads):
    with pytest.raises(ValueError, match="threads"):
        _threads.set_threads(0)
    monkeypatch.setenv("MWST_THREADS", "two")
    _threads.set_threads(None)
    with pytest.raises(ValueError, match="MWST_THREADS"):
        _threads.threads()
    monkeypatch.setenv("MWST_THREADS", "1")
    _threads.set_threads(None)
    assert _threads.threads() == 1


def test_planar_output_independent_of_threads(restore_threads, monkeypatch):
    import planar
    import planar.squares as squares
    monkeypatch.setattr(squares, "CHUNK", 1 << 9)       # many pieces even at this size
    pts = np.random.default_rng(7).random((30000, 2))
    out = []
    for k in (1, 2, 4):
        _threads.set_threads(k)
        tri = planar.triangulate(pts, "truncated")
        out.append((tri.points.copy(), tri.simplices.copy()))
    for P, T in out[1:]:
        assert np.array_equal(P, out[0][0]) and np.array_equal(T, out[0][1])
