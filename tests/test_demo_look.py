"""The demo's first picture frames the whole volume and shows its structure."""

import numpy as np
import pytest

from tetsprite.cli.demo import demo_camera, demo_tf
from tetsprite.sorter import seismic_grid


def test_demo_camera_keeps_every_corner_in_the_frame():
    mesh = seismic_grid(4)
    cam = demo_camera(mesh)
    right, up, _ = cam.basis()
    lo, hi = mesh.bounds
    corners = np.array([[(lo, hi)[(k >> a) & 1][a] for a in range(3)] for k in range(8)])
    rel = corners - np.array(cam.center)
    assert np.abs(rel @ right).max() <= cam.half_height
    assert np.abs(rel @ up).max() <= cam.half_height
    # and it fills the frame: the cube spans most of the view
    assert np.abs(rel @ right).max() > 0.8 * cam.half_height


@pytest.mark.gl
def test_demo_picture_shows_the_whole_volume(renderer):
    mesh = seismic_grid(10)
    r = renderer(64, 64)
    scene = r.scene(mesh, field="seismic", tf=demo_tf(mesh))
    try:
        img = r.render(scene, demo_camera(mesh)).image
    finally:
        scene.release()
    covered = img[..., 3] > 0.05
    assert covered.mean() > 0.45                       # the cube, not only the wave's source
    # the far side of the cube from the source still shows (nested shells)
    assert covered[:, 48:].mean() > 0.3 and covered[:, :16].mean() > 0.3
