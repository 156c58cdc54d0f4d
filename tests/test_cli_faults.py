"""Faults at the command line: outputs that never destroy anything, a default
field and camera options that say what they do, non-zero exits when nothing
was done, messages that name what and where.  Every file is made here."""

import os
import signal
import stat
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from tetsprite import sorter
from tetsprite.cli import main
from tetsprite.output import (
    OutputError,
    OutputIsInputError,
    atomic_write,
    protect_inputs,
    write_npy,
    write_text,
)
from tetsprite.testing import grid_file, one_error_line


def cli(*args, timeout=120, **kw):
    kw.setdefault("stdout", subprocess.PIPE)
    return subprocess.run([sys.executable, "-m", "tetsprite", *map(str, args)],
                          stderr=subprocess.PIPE, timeout=timeout, **kw)


# ---------------------------------------------------------------- 5: output is the input
@pytest.mark.parametrize("command", [["sort", "--view", "0,0,1"], ["render", "--size", "8x8"]])
def test_output_that_is_the_input_is_refused_and_nothing_is_written(tmp_path, capsys, command):
    path = grid_file(tmp_path)
    before = path.read_bytes()
    link = tmp_path / "link.vtu"
    link.symlink_to(path.name)
    os.link(path, tmp_path / "hard.vtu")
    for out in (path, link, tmp_path / "." / path.name, tmp_path / "hard.vtu"):
        assert main([command[0], str(path), *command[1:], "-o", str(out)]) == 2
        msg = one_error_line(capsys)
        assert "is the input file" in msg and str(out) in msg
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["grid.vtu", "hard.vtu", "link.vtu"]


def test_protected_inputs_refuse_every_write(tmp_path):
    src = tmp_path / "tf.json"
    src.write_text("{}")
    with protect_inputs(str(src)):
        with pytest.raises(OutputIsInputError, match="tf.json"):
            write_text(tmp_path / "tf.json", "x")
    assert src.read_text() == "{}"
    write_text(src, "y")                         # outside the block: a plain output again
    assert src.read_text() == "y"


# ---------------------------------------------------------------- 6: what is at the path
def test_symlink_is_followed_and_kept(tmp_path):
    target = tmp_path / "real.npy"
    write_npy(target, np.arange(3))
    link = tmp_path / "link.npy"
    link.symlink_to("real.npy")
    write_npy(link, np.arange(5))
    assert link.is_symlink() and np.load(target).tolist() == list(range(5))
    dangling = tmp_path / "new.npy"
    dangling.symlink_to("made.npy")
    write_npy(dangling, np.arange(2))
    assert dangling.is_symlink() and np.load(tmp_path / "made.npy").tolist() == [0, 1]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.npy", "made.npy", "new.npy",
                                                         "real.npy"]


def test_hard_links_all_see_the_new_content_and_mode_is_kept(tmp_path):
    a, b = tmp_path / "a.txt", tmp_path / "b.txt"
    a.write_text("old")
    os.chmod(a, 0o640)
    os.link(a, b)
    write_text(b, "new")
    assert a.read_text() == "new" and os.stat(a).st_ino == os.stat(b).st_ino
    assert stat.S_IMODE(os.stat(a).st_mode) == 0o640
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "b.txt"]


def test_symlink_loop_is_named(tmp_path):
    loop = tmp_path / "loop.png"
    loop.symlink_to("loop.png")
    with pytest.raises(OutputError, match="symbolic link loop"):
        write_text(loop, "x")
    assert main(["info", str(loop)]) == 1


def test_devices_and_pipes_are_written_through_not_replaced(tmp_path):
    write_text("/dev/null", "nothing")
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)
    with pytest.raises(OutputError, match="'/dev/full'") as exc:
        write_text("/dev/full", "x" * 10000)
    assert ".tmp" not in str(exc.value)
    assert stat.S_ISCHR(os.stat("/dev/full").st_mode)
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    reader = subprocess.Popen(["cat", str(fifo)], stdout=subprocess.PIPE)
    write_text(fifo, "through the pipe")
    assert reader.communicate(timeout=30)[0] == b"through the pipe"
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)


def test_dash_writes_to_stdout(tmp_path):
    path = grid_file(tmp_path)
    r = cli("sort", path, "--view", "0,0,1", "--backend", "numpy", "-o", "-", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    import io
    order = np.load(io.BytesIO(r.stdout))
    assert sorted(order.tolist()) == list(range(135)) and b"levels" in r.stderr
    r = cli("sort", path, "--view", "0,0,1", "--backend", "numpy", "-o", "/dev/stdout",
            cwd=tmp_path)
    assert r.returncode == 0 and np.load(io.BytesIO(r.stdout)).tolist() == order.tolist()
    with open(tmp_path / "redirected.npy", "wb") as f:      # stdout is a regular file
        r = cli("sort", path, "--view", "0,0,1", "--backend", "numpy", "-o", "/dev/stdout",
                cwd=tmp_path, stdout=f)
    assert r.returncode == 0 and np.load(tmp_path / "redirected.npy").tolist() == order.tolist()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["grid.vtu", "redirected.npy"]


def test_render_to_stdout_is_a_png(tmp_path, renderer):
    renderer(8, 8)
    path = grid_file(tmp_path)
    r = cli("render", path, "--size", "16x16", "-o", "-", cwd=tmp_path)
    assert r.returncode == 0 and r.stdout.startswith(b"\x89PNG\r\n"), r.stderr
    r = cli("render", path, "--size", "16x16", "--orbit", "2", "-o", "-", cwd=tmp_path)
    assert r.returncode == 2 and b"--orbit" in r.stderr and not r.stdout
    assert sorted(p.name for p in tmp_path.iterdir()) == ["grid.vtu"]


def test_output_into_a_directory_names_it_and_leaves_nothing(tmp_path, capsys):
    path = grid_file(tmp_path)
    folder = tmp_path / "out"
    folder.mkdir()
    assert main(["sort", str(path), "--view", "0,0,1", "-o", str(folder)]) == 1
    msg = one_error_line(capsys)
    assert str(folder) in msg and "directory" in msg and ".tmp" not in msg
    assert list(folder.iterdir()) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["grid.vtu", "out"]


# ---------------------------------------------------------------- 7: permissions
def test_outputs_get_the_mode_plain_open_gives(tmp_path):
    old = os.umask(0o027)
    try:
        write_text(tmp_path / "a.txt", "x")
    finally:
        os.umask(old)
    assert stat.S_IMODE(os.stat(tmp_path / "a.txt").st_mode) == 0o640


# ---------------------------------------------------------------- 8: leftovers
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT])
def test_signal_during_a_write_leaves_no_temporary(tmp_path, signum):
    code = textwrap.dedent("""
        import os, signal, sys, time
        from tetsprite.output import atomic_write
        def slow(f):
            f.write(b"partial")
            f.flush()
            print("writing", flush=True)
            time.sleep(60)
        atomic_write(sys.argv[1], slow)
    """)
    out = tmp_path / "x.png"
    p = subprocess.Popen([sys.executable, "-c", code, str(out)], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE)
    assert p.stdout.readline() == b"writing\n"
    p.send_signal(signum)
    p.wait(timeout=30)
    assert p.returncode != 0
    assert list(tmp_path.iterdir()) == []


def test_a_failing_write_names_the_output_not_the_temporary(tmp_path):
    def fail(f):
        raise OSError(28, "No space left on device", str(tmp_path / ".x.png.abc.tmp"))
    with pytest.raises(OutputError) as exc:
        atomic_write(tmp_path / "x.png", fail)
    assert "x.png" in str(exc.value) and ".tmp" not in str(exc.value)
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------- 3: the default field
def test_default_field_is_the_first_that_varies():
    pts, tets = sorter.grid_tets(2)
    mesh = sorter.TetMesh(pts, tets, fields={"a_density": np.ones(len(pts)),
                                             "b_nan": np.where(pts[:, 0] > 0.5, np.nan, 2.0),
                                             "c_temp": pts[:, 2]})
    assert mesh.default_field() == "c_temp"      # b_nan is constant where it has values
    flat = sorter.TetMesh(pts, tets, fields={"z": np.ones(len(pts)), "y": np.zeros(len(pts))})
    assert flat.default_field() == "y"
    assert sorter.TetMesh(pts, tets).default_field() is None


def test_render_picks_the_varying_field(tmp_path, capsys, renderer):
    renderer(8, 8)                                       # skips without EGL
    path = grid_file(tmp_path, fields=lambda p: {"density": np.ones(len(p)), "temp": p[:, 0]})
    out = tmp_path / "a.png"
    assert main(["render", str(path), "--size", "24x24", "-o", str(out)]) == 0
    assert "field 'temp'" in capsys.readouterr().out and out.exists()


def test_an_empty_image_is_an_error_unless_allowed(tmp_path, capsys, renderer):
    renderer(8, 8)
    path = grid_file(tmp_path, fields=lambda p: {"density": np.ones(len(p))})
    out = tmp_path / "a.png"
    assert main(["render", str(path), "--size", "24x24", "-o", str(out)]) == 1
    msg = one_error_line(capsys)
    assert "image is empty" in msg and "'density'" in msg and "[1, 1]" in msg
    assert "--allow-empty" in msg and not out.exists()
    assert main(["render", str(path), "--size", "24x24", "--allow-empty", "-o", str(out)]) == 0
    assert out.exists()


# ---------------------------------------------------------------- 11-13: camera options
def test_negative_vectors_need_no_equals_sign(tmp_path, capsys):
    path = grid_file(tmp_path)
    assert main(["sort", str(path), "--view", "-1,0,0", "--check"]) == 0
    assert "0 adjacency constraints violated" in capsys.readouterr().out
    assert main(["sort", str(path), "--eye", "-3,-2,-1", "--check"]) == 0
    assert "0 adjacency constraints violated" in capsys.readouterr().out


@pytest.mark.parametrize("options", [["--view", "1,0,0", "--eye", "3,3,3"],
                                     ["--view", "1,0,0", "--azimuth", "30"],
                                     ["--target", "0,0,0"],
                                     ["--azimuth", "inf"], ["--elevation", "nan"],
                                     ["--view", "inf,0,0"]])
def test_conflicting_or_non_finite_camera_options_are_usage_errors(tmp_path, capsys, options):
    path = grid_file(tmp_path)
    out = tmp_path / "x.png"
    assert main_exit(["render", str(path), *options, "-o", str(out)]) == 2
    assert "error" in capsys.readouterr().err and not out.exists()


def main_exit(argv):
    try:
        return main(argv)
    except SystemExit as exc:                      # argparse's usage errors
        return exc.code


def test_each_camera_option_works_alone(tmp_path, renderer):
    renderer(8, 8)
    path = grid_file(tmp_path)
    for options in (["--view", "-1,-1,-1"], ["--eye", "-2,-2,-3", "--target", "0.5,0.5,0.5"],
                    ["--azimuth", "40"], ["--elevation", "30"], ["--eye", "3,3,3"]):
        out = tmp_path / "x.png"
        assert main(["render", str(path), "--size", "16x16", *options, "-o", str(out)]) == 0
        out.unlink()


def test_render_honours_backend_opencl(tmp_path, renderer):
    renderer(8, 8)
    path = grid_file(tmp_path)
    env = dict(os.environ, TETSPRITE_OPENCL_DEVICE="no-such-device-anywhere")
    r = cli("render", path, "--size", "16x16", "--backend", "opencl", "-o", tmp_path / "x.png",
            env=env)
    err = r.stderr.decode().strip().splitlines()
    assert r.returncode == 1 and "no OpenCL device found" in err[-1], err
    assert not (tmp_path / "x.png").exists()
    r = cli("render", path, "--size", "16x16", "--backend", "numpy", "-o", tmp_path / "x.png",
            env=env)
    assert r.returncode == 0 and (tmp_path / "x.png").exists()


# ---------------------------------------------------------------- 14: nothing done, non-zero
def test_demo_and_bench_fail_when_they_did_nothing(tmp_path, capsys):
    assert main(["demo", "--size", "0x0", "-o", str(tmp_path / "d.png")]) == 1
    assert "size" in one_error_line(capsys) and not (tmp_path / "d.png").exists()
    assert main(["bench", "real-meshes", "--data", str(tmp_path / "nonexistent"),
                 "--out", str(tmp_path / "out")]) == 1
    assert "no data folder" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert main(["bench", "real-meshes", "--data", str(tmp_path / "empty"),
                 "--out", str(tmp_path / "out")]) == 1


# ---------------------------------------------------------------- 15: messages
def test_messages_say_what_and_where(tmp_path, capsys):
    mesh = sorter.TetMesh(*sorter.grid_tets(2))
    with pytest.raises(ValueError, match="width must be a positive integer"):
        sorter.PixelGrid.covering(mesh, view_dir=(0, 0, 1), width=0)
    from tetsprite.renderer.transfer import TransferFunction
    tf = tmp_path / "tf.json"
    tf.write_text('{"s": [1, 0], "rgb": [[0, 0, 0], [1, 1, 1]], "tau": [1, 1]}')
    with pytest.raises(ValueError, match="tf.json"):
        TransferFunction.from_json(str(tf))
    path = grid_file(tmp_path)
    assert main(["render", str(path), "--tf", "/dev/zero", "-o", str(tmp_path / "x.png")]) == 1
    assert "'/dev/zero' is not a regular file" in one_error_line(capsys)
    loop = tmp_path / "loop.vtu"
    loop.symlink_to("loop.vtu")
    assert main(["info", str(loop)]) == 1
    assert "symbolic link loop" in one_error_line(capsys)
