"""The heading change: ground track, bank and heading, altitude, servo commands; with the tracked flights'
errors when the plan was tracked."""

from __future__ import annotations

import math

import numpy as np

from .common import plt, with_cycle_mean

__all__ = ["plot_heading_change"]

_LABEL = {"tail_pitch": "tail pitch", "rudder": "rudder", "flap_differential": "differential amplitude"}


def _data(plan) -> dict:
    return plan if isinstance(plan, dict) else plan.to_json()


def plot_heading_change(plan, axes=None):
    """The re-flown heading change: ground track (equal axes), bank and heading, altitude, and the commands [deg]
    against time (bank, sideslip and altitude as flown, thin, under their wingbeat means, bold); with a tracking,
    the final errors of the open and closed loops per case (Bryson-weighted norms of the deviation from the plan,
    dimensionless).

    Parameters
    ----------
    plan : HeadingPlan or dict
        A plan (or its JSON, with ``tracking`` when it was tracked).
    axes : sequence of 4 Axes, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    d = _data(plan)
    f = d["flight"]
    if axes is None:
        fig, axs = plt().subplots(2, 2, figsize=(10.0, 7.0))
        axes = axs.ravel()
    fig = axes[0].figure
    t = np.asarray(f["t_s"], float)
    x, y = np.asarray(f["x_E_m"], float), np.asarray(f["y_E_m"], float)
    ax = axes[0]
    ax.plot(y, x, color="tab:blue", lw=1.2)  # north up, east right
    ax.plot(y[0], x[0], "o", color="tab:green", label="start")
    ax.plot(y[-1], x[-1], "s", color="tab:red", label="end")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("y_E (east) [m]")
    ax.set_ylabel("x_E (north) [m]")
    ax.set_title(f"heading change {d['heading_change_deg']:+g} deg in {d['duration_s']:g} s (CVODES re-flight)",
                 fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    period = float(d["duration_s"]) / int(d["beats"]) if d.get("beats") else None  # the frequency is fixed
    ax = axes[1]
    with_cycle_mean(ax, t, np.degrees(f["bank_rad"]), period, "tab:blue", "bank phi")
    with_cycle_mean(ax, t, np.degrees(f["sideslip_rad"]), period, "tab:orange", "sideslip beta")
    ax.set_title("thin as flown, bold its wingbeat mean", fontsize=9)
    ax.set_ylabel("bank, sideslip [deg]")
    ax.set_xlabel("time [s]")
    ax2 = ax.twinx()
    ax2.plot(t, np.degrees(np.asarray(f["heading_rad"], float) - f["heading_rad"][0]), color="k", lw=0.9,
             ls="--", label="heading change")
    ax2.set_ylabel("heading change [deg]")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    for a in (ax, ax2):  # head room for the legend above the lines
        lo, hi = a.get_ylim()
        a.set_ylim(lo, hi + 0.3 * (hi - lo))
    ax.legend(h1 + h2, l1 + l2, fontsize=7, loc="upper left")
    ax.grid(alpha=0.3)
    ax = axes[2]
    alt = np.asarray(f["altitude_m"], float)
    with_cycle_mean(ax, t, alt - alt[0], period, "tab:blue", "altitude")
    ax.legend(fontsize=7, loc="lower right")
    ax.set_ylabel("altitude change [m]")
    ax.set_xlabel("time [s]")
    ax.grid(alpha=0.3)
    ax = axes[3]
    commands = f["commands_rad"]  # in one order, whether from the plan or its JSON (sorted keys)
    for name in [n for n in _LABEL if n in commands] + sorted(n for n in commands if n not in _LABEL):
        ax.plot(t, np.degrees(commands[name]), label=_LABEL.get(name, name))
    ax.set_ylabel("servo command [deg]")
    ax.set_xlabel("time [s]")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    tr = d.get("tracking")
    if tr:
        width = max(len(c["name"]) for c in tr["cases"]) + 1
        rows = [f"{c['name'] + ':':<{width}} {c['open_loop']['final_error']:>7.3g} -> "
                f"{c['closed_loop']['final_error']:.3g}" for c in tr["cases"]]
        # in the ground track's empty lower right (the track turns from the origin to the upper right)
        axes[0].text(0.98, 0.03, "tracked: final error [-], open -> closed loop\n(Bryson-weighted norm of the "
                     "deviation from the plan)\n" + "\n".join(rows), fontsize=6.5, transform=axes[0].transAxes,
                     va="bottom", ha="right", multialignment="left", family="monospace",
                     bbox={"fc": "white", "ec": "0.7", "alpha": 0.85})
    fig.tight_layout()
    return fig
