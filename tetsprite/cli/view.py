"""``tetsprite view``: an interactive viewer in the browser (GL and trame imported when it runs).

The server renders with tetsprite's own renderer on headless EGL and streams
images to the page; it binds 127.0.0.1 unless ``--host`` says otherwise, and
the page can only see the data set given here.
"""

import argparse
import logging
import sys
from pathlib import Path

__all__ = ["add_parser", "run", "load_data"]


def add_parser(sub):
    v = sub.add_parser("view", help="explore a mesh or time series in the browser",
                       description="Start a local web app that renders MESH_OR_SERIES on this "
                                   "machine (headless OpenGL) and streams the images to a browser: "
                                   "rotate (drag), zoom (wheel, right drag), pan (shift or middle "
                                   "drag), edit the transfer function, step through time, save "
                                   "images. Needs the view extra: pip install 'tetsprite[view]'.",
                       formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    v.add_argument("data", metavar="MESH_OR_SERIES", help="mesh or time-series file (or 'seismic')")
    v.add_argument("--field", help="point field to show first (default: the first non-constant)")
    v.add_argument("--port", type=int, default=8080, help="port to listen on (0: any free port)")
    v.add_argument("--host", default="127.0.0.1",
                   help="address to bind; 0.0.0.0 makes the page reachable from other machines")
    v.add_argument("--no-browser", action="store_true", help="do not open a browser, print the URL")
    v.add_argument("--out", default=".", help="folder where 'Save image' writes its PNGs")
    v.add_argument("--backend", choices=["auto", "opencl", "numpy"], default="auto",
                   help="sort backend: auto uses OpenCL when a device exists")
    v.add_argument("--preview-scale", type=float, default=0.5,
                   help="resolution of the images while the mouse moves, relative to the full frame")
    v.set_defaults(func=run)
    return v


def load_data(path):
    """The mesh or time series of ``path`` (``tetsprite.read`` where it exists)."""
    import tetsprite

    from .args import load_mesh
    reader = getattr(tetsprite, "read", None) if path not in ("seismic", "default") else None
    return reader(path) if reader is not None else load_mesh(path)


def run(args):
    from ..viewer.app import ViewerApp, ViewerError, check_port, require_trame
    require_trame()
    if args.host in ("0.0.0.0", "::", ""):
        logging.getLogger("tetsprite.viewer").warning(
            "warning: --host %s serves the viewer to every machine that can reach this one, "
            "without a password; use 127.0.0.1 (and an SSH tunnel) unless the network is trusted",
            args.host or "''")
    check_port(args.host, args.port)             # before the (maybe long) read
    out = Path(args.out)
    if not out.is_dir():
        raise ViewerError(f"--out {args.out!r} is not a folder; create it or choose another")
    data = load_data(args.data)
    app = ViewerApp(data, field=args.field, title=f"tetsprite view: {Path(args.data).name}",
                    out_dir=out, preview_scale=args.preview_scale, sort_backend=args.backend)

    def announce(url):
        print(f"tetsprite view: {url}  (Ctrl-C stops)", flush=True)

    try:
        app.serve(host=args.host, port=args.port, open_browser=not args.no_browser, on_url=announce)
    except KeyboardInterrupt:
        pass
    print("tetsprite view: stopped", file=sys.stderr, flush=True)
    return 0
