"""One result base: every result type reads success, status, message and accuracy off its record, writes the
same versioned JSON envelope, reads it back by type, refuses a newer schema, and draws itself with .plot()."""

from __future__ import annotations

import json
import math

import casadi as ca
import matplotlib
import numpy as np
import pytest

import ornithopter_ocp as oo
from ornithopter_ocp import plotting
from ornithopter_ocp.analysis import branches, sensitivity, sweep, wing  # noqa: F401  (their result types)
from ornithopter_ocp.analysis.simulate import SimulationResult
from ornithopter_ocp.control import maneuver  # noqa: F401
from ornithopter_ocp.core.io import to_jsonable
from ornithopter_ocp.core.result import Result, result_type

matplotlib.use("Agg")


def _all_result_types():
    out, todo = [], list(Result.__subclasses__())
    while todo:
        cls = todo.pop()
        out.append(cls)
        todo.extend(cls.__subclasses__())
    return sorted(out, key=lambda c: c.__name__)


RESULT_TYPES = _all_result_types()


def _roundtrip(d: dict) -> dict:
    return json.loads(json.dumps(to_jsonable(d)))


@pytest.fixture(scope="module")
def oscillator_orbit():
    """The forced linear oscillator x'' + 0.5 x' + 4 x = cos(2 t): a periodic orbit known in closed form."""
    t, x, p = ca.SX.sym("t"), ca.SX.sym("x", 2), ca.SX.sym("p", 0)
    ode = ca.Function("oscillator", [t, x, p], [ca.vertcat(x[1], -0.5 * x[1] - 4.0 * x[0] + ca.cos(2.0 * t))],
                      ["t", "x", "p"], ["xdot"])
    return oo.periodic_orbit(ode, np.zeros(2), period=math.pi)


def test_the_result_types_are_the_packages_results():
    names = {c.__name__ for c in RESULT_TYPES}
    assert names >= {"PeriodicOrbit", "TrimResult", "FloquetResult", "PlanResult", "SimulationResult",
                     "StabilizationResult", "PeriodicLqr", "ClosedLoopFloquet", "TrackingResult", "BranchResult",
                     "DesignMap", "DesignOptResult", "ManeuverResult", "SweepResult", "WingCycleResult",
                     "SensitivityResult"}


@pytest.mark.parametrize("cls", RESULT_TYPES, ids=lambda c: c.__name__)
def test_no_result_type_redeclares_what_the_base_reads_off_the_record(cls):
    for name in ("success", "status", "to_json", "from_json"):
        assert name not in vars(cls), f"{cls.__name__} re-declares {name}"


@pytest.mark.parametrize("cls", [c for c in RESULT_TYPES if c.PLOT is not None], ids=lambda c: c.__name__)
def test_every_named_plot_function_exists_and_is_exported(cls):
    assert cls.PLOT in plotting.__all__ and callable(getattr(plotting, cls.PLOT))


def test_an_orbit_writes_the_envelope_and_reads_back_by_type(oscillator_orbit):
    orb = oscillator_orbit
    assert orb.success and orb.status == orb.record.status and "checks passed" in orb.message
    assert orb.accuracy["periodicity"] == orb.periodicity_residual < 1e-8
    d = _roundtrip(orb.to_json())
    assert d["type"] == "PeriodicOrbit" and d["schema_version"] == 1 and d["success"] is True
    for back in (oo.PeriodicOrbit.from_json(d, orb.system), Result.from_json(d)):
        assert isinstance(back, oo.PeriodicOrbit) and back.success
        np.testing.assert_allclose(back.x0, orb.x0, rtol=0, atol=1e-15)
    # the closed form: x = A cos 2t + B sin 2t with (4 - 4) A + 1 B = 1 -> B = 1, A = 0
    np.testing.assert_allclose(orb.x0, [0.0, 2.0], atol=1e-7)


def test_a_newer_schema_or_another_type_is_refused(oscillator_orbit):
    d = _roundtrip(oscillator_orbit.to_json())
    with pytest.raises(ValueError, match="schema_version 2; this version of ornithopter-ocp reads up to 1"):
        oo.PeriodicOrbit.from_json({**d, "schema_version": 2})
    with pytest.raises(ValueError, match="expected a FloquetResult"):
        oo.FloquetResult.from_json(d)
    with pytest.raises(ValueError, match="JSON type 'Nonsense'; expected one of the result types"):
        Result.from_json({**d, "type": "Nonsense"})
    assert result_type("TrimResult") is oo.TrimResult


def test_a_file_written_before_the_envelope_still_reads(oscillator_orbit):
    d = _roundtrip(oscillator_orbit.to_json())
    for key in ("type", "schema_version", "status", "message"):
        d.pop(key)
    assert oo.PeriodicOrbit.from_json(d).success


def test_the_floquet_result_of_an_orbit_plots_itself(oscillator_orbit):
    fl = oo.floquet(oscillator_orbit)
    assert fl.success
    # the damped oscillator's multipliers: exp((-0.25 +/- i sqrt(3.9375)) pi)
    np.testing.assert_allclose(np.abs(fl.multipliers), math.exp(-0.25 * math.pi), rtol=1e-8)
    fig = fl.plot()
    assert isinstance(fig, matplotlib.figure.Figure)
    d = _roundtrip(fl.to_json())
    assert d["type"] == "FloquetResult"
    assert isinstance(oo.FloquetResult.from_json(d).orbit, oo.PeriodicOrbit)


def test_a_result_without_a_figure_says_so(oscillator_orbit):
    with pytest.raises(TypeError, match="PeriodicOrbit has no figure"):
        oscillator_orbit.plot()


def test_a_diverged_simulation_is_not_a_success():
    def sim(x):
        return SimulationResult(t=np.arange(3.0), x=x, tail_pitch=np.zeros(3), p=np.zeros(1), param_names=("a",),
                                state_names=("x_E", "z_E", "theta", "u", "w", "q"), schedule=oo.TailSchedule.constant(0.0),
                                method="rk4", steps_per_period=16, wall_time_s=0.0)
    good = sim(np.zeros((3, 6)))
    bad_x = np.zeros((3, 6))
    bad_x[2, 3] = np.nan
    bad = sim(bad_x)
    assert good.success and good.accuracy == {"finite": 0.0}
    assert not bad.success and bad.accuracy == {"finite": 1.0} and "finite" in bad.message


def test_results_have_a_one_line_repr_and_trims_named_parameters(paper_trim):
    """``repr`` is the record's summary on one line (no arrays); the trimmed parameters and controls by name."""
    text = repr(paper_trim)
    assert text.startswith("<TrimResult: ") and "\n" not in text and len(text) < 400
    assert "periodicity" in text
    assert paper_trim.params["frequency"] == pytest.approx(8.0)
    assert paper_trim.controls["tail_pitch"] == pytest.approx(paper_trim.tail_pitch)
