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
    for bad in ("0", "-2"):
        monkeypatch.setenv("MWST_THREADS", bad)
        _threads.set_threads(None)
        with pytest.raises(ValueError, match="MWST_THREADS"):
            _threads.threads()
    monkeypatch.setenv("MWST_THREADS", "1")
    _threads.set_threads(None)
    assert _threads.threads() == 1


def test_planar_output_independent_of_threads(restore_threads, monkeypatch):
    import planar
    import planar.quadtree.squares as squares
    monkeypatch.setattr(squares, "CHUNK", 1 << 9)       # many pieces even at this size
    pts = np.random.default_rng(7).random((30000, 2))
    out = []
    for k in (1, 2, 4):
        _threads.set_threads(k)
        tri = planar.triangulate(pts, "truncated")
        out.append((tri.points.copy(), tri.simplices.copy()))
    for P, T in out[1:]:
        assert np.array_equal(P, out[0][0]) and np.array_equal(T, out[0][1])


def test_nested_runs_do_not_deadlock(restore_threads):
    """A task that itself calls run() (ndtree's chunks call Morton helpers that do) runs
    its inner tasks serially instead of waiting on the pool it occupies."""
    import threading
    _threads.set_threads(2)
    out = []

    def outer(i):
        return sum(_threads.run(lambda j: i * j, range(5)))

    t = threading.Thread(target=lambda: out.append(_threads.run(outer, range(8))))
    t.start()
    t.join(timeout=20)
    assert not t.is_alive(), "nested run() deadlocked"
    assert out == [[10 * i for i in range(8)]]


def test_small_work_stays_in_the_calling_thread(restore_threads):
    """run(..., work=) below MIN_WORK skips the pool (its hand-off costs more than the
    second core saves on small inputs); above it the tasks may go to workers."""
    import threading
    from ndtree import _threads
    _threads.set_threads(2)
    me = threading.get_ident()
    small = _threads.run(lambda t: threading.get_ident(), range(4), work=_threads.MIN_WORK - 1)
    assert small == [me] * 4
    big = _threads.run(lambda t: (t, threading.get_ident()), range(4), work=_threads.MIN_WORK)
    assert [t for t, _ in big] == [0, 1, 2, 3]
    assert any(ident != me for _, ident in big)


def test_background_runs_beside_the_caller_and_reraises(restore_threads):
    """Background: the job runs on another thread (its inner run() calls serially),
    wait() joins it; an error comes back from wait(), on every call."""
    import threading
    _threads.set_threads(2)
    me = threading.get_ident()
    seen = {}
    started, go = threading.Event(), threading.Event()

    def job():
        seen["thread"] = threading.get_ident()
        started.set()
        go.wait(20)                      # the caller goes on while this waits
        seen["inner"] = _threads.run(lambda t: threading.get_ident(), range(4), work=_threads.MIN_WORK)

    bg = _threads.Background(job)
    assert started.wait(20) and "inner" not in seen
    go.set()
    bg.wait()
    assert seen["thread"] != me and seen["inner"] == [seen["thread"]] * 4

    def fails():
        raise ValueError("from the job")

    bg = _threads.Background(fails)
    for _ in range(2):
        with pytest.raises(ValueError, match="from the job"):
            bg.wait()
    _threads.set_threads(1)
    order = []
    _threads.Background(lambda: order.append("job")).wait()
    order.append("after")
    assert order == ["job", "after"]
    with pytest.raises(ValueError, match="from the job"):
        _threads.Background(fails).wait()


def test_tile_mesh_triangles_wait_for_their_writer(restore_threads):
    """tile_mesh writes the triangles on a thread of their own; reading mesh.tris
    waits, so every reader sees the finished array (the same on one thread)."""
    import planar.angle_bounded as ab
    P = np.random.default_rng(3).random((3000, 2))
    out = []
    for k in (2, 1):
        _threads.set_threads(k)
        frame = ab.Frame(P)
        tree = ab.separated_tree(frame.to_grid(P), frame.m, radius=1.0)
        mesh = ab.tile_mesh(tree)
        out.append(mesh.tris.copy())
        assert mesh._pending is None
    assert np.array_equal(out[0], out[1]) and out[0].min() >= 0
    assert out[0].max() < len(mesh.coords)


def test_pieces_run_each_task_once_whoever_drains(restore_threads):
    """Pieces: a background thread and the pool drain one task list together;
    every task runs exactly once."""
    import collections
    import threading
    import time
    _threads.set_threads(2)
    seen = collections.Counter()
    lock = threading.Lock()

    def task(t):
        time.sleep(0.001)
        with lock:
            seen[t] += 1

    work = _threads.Pieces(task, range(200))
    bg = _threads.Background(work.drain)
    _threads.run(lambda _: work.drain(), range(2))
    bg.wait()
    assert seen == collections.Counter(range(200))
    work.drain()                                   # nothing left: a no-op
    assert sum(seen.values()) == 200
