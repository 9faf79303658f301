"""ndtree._memory.plain_pages: numpy's huge-page advice off inside, restored after."""
import numpy as np
import pytest

from ndtree import _memory

pytestmark = pytest.mark.skipif(_memory._set_madvise_hugepage is None,
                                reason="this numpy has no huge-page switch")


def _current():
    prev = _memory._set_madvise_hugepage(True)     # read by setting, then put it back
    _memory._set_madvise_hugepage(prev)
    return prev


def test_switch_off_inside_and_restored(monkeypatch):
    monkeypatch.delenv("NUMPY_MADVISE_HUGEPAGE", raising=False)
    for before in (True, False):
        _memory._set_madvise_hugepage(before)
        with _memory.plain_pages():
            assert _current() is False
            with _memory.plain_pages():            # nested: still off
                assert _current() is False
            assert _current() is False
        assert _current() is before
    _memory._set_madvise_hugepage(True)


def test_restored_after_an_exception(monkeypatch):
    monkeypatch.delenv("NUMPY_MADVISE_HUGEPAGE", raising=False)
    _memory._set_madvise_hugepage(True)
    with pytest.raises(ValueError):
        with _memory.plain_pages():
            raise ValueError("boom")
    assert _current() is True


def test_users_environment_choice_is_left_alone(monkeypatch):
    monkeypatch.setenv("NUMPY_MADVISE_HUGEPAGE", "1")
    _memory._set_madvise_hugepage(True)
    with _memory.plain_pages():
        assert _current() is True
    import ndtree
    ndtree.triangulate(np.random.default_rng(0).random((50, 2)))
    assert _current() is True
