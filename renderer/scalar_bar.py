"""A colour bar with the opacity curve, drawn with matplotlib onto an image.

:func:`draw_scalar_bar` composites a bar along the right edge of a
CONTRACT.md image: the transfer function's colours over ``clim``, its
opacity per unit distance as a white curve over the colours, the field's
name, its range and (for a time series) the time.  The result is again a
premultiplied float32 image of the same size (the bar drawn *over* the
volume), so it goes to any output format.  Needs matplotlib
(``pip install tetsprite[plot]``).
"""

import numpy as np

__all__ = ["draw_scalar_bar"]


def draw_scalar_bar(image, tf, clim, name, time=None, unit_distance=None):
    """``image`` (h, w, 4) float premultiplied with a colour bar over its
    right edge -> (h, w, 4) float32 premultiplied.

    tf : TransferFunction; clim : (lo, hi) the range shown; name : str, the
    field; time : float or None; unit_distance : the distance the opacity
    curve is given for (default: ``1 / tf.tau_max``, so the curve's top is
    63 % opacity).
    """
    try:
        import matplotlib
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError:
        raise ImportError("--scalar-bar needs matplotlib: pip install tetsprite[plot]") from None
    del matplotlib
    from .opacity import opacity
    img = np.asarray(image, dtype=np.float32)
    h, w = img.shape[:2]
    dpi = 100.0
    fig = Figure(figsize=(w / dpi, h / dpi), dpi=dpi)
    fig.patch.set_alpha(0.0)
    FigureCanvasAgg(fig)
    bar_w = max(0.05, 22.0 / w)
    ax = fig.add_axes([1.0 - bar_w - 60.0 / w, 0.12, bar_w, 0.72])
    lo, hi = (float(c) for c in clim)
    s = (10.0 ** np.linspace(np.log10(lo), np.log10(hi), 256) if tf.scale == "log" and lo > 0
         else np.linspace(lo, hi, 256))
    rgb, tau = tf.evaluate(s)
    ax.imshow(rgb[::-1, None, :], aspect="auto", extent=(0, 1, lo, hi))
    d = unit_distance if unit_distance is not None else (1.0 / tf.tau_max if tf.tau_max > 0 else 1.0)
    a = opacity(tau, d)
    ax.plot(a, s, color="white", linewidth=1.0)
    ax.set_xlim(0, 1)
    ax.set_ylim(lo, hi)
    if tf.scale == "log" and lo > 0:
        ax.set_yscale("log")
    ax.set_xticks([])
    ax.yaxis.tick_right()
    size = max(6.0, min(10.0, h / 50.0))
    ax.tick_params(colors="white", labelsize=size)
    for spine in ax.spines.values():
        spine.set_color("white")
    title = name if time is None else f"{name}\nt = {time:g}"
    ax.set_title(title, color="white", fontsize=size, loc="left")
    fig.canvas.draw()
    bar = np.asarray(fig.canvas.buffer_rgba(), dtype=np.float32)[:h, :w] / 255.0
    alpha = bar[..., 3:4]
    over = np.concatenate([bar[..., :3] * alpha, alpha], axis=-1)    # premultiplied
    return (over + (1.0 - alpha) * img).astype(np.float32)
