"""Figures of the closed-loop stabilisation: the periodic gain, the multipliers, the gust response."""

from __future__ import annotations

import math

import numpy as np

from .common import new_axes, plt, with_cycle_mean

__all__ = ["plot_stabilize_gain", "plot_stabilize_multipliers", "plot_stabilize_gust"]

_UNITS = {"theta": "rad/rad", "u": "rad/(m/s)", "w": "rad/(m/s)", "q": "rad/(rad/s)", "z_E": "rad/m",
          "int_z_E": "rad/(m s)"}


def _data(result) -> dict:
    return result.to_json() if hasattr(result, "to_json") else result


def _complex(v) -> np.ndarray:
    a = np.asarray(v, float).reshape(-1, 2)
    return a[:, 0] + 1j * a[:, 1]


def plot_stabilize_gain(result, ax=None):
    """The periodic LQR gain ``K(t)`` over one wingbeat, one line per fed-back state.

    Parameters
    ----------
    result : StabilizationResult or its JSON
    ax : Axes, optional
    """
    g = _data(result)["gain"]
    fig, ax = new_axes(ax, figsize=(7.2, 4.2))
    t, K = np.asarray(g["t_s"], float), np.asarray(g["K"], float)
    T = float(g["period_s"])
    for i, name in enumerate(g["states"]):
        unit = _UNITS.get(name, "rad/rad" if name.endswith("_servo") else "SI")
        ax.plot(t / T, K[:, i], marker=".", ms=3, label=f"K_{name} [{unit}]")
    ax.axhline(0.0, color="0.6", lw=0.7)
    ax.set_xlabel("phase of the wingbeat t/T [-]")
    ax.set_ylabel("gain [rad per SI unit]")
    ax.set_title("Periodic LQR: delta = delta_trim + K(t) (x_red - x*_red(t))")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return fig


def plot_stabilize_multipliers(result, ax=None):
    """Open- and closed-loop Floquet multipliers per wingbeat in the complex plane (unit circle, equal
    aspect).

    Parameters
    ----------
    result : StabilizationResult or its JSON
    ax : Axes, optional
    """
    d = _data(result)
    fig, ax = new_axes(ax, figsize=(5.4, 5.4))
    s = np.linspace(0, 2 * np.pi, 361)
    ax.plot(np.cos(s), np.sin(s), color="0.5", lw=0.8, label="unit circle")
    mo, mc = _complex(d["open_loop_multipliers"]), _complex(d["closed_loop_multipliers"])
    ax.plot(mo.real, mo.imag, "o", mfc="none", color="tab:red",
            label=f"open loop (max |mu| {np.abs(mo).max():.3f})")
    ax.plot(mc.real, mc.imag, "x", ms=8, color="tab:blue",
            label=f"closed loop (max |mu| {np.abs(mc).max():.3f})")
    ax.set_aspect("equal")
    ax.set_xlim(-1.15, 1.15)
    ax.set_ylim(-1.15, 1.15)
    ax.axhline(0, color="0.8", lw=0.6)
    ax.axvline(0, color="0.8", lw=0.6)
    ax.set_xlabel("Re mu [-]")
    ax.set_ylabel("Im mu [-]")
    ax.set_title("Floquet multipliers per wingbeat")
    ax.legend(fontsize=8, loc="lower left")
    return fig


def plot_stabilize_gust(result, ax=None):
    """A 1-cosine vertical gust from the trim: altitude, pitch and tail pitch against time, open and
    closed loop (the tail-pitch limits dashed); altitude and pitch as their flown history (thin) under its
    wingbeat mean (bold), so that the trend shows through the within-beat swing.

    Parameters
    ----------
    result : StabilizationResult or its JSON (with the gust histories)
    ax : sequence of 3 Axes, optional
    """
    d = _data(result)
    g = d["gust"]
    fl = g["flights"]
    if ax is None:
        fig, ax = plt().subplots(3, 1, figsize=(7.2, 7.6), sharex=True, constrained_layout=True)
    ax = np.ravel(ax)
    fig = ax[0].figure
    period = float(d["gain"]["period_s"])
    for key, color, label in (("open_loop", "tab:red", "open loop (trim tail pitch)"),
                              ("closed_loop", "tab:blue", "periodic LQR")):
        f = fl[key]
        t = np.asarray(f["t_s"], float)
        with_cycle_mean(ax[0], t, f["altitude_m"], period, color, label)
        with_cycle_mean(ax[1], t, np.degrees(f["theta_rad"]), period, color, label)
        ax[2].plot(t, np.degrees(f["tail_pitch_rad"]), lw=0.8, color=color, label=label)
    lo, hi = d["gain"]["saturation_rad"]
    for v in (lo, hi):
        ax[2].axhline(math.degrees(v), color="0.4", ls="--", lw=0.8)
    t0, dt = g["start_s"], g["duration_s"]
    for a in ax:
        a.axvspan(t0, t0 + dt, color="0.9", zorder=0)
        a.grid(alpha=0.3)
    ax[0].set_ylabel("altitude [m]")
    ax[1].set_ylabel("pitch theta [deg]")
    ax[2].set_ylabel("tail pitch [deg]")
    ax[2].set_xlabel("time [s]")
    ax[0].set_title(f"1-cosine vertical gust {g['amplitude_mps']:g} m/s, {dt:g} s (shaded); limits dashed\n"
                    "altitude and pitch: thin as flown, bold its wingbeat mean", fontsize=10)
    ax[0].legend(fontsize=8)
    ax[2].legend(fontsize=8)
    return fig
