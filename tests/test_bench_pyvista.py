"""bench/pyvista_side_by_side.py on a tiny scene: both pictures aligned with the
exact one, tetsprite's within the renderer's tolerance.  No timing is asserted."""

import json

import pytest

pytestmark = pytest.mark.gl


def test_pyvista_side_by_side_report(tmp_path):
    pytest.importorskip("pyvista")
    from tetsprite.bench import pyvista_side_by_side as bench
    assert bench.main(["--grid", "3", "--size", "32", "--out", str(tmp_path)]) == 0
    r = json.loads((tmp_path / "pyvista_side_by_side.json").read_text())["results"]
    ours, theirs, empty = r["tetsprite_error"], r["pyvista_error"], r["empty_image_error"]
    assert ours["rmse_255"] <= 0.5 and ours["max_255"] <= 4.0
    # PyVista drew the same scene (far closer than an empty picture), not a blank or shifted one
    assert theirs["rmse_255"] < 0.5 * empty["rmse_255"]
    assert (tmp_path / "pyvista_side_by_side.png").stat().st_size > 0
    assert "add_volume" in bench.readme_block({"results": r})
