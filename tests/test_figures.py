"""Every figure reads without the source: each panel's axes carry labels with units, a legend holds only artists
that are drawn, and no text falls outside the figure. The figures are drawn from the shipped results (the JSON
the study writes) or, where a result does not read back from JSON, from a short computation."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

import ornithopter_ocp as oo
import ornithopter_ocp.plotting as P
from ornithopter_ocp.analysis.simulate import simulate
from ornithopter_ocp.analysis.sweep import SweepGrid, run_sweep
from ornithopter_ocp.analysis.turn import TurnBranch
from ornithopter_ocp.control.maneuver import ManeuverResult
from ornithopter_ocp.core.io import read_json
from ornithopter_ocp.plotting.common import plt

from matplotlib.text import Text  # noqa: E402 (after the package chose the backend)

RESULTS = Path(__file__).resolve().parents[1] / "results"
#: a unit in brackets, "[-]" for a ratio
UNIT = re.compile(r"\[[^\]]+\]")


def _json(name: str) -> dict:
    return read_json(RESULTS / name)


def _drawn(artist) -> bool:
    """An artist with something on the canvas (a proxy with no data is not drawn)."""
    if hasattr(artist, "get_xydata"):
        return np.asarray(artist.get_xydata()).size > 0
    if hasattr(artist, "get_offsets"):
        off = np.asarray(artist.get_offsets())
        return off.size > 0 or bool(getattr(artist, "get_paths", lambda: [])())
    return artist.get_visible()


def _categorical(ax, which: str) -> bool:
    """Ticks that name things (bars of modes, variants) rather than numbers (a log axis' mathtext too)."""
    ticks = ax.get_xticklabels() if which == "x" else ax.get_yticklabels()
    return any(t.get_text() and not re.fullmatch(r"[−\-\d.,e+ ]+|\$\\mathdefault\{[^$]*\}\$", t.get_text())
               for t in ticks)


def _has_data(ax) -> bool:
    return bool(ax.lines or ax.collections or ax.patches or ax.images)


def _drawn_labels(axes) -> set[str]:
    """The labels of every artist drawn in these axes (containers: bar groups)."""
    return {a.get_label() for other in axes
            for a in (*other.lines, *other.collections, *other.patches, *other.containers)
            if not str(a.get_label()).startswith("_") and (_drawn(a) if not hasattr(a, "patches") else True)}


def _twins(fig, ax) -> list:
    """The axes drawn over the same area as ``ax`` (itself and its twins)."""
    box = ax.get_position().bounds
    return [o for o in fig.axes if np.allclose(o.get_position().bounds, box)]


def _titles(ax) -> list:
    return [t for t in (ax.title, ax._left_title, ax._right_title) if t.get_visible() and t.get_text().strip()]


def check_figure(fig) -> list[str]:
    """What a reader would miss: axes without labels or units, legend entries for artists not drawn in their axes,
    text outside the figure, a figure title over a panel or its title."""
    problems = []
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    box = fig.bbox
    drawn = _drawn_labels(fig.axes)
    for k, ax in enumerate(fig.axes):
        if not ax.get_visible() or not _has_data(ax) or ax.get_label() == "<colorbar>":
            continue
        name = f"axes {k} ({ax.get_title() or ax.get_ylabel()!r})"
        for which, label in (("x", ax.get_xlabel()), ("y", ax.get_ylabel())):
            group = (ax.get_shared_x_axes() if which == "x" else ax.get_shared_y_axes()).get_siblings(ax)
            categorical = any(_categorical(o, which) for o in group)  # names as ticks (on this panel or a sibling)
            # a shared axis may leave its label to a sibling that carries it (stacked panels)
            shared = any(o is not ax and (o.get_xlabel() if which == "x" else o.get_ylabel()) for o in group)
            if not label and not categorical and not shared:
                problems.append(f"{name}: no {which} label")
            elif label and not categorical and not UNIT.search(label):
                problems.append(f"{name}: {which} label {label!r} has no [unit]")
        legend = ax.get_legend()
        if legend is not None:  # (its handles may come from a twin of the axes, drawn over the same area)
            here = _drawn_labels(_twins(fig, ax))
            for text in legend.get_texts():
                if text.get_text() not in here:
                    problems.append(f"{name}: legend entry {text.get_text()!r} is not drawn in its axes")
    for legend in fig.legends:  # figure-level legends
        for text in legend.get_texts():
            if text.get_text() not in drawn:
                problems.append(f"figure legend entry {text.get_text()!r} is not drawn")
    sup = fig._suptitle
    if sup is not None and sup.get_visible() and sup.get_text().strip():
        ext = sup.get_window_extent(renderer)
        for k, ax in enumerate(fig.axes):
            if not ax.get_visible():
                continue
            for what, other in [("its title", t.get_window_extent(renderer)) for t in _titles(ax)] + [
                    ("its area", ax.get_window_extent(renderer))]:
                if ext.overlaps(other):
                    problems.append(f"the figure title {sup.get_text()[:40]!r} overlaps axes {k} "
                                    f"({ax.get_title()[:30]!r}): {what}")
    ticks, shown = set(), []
    for ax in fig.axes:  # tick labels outside the view limits exist but are not drawn
        for axis in (ax.xaxis, ax.yaxis):
            lo, hi = sorted(axis.get_view_interval())
            for tick in (*axis.get_major_ticks(), *axis.get_minor_ticks()):
                ticks.update((tick.label1, tick.label2))
                if lo - 1e-9 * abs(hi - lo) <= tick.get_loc() <= hi + 1e-9 * abs(hi - lo):
                    shown += [lab for lab in (tick.label1, tick.label2) if lab.get_visible()]
    texts = [t for t in fig.findobj(lambda a: isinstance(a, Text)) if t not in ticks]
    for text in texts + shown:
        if not text.get_visible() or not text.get_text().strip():
            continue
        ext = text.get_window_extent(renderer)
        if ext.x0 < box.x0 - 2 or ext.x1 > box.x1 + 2 or ext.y0 < box.y0 - 2 or ext.y1 > box.y1 + 2:
            problems.append(f"text {text.get_text()[:40]!r} outside the figure")
    return problems


def _assert_readable(fig):
    try:
        problems = check_figure(fig)
    finally:
        plt().close(fig)
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize("plot, name", [
    ("plot_sensitivity", "sensitivity.json"), ("plot_design_map", "design_map.json"),
    ("plot_trim_curve", "trim_curve.json"), ("plot_heading_change", "heading_change.json"),
    ("plot_stabilize_gain", "stabilize.json"), ("plot_stabilize_multipliers", "stabilize.json"),
    ("plot_stabilize_gust", "stabilize.json"), ("plot_six_dof_gusts", "stabilize_6dof.json"),
    ("plot_mass_properties", "mass_properties.json"),
])
def test_a_figure_drawn_from_its_json_reads(plot, name):
    d = _json(name)
    fig = getattr(P, plot)(d, paper=d["paper"]) if plot == "plot_sensitivity" else getattr(P, plot)(d)
    _assert_readable(fig)


def test_the_design_map_cites_the_grid_crossing_once_at_a_point_it_draws():
    d = _json("design_map.json")
    b = d["boundary_refined"][0]
    fig = P.plot_design_map(d)
    fig.canvas.draw()
    number = f"{b['interpolated']:.4g}"
    citing = [(ax, t.get_text()) for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()
              if number in t.get_text()]
    citing += [(ax, t.get_text()) for ax in fig.axes for t in ax.texts if number in t.get_text()]
    assert len(citing) == 1, citing  # once, not in every panel
    ax, label = citing[0]
    drawn = [ln for ln in ax.lines if ln.get_label() == label]  # the legend entry names an artist of its axes...
    assert drawn and np.allclose(drawn[0].get_xdata(), b["interpolated"])  # ... drawn where the number says
    _assert_readable(fig)


@pytest.mark.parametrize("plot, name", [
    ("plot_multipliers", "modes.json"), ("plot_mode_shapes", "modes.json"), ("plot_mode_growth", "modes.json"),
    ("plot_exponent_continuation", "modes.json"), ("plot_lateral_modes", "lateral_modes.json"),
])
def test_a_modes_figure_reads(plot, name):
    _assert_readable(getattr(P, plot)(oo.FloquetResult.from_json(_json(name))))


def test_the_turn_branch_figure_reads():
    _assert_readable(P.plot_turn_branch(TurnBranch.from_json(_json("turns.json"))))


def _flown(d: dict, name: str) -> ManeuverResult:
    return ManeuverResult(name=d.get("name", name), t=np.asarray(d["t_s"]), tail_pitch=np.asarray(d["tail_pitch_rad"]),
                          interpolation=d.get("interpolation", "linear"), altitude=np.asarray(d["altitude_m"]),
                          airspeed=np.asarray(d["airspeed_mps"]), theta=np.asarray(d["theta_rad"]),
                          x_e=np.asarray(d["x_E_m"]))


def _beat_amplitude(line, period: float, lo: float, hi: float, beats: int = 4) -> float:
    """The mean amplitude of a line's oscillation at the wingbeat frequency in [lo, hi], over windows of ``beats``
    wingbeats (the slower motion in a window, a quadratic, taken out first)."""
    t, y = np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)
    amps = []
    for a in np.arange(lo, hi - beats * period, beats * period):
        keep = (t >= a) & (t <= a + beats * period)
        tw, yw = t[keep], y[keep]
        yw = yw - np.polyval(np.polyfit(tw, yw, 2), tw)
        amps.append(abs(np.trapezoid(yw * np.exp(-2j * np.pi * tw / period), tw)) * 2 / (beats * period))
    return float(np.mean(amps))


def _assert_wingbeat_means(ax, flights: int, period: float):
    """``flights`` bold wingbeat means in the panel, each over a pale history of its colour whose within-beat swing
    it has taken out (at the wingbeat frequency, a tenth of the history's amplitude at most)."""
    means = [ln for ln in ax.lines if "wingbeat mean" in ln.get_label()]
    assert len(means) == flights, f"{ax.get_ylabel()!r}: {[ln.get_label() for ln in ax.lines]}"
    for mean in means:
        raw = [ln for ln in ax.lines if ln is not mean and ln.get_color() == mean.get_color()
               and ln.get_linewidth() < mean.get_linewidth() and ln.get_alpha() is not None and ln.get_alpha() < 1]
        assert raw, f"{ax.get_ylabel()!r}: {mean.get_label()!r} has no pale history under it"
        t = mean.get_xdata()
        swing, left = _beat_amplitude(raw[0], period, t[0], t[-1]), _beat_amplitude(mean, period, t[0], t[-1])
        assert swing > 0 and left < 0.1 * swing, f"{ax.get_ylabel()!r}: {mean.get_label()!r} swings {left:.3g}"


def test_the_gust_figures_show_the_wingbeat_mean_of_altitude_and_pitch():
    d = _json("stabilize.json")
    fig = P.plot_stabilize_gust(d)
    for ax in fig.axes[:2]:  # altitude, pitch: open and closed loop
        _assert_wingbeat_means(ax, 2, d["gain"]["period_s"])
    plt().close(fig)
    d = _json("stabilize_6dof.json")
    fig = P.plot_six_dof_gusts(d)
    for ax in np.asarray(fig.axes).reshape(3, 2)[0]:  # the altitude of either gust
        _assert_wingbeat_means(ax, 2, d["law"]["t_s"][-1] - d["law"]["t_s"][0])  # (the law's nodes: one wingbeat)
    plt().close(fig)


def test_the_heading_figure_shows_the_wingbeat_mean_of_the_bank_and_the_units_of_its_errors():
    d = _json("heading_change.json")
    fig = P.plot_heading_change(d)
    period = d["duration_s"] / d["beats"]
    _assert_wingbeat_means(fig.axes[1], 2, period)  # bank and sideslip
    _assert_wingbeat_means(fig.axes[2], 1, period)  # altitude
    boxes = [t.get_text() for ax in fig.axes for t in ax.texts if "final error" in t.get_text()]
    assert len(boxes) == 1 and UNIT.search(boxes[0].splitlines()[0]), boxes  # the numbers' unit, "[-]" for a norm
    assert "Bryson-weighted" in boxes[0]
    _assert_readable(fig)


def test_the_levelup_figure_reads_and_shows_the_wingbeat_mean():
    d = _json("levelup.json")
    fig = P.plot_levelup(_flown(d["replay"], "replay"), _flown(d["optimal"], "optimal"),
                         target_altitude=d["target_altitude_m"], period=0.125)
    labels = [ln.get_label() for ln in fig.axes[2].lines]
    assert any("wingbeat mean" in lab for lab in labels)
    # the running mean has no within-beat oscillation left: its total variation is a small part of the raw one's
    raw, mean = fig.axes[2].lines[0].get_ydata(), fig.axes[2].lines[1].get_ydata()
    assert np.abs(np.diff(mean)).sum() < 0.2 * np.abs(np.diff(raw)).sum()
    _assert_readable(fig)


def test_a_flight_figure_reads(model, paper_trim):
    sim = simulate(model, paper_trim.x0, 3.0, paper_trim.tail_pitch, paper_trim.p, steps_per_period=32)
    fig = P.plot_trajectory(sim, label="paper trim")
    assert any("wingbeat mean" in ln.get_label() for ln in fig.axes[2].lines)
    _assert_readable(fig)


def _under_legend(ax) -> list[str]:
    """The lines of ``ax`` that pass under its legend (each line's path sampled densely on the canvas)."""
    legend = ax.get_legend()
    if legend is None:
        return []
    box = legend.get_window_extent(ax.figure.canvas.get_renderer())
    hidden = []
    for line in ax.lines:
        xy = line.get_transform().transform(np.asarray(line.get_xydata(), float))
        xy = xy[np.all(np.isfinite(xy), axis=1)]
        if len(xy) > 1:  # 50 points on every segment (an axhline has two vertices only)
            s = np.linspace(0.0, 1.0, 50)[:, None, None]
            xy = (xy[:-1] * (1 - s) + xy[1:] * s).reshape(-1, 2)
        inside = (xy[:, 0] > box.x0) & (xy[:, 0] < box.x1) & (xy[:, 1] > box.y0) & (xy[:, 1] < box.y1)
        if inside.any():
            hidden.append(line.get_label())
    return hidden


def _tracking_result() -> dict:
    """A tracking's JSON (with its flights), its cases drifting from the plan and asking the tail up to the rate
    limit's tenth."""
    t = np.linspace(0.0, 2.5, 161)
    rng = np.random.default_rng(0)
    flights = []
    for k, case in enumerate(("nominal", "mass +10 %", "mass -10 %", "gust 1 m/s at 1 s")):
        ref = 10.5 + 0.2 * t / 2.5
        command = 0.17 + 0.04 * np.abs(np.sin(2 * np.pi * t / 0.125 + k)) * rng.uniform(0.2, 1.0, t.size)
        flights.append({"case": case, "t_s": t, "altitude_m": ref + 0.3 * (k - 1.5) * (t / 2.5) ** 2,
                        "altitude_reference_m": ref, "tail_command_rad": command, "tail_deflection_rad": 0.17 + 0 * t})
    return {"controller": "mpc", "rate_limit_rad_s": 10.471976, "servo_time_constant_s": 0.04, "flights": flights}


def test_the_tracking_figure_keeps_its_legends_off_the_lines():
    fig = P.plot_tracking(_tracking_result())
    fig.canvas.draw()
    assert [ln.get_label() for ln in fig.axes[1].lines if ln.get_label() == "servo rate limit"]
    for ax in fig.axes[:2]:
        assert not _under_legend(ax), f"{ax.get_ylabel()!r}: the legend hides {_under_legend(ax)}"
    _assert_readable(fig)


def test_the_sweep_maps_read_with_round_colour_bar_ticks(vehicle):
    grid = SweepGrid(amplitudes=(math.radians(30.0), math.radians(45.0)),
                     twists=tuple(np.radians(np.linspace(0, 40, 5))), phases=tuple(np.radians(np.linspace(180, 360, 5))))
    res = run_sweep(vehicle, grid, samples=16, strips=6, progress=False, compile=False)
    fig = P.plot_sweep_maps(res)
    bars = [ax for ax in fig.axes if ax.get_label() == "<colorbar>"]
    assert bars
    for ax in bars:
        fig.canvas.draw()
        for t in ax.get_yticklabels():
            text = t.get_text().replace("−", "-")
            if text:
                assert len(text.split(".")[-1]) <= 2 if "." in text else True, f"colour-bar tick {text!r}"
    _assert_readable(fig)


def test_the_checker_finds_what_a_reader_would_miss():
    fig, ax = plt().subplots()
    ax.plot([0, 1], [0, 1], label="drawn")
    ax.plot([], [], label="a proxy")
    ax.set_xlabel("speed")
    ax.legend()
    ax.text(2.5, 0.5, "far outside", transform=ax.transAxes)
    log = fig.add_axes((0.7, 0.7, 0.2, 0.2))
    log.semilogy([1, 2], [1e-3, 1e1])
    log.set_xlabel("time [s]")
    problems = check_figure(fig)
    plt().close(fig)
    assert any("no y label" in p and "axes 1" in p for p in problems)  # a log axis is checked too
    assert any("no y label" in p for p in problems)
    assert any("'speed' has no [unit]" in p for p in problems)
    assert any("'a proxy' is not drawn" in p for p in problems)
    assert any("outside the figure" in p for p in problems)


def test_the_checker_finds_a_figure_title_over_a_panel_and_a_legend_for_another_panel():
    fig, (a, b) = plt().subplots(1, 2, figsize=(6.0, 3.0))  # no layout: the figure title falls on the panels' titles
    a.plot([0, 1], [0, 1], label="drawn in the left panel")
    b.plot([0, 1], [1, 0])
    b.legend([b.lines[0]], ["drawn in the left panel"])  # an entry whose artist is in another axes
    for ax in (a, b):
        ax.set_title("a panel\nwith a two-line title")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
    fig.suptitle("a figure title", y=0.97)
    problems = check_figure(fig)
    plt().close(fig)
    assert any("the figure title 'a figure title' overlaps axes 0" in p for p in problems)
    assert any("axes 1" in p and "is not drawn in its axes" in p for p in problems)
