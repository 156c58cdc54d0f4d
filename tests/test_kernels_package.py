"""The kernel sources and the one table of shared constants: sources load by
name with their headers inlined, builds get the table as -D options, a
source can never hard-code a constant the host also defines."""
import re

import pytest

from tetsprite import kernels
from tetsprite.sorter import constants


def test_sources_inline_headers_and_are_cached():
    assert {"orient", "successors", "bfs"} <= set(kernels.names())
    src = kernels.source("bfs")
    assert '#include "' not in src and "ST_LEVEL_END" in src and "typedef" in src
    assert kernels.source("bfs") is src                                  # cached
    with pytest.raises(KeyError, match="no OpenCL source"):
        kernels.source("nope")


def test_build_options_are_one_define_each():
    opts = kernels.build_options({"WG": 64, "B": "0x0Fu", "FACE_VERTS_INIT": "{{1,2},{3,4}}"})
    assert opts == ["-DB=0x0Fu", "-DFACE_VERTS_INIT={{1,2},{3,4}}", "-DWG=64"]
    with pytest.raises(ValueError, match="preprocessor name"):
        kernels.build_options({"1X": 1})
    with pytest.raises(ValueError, match="without spaces"):
        kernels.build_options({"X": "int int"})


def test_the_sources_define_none_of_the_shared_constants():
    table = constants.kernel_defines()
    for name in kernels.names():
        src = kernels.source(name)
        for key in table:
            assert not re.search(rf"^\s*#\s*define\s+{key}\b", src, re.M), (name, key)
            assert not re.search(rf"\b(int|uint|float|double)\s+{key}\s*=", src), (name, key)


def test_every_constant_the_sources_require_is_in_the_table():
    table = constants.kernel_defines()
    required = set()
    for name in kernels.names():
        for block in re.findall(r"#if (!defined\(.*?)\n#error", kernels.source(name), re.S):
            required |= set(re.findall(r"defined\((\w+)\)", block))
    assert required and required <= set(table), required - set(table)


def test_table_values_match_the_host_values():
    t = constants.kernel_defines()
    assert int(t["COUNT_MASK"].rstrip("u"), 16) == constants.COUNT_MASK
    assert int(t["RELEASED_COUNT"].rstrip("u"), 16) == constants.RELEASED_COUNT
    assert int(t["ST_TAIL"]) == constants.ST_TAIL and int(t["ST_SIZE"]) == constants.ST_SIZE
    assert float(t["GAMMA32"].rstrip("f")) == constants.GAMMA32
    rows = re.findall(r"\{(\d+),(\d+),(\d+)\}", t["FACE_VERTS_INIT"])
    assert [[int(x) for x in r] for r in rows] == constants.FACE_VERTS.tolist()


def test_build_without_the_table_stops_with_the_reason():
    from tetsprite.sorter.device import get_env, opencl_available
    if not opencl_available():
        pytest.skip("no OpenCL device")
    env = get_env()
    with pytest.raises(env.cl.RuntimeError, match="kernel_defines"):
        env.cl.Program(env.ctx, kernels.source("orient")).build()


def test_build_error_names_file_and_saves_source():
    from tetsprite.sorter.device import get_env, opencl_available
    from tetsprite.sorter.errors import KernelBuildError
    if not opencl_available():
        pytest.skip("no OpenCL device")
    env = get_env()
    with pytest.raises(KernelBuildError) as info:
        env.program("orient", {"float4": "int"})
    msg = str(info.value)
    assert "orient.cl" in msg and "saved to" in msg
    path = msg.split("saved to ")[1].split(":")[0]
    assert "-Dfloat4=int" in open(path).read()


def test_typed_kernels_declare_scalars_once_and_refuse_python_numbers():
    import numpy as np
    from tetsprite.sorter.device import TypedKernel, get_env, opencl_available
    if not opencl_available():
        pytest.skip("no OpenCL device")
    env = get_env()
    cl = env.cl
    prg = cl.Program(env.ctx, "__kernel void fill(__global float *a, const int n, const float x)"
                              "{ int i = get_global_id(0); if (i < n) a[i] = x * i; }").build()
    out = np.zeros(8, np.float32)
    buf = cl.Buffer(env.ctx, cl.mem_flags.WRITE_ONLY, out.nbytes)
    k = TypedKernel(cl.Kernel(prg, "fill"))
    with pytest.raises(TypeError, match=r"argument 1 of kernel fill: pass scalars as numpy"):
        k(env.queue, (8,), None, buf, 8, np.float32(2.0))
    for n, x in ((np.int32(8), np.float32(2.0)), (np.int32(5), np.float32(-1.5))):
        k(env.queue, (8,), None, buf, n, x).wait()
        cl.enqueue_copy(env.queue, out, buf)
        want = x * np.arange(8, dtype=np.float32)
        np.testing.assert_array_equal(out[:n], want[:n])
    assert k.function_name == "fill"        # the kernel's attributes pass through
