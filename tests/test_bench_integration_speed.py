"""bench/integration_speed.py on tiny scenes: its functions are what they claim
(no quadrature), a measurement gives both integrations' times, and the report
names the rule's figures.  No timing is asserted."""

import numpy as np
import pytest

from tetsprite.bench import integration_speed as bench
from tetsprite.bench.speed_vs_error_narrow import grid_mesh
from tetsprite.renderer import integration_choice
from tetsprite.renderer.pieces import needs_quadrature


def test_band_functions_need_no_quadrature_and_span_the_field():
    mesh = grid_mesh(4)
    f = mesh.field("f")
    for k in (1, 2, 16, 31):
        tf = bench.stair_tf(mesh, k)
        assert len(tf.s) == 2 * k + 2 and not needs_quadrature(tf)
        assert tf.s[0] == pytest.approx(f.min()) and tf.s[-1] == pytest.approx(f.max())
        assert np.ptp(tf.tau) == 0 and tf.tau[0] > 0
    # more bands, more control points crossed by the same segments
    seg = integration_choice.sample_segments(mesh.local_points, mesh.tets, f)
    assert (integration_choice.crossings(bench.stair_tf(mesh, 2), seg)
            < integration_choice.crossings(bench.stair_tf(mesh, 31), seg))


@pytest.mark.gl
def test_a_measurement_and_its_report(tmp_path):
    from tetsprite.renderer.context import GLUnavailableError
    mesh = grid_mesh(3)
    tf = bench.stair_tf(mesh, 8)
    try:
        auto = bench._choice(mesh, "f", tf, 24)
    except GLUnavailableError as exc:
        pytest.skip(str(exc))
    m = bench.measure(mesh, "f", tf, 24, rounds=2)
    assert m["rounds"] == 2 and len(m["runs"]["table"]) == len(m["runs"]["pieces"]) == 2
    assert m["ratio"] == pytest.approx(m["pieces_s"] / m["table_s"])
    assert auto["quadrature"] is False and auto["choice"] in ("table", "pieces")
    assert auto["grew"] == (auto["table_res"][0] > auto["base_res"][0]
                            or auto["table_res"][1] > auto["base_res"][1])
    row = {"name": "3^3 grid, 8 bands", "tets": mesh.n_cells, "size": 24, "auto": auto,
           "crossings_all": 0.5, **m}
    results = {"date": "-", "wall_s": 1.0, "fast_crossings": 1.0, "base_res": auto["base_res"],
               "scenes": [row]}
    md = bench.markdown(results)
    assert "| 3^3 grid, 8 bands |" in md and f"{m['ratio']:.2f}x" in md
    pytest.importorskip("matplotlib")
    png = bench.plot(results, str(tmp_path / "p.png"))
    assert (tmp_path / "p.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png
