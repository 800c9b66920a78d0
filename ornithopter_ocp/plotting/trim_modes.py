"""Figures of trims and their stability: trim curve, branch diagram, Floquet multipliers and modes."""

from __future__ import annotations

import math

import numpy as np

from .common import new_axes, plt

__all__ = ["plot_trim_curve", "plot_branches", "plot_multipliers", "plot_exponent_continuation",
           "plot_mode_shapes", "plot_mode_growth"]


def _segments(x, ys, jump):
    """Split a curve where consecutive points jump by more than ``jump`` (another branch): no line across."""
    x = np.asarray(x, float)
    cuts = [0]
    for k in range(1, x.size):
        if any(abs(y[k] - y[k - 1]) > jump[i] for i, y in enumerate(ys)):
            cuts.append(k)
    cuts.append(x.size)
    return [slice(a, b) for a, b in zip(cuts[:-1], cuts[1:]) if b > a]


def plot_trim_curve(result, axes=None):
    """Tail pitch, mean angle of attack, flapping frequency and power against mean airspeed.

    Points that did not trim are marked and never joined; a jump between neighbouring trims (another
    branch) breaks the line.

    Parameters
    ----------
    result : dict
        As written to ``trim_curve.json`` (``points`` with ``mean_airspeed_mps``, ``tail_pitch_deg``,
        ``mean_alpha_deg``, ``frequency_hz``, ``mean_power_W``, ``success``).
    axes : array of 4 Axes, optional
    """
    if axes is None:
        fig, axes = plt().subplots(2, 2, figsize=(9.5, 6.2), sharex=True, constrained_layout=True)
        axes = axes.ravel()
    fig = axes[0].figure
    pts = sorted(result["points"], key=lambda p: p["target_airspeed_mps"])
    ok = [p for p in pts if p["success"]]
    bad = [p for p in pts if not p["success"]]
    keys = ("tail_pitch_deg", "mean_alpha_deg", "frequency_hz", "mean_power_W")
    v = [p["mean_airspeed_mps"] for p in ok]
    cols = [[p[k] for p in ok] for k in keys]
    segs = _segments(v, [cols[0], cols[2]], jump=(3.0, 2.0)) if ok else []
    for ax, key, col, label in zip(axes, keys, cols, ("tail pitch [deg]", "mean angle of attack [deg]",
                                                      "flapping frequency [Hz]", "mean input power [W]")):
        for k, sl in enumerate(segs):
            ax.plot(v[sl], col[sl], "o-", ms=4, color="C0",
                    label="verified trim (joined while neighbours differ by < 3 deg and < 2 Hz)" if k == 0 else None)
        for k, p in enumerate(bad):
            ax.axvline(p["target_airspeed_mps"], color="r", ls=":", lw=1, label="not trimmed" if k == 0 else None)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    if segs or bad:
        axes[0].legend(fontsize=7, loc="best")
    for ax in axes[2:]:
        ax.set_xlabel("mean airspeed [m/s]")
    if bad:
        axes[0].set_title("not trimmed at " + ", ".join(f"{p['target_airspeed_mps']:g}" for p in bad) + " m/s",
                          fontsize=9)
    fig.suptitle("Level-flight trim curve (free tail pitch and flapping frequency)")
    return fig


def plot_branches(result, axes=None):
    """Branch diagram: mean climb rate, mean airspeed and mean pitch attitude of the periodic orbits against the
    continued parameter; stable parts solid, unstable dashed, folds and the level-flight trims marked (inverted
    trims hollow).

    Parameters
    ----------
    result : BranchResult
        The branch diagram.
    axes : three Axes, optional
        Where to draw (a new figure when omitted).
    """
    if axes is None:
        fig, axes = plt().subplots(3, 1, figsize=(8, 8.4), sharex=True, constrained_layout=True)
    fig = axes[0].figure
    scale, unit = (180 / math.pi, "deg") if result.parameter_unit == "rad" else (1.0, result.parameter_unit)
    pts = result.points
    x = np.array([p.value for p in pts]) * scale
    series = (np.array([p.mean_climb_rate for p in pts]), np.array([p.mean_airspeed for p in pts]),
              np.degrees([math.remainder(p.mean_theta, 2 * math.pi) for p in pts]))
    labels = ("mean climb rate [m/s]", "mean airspeed [m/s]", "mean pitch attitude [deg]")
    stable = np.array([p.stable for p in pts])
    drawn = {}

    def mark(ax, xv, yv, fmt, label, **kw):
        ax.plot(xv, yv, fmt, label=None if label in drawn else label, **kw)
        drawn[label] = True

    for i, (ax, y, ylabel) in enumerate(zip(axes, series, labels)):
        for k in range(len(pts) - 1):
            if getattr(pts[k], "branch", 0) != getattr(pts[k + 1], "branch", 0) or abs(y[k + 1] - y[k]) > 180.0:
                continue  # another branch (not connected), or the pitch attitude wrapping through +/-180 deg
            st = bool(stable[k] and stable[k + 1])
            ax.plot(x[k:k + 2], y[k:k + 2], "-" if st else "--", color="C0", lw=1.4,
                    label=None if i or ("stable orbit" if st else "unstable orbit") in drawn
                    else ("stable orbit" if st else "unstable orbit"))
            if i == 0:
                drawn["stable orbit" if st else "unstable orbit"] = True
        for f in result.folds:
            fy = (f.mean_climb_rate, f.mean_airspeed, math.degrees(math.remainder(f.mean_theta, 2 * math.pi)))[i]
            mark(ax, f.value * scale, fy, "ks", "fold", ms=7, mfc="none")
        for t in list(result.trims) + list(getattr(result, "inverted_trims", ())):
            ty = (0.0, t.trim.means["airspeed"], math.degrees(math.remainder(t.trim.means["theta"], 2 * math.pi)))[i]
            inv = t.attitude == "inverted"
            lab = f"level trim ({'stable' if t.stable else 'unstable'}{', inverted' if inv else ''})"
            mark(ax, t.value * scale, ty, "o", lab, color="C2" if t.stable else "C3", ms=8,
                 mfc="none" if inv else None)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    axes[0].axhline(0.0, color="k", lw=0.8)
    for lim in (90.0, -90.0):
        axes[2].axhline(lim, color="grey", lw=0.6, ls=":")
    axes[-1].set_xlabel(f"{result.parameter.replace('_', ' ')} [{unit}]")
    handles = [h for ax in axes for h in ax.get_legend_handles_labels()[0]]
    names = [n for ax in axes for n in ax.get_legend_handles_labels()[1]]
    axes[0].legend(handles, names, fontsize=8)
    axes[0].set_title(f"periodic orbits continued in {result.parameter.replace('_', ' ')} (beyond +/-90 deg "
                      "pitch: inverted)")
    return fig


def plot_multipliers(result, ax=None):
    """Floquet multipliers in the complex plane with the unit circle.

    Parameters
    ----------
    result : FloquetResult
    ax : Axes, optional
    """
    fig, ax = new_axes(ax, figsize=(5.2, 5.2))
    th = np.linspace(0, 2 * np.pi, 361)
    ax.plot(np.cos(th), np.sin(th), "k-", lw=0.8, label="unit circle")
    mu = np.asarray(result.multipliers)
    ax.plot(mu[:result.trivial].real, mu[:result.trivial].imag, "ks", mfc="none", ms=9,
            label=f"trivial ({result.trivial}, exactly 1)")
    for m in result.modes:
        z = m.multiplier
        ax.plot([z.real, z.real], [z.imag, -z.imag], "o", ms=7, label=f"{m.label}: |mu| = {abs(z):.4f}")
    ax.axhline(0, color="grey", lw=0.5)
    ax.axvline(0, color="grey", lw=0.5)
    ax.set_aspect("equal")
    ax.set_xlabel("Re mu [-]")
    ax.set_ylabel("Im mu [-]")
    ax.set_title(f"Floquet multipliers (T = {result.orbit.period_s:.4g} s)")
    ax.legend(fontsize=7, loc="lower left")
    return fig


def plot_exponent_continuation(result, ax=None):
    """Floquet exponents along the amplitude homotopy (0 = no flapping, 1 = the trim), each labelled with
    its mode, with the eigenvalues of the cycle-averaged linear model at the trim."""
    fig, ax = new_axes(ax, figsize=(6.8, 4.6))
    cont = result.continuation
    if not cont or "scale" not in cont:
        ax.text(0.5, 0.5, "continuation not run (verify=False)", ha="center", transform=ax.transAxes)
        return fig
    s = np.asarray(cont["scale"])
    ex = np.array([[complex(a, b) for a, b in row] for row in cont["exponents"]])
    T = result.orbit.period_s
    for i in range(ex.shape[1]):
        if ex[-1, i].imag < -1e-9:
            continue
        mu = np.exp(ex[-1, i] * T)
        label = min(result.modes, key=lambda m: abs(m.multiplier - mu)).label if result.modes else f"exponent {i}"
        line, = ax.plot(s, ex[:, i].real, "-o", ms=3, label=f"{label}: Re lambda")
        ax.plot(s, ex[:, i].imag, "--s", ms=3, color=line.get_color(), label=f"{label}: Im lambda")
    upper = [v for v in result.averaged_eigenvalues if v.imag >= 0]
    for k, v in enumerate(upper):  # the first of each carries the legend label
        ax.plot([1.0], [v.real], "k*", ms=10, label="cycle-averaged model: Re" if k == 0 else None)
        ax.plot([1.0], [v.imag], "kx", ms=9, label="cycle-averaged model: Im" if k == 0 else None)
    ax.set_xlabel("flapping and twist amplitude / trim value [-]")
    ax.set_ylabel("exponent [1/s]")
    ax.set_title("branch cross-check: continuation from zero flapping")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    return fig


#: SI units of the states, for the mode-shape ticks
_STATE_UNITS = {"theta": "rad", "phi": "rad", "psi": "rad", "u": "m/s", "v": "m/s", "w": "m/s", "q": "rad/s",
                "p": "rad/s", "r": "rad/s", "x_E": "m", "y_E": "m", "z_E": "m"}


def plot_mode_shapes(result, ax=None):
    """Mode shapes by state: the magnitude of each component relative to the mode's largest, and its phase
    relative to that component [deg]. In each state's characteristic scale (an equivalent speed) when the result
    carries the scales (six degrees of freedom), else in each state's SI unit (named in the ticks).

    Parameters
    ----------
    result : FloquetResult
        The modes (each with its ``shape``).
    ax : Axes or sequence of two Axes, optional
        (magnitude, phase); one Axes: the magnitudes only; a new figure when omitted.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if ax is None:
        fig, ax = plt().subplots(2, 1, figsize=(7.0, 5.8), sharex=True, constrained_layout=True)
    given = list(np.ravel(ax))
    mag_ax, phase_ax = given[0], (given[1] if len(given) > 1 else None)
    fig = mag_ax.figure
    names = list(result.modes[0].shape) if result.modes else []
    width = 0.8 / max(1, len(result.modes))
    scales = result.extras.get("state_scales", {})
    pos = np.arange(len(names))
    for i, m in enumerate(result.modes):
        z = np.asarray(m.shape_vector) / np.array([scales.get(n, 1.0) for n in names])
        k = int(np.argmax(np.abs(z)))
        mag_ax.bar(pos + i * width, np.abs(z) / abs(z[k]), width, label=m.label)
        if phase_ax is not None:
            phase = np.degrees(np.angle(z / z[k]))
            phase_ax.bar(pos + i * width, np.where(np.abs(z) / abs(z[k]) > 1e-3, phase, 0.0), width, label=m.label)
    ticks = names if scales else [f"{n} [{_STATE_UNITS.get(n, '-')}]" for n in names]
    bottom = phase_ax if phase_ax is not None else mag_ax
    bottom.set_xticks(pos + 0.4 - width / 2)
    bottom.set_xticklabels(ticks)
    mag_ax.set_ylabel("|component| / largest [-]" + (" (characteristic scales)" if scales else ""))
    if phase_ax is not None:
        phase_ax.set_ylabel("phase to the largest [deg]")
        phase_ax.set_ylim(-180, 180)
        phase_ax.set_yticks([-180, -90, 0, 90, 180])
        phase_ax.grid(alpha=0.3, axis="y")
    mag_ax.grid(alpha=0.3, axis="y")
    mag_ax.set_title("mode shapes (eigenvectors of the monodromy)" + ("" if scales else
                                                                      ": each state in its SI unit"))
    mag_ax.legend(fontsize=8)
    return fig


def _snap(x: float, up: bool) -> float:
    """The nearest of 1, 2, 5 x 10^n above (``up``) or below ``x`` > 0 (an axis limit that a last-digit change of the
    data does not move)."""
    e = math.floor(math.log10(x))
    steps = [m * 10.0 ** k for k in (e - 1, e, e + 1) for m in (1.0, 2.0, 5.0)]
    return min(v for v in steps if v >= x) if up else max(v for v in steps if v <= x)


def plot_mode_growth(result, ax=None):
    """Perturbation responses: the modal component of a nonlinear flight once per period, against |mu|^k.

    The flown amplitudes are drawn to 3 significant digits and the simulated growth is written to 3 decimals (a
    flight's adaptive steps move them in later digits from one machine to another), and the axis limits snap to
    1-2-5 values, so that the figure is the same wherever it is drawn.
    """
    fig, ax = new_axes(ax)
    shown = []
    for m in result.modes:
        if not m.simulated_amplitude:
            continue
        amp = np.array([float(f"{a:.3g}") for a in m.simulated_amplitude])
        k = np.arange(amp.size)
        line, = ax.semilogy(k, amp, "o", label=f"{m.label}: simulated")
        model = abs(m.multiplier) ** k
        ax.semilogy(k, model, "-", color=line.get_color(),
                    label=f"|mu|^k, |mu| = {abs(m.multiplier):.5f} (sim {m.growth_per_period_simulated:.3f})")
        shown.extend([*amp[amp > 0], *model[model > 0]])
    if not shown:
        ax.text(0.5, 0.5, "growth check not run (verify=False)", ha="center", transform=ax.transAxes)
    else:
        ax.set_ylim(_snap(min(shown) / 1.1, up=False), _snap(max(shown) * 1.1, up=True))
    ax.set_xlabel("wingbeats k [-]")
    ax.set_ylabel("modal amplitude / initial [-]")
    ax.set_title("nonlinear flight from the perturbed trim orbit")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    return fig
