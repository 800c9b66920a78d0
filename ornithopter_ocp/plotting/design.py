"""Figure of a design map: the stability boundary (largest |multiplier| = 1), the flapping frequency, the power
and the trim tail pitch over the varied keys (line plots for one key; maps with the boundary contour for two; the
middle slice of the third key for three). Failed designs are marked with a cross; the bisected boundary is drawn
with the bracket the bisection ended on, and (one key) the |multiplier| panel marks where the straight line between
the grid's designs crosses |mu| = 1 instead."""

from __future__ import annotations

import math

import numpy as np

from .common import plt

__all__ = ["plot_design_map", "key_label"]

_PANELS = (("max_abs_multiplier", "largest |multiplier| per wingbeat [-]", 1.0),
           ("frequency_hz", "flapping frequency [Hz]", 1.0), ("power_W", "mean power [W]", 1.0),
           ("tail_pitch_rad", "trim tail pitch [deg]", 180.0 / math.pi))
#: vehicle-file key suffixes and the units they stand for
_SUFFIX_UNITS = (("_deg_s", "deg/s"), ("_kg_m3", "kg/m^3"), ("_m2_s", "m^2/s"), ("_m_s2", "m/s^2"), ("_m2", "m^2"),
                 ("_deg", "deg"), ("_kg", "kg"), ("_hz", "Hz"), ("_s", "s"), ("_m", "m"))


def key_label(key: str) -> str:
    """A vehicle-file key as an axis label: ``body.mass_centre_x_m`` -> ``body mass centre x [m]``.

    Parameters
    ----------
    key : str
        ``section.key`` of a vehicle file (its unit in the suffix).
    """
    section, _, name = key.rpartition(".")
    unit = "-"
    for suffix, u in _SUFFIX_UNITS:
        if name.endswith(suffix):
            name, unit = name[: -len(suffix)], u
            break
    return f"{section + ' ' if section else ''}{name.replace('_', ' ')} [{unit}]"


def _grids(d: dict):
    """Axes values and a quantity-getter over the grid from the map's JSON."""
    axes = d["axes"]
    shape = tuple(a["count"] for a in axes)

    def grid(name: str, scale: float = 1.0) -> np.ndarray:
        out = np.full(shape, np.nan)
        for r in d["designs"]:
            v = r.get(name)
            if v is not None and (name == "max_abs_multiplier" or r["success"]):
                out[tuple(r["index"])] = float(v) * scale
        return out

    ok = np.zeros(shape, bool)
    for r in d["designs"]:
        ok[tuple(r["index"])] = bool(r["success"])
    return axes, grid, ok


def _line_panels(axs, axes, grid, ok, panels=_PANELS):
    x = np.asarray(axes[0]["values"])
    for ax, (name, label, scale) in zip(axs, panels):
        y = grid(name, scale)
        ax.plot(x, y, "o-", ms=4)
        if (~ok).any():
            fin = y[np.isfinite(y)]
            low = fin.min() if fin.size else 0.0
            base = low if name == "max_abs_multiplier" else min(low, 0.0)
            ax.plot(x[~ok], np.full((~ok).sum(), base), "rx", label="failed")
            ax.legend(fontsize=8)
        if name == "max_abs_multiplier":
            ax.axhline(1.0, color="k", ls="--", lw=1, label="|mu| = 1")
            pos = y[np.isfinite(y) & (y > 0)]
            if pos.size and pos.max() > 10 * pos.min():
                ax.set_yscale("log")
        ax.set_xlabel(key_label(axes[0]["key"]))
        ax.set_ylabel(label)
        ax.tick_params(axis="x", labelrotation=30)
        ax.grid(alpha=0.3)


def _mark_bisected(axs, axes, bisected):
    """The bisected boundary: a vertical line on a line plot, points on a 2-D map."""
    pts = [b for b in bisected if b.get("bracket")]
    if not pts:
        return
    for ax in axs:
        if len(axes) == 1:
            first = ax is axs[0]  # the |multiplier| panel: the numbers; the others: the line alone
            for k, b in enumerate(pts):
                label = f"|mu| = 1 bisected at {b['value']:.4g}" if first else "|mu| = 1 (bisected)"
                ax.axvline(b["value"], color="r", ls=":", lw=1.5, label=label if k == 0 or first else None)
                if first and b.get("max_abs_multiplier"):
                    ax.plot(b["bracket"], b["max_abs_multiplier"], "r^", ms=6,
                            label="the bisection's bracket" if k == 0 else None)
                if first and b.get("interpolated") is not None:  # where the line drawn between designs crosses 1
                    ax.plot([b["interpolated"]], [1.0], "o", ms=7, mfc="none", mec="k", mew=1.2,
                            label=f"|mu| = 1 on the line between designs at {b['interpolated']:.4g}")
        else:
            xy = [(b["value"] if b["key"] == axes[1]["key"] else b["at"][axes[1]["key"]],
                   b["value"] if b["key"] == axes[0]["key"] else b["at"][axes[0]["key"]]) for b in pts]
            ax.plot(*zip(*xy), "r*", ms=9, label="boundary (bisected)")
        ax.legend(fontsize=8, loc="best")


def _map_panels(axs, axes, grid, ok, sl, panels=_PANELS):
    x, y = np.asarray(axes[0]["values"]), np.asarray(axes[1]["values"])
    mult = grid("max_abs_multiplier")[sl]
    for ax, (name, label, scale) in zip(axs, panels):
        z = grid(name, scale)[sl]
        if np.isfinite(z).any():
            norm = None
            pos = z[np.isfinite(z) & (z > 0)]
            if name == "max_abs_multiplier" and pos.size and pos.max() > 10 * pos.min():
                from matplotlib.colors import LogNorm  # matplotlib is imported lazily (plotting.common.plt)

                norm = LogNorm(pos.min(), pos.max())
            m = ax.pcolormesh(y, x, np.ma.masked_invalid(z), shading="nearest", cmap="viridis", norm=norm)
            ax.figure.colorbar(m, ax=ax, label=label)
        finite = np.isfinite(mult)
        if finite.sum() >= 4 and np.nanmin(mult) < 1.0 < np.nanmax(mult) and min(x.size, y.size) >= 2:
            ax.contour(y, x, np.where(finite, mult, np.nanmax(mult)), levels=[1.0], colors="r", linewidths=2)
            ax.plot([], [], "r-", lw=2, label="|mu| = 1")
            ax.legend(fontsize=8, loc="best")
        bad = ~ok[sl]
        if bad.any():
            yy, xx = np.meshgrid(y, x)
            ax.plot(yy[bad], xx[bad], "kx", ms=7, label="failed")
            ax.legend(fontsize=8)
        ax.set_xlabel(key_label(axes[1]["key"]))
        ax.set_ylabel(key_label(axes[0]["key"]))
        ax.set_title(label, fontsize=10)


def plot_design_map(result, ax=None):
    """The design map figure.

    Parameters
    ----------
    result : DesignMap or dict
        A :class:`~ornithopter_ocp.design.map.DesignMap` or its JSON (``axes``, ``designs``; with
        ``boundary_refined`` from :func:`~ornithopter_ocp.design.boundary.refine_boundary`, the bisected
        boundary is marked).
    ax : sequence of four (or three) Axes, optional
        Panels for the largest |multiplier| (stability boundary: |mu| = 1, red contour / dashed line), the
        flapping frequency [Hz] (left out when three Axes are given), the mean power [W] and the trim tail pitch
        [deg]; a new figure when omitted.

    Returns
    -------
    matplotlib.figure.Figure
    """
    d = result.to_json() if hasattr(result, "to_json") else result
    axes, grid, ok = _grids(d)
    if ax is None:
        fig, ax = plt().subplots(1, 4, figsize=(18, 4.6), constrained_layout=True)
    axs = list(np.ravel(ax))
    if len(axs) not in (3, 4):
        raise ValueError(f"ax: {len(axs)} Axes; expected 4 (|multiplier|, frequency, power, tail pitch) or 3 "
                         "(without the frequency)")
    panels = _PANELS if len(axs) == 4 else tuple(p for p in _PANELS if p[0] != "frequency_hz")
    fig = axs[0].figure
    title = f"design map: level flight at {d.get('speed_mps', float('nan')):g} m/s"
    if len(axes) == 1:
        _line_panels(axs, axes, grid, ok, panels)
    else:
        sl = (slice(None), slice(None)) + tuple(a["count"] // 2 for a in axes[2:])
        if len(axes) > 2:
            title += "; " + ", ".join(f"{a['key']} = {a['values'][a['count'] // 2]:g}" for a in axes[2:])
        _map_panels(axs, axes, grid, ok, sl, panels)
    if d.get("boundary_refined") and len(axes) <= 2:
        _mark_bisected(axs, axes, d["boundary_refined"])
    counts = d.get("counts", {})
    if counts:
        title += (f" ({counts.get('success', 0)} of {counts.get('designs', 0)} analysed, "
                  f"{counts.get('stable', 0)} stable)")
    fig.suptitle(title, fontsize=11)
    return fig
