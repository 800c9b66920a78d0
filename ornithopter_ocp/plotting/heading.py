"""The heading change: ground track, bank and heading, altitude, servo commands; with the tracked flights'
errors when the plan was tracked."""

from __future__ import annotations

import math

import numpy as np

from .common import plt

__all__ = ["plot_heading_change"]

_LABEL = {"tail_pitch": "tail pitch", "rudder": "rudder", "flap_differential": "differential amplitude"}


def _data(plan) -> dict:
    return plan if isinstance(plan, dict) else plan.to_json()


def plot_heading_change(plan, axes=None):
    """The re-flown heading change: ground track (equal axes), bank and heading, altitude, and the commands [deg]
    against time; with a tracking, the final errors of the open and closed loops per case.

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
    ax = axes[1]
    ax.plot(t, np.degrees(f["bank_rad"]), color="tab:blue", label="bank phi")
    ax.plot(t, np.degrees(f["sideslip_rad"]), color="tab:orange", label="sideslip beta")
    ax.set_ylabel("bank, sideslip [deg]")
    ax.set_xlabel("time [s]")
    ax2 = ax.twinx()
    ax2.plot(t, np.degrees(np.asarray(f["heading_rad"], float) - f["heading_rad"][0]), color="k", lw=0.9,
             ls="--", label="heading change")
    ax2.set_ylabel("heading change [deg]")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, fontsize=7, loc="upper left")  # where the bank and the heading are still small
    ax.grid(alpha=0.3)
    ax = axes[2]
    alt = np.asarray(f["altitude_m"], float)
    ax.plot(t, alt - alt[0], color="tab:blue")
    ax.set_ylabel("altitude change [m]")
    ax.set_xlabel("time [s]")
    ax.grid(alpha=0.3)
    ax = axes[3]
    for name, c in f["commands_rad"].items():
        ax.plot(t, np.degrees(c), label=_LABEL.get(name, name))
    ax.set_ylabel("servo command [deg]")
    ax.set_xlabel("time [s]")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    tr = d.get("tracking")
    if tr:
        rows = [f"{c['name']}: {c['open_loop']['final_error']:.2g} -> {c['closed_loop']['final_error']:.2g}"
                for c in tr["cases"]]
        axes[2].text(0.5, 0.97, "tracked, final error open -> closed:\n" + "\n".join(rows), fontsize=6.5,
                     transform=axes[2].transAxes, va="top", ha="center", family="monospace",
                     bbox={"fc": "white", "ec": "0.7", "alpha": 0.85})
    fig.tight_layout()
    return fig
