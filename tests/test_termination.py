"""Early ray termination: the image it saves work on is the image without it."""

import numpy as np
import pytest

from tetsprite import sorter
from tetsprite.renderer import Camera, TransferFunction
from tetsprite.renderer.termination import DEFAULT_OPAQUE, split_runs
from tetsprite.sorter.samples import grid_tets, seismic_field


def test_split_runs_cuts_at_chunks_and_keeps_every_cell():
    runs = [(0, 0, 5), (1, 5, 7), (0, 12, 1)]
    pieces = split_runs(runs, 13, 4)
    assert [(c, s, n) for c, s, n, _ in pieces] == [
        (0, 0, 4), (0, 4, 1), (1, 5, 3), (1, 8, 4), (0, 12, 1)]
    assert [s for _, s, _, mark in pieces if mark] == [4, 8, 12]


@pytest.mark.gl
@pytest.mark.parametrize("tau", [4.0, 60.0])
def test_early_termination_matches_full_drawing(renderer, tau):
    pts, tets = grid_tets(14, scheme=5)
    mesh = sorter.TetMesh(pts, tets, fields={"seismic": seismic_field(pts)})
    f = mesh.field("seismic")
    diag = float(np.linalg.norm(np.ptp(mesh.points, axis=0)))
    tf = _tf(f, tau / diag)
    cam = Camera.orbit(mesh, 30.0, 20.0)
    full = renderer(96, 96, early_termination=False)
    ert = renderer(96, 96)
    ert.termination_chunk = 1000
    a = full.render(full.scene(mesh, field="seismic", tf=tf), cam)
    for _ in range(2):      # the second frame must start from a cleared mask
        b = ert.render(ert.scene(mesh, field="seismic", tf=tf), cam)
    assert ert.termination.marks == (b.n_drawn - 1) // 1000
    # what a saturated pixel hides is at most 1 - opaque of full intensity
    assert np.abs(a.image - b.image).max() <= (1.0 - DEFAULT_OPAQUE) + 1e-5
    if tau > 10:
        assert (a.image[..., 3] >= DEFAULT_OPAQUE).mean() > 0.2, "scene never saturates"
        assert ert.termination.saturated > 0


def _tf(field, tau):
    lo, hi = float(field.min()), float(field.max())
    rgb = np.random.default_rng(3).random((5, 3))
    return TransferFunction(np.linspace(lo, hi, 5), rgb, np.full(5, tau))


def test_bad_opacity_is_refused(renderer):
    with pytest.raises(ValueError, match="opacity"):
        renderer(8, 8, opaque=1.5)


@pytest.mark.gl
def test_resize_gives_early_termination_a_matching_depth_buffer():
    from tetsprite.renderer.draw import Renderer
    pts, tets = grid_tets(6, scheme=5)
    mesh = sorter.TetMesh(pts, tets, fields={"seismic": seismic_field(pts)})
    tf = _tf(mesh.field("seismic"), 60.0)
    cam = Camera.orbit(mesh, 30.0, 20.0)
    with Renderer(32, 32) as r, Renderer(48, 40, early_termination=False) as full:
        r.resize(48, 40)
        assert r.termination.depth.size == (48, 40)
        r.termination_chunk = 100
        a = r.render(r.scene(mesh, field="seismic", tf=tf), cam)
        b = full.render(full.scene(mesh, field="seismic", tf=tf), cam)
        assert a.image.shape == (40, 48, 4) and r.error == "GL_NO_ERROR"
        assert np.abs(a.image - b.image).max() <= (1.0 - DEFAULT_OPAQUE) + 1e-5
