"""Exact reference images of the speed-vs-error scenes, cached on disk by a key of
the scene and of the code that computes them (:mod:`tetsprite.bench.speed_vs_error`)."""

import hashlib
import json
import logging
import os
import time

import numpy as np

from ..sorter.view import Camera
from . import HERE
from .speed_vs_error_common import (
    CACHE,
    REFERENCE_SOURCES,
    TILE_ROWS,
    write_file,
)

log = logging.getLogger("tetsprite.bench.speed_vs_error")

def _sha(*arrays):
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(str((a.dtype.str, a.shape)).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def mesh_digest(mesh, field_name):
    """Hash of the mesh's identity: points, cells and the field's values."""
    return _sha(mesh.points, mesh.tets, mesh.field(field_name))


def _code_digest():
    h = hashlib.sha256()
    for rel in REFERENCE_SOURCES:
        p = os.path.join(HERE.parent, rel)
        h.update(rel.encode())
        if os.path.exists(p):
            with open(p, "rb") as f:
                h.update(f.read())
    return h.hexdigest()[:16]


def reference_key(scene, n_gauss=6):
    """The cache key of ``scene``'s reference image (24 hex digits)."""
    ident = {"scene": scene.name, "mesh": mesh_digest(scene.mesh, scene.field),
             "field": scene.field, "camera": scene.cam.to_dict(), "size": [scene.width, scene.height],
             "tf": scene.tf.key(), "n_gauss": int(n_gauss), "code": _code_digest()}
    text = json.dumps(ident, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def tiled_reference(mesh, field_name, tf, cam, width, height, tile_rows=TILE_ROWS, n_gauss=6):
    """``renderer.render_reference``, in bands of ``tile_rows`` rows for an
    orthographic camera (each band is an orthographic camera whose pixel rays
    are exactly the band's rays of the full image), whole for a perspective one."""
    from ..renderer import exact as refmod
    if cam.kind != "ortho" or height <= tile_rows:
        return refmod.render_reference(mesh, field_name, tf, cam, width, height, n_gauss=n_gauss)
    _, upp, _ = cam.basis()
    hh = float(cam.half_height)
    out = np.empty((height, width, 4), np.float32)
    for j0 in range(0, height, tile_rows):
        j1 = min(height, j0 + tile_rows)
        centre = np.asarray(cam.center) + hh * (1.0 - (j0 + j1) / height) * upp
        band = Camera.ortho(cam.view_dir, cam.up, centre, hh * (j1 - j0) / height)
        out[j0:j1] = refmod.render_reference(mesh, field_name, tf, band, width, j1 - j0,
                                             n_gauss=n_gauss)
    return out



def cached_reference(scene, cache_dir=CACHE, n_gauss=6):
    """The exact image of ``scene``, from ``cache_dir`` or computed once and stored there.

    Returns (image (h, w, 4) float32, info dict: key, path, cached (bool), seconds
    (of the computation, then or now)).
    """
    key = reference_key(scene, n_gauss)
    path = os.path.join(cache_dir, f"ref-{scene.name}-{scene.width}x{scene.height}-{key}.npy")
    meta_path = path[:-4] + ".json"
    if os.path.exists(path):
        try:
            img = np.load(path)
            if img.shape == (scene.height, scene.width, 4):
                meta = {}
                if os.path.exists(meta_path):
                    with open(meta_path) as f:
                        meta = json.load(f)
                return img, {"key": key, "path": path, "cached": True,
                             "seconds": meta.get("seconds")}
        except (OSError, ValueError) as exc:
            log.warning("unreadable cached reference %s (%s); recomputing", path, exc)
    t0 = time.perf_counter()
    img = tiled_reference(scene.mesh, scene.field, scene.tf, scene.cam, scene.width, scene.height,
                          n_gauss=n_gauss)
    secs = time.perf_counter() - t0
    img = np.ascontiguousarray(img, dtype=np.float32)
    write_file(path, lambda f: np.save(f, img))
    meta = {"scene": scene.name, "size": [scene.width, scene.height], "tf": scene.tf.key(),
            "camera": scene.cam.to_dict(), "seconds": secs, "n_gauss": n_gauss}
    write_file(meta_path, lambda f: f.write(json.dumps(meta, indent=1, default=str).encode()))
    return img, {"key": key, "path": path, "cached": False, "seconds": secs}


