"""Figures of flights in time: trajectories (paper Fig. 8) and altitude changes (paper Fig. 9)."""

from __future__ import annotations

import numpy as np

from .common import beat_period, plt, with_cycle_mean

__all__ = ["plot_trajectory", "plot_levelup", "path_axes_label"]


def path_axes_label(ax, x, h) -> None:
    """Label a flight-path panel with its vertical exaggeration (the path is kilometres long and metres high)."""
    span_x = max(float(np.ptp(x)), 1e-9)
    span_h = max(float(np.ptp(h)), 1e-9)
    box = ax.get_position()
    fig_w, fig_h = ax.figure.get_size_inches()
    aspect_box = (box.height * fig_h) / (box.width * fig_w)
    exaggeration = aspect_box * span_x / span_h
    ax.set_title(f"flight path (vertical scale exaggerated {exaggeration:.0f}:1)" if exaggeration > 1.5
                 else "flight path")


def _layout(fig_w=11.0, fig_h=7.0, rows=3):
    fig = plt().figure(figsize=(fig_w, fig_h), constrained_layout=True)
    gs = fig.add_gridspec(rows + 1, 1, height_ratios=(1.3, *([1] * rows)))
    path = fig.add_subplot(gs[0])
    hist = [fig.add_subplot(gs[i + 1]) for i in range(rows)]
    for ax in hist[1:]:
        ax.sharex(hist[0])
    return fig, [path, *hist]


def plot_trajectory(result, axes=None, *, label: str | None = None, glyph_every_s: float = 1.0):
    """Fig. 8 equivalent: the flight path in the vertical plane (full width, its vertical exaggeration
    stated) with the body attitude drawn along it, and altitude, airspeed and pitch attitude against time.

    Parameters
    ----------
    result : SimulationResult
    axes : list of 4 Axes, optional
        (path, altitude, airspeed, pitch); several results can share them.
    label : str, optional
        What distinguishes this flight (for example its tail-pitch schedule).
    glyph_every_s : float
        Spacing of the body-attitude glyphs [s].
    """
    if axes is None:
        fig, axes = _layout()
    fig = axes[0].figure
    t, x = result.t, result.x
    ix, ith = list(result.state_names).index("x_E"), list(result.state_names).index("theta")
    alt = result.outputs["altitude"]
    line, = axes[0].plot(x[:, ix], alt, lw=1, label=label)
    step = max(1, int(round(glyph_every_s / max(t[1] - t[0], 1e-12))))
    xs, hs = x[::step, ix], alt[::step]
    axes[0].quiver(xs, hs, np.cos(x[::step, ith]), np.sin(x[::step, ith]), color=line.get_color(), angles="uv",
                   scale=40, width=0.002, headwidth=0, headlength=0, headaxislength=0, pivot="middle")
    axes[0].set_xlabel("x_E [m]")
    axes[0].set_ylabel("altitude [m]")
    axes[0].grid(alpha=0.3)
    period = None
    if "frequency" in tuple(getattr(result, "param_names", ())):
        f = float(np.asarray(result.p)[list(result.param_names).index("frequency")])
        period = 1.0 / f if f > 0 else None
    for ax, y, name in ((axes[1], alt, "altitude [m]"), (axes[2], result.outputs["airspeed"], "airspeed [m/s]"),
                        (axes[3], np.degrees(x[:, ith]), "pitch attitude [deg]")):
        with_cycle_mean(ax, t, y, period, line.get_color(), label)
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    axes[3].set_xlabel("time [s]")
    if label:
        axes[0].legend(fontsize=8, loc="best")
    xall = np.concatenate([ln.get_xdata() for ln in axes[0].get_lines()])
    hall = np.concatenate([ln.get_ydata() for ln in axes[0].get_lines()])
    fig.canvas.draw_idle()
    path_axes_label(axes[0], xall, hall)
    axes[0].text(0.01, 0.02, f"attitude glyphs every {glyph_every_s:g} s", transform=axes[0].transAxes, fontsize=7)
    return fig


def plot_levelup(replay, optimal, axes=None, *, target_altitude: float | None = None, period: float | None = None):
    """Fig. 9 equivalent: both paths in the vertical plane (vertical exaggeration stated), and altitude,
    airspeed, pitch attitude and tail pitch against time for the replay and the optimal manoeuvre.

    Parameters
    ----------
    replay, optimal : ManeuverResult or PlanResult (either may be None)
    axes : list of 5 Axes, optional
    target_altitude : float, optional
        Drawn as a dotted line [m].
    period : float, optional
        The wingbeat [s] of the bold running means of airspeed and pitch; found from the pitch history when
        omitted.
    """
    if axes is None:
        fig, axes = _layout(11.0, 9.0, rows=4)
    fig = axes[0].figure
    xs, hs = [], []
    for res in (replay, optimal):
        if res is None:
            continue
        lab = f"{res.name} (final {res.altitude[-1]:.2f} m)"
        axes[0].plot(res.x_e, res.altitude, lw=0.9, label=lab)
        xs.append(res.x_e)
        hs.append(res.altitude)
        line, = axes[1].plot(res.t, res.altitude, lw=0.9, label=lab)
        beat = period
        if beat is None:
            beat = beat_period(res.t, res.theta)
        with_cycle_mean(axes[2], res.t, res.airspeed, beat, line.get_color(), res.name)
        with_cycle_mean(axes[3], res.t, np.degrees(res.theta), beat, line.get_color(), res.name)
        if res.interpolation == "zoh":
            axes[4].step(res.t, np.degrees(res.tail_pitch), where="post", label=res.name)
        else:  # a plan: its knots, linear between them
            t_k = getattr(res, "t_s", res.t)
            axes[4].plot(t_k, np.degrees(res.tail_pitch), label=res.name)
    if target_altitude is not None:
        for ax in (axes[0], axes[1]):
            ax.axhline(target_altitude, color="k", ls=":", lw=0.8)
    for ax, lab in zip(axes[1:], ("altitude [m]", "airspeed [m/s]", "pitch attitude [deg]", "tail pitch [deg]")):
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
    axes[4].set_xlabel("time [s]")
    axes[1].legend(fontsize=8)
    axes[2].legend(fontsize=7, loc="best")
    axes[0].set_xlabel("x_E [m]")
    axes[0].set_ylabel("altitude [m]")
    axes[0].grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    if xs:
        fig.canvas.draw_idle()
        path_axes_label(axes[0], np.concatenate(xs), np.concatenate(hs))
    return fig
