"""Shared plotting helpers: lazy matplotlib import, atomic saving, consistent styling."""

from __future__ import annotations

import io
import os

import numpy as np

from ..core.io import atomic_write_bytes

__all__ = ["plt", "save_figure", "new_axes", "cycle_mean", "beat_period", "with_cycle_mean"]


def plt():
    """matplotlib.pyplot, with a non-interactive backend when there is no display."""
    import matplotlib  # costly (about 0.3 s): imported when the first figure is drawn, not with the package

    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg") and not (
            os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        matplotlib.use("Agg")
    import matplotlib.pyplot as pyplot  # after the backend is chosen

    return pyplot


def save_figure(fig, path) -> None:
    """Save a figure atomically (temporary file, then rename) and close it.

    PNG files carry no timestamp, so the same figure gives the same bytes (tracked results stay clean).
    """
    buf = io.BytesIO()
    fmt = str(path).rsplit(".", 1)[-1]
    fig.savefig(buf, format=fmt, dpi=130, bbox_inches="tight", metadata={"Software": None})
    atomic_write_bytes(path, buf.getvalue())
    plt().close(fig)


def new_axes(ax, figsize=(6.4, 4.2)):
    """(fig, ax): the given Axes' figure, or a new figure with one Axes (constrained layout: its labels inside).

    Parameters
    ----------
    ax : Axes or None
        The Axes to draw into.
    figsize : (float, float)
        Size of a new figure [in].
    """
    if ax is None:
        fig, ax = plt().subplots(figsize=figsize, layout="constrained")
        return fig, ax
    return ax.figure, ax


def beat_period(t, y) -> float | None:
    """The period of the strongest oscillation of ``y(t)`` [s] (the wingbeat in a flight history), from the
    spectrum of the detrended signal; None when the history is too short.

    Parameters
    ----------
    t, y : array_like
        Times [s] (increasing) and the signal.
    """
    t, y = np.asarray(t, float), np.asarray(y, float)
    if t.size < 16 or not np.all(np.isfinite(y)):
        return None
    dt = float(np.min(np.diff(t))) if t.size > 1 else 0.0
    if dt <= 0:
        return None
    grid = np.arange(t[0], t[-1], dt)
    v = np.interp(grid, t, y)
    v = v - np.polyval(np.polyfit(grid, v, 3), grid)
    power = np.abs(np.fft.rfft(v * np.hanning(v.size))) ** 2
    freq = np.fft.rfftfreq(v.size, dt)
    keep = freq > 2.0 / max(t[-1] - t[0], dt)  # at least two cycles in the history
    if not keep.any():
        return None
    return float(1.0 / freq[keep][np.argmax(power[keep])])


def cycle_mean(t, y, period: float | None):
    """The running mean of ``y(t)`` over one period, centred (the trend under the within-beat oscillation).

    Parameters
    ----------
    t, y : array_like
        Times [s] and the signal.
    period : float or None
        The averaging window [s] (a wingbeat); None: :func:`beat_period` of the signal.

    Returns
    -------
    (t_mean, y_mean) : ndarray
        Half a period shorter at each end; empty when the history is shorter than two periods.
    """
    t, y = np.asarray(t, float), np.asarray(y, float)
    period = beat_period(t, y) if period is None else float(period)
    if period is None or t.size < 2 or t[-1] - t[0] < 2 * period:
        return np.array([]), np.array([])
    n = max(2, int(round(period / float(np.min(np.diff(t))))))
    grid = np.linspace(t[0], t[-1], int(round((t[-1] - t[0]) / period * n)) + 1)
    v = np.interp(grid, t, y)
    kernel = np.ones(n) / n
    return np.convolve(grid, kernel, mode="valid"), np.convolve(v, kernel, mode="valid")


def with_cycle_mean(ax, t, y, period, color, label, *, ls="-"):
    """The history thin and pale, its running mean over a wingbeat bold (the trend under the flapping).

    Parameters
    ----------
    ax : Axes
    t, y : array_like
        Times [s] and the signal.
    period : float or None
        The wingbeat [s] (None: found from the signal, :func:`beat_period`).
    color : colour
        Of both lines.
    label : str or None
        What the flight is; the mean is labelled ``"<label>, wingbeat mean"`` (the history alone, labelled
        ``label``, when it is shorter than two wingbeats).
    ls : str
        The line style of the mean (the pale history is drawn solid).

    Returns
    -------
    Line2D
        The bold mean (or the history when there is no mean).
    """
    tm, ym = cycle_mean(t, y, period)
    if tm.size:
        ax.plot(t, y, lw=0.5, color=color, alpha=0.45)
        line, = ax.plot(tm, ym, lw=1.6, color=color, ls=ls,
                        label=f"{label}, wingbeat mean" if label else "wingbeat mean")
    else:
        line, = ax.plot(t, y, lw=0.8, color=color, ls=ls, label=label)
    return line
