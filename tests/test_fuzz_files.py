"""Damaged copies of the real files: truncated, bytes flipped, counts made
wrong or huge, numbers made NaN.  Every outcome is a valid TetMesh or one of
our named MeshErrors with a one-line message naming the file: no hang, no
crash of the process, no MemoryError.  Each read runs in a forked child with
a time limit and an address-space limit (3 GiB more than it inherits), so a
hang or a crash is seen as one."""
import itertools
import multiprocessing
import os
import re
import resource
import shutil
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from tetsprite import sorter
from tetsprite.testing import DATA

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"),
                                reason="the isolation of each read uses fork")

SMALL = ["vtk_cells/Hexahedron.vtu", "vtk_cells/Voxel.vtu", "vtk_cells/Wedge.vtu",
         "mixed_small/uGridEx.vtk", "mixed_small/tetraMesh.vtk", "mixed_small/PentaHexa.vtk",
         "mixed_small/CylinderLinear.vtk", "skfem_msh/box.msh", "skfem_msh/cuubat.msh",
         "skfem_msh/quadratic_sphere_tet.msh", "sfepy/matrix_fiber.mesh", "post_vtk/post.vtk",
         "can/can.vtu", "disk_out_ref/disk_out_ref.ex2", "small/smallxyz.bin",
         "small/smallq.bin", "spx/spx.kvsml", "spx/spx_havs.off"]
COMPANIONS = {"small/smallxyz.bin": ["small/smallq.bin"],
              "small/smallq.bin": ["small/smallxyz.bin"],
              "spx/spx.kvsml": ["spx/spx_coord.dat", "spx/spx_connect.dat", "spx/spx_value.dat"]}
TIME_LIMIT = 30
MEMORY_LIMIT = 3 << 30
NAMED = tuple(c for c in vars(sorter.errors).values()
              if isinstance(c, type) and issubclass(c, sorter.MeshError))


def _child(path, conn):
    # MEMORY_LIMIT on top of the address space the fork inherits (the test
    # process's own grows with every GL context and kernel build of the suite)
    with open("/proc/self/statm") as f:
        held = int(f.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
    hard = resource.getrlimit(resource.RLIMIT_AS)[1]
    limit = held + MEMORY_LIMIT if hard == resource.RLIM_INFINITY else min(hard, held + MEMORY_LIMIT)
    resource.setrlimit(resource.RLIMIT_AS, (limit, hard))
    try:
        mesh = sorter.read_mesh(path, drop_degenerate=True)
        t = mesh.tets
        ok = (mesh.n_cells > 0 and t.min() >= 0 and t.max() < mesh.n_points
              and np.isfinite(mesh.points).all()
              and all(np.isfinite(v).all() for v in mesh.fields.values()))
        conn.send(("mesh", bool(ok), mesh.n_cells))
    except sorter.MeshError as exc:
        conn.send(("named", type(exc).__name__, str(exc)))
    except BaseException as exc:  # what the test must never see
        conn.send(("other", type(exc).__name__, str(exc)[:300]))
    finally:
        conn.close()


def read_isolated(path):
    """('mesh', valid, cells) | ('named', class, message) | ('other', ...)
    | ('hang',) | ('crash', exit code), from reading ``path`` in a child."""
    ctx = multiprocessing.get_context("fork")
    recv, send = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child, args=(str(path), send), daemon=True)
    proc.start()
    send.close()
    try:
        if not recv.poll(TIME_LIMIT):
            proc.kill()
            proc.join()
            return ("hang",)
        try:
            return recv.recv()
        except EOFError:
            proc.join()
            return ("crash", proc.exitcode)
    finally:
        recv.close()
        proc.join(5)


def check(outcome, path):
    assert outcome[0] in ("mesh", "named"), f"{path}: {outcome}"
    if outcome[0] == "mesh":
        assert outcome[1], f"{path}: an invalid mesh came back"
    else:
        msg = outcome[2]
        assert outcome[1] in {c.__name__ for c in NAMED}
        assert msg and "\n" not in msg and os.path.basename(str(path)) in msg, msg


def _small_plot3d(folder):
    """A 4 x 3 x 3 corner of the Combustion Chamber grid and its q file."""
    from tetsprite.sorter.readers.plot3d import read_plot3d
    raw = read_plot3d(str(DATA / "comb" / "combxyz.bin"))
    a, b, c = raw.meta["dims"][0]
    i, j, k = np.meshgrid(np.arange(4), np.arange(3), np.arange(3), indexing="ij")
    idx = (i + a * (j + b * k)).ravel(order="F")
    dims = np.array([4, 3, 3], ">i4").tobytes()
    xyz = raw.points[idx].T.astype(">f4").tobytes()
    q = np.vstack([raw.point_data["density"][idx], raw.point_data["momentum"][idx].T,
                   raw.point_data["energy"][idx]]).astype(">f4").tobytes()
    (folder / "smallxyz.bin").write_bytes(dims + xyz)
    (folder / "smallq.bin").write_bytes(dims + np.zeros(4, ">f4").tobytes() + q)


@pytest.fixture(scope="module")
def originals(tmp_path_factory):
    if not (DATA / "comb" / "combxyz.bin").exists():
        pytest.skip(f"real-mesh collection not found: {DATA} (set TETSPRITE_DATA)")
    root = tmp_path_factory.mktemp("originals")
    (root / "small").mkdir()
    _small_plot3d(root / "small")
    out = {}
    for rel in SMALL + [c for v in COMPANIONS.values() for c in v]:
        src = root / rel if rel.startswith("small/") else DATA / rel
        out[rel] = src.read_bytes()
    return out, tmp_path_factory.mktemp("damaged")


_counter = itertools.count()


def _place(folder, rel, data, originals):
    """Write ``data`` as ``rel``'s copy in a fresh folder (with the files it names)."""
    d = folder / f"case{next(_counter)}"
    d.mkdir()
    name = os.path.basename(rel)
    for other in COMPANIONS.get(rel, []):
        (d / os.path.basename(other)).write_bytes(originals[other])
    (d / name).write_bytes(data)
    return d / name


NUMBERS = [b"0", b"-1", b"7", b"1000000000000", b"99999999999999999999", b"nan", b"inf",
           b"-nan", b"1e308"]
damage = st.one_of(
    st.tuples(st.just("truncate"), st.floats(0, 1)),
    st.tuples(st.just("flip"), st.lists(st.tuples(st.floats(0, 1), st.integers(0, 255)),
                                        min_size=1, max_size=16)),
    st.tuples(st.just("number"), st.integers(0, 10 ** 6), st.sampled_from(NUMBERS)),
    st.tuples(st.just("int32"), st.floats(0, 1), st.sampled_from([0, -1, 2 ** 31 - 1, 10 ** 9]),
              st.sampled_from([">", "<"])),
)


def apply(data, how):
    b = bytearray(data)
    if how[0] == "truncate":
        return bytes(b[:int(how[1] * len(b))])
    if how[0] == "flip":
        for pos, val in how[1]:
            b[min(int(pos * len(b)), len(b) - 1)] = val
        return bytes(b)
    if how[0] == "number":
        nums = list(re.finditer(rb"\d+(\.\d+)?", bytes(b[:200_000])))
        if nums:
            m = nums[how[1] % len(nums)]
            b[m.start():m.end()] = how[2]
        return bytes(b)
    pos = min(int(how[1] * len(b)) // 4 * 4, max(len(b) - 4, 0))
    b[pos:pos + 4] = np.array([how[2]], f"{how[3]}i4").tobytes()
    return bytes(b)


@settings(max_examples=45, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@pytest.mark.slow
@given(rel=st.sampled_from(SMALL), how=damage)
def test_damaged_copies_read_or_fail_clearly(originals, rel, how):
    data, folder = originals
    path = _place(folder, rel, apply(data[rel], how), data)
    check(read_isolated(path), path)
    shutil.rmtree(path.parent)


def _edit(data, pattern, repl):
    new, n = re.subn(pattern, repl, data, count=1)
    assert n == 1, pattern
    return new


HUGE = [  # (file, pattern, replacement): a declared count of 10^12
    ("mixed_small/tetraMesh.vtk", rb"POINTS \d+", b"POINTS 1000000000000"),
    ("mixed_small/tetraMesh.vtk", rb"CELLS \d+ \d+", b"CELLS 1000000000000 5000000000000"),
    ("post_vtk/post.vtk", rb"POINTS \d+", b"POINTS 1000000000000"),
    ("mixed_small/CylinderLinear.vtk", rb"CELLS \d+", b"CELLS 1000000000000"),
    ("vtk_cells/Hexahedron.vtu", rb'NumberOfPoints="\d+"', b'NumberOfPoints="1000000000000"'),
    ("can/can.vtu", rb'NumberOfCells="\d+"', b'NumberOfCells="1000000000000"'),
    ("skfem_msh/box.msh", rb"\$Nodes\n\d+", b"$Nodes\n1000000000000"),
    ("sfepy/matrix_fiber.mesh", rb"Hexahedra\n *\d+", b"Hexahedra\n1000000000000"),
    ("small/smallxyz.bin", rb"^\x00\x00\x00\x04", b"\x7f\xff\xff\xff"),
]


@pytest.mark.parametrize("rel, pattern, repl", HUGE, ids=[f"{h[0]}:{h[2][:20]!r}" for h in HUGE])
def test_huge_declared_counts_fail_fast_without_memory_errors(originals, rel, pattern, repl):
    data, folder = originals
    path = _place(folder, rel, _edit(data[rel], pattern, repl), data)
    out = read_isolated(path)
    check(out, path)


def test_huge_exodus_dimension_is_refused(originals):
    data, folder = originals
    raw = data["disk_out_ref/disk_out_ref.ex2"]
    at = raw.index(b"num_nodes\x00\x00\x00") + 12
    path = _place(folder, "disk_out_ref/disk_out_ref.ex2",
                  raw[:at] + np.array([10 ** 9], ">i4").tobytes() + raw[at + 4:], data)
    out = read_isolated(path)
    check(out, path)
    assert out[0] == "named"


def test_nan_coordinates_are_named(originals):
    data, folder = originals
    text = data["mixed_small/tetraMesh.vtk"]
    head, body = text.split(b"POINTS", 1)
    lines = body.split(b"\n")
    lines[1] = re.sub(rb"^\s*\S+", b"nan", lines[1])
    path = _place(folder, "mixed_small/tetraMesh.vtk", head + b"POINTS" + b"\n".join(lines), data)
    out = read_isolated(path)
    check(out, path)
    assert out[:2] == ("named", "NonFiniteError") and "file point 0" in out[2]


def _sleep():
    import time
    time.sleep(30)


def test_isolated_readers_that_crash_or_hang_become_errors(monkeypatch, tmp_path):
    from tetsprite.sorter.readers import isolate
    path = str(tmp_path / "x.vtu")
    with pytest.raises(sorter.MeshFileError, match=r"x.vtu: the VTK reader crashed on this "
                                                   r"file \(signal 6\)"):
        isolate.run_isolated(os.abort, (), path, "VTK")
    monkeypatch.setattr(isolate, "time_limit", lambda p: 0.5)
    with pytest.raises(sorter.MeshFileError, match="x.vtu: the VTK reader did not finish"):
        isolate.run_isolated(_sleep, (), path, "VTK")
    assert isolate.run_isolated(np.arange, (3,), path, "VTK").tolist() == [0, 1, 2]
    with pytest.raises(sorter.MeshFileError, match="x.vtu: ValueError: no"):
        isolate.run_isolated(_raise, (), path, "VTK")


def _raise():
    raise ValueError("no")
