"""Large view results in anonymous mappings of their own (sorter/result_arrays.py):
the same arrays as np.empty would give, writable, freed with the array; the
OpenCL sort returns its order in one."""

import gc
import mmap
import os
import weakref

import numpy as np
import pytest

from tetsprite import sorter
from tetsprite.sorter import result_arrays
from tetsprite.sorter.device import opencl_available
from tetsprite.sorter.result_arrays import MAPPED_MIN_BYTES, result_array
from tetsprite.sorter.samples import seismic_grid


def _mapping(a):
    """The mmap under ``a``, or None (numpy's own memory)."""
    base = a.base
    while isinstance(base, np.ndarray):
        base = base.base
    if isinstance(base, memoryview):
        base = base.obj
    return base if isinstance(base, mmap.mmap) else None


def test_small_arrays_come_from_numpy():
    a = result_array(1000, np.int32)
    assert a.shape == (1000,) and a.dtype == np.int32 and a.flags.owndata


@pytest.mark.parametrize("dtype", [np.int32, np.uint8, np.float64])
def test_large_arrays_are_their_own_writable_mapping(dtype):
    n = MAPPED_MIN_BYTES // np.dtype(dtype).itemsize + 3
    a = result_array(n, dtype)
    assert a.shape == (n,) and a.dtype == dtype and a.flags.writeable and a.flags.c_contiguous
    m = _mapping(a)
    assert m is not None and len(m) == n * np.dtype(dtype).itemsize
    a[:] = 7
    a[-1] = 3
    assert a[0] == 7 and a[-1] == 3 and a[1:-1].min() == 7


def test_the_mapping_is_released_with_the_array(monkeypatch):
    monkeypatch.setattr(result_arrays, "MAPPED_MIN_BYTES", 4096)
    a = result_array(10_000, np.int32)
    mapping = weakref.ref(_mapping(a))
    view = a[5:9]
    del a
    gc.collect()
    assert mapping() is not None                       # a view keeps the memory alive
    view[:] = 1
    assert (view == 1).all()
    del view
    gc.collect()
    assert mapping() is None


def test_empty_arrays_need_no_mapping(monkeypatch):
    monkeypatch.setattr(result_arrays, "MAPPED_MIN_BYTES", 0)
    a = result_array(0, np.int32)
    assert a.shape == (0,) and a.dtype == np.int32
    assert _mapping(result_array(1, np.int32)) is not None


def test_object_arrays_come_from_numpy(monkeypatch):
    monkeypatch.setattr(result_arrays, "MAPPED_MIN_BYTES", 0)
    a = result_array(4, object)
    assert a.dtype == object and _mapping(a) is None


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork")
def test_a_forked_child_writes_its_own_copy():
    a = result_array(MAPPED_MIN_BYTES // 4, np.int32)
    a[0] = 3
    pid = os.fork()
    if pid == 0:                       # the child: write, and leave at once
        a[0] = 99
        os._exit(0)
    os.waitpid(pid, 0)
    assert a[0] == 3


def test_bad_lengths_are_refused():
    with pytest.raises(ValueError, match=">= 0"):
        result_array(-1)


@pytest.mark.skipif(not opencl_available(), reason="no OpenCL device")
def test_the_opencl_order_comes_in_its_own_mapping_and_is_the_same(monkeypatch):
    mesh = seismic_grid(6)
    s = sorter.Sorter(mesh, backend="opencl")
    view = (0.3, 0.5, -0.8)
    before = s.sort(view_dir=view, mode="mpvo").order
    assert _mapping(before) is None                   # 5*6^3 cells: numpy's memory
    monkeypatch.setattr(result_arrays, "MAPPED_MIN_BYTES", 0)
    after = s.sort(view_dir=view, mode="mpvo").order
    assert _mapping(after) is not None
    assert np.array_equal(before, after)
    assert sorter.check_order(s.topo, after, view_dir=view) == 0
