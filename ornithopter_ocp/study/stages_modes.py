"""The stability stage: Floquet modes of the paper trim, with every cross-check, beside the paper's periods."""

from __future__ import annotations

import math

from ..analysis.modes import floquet
from ..core.io import read_json
from ..plotting import plot_exponent_continuation, plot_mode_growth, plot_mode_shapes, plot_multipliers
from .context import Stage, StageResult, StudyContext

__all__ = ["MODES", "compare_with_paper"]


def compare_with_paper(res, scenario, gravity: float) -> dict:
    """Our modes beside the paper's (short and long period of the scenario) and Lanchester's phugoid."""
    m = scenario.modes
    U = res.orbit.means["airspeed"]
    T = res.orbit.period_s
    by = {md.label: md for md in res.modes}
    ph, sp = by.get("phugoid"), by.get("short period")
    lanchester = math.pi * math.sqrt(2.0) * U / gravity
    out = {"paper_short_period_s": m.paper_short_period_s, "paper_long_period_s": m.paper_long_period_s,
           "flapping_period_s": T, "lanchester_phugoid_period_s": lanchester,
           "lanchester_phugoid_period_at_8mps_s": math.pi * math.sqrt(2.0) * 8.0 / gravity,
           "phugoid_period_s": ph.period_s if ph else None, "short_period_s": sp.period_s if sp else None}
    notes = []
    if ph:
        notes.append(f"Our phugoid period is {ph.period_s:.2f} s at the trim's {U:.2f} m/s (paper: "
                     f"{m.paper_long_period_s:g} s); Lanchester's estimate pi sqrt(2) U/g is {lanchester:.2f} s. The "
                     f"ratio {ph.period_s / lanchester:.2f} measures how far the flapping wing's lift departs from "
                     "Lanchester's constant-lift-coefficient assumption.")
    if sp:
        notes.append(f"Our short period is {sp.period_s:.3f} s (damping ratio {sp.damping_ratio:.2f}; "
                     f"{100 * sp.branch_energy_share:.0f} % of its energy at that frequency, the next candidate "
                     f"{sp.candidate_periods_s[1]:.3f} s), distinct from the flapping period {T:.3f} s. The "
                     f"{m.paper_short_period_s:g} s the paper reports equals the 8 Hz flapping period: it is the forced "
                     "response of the flapping, present in every state at exactly the flapping frequency, not a free "
                     "mode; a Floquet analysis removes it (the orbit itself oscillates at 1/T, the modes are what is "
                     "left).")
    out["notes"] = notes
    return out


def _modes(ctx: StudyContext) -> StageResult:
    trim = ctx.value("trim")["paper"]
    res = floquet(ctx.model, trim, verify=True, continuation_steps=ctx.scenario.modes.continuation_steps)
    data = res.to_json()
    data["case"] = "paper"
    data["comparison"] = compare_with_paper(res, ctx.scenario, ctx.vehicle.air.gravity)
    for fn, name in ((plot_multipliers, "modes_multipliers.png"), (plot_exponent_continuation, "modes_continuation.png"),
                     (plot_mode_shapes, "modes_shapes.png"), (plot_mode_growth, "modes_growth.png")):
        ctx.save_figure(fn(res), name)
    ctx.write_json("modes.json", data)  # last: a complete JSON means the figures are there too
    lines = [f"modes (paper trim, {1 / trim.period_s:g} Hz, {trim.means['airspeed']:.3f} m/s) -> {ctx.out}: "
             f"{res.record.describe()}"]
    for m in res.modes:
        lines.append(f"  {m.label}: mu = {m.multiplier:.6f} (|mu| {abs(m.multiplier):.6f}), branch {m.branch} "
                     f"(energy share {m.branch_energy_share:.2f}{', AMBIGUOUS' if m.branch_ambiguous else ''}), "
                     f"period {m.period_s:.3f} s, damping ratio {m.damping_ratio:.3f}")
    return StageResult("modes", "\n".join(lines), ctx.take_files(), data, res, 0 if res.success else 2)


def _load(ctx: StudyContext):
    return read_json(ctx.out / "modes.json")


MODES = Stage("modes", ("trim", "modes"), ("modes.json", "modes_multipliers.png", "modes_continuation.png",
                                           "modes_shapes.png", "modes_growth.png"), _modes, _load, needs=("trim",))
