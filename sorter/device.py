"""OpenCL device choice, one context per process, programs built once per context."""

import functools
import os
import re
import tempfile
import warnings

import numpy as np

from .. import kernels
from .constants import kernel_defines
from .errors import KernelBuildError, NoDeviceError

__all__ = ["ClEnv", "TypedKernel", "get_env", "opencl_available"]

_INSTALL_HINT = ("install an OpenCL runtime: `pip install pyopencl pocl-binary-distribution` "
                 "gives a CPU device (PoCL); a GPU driver's ICD gives a GPU device")


def _version(platform):
    m = re.search(r"(\d+)\.(\d+)", platform.version.split("PoCL")[-1])
    return (int(m.group(1)), int(m.group(2))) if m else (0, 0)


class ClEnv:
    """An OpenCL context, queue and device, and the programs built on them.

    Attributes: ``cl`` (the pyopencl module), ``ctx``, ``queue`` (profiling
    enabled), ``device``, ``is_cpu``, ``has_fp64``, ``name``.
    """

    def __init__(self, device):
        import pyopencl as cl
        self.cl = cl
        self.device = device
        self.ctx = cl.Context([device])
        self.queue = cl.CommandQueue(
            self.ctx, properties=cl.command_queue_properties.PROFILING_ENABLE)
        self.is_cpu = bool(device.type & cl.device_type.CPU)
        self.has_fp64 = "cl_khr_fp64" in device.extensions or device.double_fp_config != 0
        version = " ".join(device.platform.version.split()[:4])
        self.name = f"{device.name.strip()} [{device.max_compute_units} CU, {version}]"
        self.compute_units = device.max_compute_units
        self._programs = {}

    def program(self, name, defines=None):
        """The built program of ``kernels/<name>.cl``, memoised per (name, defines).

        The build gets the shared constants (:func:`kernel_defines`), then
        ``HAVE_FP64`` where the device has it, then ``defines`` (which win),
        all as ``-D`` options.
        """
        merged = dict(kernel_defines())
        if self.has_fp64:
            merged["HAVE_FP64"] = 1
        merged.update(defines or {})
        key = (name, tuple(sorted((k, str(v)) for k, v in merged.items())))
        prg = self._programs.get(key)
        if prg is None:
            src = kernels.source(name)
            options = kernels.build_options(merged)
            try:
                prg = self.cl.Program(self.ctx, src).build(options=options)
            except self.cl.RuntimeError as exc:
                fd, path = tempfile.mkstemp(prefix=f"tetsprite-{name}-", suffix=".cl")
                with os.fdopen(fd, "w") as f:
                    f.write(f"/* build options: {' '.join(options)} */\n{src}")
                raise KernelBuildError(
                    f"building {kernels.path_of(name)} with defines {dict(defines or {})} failed "
                    f"on {self.name}; full source and options saved to {path}:\n{exc}") from exc
            self._programs[key] = prg
        return prg

    def kernel(self, name, kernel_name, defines=None):
        """A new kernel (kernels carry their arguments, so each user holds its
        own) of the memoised program ``name``, as a :class:`TypedKernel`."""
        return TypedKernel(self.cl.Kernel(self.program(name, defines), kernel_name))


class TypedKernel:
    """A pyopencl kernel whose scalar argument types are declared on its first
    launch, from the numpy scalars passed then.

    Called like the kernel, ``k(queue, global_size, local_size, *args)``.
    pyopencl sets an undeclared scalar argument through a generic path: on
    PoCL (pyopencl 2026.1) ~16-18 us per scalar, so a launch with 7 scalars
    took ~110 us to enqueue; once declared, one packed call sets them all and
    the launch takes ~5 us.  Every scalar argument must be a numpy scalar
    (``np.int32(n)``, not ``n``), so that its type is the kernel's; buffers
    and None (a null buffer) pass through.  Other attributes are the kernel's.
    """

    __slots__ = ("kernel", "_declared")

    def __init__(self, kernel):
        self.kernel = kernel
        self._declared = False

    def __call__(self, queue, global_size, local_size, *args, **kwargs):
        if not self._declared:
            types = []
            for i, a in enumerate(args):
                if isinstance(a, (bool, int, float)) and not isinstance(a, np.generic):
                    raise TypeError(f"argument {i} of kernel {self.kernel.function_name}: pass "
                                    f"scalars as numpy scalars (np.int32, np.float32, ...), "
                                    f"got {type(a).__name__} {a!r}")
                types.append(a.dtype if isinstance(a, np.generic) else None)
            self.kernel.set_scalar_arg_dtypes(types)
            self._declared = True
        return self.kernel(queue, global_size, local_size, *args, **kwargs)

    def __getattr__(self, name):
        return getattr(self.kernel, name)


def _pick_device():
    try:
        import pyopencl as cl
    except ImportError as exc:
        raise NoDeviceError(f"pyopencl is not importable ({exc}); {_INSTALL_HINT}") from None
    try:
        platforms = cl.get_platforms()
    except cl.Error as exc:
        raise NoDeviceError(f"no OpenCL platform found ({exc}); {_INSTALL_HINT}") from None
    want = os.environ.get("TETSPRITE_OPENCL_DEVICE", "").lower()
    found = []
    for p in platforms:
        try:
            devs = p.get_devices()
        except cl.Error:
            continue
        for d in devs:
            label = f"{p.name} {d.name}".lower()
            if want and want not in label:
                continue
            gpu = bool(d.type & cl.device_type.GPU)
            found.append(((gpu, _version(p)), d))
    if not found:
        extra = f" matching TETSPRITE_OPENCL_DEVICE={want!r}" if want else ""
        raise NoDeviceError(f"no OpenCL device found{extra}; {_INSTALL_HINT}")
    found.sort(key=lambda t: t[0], reverse=True)
    return found[0][1]


@functools.lru_cache(maxsize=1)
def get_env():
    """The process-wide :class:`ClEnv` (GPU first, else the newest CPU platform;
    ``TETSPRITE_OPENCL_DEVICE`` selects by a substring of platform + device name).
    Raises :class:`NoDeviceError` when there is none."""
    return ClEnv(_pick_device())


def opencl_available():
    """True when an OpenCL device can be used (warnings silenced)."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            get_env()
        return True
    except NoDeviceError:
        return False
