import os
import pathlib

import numpy as np
import pytest

DATA = pathlib.Path(os.environ.get("TETSPRITE_DATA", pathlib.Path(__file__).resolve().parents[2] / "shared" / "data"))


def data_file(rel):
    """Path of a file of the shared real-mesh collection, or skip the test."""
    p = DATA / rel
    if not p.exists():
        pytest.skip(f"real-mesh collection not found: {p} (set TETSPRITE_DATA)")
    return p


def opencl_ok():
    from sorter.device import opencl_available
    return opencl_available()


BACKENDS = ["numpy", pytest.param("opencl", marks=pytest.mark.opencl)]


@pytest.fixture(params=BACKENDS)
def backend(request):
    if request.param == "opencl" and not opencl_ok():
        pytest.skip("no OpenCL device")
    return request.param


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
