"""Property tests: random Delaunay meshes (acyclic from every viewpoint) and
random views give orders with zero violated constraints, both backends."""
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st
from scipy.spatial import Delaunay

from tetsprite import sorter

_CACHE = {}


def delaunay(seed, n=150):
    if seed not in _CACHE:
        pts = np.random.default_rng(seed).random((n, 3))
        tri = Delaunay(pts)
        mesh = sorter.TetMesh(pts, tri.simplices, drop_degenerate=True)
        topo = sorter.Topology(mesh)
        _CACHE[seed] = (topo, {b: sorter.Sorter(topo, backend=b) for b in ("numpy", "opencl")
                               if b == "numpy" or _ocl()})
    return _CACHE[seed]


def _ocl():
    from tetsprite.sorter.device import opencl_available
    return opencl_available()


unit = st.floats(-1, 1, allow_nan=False)
vec = st.tuples(unit, unit, unit).filter(lambda v: sum(x * x for x in v) > 1e-6)
SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@SETTINGS
@given(seed=st.integers(0, 4), v=vec)
def test_orthographic_views(seed, v):
    topo, sorters = delaunay(seed)
    for s in sorters.values():
        res = s.sort(view_dir=v)
        assert res.released == 0
        assert sorter.check_order(topo, res.order, view_dir=v) == 0


@SETTINGS
@given(seed=st.integers(0, 4), e=st.tuples(*[st.floats(-2, 3, allow_nan=False)] * 3))
def test_perspective_views_including_eye_inside(seed, e):
    topo, sorters = delaunay(seed)
    for s in sorters.values():
        res = s.sort(eye=e)
        assert res.released == 0
        assert sorter.check_order(topo, res.order, eye=e) == 0


@pytest.mark.parametrize("eye", [(0.5, 0.5, 0.5), (0.3, 0.6, 0.45), (0.9, 0.1, 0.2)])
def test_eye_inside_the_mesh(eye, backend):
    topo, sorters = delaunay(7, n=400)
    res = sorters[backend].sort(eye=eye)
    assert sorter.check_order(topo, res.order, eye=eye) == 0
    # the cell containing the eye comes first among its neighbours: a source
    assert res.level_starts[1] >= 1


def test_eye_on_a_vertex_and_on_a_face_plane(backend):
    topo, sorters = delaunay(3)
    pts = topo.mesh.points
    for eye in (pts[topo.mesh.tets[0, 0]], pts[topo.mesh.tets[5]][:3].mean(axis=0)):
        res = sorters[backend].sort(eye=eye)
        assert sorter.check_order(topo, res.order, eye=eye) == 0
