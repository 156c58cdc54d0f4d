"""Narrow transfer-function features at the default settings, against the
exact reference: a 1 %-wide opaque band holding a 0.1 %-wide colour step, on
a 20k-point Delaunay ball and a 24^3 grid at 96 x 96, orthographic and
perspective.  Target (CONTRACT.md units, four channels): RMSE <= 0.1/255
and max <= 2/255.  Before the table's support clipping and control-point
axis (an even 128-texel table over the field's range, the previous default)
these scenes gave RMSE 2.5-10.4/255 and max 102-244/255.
"""

import warnings

import numpy as np
import pytest

from tetsprite.bench.speed_vs_error_narrow import NARROW_SCENES, narrow_scene, ramped_colour
from tetsprite.renderer.exact import render_reference
from tetsprite.renderer.image import image_error, save_png

pytestmark = pytest.mark.gl

RMSE, MAX = 0.1, 2.0


@pytest.mark.parametrize("name", sorted(NARROW_SCENES))
def test_narrow_band_at_default_settings(renderer, name, tmp_path):
    mesh, field, tf, cam, w, h, _ = narrow_scene(name)
    ref = render_reference(mesh, field, tf, cam, w, h)
    assert ref[..., 3].max() > 0.5            # the band is there, and opaque somewhere
    # the default (the pieces, for speed) and the table it would otherwise take
    for how in ("auto", "table"):
        r = renderer(w, h, integration=how)
        sc = r.scene(mesh, field=field, tf=tf)
        assert sc.integration == ("pieces" if how == "auto" else "table")
        img = r.render(sc, cam).image
        err = image_error(img, ref)
        if not (err["rmse_255"] <= RMSE and err["max_255"] <= MAX):
            save_png(img, tmp_path / f"{how}.png")
            save_png(ref, tmp_path / "reference.png")
            save_png(np.abs(img - ref) * 16, tmp_path / f"{how}-diff16.png")
        assert err["rmse_255"] <= RMSE, (how, err)
        assert err["max_255"] <= MAX, (how, err)


def test_even_table_smears_the_band(renderer):
    # The same scene through an even axis over the whole field range: the
    # failure the default axis removes (so the scene really is a hard one).
    mesh, field, tf, cam, w, h, _ = narrow_scene("narrow-grid-ortho")
    ref = render_reference(mesh, field, tf, cam, w, h)
    r = renderer(w, h, table_axis="uniform", integration="table")
    with pytest.warns(RuntimeWarning, match="narrower than the pre-integration table"):
        sc = r.scene(mesh, field=field, tf=tf)
    err = image_error(r.render(sc, cam).image, ref)
    assert err["max_255"] > 10 * MAX, err
    # the default integration takes the pieces here (for speed: the band's
    # pieces need no quadrature); the table is then neither built nor drawn,
    # so nothing is said about its resolution
    auto = renderer(w, h, table_axis="uniform")
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        sa = auto.scene(mesh, field=field, tf=tf)
    assert not [m for m in said if "narrower than the pre-integration table" in str(m.message)]
    assert sa.integration == "pieces" and sa.integration_choice["reason"] == "speed"
    fixed = image_error(auto.render(sa, cam).image, ref)
    assert fixed["rmse_255"] <= RMSE and fixed["max_255"] <= MAX, fixed
    # with the band's colour ramping where its extinction does, the pieces
    # need the quadrature, so the table is probed: the probe finds the smear
    ramped = ramped_colour(tf)
    sr = auto.scene(mesh, field=field, tf=ramped)
    assert sr.integration == "pieces" and sr.integration_choice["reason"] == "accuracy"
    assert sr.integration_choice["tail_255"] > 10 * MAX
