"""The machinery of bench/speed_vs_error.py (not the benchmark itself): the
on-disk reference cache, the reference's error against itself, the banded
orthographic reference, the Pareto front, and one tiny end-to-end scene."""

import os
import re
import sys

import numpy as np
import pytest

from tetsprite import Camera
from tetsprite.bench import speed_vs_error as sve
from tetsprite.bench.speed_vs_error_report import summary_lines
from tetsprite.renderer import exact as refmod
from tetsprite.renderer.image import image_error
from tetsprite.sorter.mesh import TetMesh
from tetsprite.sorter.samples import grid_tets, seismic_field

W = H = 32


def tiny_scene(name="tiny", n=4, size=(W, H), perspective=False):
    pts, tets = grid_tets(n)
    mesh = TetMesh(pts, tets, fields={"seismic": seismic_field(pts)})
    tf = sve.band_tf(mesh.field("seismic"), center=0.3, width=0.2, tau_max=15.0)
    cam = Camera.orbit(mesh, 30, 20, perspective=perspective)
    return sve.BenchScene(name, mesh, "seismic", tf, cam, size[0], size[1], "a 4^3 grid")


@pytest.fixture
def gl_or_skip():
    """Skip the test where no OpenGL context can be made."""
    from tetsprite.renderer.context import GLUnavailableError, create_context
    try:
        create_context().release()
    except GLUnavailableError as exc:
        pytest.skip(f"no OpenGL: {exc}")


@pytest.fixture
def counted(monkeypatch):
    """Count the calls of renderer.reference.render_reference."""
    calls = []
    real = refmod.render_reference

    def counting(*args, **kwargs):
        calls.append(args[4:6])
        return real(*args, **kwargs)

    monkeypatch.setattr(refmod, "render_reference", counting)
    return calls


def test_reference_is_cached_on_disk_and_reused(tmp_path, counted):
    scene = tiny_scene()
    img1, info1 = sve.cached_reference(scene, cache_dir=str(tmp_path))
    assert not info1["cached"] and len(counted) == 1
    assert os.path.exists(info1["path"]) and os.path.dirname(info1["path"]) == str(tmp_path)
    img2, info2 = sve.cached_reference(scene, cache_dir=str(tmp_path))
    assert info2["cached"] and len(counted) == 1, "the second call must not recompute"
    assert info2["key"] == info1["key"]
    np.testing.assert_array_equal(img1, img2)
    assert img1.shape == (H, W, 4) and img1.dtype == np.float32
    assert img1[..., 3].max() > 0.05, "the scene should not be empty"


def test_cache_key_follows_what_the_image_depends_on(tmp_path, counted):
    scene = tiny_scene()
    k = sve.reference_key(scene)
    assert sve.reference_key(tiny_scene()) == k                     # same scene, same key
    other_tf = sve.band_tf(scene.mesh.field("seismic"), center=0.5, width=0.2, tau_max=15.0)
    other_cam = Camera.orbit(scene.mesh, 31, 20)
    moved = TetMesh(scene.mesh.points * 1.01, scene.mesh.tets,
                    fields={"seismic": scene.mesh.field("seismic")})
    variants = [sve.BenchScene(**{**scene.__dict__, "tf": other_tf}),
                sve.BenchScene(**{**scene.__dict__, "cam": other_cam}),
                sve.BenchScene(**{**scene.__dict__, "width": W + 1}),
                sve.BenchScene(**{**scene.__dict__, "mesh": moved})]
    keys = {sve.reference_key(v) for v in variants}
    assert k not in keys and len(keys) == len(variants)
    sve.cached_reference(scene, cache_dir=str(tmp_path))
    sve.cached_reference(variants[0], cache_dir=str(tmp_path))
    assert len(counted) == 2


def test_reference_error_against_itself_is_zero(tmp_path):
    img, _ = sve.cached_reference(tiny_scene(), cache_dir=str(tmp_path))
    err = image_error(img, img)
    assert err == {"rmse_255": 0.0, "max_255": 0.0}


def test_banded_orthographic_reference_equals_the_whole_image(counted):
    scene = tiny_scene(size=(24, 40))
    whole = refmod.render_reference(scene.mesh, scene.field, scene.tf, scene.cam, 24, 40)
    counted.clear()
    banded = sve.tiled_reference(scene.mesh, scene.field, scene.tf, scene.cam, 24, 40, tile_rows=16)
    assert len(counted) == 3 and [c[1] for c in counted] == [16, 16, 8]
    err = image_error(banded, whole)
    assert err["max_255"] < 1e-3, err


def test_pareto_front_with_ties_and_dominated_points():
    #          0    1    2    3    4    5    6    7    8
    times = [1.0, 2.0, 2.0, 3.0, 1.0, 4.0, 2.0, 5.0, np.nan]
    errs = [5.0, 3.0, 3.0, 1.0, 6.0, 1.0, 4.0, 0.5, 0.1]
    front = sve.pareto_front(times, errs)
    # 1 and 2 are equal (both kept); 4 is dominated by 0 (same time, larger
    # error); 5 by 3 (same error, slower); 6 by 1; 8 is not finite.
    assert front == [0, 1, 2, 3, 7]
    assert sve.pareto_front([], []) == []
    assert sve.pareto_front([1.0], [1.0]) == [0]
    assert sve.pareto_front([1.0, 1.0], [1.0, 1.0]) == [0, 1]
    # A single best point dominates everything else.
    assert sve.pareto_front([1, 2, 3], [1, 2, 3]) == [0]
    with pytest.raises(ValueError):
        sve.pareto_front([1, 2], [1])


def _row(name, axis, table, rmse, frame_s, **changes):
    cfg = sve.Config(name=name, axis=axis, **changes)
    return {"name": name, "axis": axis, "options": cfg.options(), "table": table,
            "rmse_255": rmse, "max_255": 10 * rmse, "frame_s": frame_s}


def test_default_twins_build_the_same_table_with_the_same_settings():
    t = "128x128x64 support axis, linear lengths 0..0.02"
    rows = [_row("default", "default", t, 0.01, 1.0),
            # asked differently, built the same: twins
            _row("table 128x128x64 linear", "table", t, 0.01, 0.8, length_axis="linear"),
            _row("support axis", "table axis", t, 0.01, 0.9, table_axis="support"),
            # another table, another setting, or another image: not twins
            _row("table 128x128x64 log", "table", "128x128x64 support axis, log lengths "
                 "0.0002..0.02", 0.02, 0.7, length_axis="log"),
            _row("mpvo sort", "sort", t, 0.01, 0.7, sort="mpvo"),
            _row("odd", "table axis", t, 0.03, 0.7, table_axis="pieces")]
    assert sve.default_twins(rows) == {"table 128x128x64 linear", "support axis"}
    assert sve.default_twins(rows[1:]) == set()
    # the summary neither lists a twin as the fastest nor as the most accurate
    for r in rows:
        r["twin"] = r["name"] in sve.default_twins(rows)
    rows[-1]["rmse_255"] = 0.5
    sc = {"name": "s", "rows": rows, "peers": [], "front": ["mpvo sort"]}
    line = summary_lines({"scenes": [sc]})[-2]
    assert line.count("mpvo sort: 700.0, 0.010") == 2, line
    assert "linear" not in line and "support axis" not in line, line


def test_on_a_convex_mesh_the_mpvo_sort_is_a_twin_of_the_exact_default():
    t = "128x128x64 support axis, linear lengths 0..0.02"
    fine = "256x256x128 support axis, linear lengths 0..0.02"
    # (name, axis, table built, RMSE, frame s, changed settings)
    specs = [("default", "default", t, 0.01, 1.0, {}),
             ("mpvo sort", "sort", t, 0.01, 0.7, {"sort": "mpvo"}),
             ("centroid sort", "sort", t, 0.01, 0.7, {"sort": "centroid"}),
             ("fine: table 256 + mpvo", "combo", fine, 0.005, 1.2,
              {"sort": "mpvo", "table_res": (256, 128)})]
    rows = [_row(*spec[:5], **spec[5]) for spec in specs]
    # exact = mpvo only where the mesh is convex; another sort or table never
    assert sve.default_twins(rows, convex=True) == {"mpvo sort"}
    assert sve.default_twins(rows, convex=False) == set()
    # a different image is not a twin, whatever the settings
    rows[1]["max_255"] *= 2
    assert sve.default_twins(rows, convex=True) == set()


def test_a_footprint_request_that_draws_what_the_default_draws_is_a_twin():
    t = "128x128x64 support axis, linear lengths 0..0.02"
    draw = {"n_sprites": 900, "n_quads": 100, "n_hull": 0, "n_runs": 3}
    rows = [_row("default", "default", t, 0.01, 1.0),
            _row("sprite footprint", "footprint", t, 0.01, 0.9, footprint="sprite"),
            _row("hull footprint", "footprint", t, 0.01, 0.8, footprint="hull"),
            _row("no majority", "footprint", t, 0.01, 0.9, hull_majority=False),
            _row("sprite + mpvo", "combo", t, 0.01, 0.9, footprint="sprite", sort="mpvo")]
    for r in rows:
        r.update(draw)
    rows[2].update(n_hull=900)          # the hull drew what the default drew as sprites
    # the sprite request and the majority rule off changed nothing in this view
    assert sve.default_twins(rows) == {"sprite footprint", "no majority"}
    # another draw call split, or draw counts missing (older results): not twins
    rows[1]["n_runs"] = 4
    del rows[3]["n_hull"]
    assert sve.default_twins(rows) == set()
    # the same image with another footprint drawn is not a twin
    rows[0].update(n_hull=900)
    rows[1]["n_runs"] = 3
    assert sve.default_twins(rows) == {"hull footprint"}


def test_an_integration_request_is_compared_by_what_the_scene_took():
    t, none = "128x128x64 support axis, linear lengths 0..0.02", "none (per-fragment pieces)"
    rows = [_row("default", "default", t, 0.01, 1.0),
            _row("table integration", "integration", t, 0.01, 0.9, integration="table"),
            _row("per-fragment pieces", "integration", none, 0.001, 1.3, integration="pieces")]
    # rows of older results say nothing of what was taken: "auto" is not "table"
    assert sve.default_twins(rows) == set()
    for r, took in zip(rows, ("table", "table", "pieces")):
        r["integration"] = took
    assert sve.default_twins(rows) == {"table integration"}
    # where "auto" took the pieces, the forced pieces are the twin
    rows[0].update(integration="pieces", table=none, rmse_255=0.001, max_255=0.01)
    assert sve.default_twins(rows) == {"per-fragment pieces"}


def test_rounds_are_shuffled_permutations_that_change_each_ones_neighbours():
    from tetsprite.bench import round_order
    orders = [round_order(25, k) for k in range(5)]
    for o in orders:
        assert sorted(o) == list(range(25))
    assert orders == [round_order(25, k) for k in range(5)]     # the same for every run
    # the default (0) does not follow one configuration every round
    before = {o[o.index(0) - 1] for o in orders if o.index(0) > 0}
    assert len(before) >= 2, orders
    assert round_order(0, 3) == [] and round_order(1, 7) == [0]


def test_centroid_order_is_front_to_back_by_centroid_depth():
    scene = tiny_scene()
    mesh = scene.mesh
    cents = mesh.local_points[mesh.tets].mean(axis=1)
    order = sve.centroid_order(cents, scene.cam.view_dir)
    assert order.dtype == np.int32 and np.array_equal(np.sort(order), np.arange(mesh.n_cells))
    depth = cents[order] @ np.asarray(scene.cam.view_dir)
    assert (np.diff(depth) >= 0).all()


def test_configurations_vary_one_axis_at_a_time():
    configs = sve.configurations()
    names = [c.name for c in configs]
    assert len(names) == len(set(names)) and configs[0] == sve.DEFAULT
    fields = ("framebuffer", "fragment", "table_res", "length_axis", "table_axis", "sort",
              "primitive", "footprint", "hull_majority", "integration", "field_offsets")
    for c in configs:
        changed = [f for f in fields if getattr(c, f) != getattr(sve.DEFAULT, f)]
        if c.axis == "table":
            assert set(changed) <= {"table_res", "length_axis", "integration"} and changed
        elif c.axis == "table axis":
            assert "table_axis" in changed
            assert set(changed) <= {"table_axis", "table_res", "integration"}
        if c.axis in ("table", "table axis") or (c.axis == "combo" and "table_res" in changed):
            assert c.integration == "table", c.name       # the table asked for, drawn
        elif c.axis not in ("default", "combo"):
            assert len(changed) == 1, (c.name, changed)
    assert {c.sort for c in configs} == set(sve.SORTS)
    assert {c.footprint for c in configs if c.axis == "footprint"} == {"sprite", "hull", "auto"}
    assert sve.DEFAULT.renderer_kwargs()["footprint"] == "auto" and sve.DEFAULT.hull_majority
    assert sve.DEFAULT.renderer_kwargs()["integration"] == "auto"
    assert [c.renderer_kwargs()["integration"] for c in configs if c.axis == "integration"] \
        == ["pieces", "table"]
    assert sve.DEFAULT.field_offsets
    assert [c.field_offsets for c in configs if c.axis == "field offset"] == [False]


@pytest.mark.gl
def test_tiny_scene_with_per_fragment_pieces(tmp_path, gl_or_skip):
    pieces, table = [c for c in sve.configurations(quick=True) if c.axis == "integration"]
    res = sve.run_scene(tiny_scene(), [sve.DEFAULT, pieces, table], frames=1, peers=[],
                        quick=True, peer_cap=10.0, cache_dir=str(tmp_path), workdir=str(tmp_path))
    d, p, t = res["rows"]
    assert p["table"] == "none (per-fragment pieces)" and not p["twin"]
    assert p["rmse_255"] < 1.0 and p["frame_s"] > 0
    assert p["integration"] == "pieces" and p["table_probe"] is None
    # a gentle band: "auto" keeps the table, so the forced table is its twin
    assert d["integration"] == t["integration"] == "table" and t["table_probe"] is None
    assert d["table_probe"]["choice"] == "table" and d["table_probe"]["samples"] > 0
    assert res["default_integration"] == "table" and res["default_probe"] == d["table_probe"]
    assert t["twin"] and res["twins"] == [table.name]
    report = {"date": "-", "quick": True, "frames": 1, "peer_cap": 10.0, "configs": [],
              "scenes": [res], "skipped_scenes": [], "peer_note": "", "wall_s": 1.0,
              "machine": sve._machine("cpu", d["gl_renderer"], d["gl_version"])}
    assert "Default integration: auto -> **table**" in sve.markdown(report)
    # the pieces taken for speed: no table figures to give, the crossings instead
    fast = {"samples": 4096, "crossings": 0.85, "choice": "pieces", "reason": "speed",
            "max_255": None, "tail_255": None, "rms_255": None}
    report["scenes"] = [dict(res, default_integration="pieces", default_probe=fast)]
    md = sve.markdown(report)
    assert "Default integration: auto -> **pieces** (for speed:" in md
    assert "cross 0.85 times on average" in md and "the table not probed" in md


def test_missing_peer_module_is_a_reason_not_an_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "tetsprite.bench.vtk_peer", None)   # -> ImportError
    mod, reason = sve._peer_module()
    assert mod is None and "vtk_peer" in reason


@pytest.mark.gl
def test_tiny_scene_end_to_end(tmp_path, gl_or_skip):
    scene = tiny_scene()
    configs = [sve.DEFAULT,
               sve.Config(name="auto again", axis="table axis", table_axis="auto"),
               sve.Config(name="none sort", axis="sort", sort="none"),
               sve.Config(name="quads", axis="primitive", primitive="quads")]
    res = sve.run_scene(scene, configs, frames=1, peers=[], quick=True, peer_cap=10.0,
                        cache_dir=str(tmp_path), workdir=str(tmp_path))
    assert [r["name"] for r in res["rows"]] == ["default", "auto again", "none sort", "quads"]
    d = res["rows"][0]
    assert d["rmse_255"] < 1.0 and d["frame_s"] > 0 and d["n_quads"] == 0
    assert res["rows"][3]["n_quads"] == res["rows"][3]["n_drawn"] > 0
    # the same configuration again is the default's twin: shown, never on the front
    assert res["twins"] == ["auto again"] and res["rows"][1]["twin"]
    assert not res["rows"][1]["pareto"] and "auto again" not in res["front"]
    assert [r["twin"] for r in res["rows"]] == [False, True, False, False]
    assert any(r["pareto"] for r in res["rows"]) and res["front"]
    # The report writers accept it.
    report = {"date": "-", "quick": True, "frames": 1, "peer_cap": 10.0, "configs": [],
              "scenes": [res], "skipped_scenes": [{"scene": "x", "reason": "absent"}],
              "peer_note": "", "wall_s": 1.0,
              "machine": sve._machine("cpu", d["gl_renderer"], d["gl_version"])}
    sve.write_md(report, str(tmp_path / "r.md"))
    text = (tmp_path / "r.md").read_text()
    assert "| default |" in text and "| auto again |" in text and "| = default |" in text


@pytest.mark.gl
def test_tiny_scene_reports_intervals_and_the_noise_check(tmp_path, gl_or_skip):
    configs = [sve.DEFAULT, sve.Config(name="auto again", axis="table axis", table_axis="auto"),
               sve.Config(name="mpvo sort", axis="sort", sort="mpvo"),
               sve.Config(name="rgba8", axis="framebuffer", framebuffer="rgba8")]
    res = sve.run_scene(tiny_scene(), configs, frames=3, peers=[], quick=True, peer_cap=10.0,
                        cache_dir=str(tmp_path), workdir=str(tmp_path))
    rows = {r["name"]: r for r in res["rows"]}
    # a convex grid: the exact and the MPVO sort are timed as one
    assert res["pooled_sorts"] == ["exact", "mpvo"]
    assert res["sort_info"]["exact"]["seconds"] == res["sort_info"]["mpvo"]["seconds"]
    for name in ("auto again", "mpvo sort", "rgba8"):
        v = rows[name]["vs_default"]
        assert v["lo"] <= v["ratio"] <= v["hi"] and v["verdict"] in ("faster", "slower", "same")
        assert len(rows[name]["render_runs"]) == len(rows["default"]["render_runs"]) >= 3
    assert isinstance(res["dominating"], list)
    report = {"date": "-", "quick": True, "frames": 3, "peer_cap": 10.0, "configs": [],
              "scenes": [res], "skipped_scenes": [], "peer_note": "", "wall_s": 1.0,
              "machine": sve._machine("cpu", rows["default"]["gl_renderer"],
                                      rows["default"]["gl_version"])}
    text = sve.markdown(report)
    # "auto again" is always a twin; "mpvo sort" where the search drivers gave
    # the same order within the levels (then the same image)
    assert re.search(r"Noise check: the default's [12] twin\(s\)", text), text
    assert "sorts timed as one: exact and mpvo" in text
    assert "Dominating the default by the medians:" in text
