"""One schema for every results file in ``bench/results/``.

A results file ``<name>.json`` holds::

    {"schema": "tetsprite-bench/1",
     "benchmark": "<name>",
     "environment": {commit, dirty, date, command, host, os, python,
                     libraries: {name: version}, opencl: {...} | null, gl: {...} | null},
     "results": {...}}                      # the benchmark's own numbers

next to ``<name>.md`` (the same numbers as tables, opened by one line naming
the commit, machine, devices and drivers) and any plots.  The README's
measured tables are generated from these files by :mod:`tetsprite.bench.readme`.
Every file is written atomically.
"""

import datetime
import importlib.metadata
import json
import os
import pathlib
import platform
import re
import subprocess
import sys

from ..output import write_text

__all__ = ["SCHEMA", "environment", "describe", "write", "load", "gl_info", "opencl_info"]

SCHEMA = "tetsprite-bench/1"

_LIBRARIES = ("tetsprite", "numpy", "scipy", "pyopencl", "pocl-binary-distribution", "moderngl",
              "glcontext", "meshio", "vtk", "matplotlib", "mpi4py", "trame")


def _git(*args):
    root = pathlib.Path(__file__).resolve().parents[1]
    try:
        r = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True,
                           timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return r.stdout.strip() if r.returncode == 0 else None


def _host():
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            names = [ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name")]
        cpu = names[0] if names else cpu
    except OSError:
        pass
    mem = None
    try:
        with open("/proc/meminfo") as f:
            for ln in f:
                if ln.startswith("MemTotal:"):
                    mem = int(ln.split()[1]) * 1024
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "memory_B": mem, "node": platform.node()}


def opencl_info():
    """The OpenCL device a sort would use: name, platform and driver versions; None without one."""
    from ..sorter.device import get_env, opencl_available
    if not opencl_available():
        return None
    env = get_env()
    d = env.device
    return {"device": env.name, "platform": d.platform.name.strip(),
            "platform_version": d.platform.version.strip(), "driver": d.driver_version.strip(),
            "compute_units": int(d.max_compute_units)}


def gl_info(renderer=None):
    """The GL context's vendor, renderer and version (of ``renderer``, or of a
    fresh context); None where no EGL context can be made."""
    from ..renderer.context import GLUnavailableError, context_info, create_context
    if renderer is not None:
        info = renderer.info
    else:
        try:
            ctx = create_context()
        except GLUnavailableError:
            return None
        info = context_info(ctx)
        ctx.release()
    return {k: info[k] for k in ("vendor", "renderer", "version")}


def environment(gl=None, opencl=True):
    """Where and with what a benchmark ran.

    gl : a Renderer whose context to describe, True to probe a context, or None
    opencl : describe the OpenCL device
    """
    libs = {}
    for name in _LIBRARIES:
        try:
            libs[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            pass
    commit = _git("rev-parse", "HEAD")
    dirty = bool(_git("status", "--porcelain", "--untracked-files=no")) if commit else None
    return {
        "commit": commit or "unknown (not a git checkout)",
        "dirty": dirty,
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "command": " ".join([os.path.basename(sys.argv[0])] + sys.argv[1:]),
        "host": _host(),
        "os": platform.platform(),
        "python": platform.python_version(),
        "libraries": libs,
        "opencl": opencl_info() if opencl else None,
        "gl": (gl_info(None if gl is True else gl) if gl else None),
    }


def describe(env):
    """One line naming the commit, machine, devices and drivers of ``env``."""
    h = env["host"]
    parts = [f"commit {env['commit'][:10]}{' (modified)' if env.get('dirty') else ''}",
             f"{h['cpu']}, {h['cores']} cores"
             + (f", {h['memory_B'] / 2**30:.0f} GiB" if h.get("memory_B") else "")]
    if env.get("opencl"):
        o = env["opencl"]
        parts.append(f"OpenCL: {o['device']} (driver {o['driver']})")
    if env.get("gl"):
        g = env["gl"]
        parts.append(f"GL: {g['renderer']}, {g['version']}")
    libs = env.get("libraries", {})
    parts.append(", ".join(f"{k} {libs[k]}" for k in ("numpy", "pyopencl", "moderngl", "vtk")
                           if k in libs))
    return "; ".join(parts) + f"; {env['date']}"


# A JSON array of plain numbers spread one per line by ``indent`` (JSON
# strings hold no raw newline, so this never matches inside one).
_NUM = r"-?[0-9][-+0-9.eE]*"
_NUMBER_ARRAY = re.compile(r"\[\n\s*(" + _NUM + r"(?:,\n\s*" + _NUM + r")*)\n\s*\]")


def dumps(doc):
    """``doc`` as indented JSON (str), arrays of plain numbers on one line each
    (the timed runs of a benchmark would otherwise take a line per number).
    ``json.loads`` reads back what ``json.dumps`` wrote, strings unchanged."""
    text = json.dumps(doc, indent=1, default=_jsonable)
    return _NUMBER_ARRAY.sub(lambda m: "[" + ", ".join(re.split(r",\n\s*", m.group(1))) + "]",
                             text)


def write(out_dir, name, results, markdown, env):
    """Write ``<name>.json`` (the schema above) and ``<name>.md`` into ``out_dir``.

    results : a JSON-ready dict; markdown : the body (str) under a heading and
    the environment line.  Returns the two paths.
    """
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    doc = {"schema": SCHEMA, "benchmark": name, "environment": env, "results": results}
    jpath, mpath = out / f"{name}.json", out / f"{name}.md"
    write_text(jpath, dumps(doc) + "\n")
    write_text(mpath, f"<!-- generated by tetsprite.bench.{name}; do not edit -->\n"
               + f"Measured on: {describe(env)}.\n\n" + markdown.rstrip() + "\n")
    return jpath, mpath


def load(path):
    """The results document of ``path``; a ValueError naming the file unless it
    follows the schema."""
    path = pathlib.Path(path)
    try:
        doc = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: cannot read benchmark results ({exc})") from None
    if not isinstance(doc, dict) or doc.get("schema") != SCHEMA:
        raise ValueError(f"{path}: not a {SCHEMA} results file (rerun its benchmark)")
    return doc


def _jsonable(x):
    try:
        import numpy as np
        if isinstance(x, np.generic):
            return x.item()
        if isinstance(x, np.ndarray):
            return x.tolist()
    except ImportError:
        pass
    return str(x)
