"""kernels/ is a real package: sources load by name, headers are inlined, and
a non-editable wheel ships the .cl and .h files."""
import pathlib
import subprocess
import sys
import zipfile

import pytest

import kernels

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_sources_and_defines():
    assert {"orient", "successors", "bfs"} <= set(kernels.names())
    src = kernels.source("bfs", {"WG": 64, "CHUNK": 128})
    assert src.startswith("#define CHUNK 128\n#define WG 64\n")
    assert '#include "' not in src and "ST_LEVEL_END" in src and "typedef" in src
    assert kernels.source("bfs", {"WG": 64, "CHUNK": 128}) is src       # cached
    with pytest.raises(KeyError, match="no OpenCL source"):
        kernels.source("nope")


def test_build_error_names_file_and_saves_source(monkeypatch):
    from sorter.device import get_env, opencl_available
    from sorter.errors import KernelBuildError
    if not opencl_available():
        pytest.skip("no OpenCL device")
    env = get_env()
    with pytest.raises(KernelBuildError) as info:
        env.program("orient", {"float4": "int int"})
    msg = str(info.value)
    assert "orient.cl" in msg and "full source saved to" in msg


@pytest.mark.slow
def test_wheel_ships_kernel_sources(tmp_path):
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps",
                        "-q", "-w", str(tmp_path), str(ROOT)], capture_output=True, text=True,
                       timeout=300)
    if r.returncode != 0 and "No module named" in r.stderr:
        pytest.skip(f"cannot build a wheel here: {r.stderr.strip().splitlines()[-1]}")
    assert r.returncode == 0, r.stderr
    (whl,) = tmp_path.glob("tetsprite-*.whl")
    names = zipfile.ZipFile(whl).namelist()
    for f in ("kernels/__init__.py", "kernels/bfs.cl", "kernels/orient.cl", "kernels/successors.cl",
              "kernels/common.h", "kernels/bfs_state.h", "sorter/sort.py", "renderer/cli.py"):
        assert f in names, f
