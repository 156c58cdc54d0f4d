"""Time series: .pvd, numbered file sets, every Exodus II step, XDMF; info and render of a series."""

import numpy as np
import pytest

from tetsprite import sorter
from tetsprite.cli import main
from tetsprite.sorter.errors import MeshFileError
from tetsprite.sorter.series import TimeSeries, is_series, read_series

meshio = pytest.importorskip("meshio")


def grid(n=2):
    pts, tets = sorter.grid_tets(n)
    return pts, tets


def write_steps(tmp_path, k=3, moving=False, name="step"):
    pts, tets = grid()
    paths = []
    for i in range(k):
        p = pts + (0.1 * i if moving else 0.0)
        path = tmp_path / f"{name}_{i:04d}.vtu"
        meshio.write(str(path), meshio.Mesh(p, [("tetra", tets)],
                                            point_data={"f": pts[:, 0] * (i + 1)}))
        paths.append(path)
    return pts, paths


def write_pvd(tmp_path, paths, times):
    rows = "\n".join(f'    <DataSet timestep="{t}" part="0" file="{p.name}"/>'
                     for t, p in zip(times, paths))
    path = tmp_path / "run.pvd"
    path.write_text(f'<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n'
                    f'  <Collection>\n{rows}\n  </Collection>\n</VTKFile>\n')
    return path


def write_exodus(path, times):
    netCDF4 = pytest.importorskip("netCDF4")
    pts, tets = grid()
    with netCDF4.Dataset(str(path), "w", format="NETCDF4") as d:
        for name, n in (("len_name", 33), ("num_dim", 3), ("num_nodes", len(pts)),
                        ("num_elem", len(tets)), ("num_el_blk", 1),
                        ("num_el_in_blk1", len(tets)), ("num_nod_per_el1", 4),
                        ("num_nod_var", 1), ("time_step", None)):
            d.createDimension(name, n)
        d.createVariable("time_whole", "f8", ("time_step",))[:] = times
        for i, c in enumerate("xyz"):
            d.createVariable(f"coord{c}", "f8", ("num_nodes",))[:] = pts[:, i]
        v = d.createVariable("connect1", "i4", ("num_el_in_blk1", "num_nod_per_el1"))
        v[:] = tets + 1
        v.elem_type = "TETRA"
        nv = d.createVariable("name_nod_var", "S1", ("num_nod_var", "len_name"))
        nv[:] = netCDF4.stringtochar(np.array(["T"], "S33"))
        vals = d.createVariable("vals_nod_var1", "f8", ("time_step", "num_nodes"))
        for k in range(len(times)):
            vals[k, :] = pts[:, 2] + 10 * k
    return pts


# ---------------------------------------------------------------- readers
def test_numbered_files_and_pvd_give_times_and_fields(tmp_path):
    pts, paths = write_steps(tmp_path)
    ts = read_series(str(tmp_path / "step_*.vtu"))
    assert len(ts) == 3 and list(ts.times) == [0, 1, 2] and ts.field_names == ["f"]
    assert ts.static_mesh
    m = ts.mesh(2)
    np.testing.assert_allclose(ts.values("f", 2), 3 * m.points[:, 0])
    pvd = write_pvd(tmp_path, paths[::-1], [0.5, 0.25, 0.0])     # listed out of order
    tp = read_series(pvd)
    assert is_series(pvd) and list(tp.times) == [0.0, 0.25, 0.5]
    np.testing.assert_allclose(tp.values("f", 1), 2 * tp.mesh(1).points[:, 0])
    assert tp.step_at(0.3) == 1
    listed = read_series([paths[1], paths[0]])                    # natural order
    np.testing.assert_allclose(listed.values("f", 0), ts.values("f", 0))


def test_a_moving_mesh_is_not_static(tmp_path):
    _, paths = write_steps(tmp_path, moving=True)
    assert not read_series(str(tmp_path / "step_*.vtu")).static_mesh


def test_every_exodus_step(tmp_path):
    path = tmp_path / "run.exo"
    pts = write_exodus(path, [0.0, 0.5, 2.0])
    assert is_series(path)
    ts = read_series(path)
    assert len(ts) == 3 and list(ts.times) == [0.0, 0.5, 2.0] and ts.static_mesh
    for k in range(3):
        m = ts.mesh(k)
        np.testing.assert_allclose(ts.values("T", k), m.points[:, 2] + 10 * k)
    assert ts.value_range("T") == (0.0, 21.0)


def test_xdmf_time_series(tmp_path):
    pts, tets = grid()
    path = tmp_path / "run.xdmf"
    with meshio.xdmf.TimeSeriesWriter(str(path), data_format="XML") as w:   # no h5py needed
        w.write_points_cells(pts, [("tetra", tets)])
        for k, t in enumerate([0.0, 1.5]):
            w.write_data(t, point_data={"u": pts[:, 1] * (k + 2)})
    ts = read_series(path)
    assert len(ts) == 2 and list(ts.times) == [0.0, 1.5]
    np.testing.assert_allclose(ts.values("u", 1), 3 * ts.mesh(1).points[:, 1])


def test_xdmf_time_series_in_hdf5(tmp_path, monkeypatch):
    pytest.importorskip("h5py")
    monkeypatch.chdir(tmp_path)            # meshio's writer puts the .h5 in the working folder
    pts, tets = grid()
    path = tmp_path / "run.xdmf"
    with meshio.xdmf.TimeSeriesWriter(str(path)) as w:            # arrays in run.h5
        w.write_points_cells(pts, [("tetra", tets)])
        for t in (0.0, 0.1, 0.2):
            w.write_data(t, point_data={"u": pts[:, 0] + t})
    ts = read_series(path)
    assert len(ts) == 3 and ts.static_mesh
    np.testing.assert_allclose(ts.values("u", 2), ts.mesh(2).points[:, 0] + 0.2)


def test_bad_series_say_what_and_where(tmp_path):
    with pytest.raises(MeshFileError, match="no file matches"):
        read_series(str(tmp_path / "none_*.vtu"))
    _, paths = write_steps(tmp_path, k=2)
    pvd = write_pvd(tmp_path, [paths[0], tmp_path / "gone.vtu"], [0, 1])
    with pytest.raises(MeshFileError, match="gone.vtu"):
        read_series(pvd)
    pvd = write_pvd(tmp_path, paths, [0, 0])
    with pytest.raises(MeshFileError, match="parts"):
        read_series(pvd)
    with pytest.raises(IndexError, match="no step 5"):
        read_series(str(tmp_path / "step_*.vtu")).mesh(5)
    with pytest.raises(MeshFileError, match="increase"):
        TimeSeries([lambda: None] * 2, [1.0, 1.0], "x")


# ---------------------------------------------------------------- command line
def test_info_prints_time_steps(tmp_path, capsys):
    path = tmp_path / "run.exo"
    write_exodus(path, [0.0, 0.5, 2.0])
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "3 time steps, t = 0, 0.5, 2" in out and "the same in every step" in out


@pytest.mark.gl
def test_render_all_steps_fixed_colour_range(tmp_path, capsys):
    from PIL import Image
    write_steps(tmp_path)
    pattern = str(tmp_path / "step_*.vtu")
    assert main(["render", pattern, "--all-steps", "--size", "24x24", "-o",
                 str(tmp_path / "t.png")]) == 0
    out = capsys.readouterr().out
    assert "colour range 0..3" in out                      # over every step, not per step
    imgs = [np.asarray(Image.open(tmp_path / f"t_{k:04d}.png")) for k in range(3)]
    assert all(i.shape == (24, 24, 3) for i in imgs)
    assert np.abs(imgs[2].astype(int) - imgs[0].astype(int)).max() > 10
    assert main(["render", pattern, "--time", "1.2", "--size", "24x24", "-o",
                 str(tmp_path / "one.png")]) == 0
    assert "step 1" in capsys.readouterr().out
    assert main(["render", str(tmp_path / "step_0000.vtu"), "--all-steps", "-o",
                 str(tmp_path / "x.png")]) == 1
    assert "not a time series" in capsys.readouterr().err


@pytest.mark.gl
def test_render_series_to_one_movie(tmp_path, capsys):
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    path = tmp_path / "run.exo"
    write_exodus(path, [0.0, 0.5, 2.0, 3.0])
    out = tmp_path / "run.mp4"
    assert main(["render", str(path), "--all-steps", "--size", "32x24", "--fps", "5",
                 "-o", str(out)]) == 0
    reader = imageio_ffmpeg.read_frames(str(out))
    meta = next(reader)
    assert meta["size"] == (32, 24) and sum(1 for _ in reader) == 4


@pytest.mark.gl
def test_only_the_scalars_travel_per_step(tmp_path, renderer):
    from tetsprite.renderer.opacity import transfer_function
    _, _ = write_steps(tmp_path)
    ts = read_series(str(tmp_path / "step_*.vtu"))
    r = renderer(16, 16)
    m = ts.mesh(0)
    scene = r.scene(m, tf=transfer_function((0, 3)), values=ts.values("f", 0))
    try:
        for k in range(1, len(ts)):
            scene.set_field(ts.values("f", k))
            assert scene.bytes_field == 4 * m.n_points
            assert r.render(scene).image[..., 3].max() > 0
    finally:
        scene.release()
