"""Sort-last rendering over MPI: P ranks give the single-process image.

Each test starts ``mpiexec`` (from the ``mpi`` extra) with a timeout; the
distributed image must equal the single-process image of the same scene
within RMSE <= 0.1/255 and max <= 1/255, and every rank must report its own
share of the cells.
"""

import importlib.util
import json
import os
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest

from tetsprite.renderer.image import image_error
from tetsprite.renderer.transfer import TransferFunction
from tetsprite.sorter import Camera, TetMesh, grid_tets, read_mesh
from tetsprite.sorter.hard_cases import ring
from tetsprite.sorter.partition import kd_partition
from tetsprite.sorter.samples import seismic_field
from tetsprite.testing import data_file

MPIEXEC = shutil.which("mpiexec", path=os.path.dirname(sys.executable)) or shutil.which("mpiexec")
pytestmark = [
    pytest.mark.gl,
    pytest.mark.skipif(MPIEXEC is None, reason="mpiexec not found (pip install 'tetsprite[mpi]')"),
    pytest.mark.skipif(importlib.util.find_spec("mpi4py") is None,
                       reason="mpi4py not installed (pip install 'tetsprite[mpi]')"),
]

SIZE = (72, 56)
OPTIONS = {"table_res": (32, 16)}
RMSE, MAX = 0.1, 1.0

# Runs under mpiexec: renders every case of a JSON list with all ranks.
DRIVER = r"""
import json, sys
import numpy as np
from tetsprite import distributed
from tetsprite.renderer.transfer import TransferFunction
from tetsprite.sorter import Camera, TetMesh
comm = distributed.mpi_comm_world()
for c in json.load(open(sys.argv[1])):
    mesh = None
    if comm.rank == 0:
        d = np.load(c["mesh"])
        mesh = TetMesh(d["points"], d["tets"], {"f": d["f"]})
    res = distributed.render(comm, mesh, "f", TransferFunction.from_json(c["tf"]),
                             Camera.from_dict(c["camera"]), tuple(c["size"]), backend="numpy",
                             renderer_options={"table_res": (32, 16)})
    sys.stderr.write(c["name"] + " " + res.stats.line() + "\n")
    sys.stderr.flush()
    if comm.rank == 0:
        np.save(c["out"], res.image)
"""


def _ball(n=900, seed=1):
    from scipy.spatial import Delaunay
    rng = np.random.default_rng(seed)
    d = rng.standard_normal((n, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    pts = np.vstack([d * rng.random((n, 1)) ** (1 / 3), d[: n // 4]])
    return TetMesh(pts, Delaunay(pts).simplices, drop_degenerate=True)


def _mesh(name):
    if name == "grid":
        p, t = grid_tets(8, scheme=5)
        m = TetMesh(p, t)
    elif name == "ball":
        m = _ball()
    elif name == "ring":
        m = ring()
    else:
        m = read_mesh(str(data_file("spx/spx.inp")), drop_degenerate=True)
    values = m.fields["density"] if "density" in m.fields else seismic_field(m.points)
    return m, np.asarray(values)


def _tf(values, mesh):
    diag = float(np.linalg.norm(np.ptp(mesh.points, axis=0)))
    return TransferFunction.from_colormap("viridis", field_range=(float(values.min()),
                                                                  float(values.max())),
                                          tau_max=8.0 / diag)


def _between_planes(mesh, p):
    """A perspective eye outside the mesh whose coordinates lie between the
    root plane and the next plane of the k-d tree of ``p`` leaves."""
    part = kd_partition(mesh.points, mesh.tets, p)
    n0, n1 = part.nodes[0], part.nodes[1]
    lo, hi = mesh.bounds
    eye = 0.5 * (lo + hi)
    eye[n0.axis] = n0.value + 0.02 * (hi - lo)[n0.axis]
    if n1.axis != n0.axis:
        eye[n1.axis] = n1.value - 0.02 * (hi - lo)[n1.axis]
    free = [a for a in range(3) if a not in (n0.axis, n1.axis)][0]
    eye[free] = hi[free] + 1.5 * np.ptp(mesh.points, axis=0).max()
    target = 0.5 * (lo + hi)
    up = np.zeros(3)
    up[n0.axis] = 1.0
    return Camera.perspective(eye, target, up, 40.0)


def _camera(kind, mesh, p):
    if kind == "ortho":
        return Camera.framing(mesh, view_dir=(0.45, -0.3, -0.84), aspect=SIZE[0] / SIZE[1])
    if kind == "persp":
        return Camera.orbit(mesh, 35.0, 25.0, perspective=True, fov_y=35.0)
    return _between_planes(mesh, p)


def _run(cmd, timeout=150, **kw):
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, **kw)


def _distributed_cases(tmp_path, p, cases, renderer):
    meshes, jobs = {}, []
    for name, kind in cases:
        if name not in meshes:
            mesh, values = _mesh(name)
            path = tmp_path / f"{name}.npz"
            np.savez(path, points=mesh.points, tets=mesh.tets, f=values)
            meshes[name] = (mesh, values, path)
        mesh, values, path = meshes[name]
        cam = _camera(kind, mesh, p)
        jobs.append({"name": f"{name}-{kind}", "mesh": str(path), "tf": _tf(values, mesh).to_json(),
                     "camera": cam.to_dict(), "size": list(SIZE),
                     "out": str(tmp_path / f"{name}-{kind}.npy")})
    spec = tmp_path / "cases.json"
    spec.write_text(json.dumps(jobs))
    res = _run([MPIEXEC, "-n", str(p), sys.executable, "-c", DRIVER, str(spec)])
    assert res.returncode == 0, res.stderr[-3000:]
    for job, (name, kind) in zip(jobs, cases):
        mesh, values, _ = meshes[name]
        # every rank reports its piece, and the pieces share the work
        lines = re.findall(rf"^{job['name']} rank (\d+)/{p}: ([\d,]+) cells", res.stderr, re.M)
        assert sorted(int(r) for r, _ in lines) == list(range(p)), res.stderr[-2000:]
        cells = [int(c.replace(",", "")) for _, c in lines]
        assert sum(cells) >= mesh.n_cells and max(cells) < mesh.n_cells
        r = renderer(*SIZE, **OPTIONS)
        cam = Camera.from_dict(job["camera"])
        single = r.render(r.scene(mesh, values=values, tf=_tf(values, mesh)), cam,
                          sort_backend="numpy").image
        assert single[..., 3].max() > 0.2, f"{job['name']}: the scene is nearly empty"
        err = image_error(np.load(job["out"]), single)
        assert err["rmse_255"] <= RMSE and err["max_255"] <= MAX, (job["name"], err)


def test_two_ranks_match_one(tmp_path, renderer):
    _distributed_cases(tmp_path, 2, [("grid", "ortho"), ("ball", "persp"), ("ring", "ortho")],
                       renderer)


def test_three_ranks_match_one(tmp_path, renderer):
    _distributed_cases(tmp_path, 3, [("grid", "persp"), ("ball", "ortho"), ("ball", "between"),
                                     ("ring", "persp"), ("ring", "between")], renderer)


def test_four_ranks_binary_swap(tmp_path, renderer):
    _distributed_cases(tmp_path, 4, [("ball", "persp"), ("ring", "between")], renderer)


def test_three_ranks_spx_non_convex(tmp_path, renderer):
    _distributed_cases(tmp_path, 3, [("spx", "ortho"), ("spx", "between")], renderer)


def test_every_rank_integrates_as_the_rank_that_needs_the_pieces(tmp_path, renderer):
    """A deep narrow band in one half of a slab, its colour ramping with its
    extinction (so that "auto" probes the table): under integration "auto"
    the rank holding it takes the per-fragment pieces, the other's probe
    alone would keep the table; both must draw with the pieces."""
    from tetsprite.bench.speed_vs_error_narrow import narrow_tf, ramped_colour
    pts, tets = grid_tets(12, 6, 6, bounds=((0, 0, 0), (2, 1, 1)))
    values = pts[:, 0] + 0.3 * pts[:, 1]
    mesh = TetMesh(pts, tets, {"f": values})
    tf = ramped_colour(narrow_tf(mesh, center=0.8, depth=100.0))
    # the premise: probed apart, the two pieces choose differently
    r = renderer(*SIZE, **OPTIONS)
    part = kd_partition(mesh.points, mesh.tets, 2, {"f": values})
    alone = [r.scene(TetMesh(lf.points, lf.tets, {"f": lf.fields["f"]}, rel_volume_tol=1e-20),
                     field="f", tf=tf).integration for lf in part.leaves]
    assert sorted(alone) == ["pieces", "table"]
    path = tmp_path / "slab.npz"
    np.savez(path, points=pts, tets=tets, f=values)
    cam = Camera.orbit(mesh, 30.0, 20.0)
    job = {"name": "slab", "mesh": str(path), "tf": tf.to_json(), "camera": cam.to_dict(),
           "size": list(SIZE), "out": str(tmp_path / "slab.npy")}
    spec = tmp_path / "cases.json"
    spec.write_text(json.dumps([job]))
    res = _run([MPIEXEC, "-n", "2", sys.executable, "-c", DRIVER, str(spec)])
    assert res.returncode == 0, res.stderr[-3000:]
    used = re.findall(r"^slab rank (\d)/2: .*, integration (\w+)$", res.stderr, re.M)
    assert sorted(used) == [("0", "pieces"), ("1", "pieces")], res.stderr[-2000:]
    single = r.render(r.scene(mesh, field="f", tf=tf), cam, sort_backend="numpy").image
    assert r.scene(mesh, field="f", tf=tf).integration == "pieces"
    assert single[..., 3].max() > 0.2
    err = image_error(np.load(job["out"]), single)
    assert err["rmse_255"] <= RMSE and err["max_255"] <= MAX, err


def _write_grid(tmp_path):
    import meshio
    p, t = grid_tets(6, scheme=5)
    path = tmp_path / "grid.vtu"
    meshio.write(path, meshio.Mesh(p, [("tetra", t)], point_data={"f": seismic_field(p)}))
    return path


def test_cli_distributed_npy_matches_single_process(tmp_path, renderer):
    from tetsprite.cli import build_parser
    from tetsprite.cli.render import camera_of, transfer_function
    from tetsprite.cli.args import load_mesh
    path = _write_grid(tmp_path)
    argv = ["render", str(path), "--field", "f", "--view", "1,0.4,-0.3", "--size", "48x40",
            "--backend", "numpy", "--distributed", "-o", str(tmp_path / "out.npy")]
    res = _run([MPIEXEC, "-n", "3", sys.executable, "-m", "tetsprite", *argv])
    assert res.returncode == 0, res.stderr[-3000:]
    assert len(re.findall(r"^rank \d/3: [\d,]+ cells, ", res.stderr, re.M)) == 3, res.stderr
    image = np.load(tmp_path / "out.npy")
    assert image.dtype == np.float32 and image.shape == (40, 48, 4)
    args = build_parser().parse_args(argv)
    mesh = load_mesh(args.mesh)
    tf = transfer_function(args.tf, mesh.field("f"), mesh)
    r = renderer(48, 40)
    single = r.render(r.scene(mesh, field="f", tf=tf), camera_of(args, mesh),
                      sort_backend="numpy").image
    err = image_error(image, single)
    assert single[..., 3].max() > 0.2 and err["rmse_255"] <= RMSE and err["max_255"] <= MAX, err


def test_a_failing_rank_stops_every_rank(tmp_path):
    """Rank 1 has no usable EGL: both ranks exit non-zero with rank 1's
    message, within the timeout; a missing file on rank 0 likewise."""
    path = _write_grid(tmp_path)
    cmd = [sys.executable, "-m", "tetsprite", "render", str(path), "--size", "16x16",
           "--backend", "numpy", "--distributed", "-o", str(tmp_path / "x.png")]
    res = _run([MPIEXEC, "-n", "1", *cmd, ":", "-n", "1", "-env", "__EGL_VENDOR_LIBRARY_FILENAMES",
                "/nonexistent.json", "-env", "EGL_PLATFORM", "none", *cmd], timeout=90)
    assert res.returncode != 0
    assert res.stderr.count("error: rank 1/2 failed in render") == 2, res.stderr[-3000:]
    assert not (tmp_path / "x.png").exists()
    cmd[4] = str(tmp_path / "missing.vtu")
    res = _run([MPIEXEC, "-n", "2", *cmd], timeout=90)
    assert res.returncode != 0
    assert res.stderr.count("error: rank 0/2 failed in read") == 2, res.stderr[-3000:]
