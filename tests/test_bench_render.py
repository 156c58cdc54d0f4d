"""The render benchmark's machinery on a small mesh: the VTK peer (image
convention, camera alignment, opacity reading) and one tiny run of
bench/render_throughput.py.  No timing is asserted."""

import os

import numpy as np
import pytest

from tetsprite.bench import vtk_peer

pytestmark = pytest.mark.gl


@pytest.fixture(scope="module")
def vtk_ok():
    ok, why = vtk_peer.vtk_available()
    if not ok:
        pytest.skip(why)
    return why


def test_peer_image_and_camera(vtk_ok):
    r, img, ref = vtk_peer.alignment_check("projected", size=(64, 48), perspective=True,
                                           return_images=True)
    assert img.shape == ref.shape == (48, 64, 4) and img.dtype == np.float32
    assert np.isfinite(img).all() and img.min() >= 0 and img[..., 3].max() <= 1
    assert (img[..., :3] <= img[..., 3:] + 2 / 255).all()     # premultiplied
    # Same silhouette as the exact image: not flipped, not shifted.
    assert r["covered_ref"] > 500 and r["mismatch"] <= 3, r
    assert r["mismatch_flipped"] > 10 * max(r["mismatch"], 1), r
    assert max(abs(x) for x in r["shift_px"]) < 0.25, r


def test_peer_reads_opacity_as_attenuation(vtk_ok):
    r = vtk_peer.opacity_calibration("projected", modes=("attenuation",))
    assert abs(r["alpha_attenuation_reading"] - r["exact_alpha"]) < 0.02, r


@pytest.mark.slow
def test_render_throughput_runs(tmp_path):
    from tetsprite.bench import render_throughput
    from tetsprite.bench import report
    render_throughput.main(["--quick", "--grid", "4", "--views", "2", "--sizes", "32", "48",
                            "--vtk-sizes", "32", "--error-size", "16", "--scene-size", "32",
                            "--out", str(tmp_path)])
    for ext in ("json", "md", "png"):
        assert (tmp_path / f"render_throughput.{ext}").stat().st_size > 0
    doc = report.load(tmp_path / "render_throughput.json")
    assert doc["benchmark"] == "render_throughput" and doc["environment"]["gl"]["renderer"]
    rep = doc["results"]
    t = rep["tables"]
    assert [r["size"] for r in t["table2"]] == [32, 48]
    assert len(t["table3"]) == 2 and all("compact" in r and "paper" in r for r in t["table4"])
    assert set(t["variants"]["32"]) == {"planes", "paper", "planes_nocull"}
    assert "ours_planes" in rep["errors"]["methods"]
    if vtk_peer.vtk_available()[0]:
        assert "vtk_tets_per_s" in t["vtk"][0]
        assert "rmse_255" in rep["errors"]["methods"]["vtk_projected"]
    assert rep["machine"]["gl_renderer"] and rep["machine"]["cpu_count"]
    # the three scenes: both footprints, fragments per pixel, skipped shares
    assert set(rep["scenes"]) == {"visible", "band", "opaque"}
    for name, sc in rep["scenes"].items():
        for fp in ("auto", "hull", "sprite"):
            st = sc["stats"][fp]
            assert st["written_per_pixel"] > 0 and 0 <= st["culled_tf_share"] < 1, (name, fp, st)
            assert "median" in sc["runs"][f"ours_{fp}"]
    assert rep["scenes"]["visible"]["stats"]["hull"]["culled_tf_share"] == 0
    assert rep["scenes"]["band"]["stats"]["hull"]["culled_tf_share"] > 0
    for key in ("table", "scenes"):
        assert render_throughput.readme_block(doc, key).startswith("| ")


@pytest.mark.slow
def test_render_throughput_in_two_parts(tmp_path):
    # --no-scenes, then --scenes-only: one results file holding both.
    from tetsprite.bench import render_throughput
    from tetsprite.bench import report
    common = ["--quick", "--grid", "3", "--views", "2", "--no-vtk", "--out", str(tmp_path)]
    render_throughput.main(common + ["--sizes", "24", "--error-size", "12", "--no-scenes"])
    first = report.load(tmp_path / "render_throughput.json")["results"]
    assert "scenes" not in first
    render_throughput.main(common + ["--scene-size", "24", "--scenes-only"])
    rep = report.load(tmp_path / "render_throughput.json")["results"]
    assert set(rep["scenes"]) == {"visible", "band", "opaque"}
    assert rep["tables"]["table2"] == first["tables"]["table2"]       # the first part kept
    assert [k for k, _ in rep["load"]][-2:] == ["scenes", "end"]
    assert "## Three scenes" in (tmp_path / "render_throughput.md").read_text()
    with pytest.raises(SystemExit, match="seismic_grid"):
        render_throughput.main(["--grid", "4", "--scenes-only", "--no-vtk", "--out", str(tmp_path)])
