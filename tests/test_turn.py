"""Turning flight in six degrees of freedom: steady level turns as relative periodic orbits (every body-axis state
returns, the heading advances), coordinated, mirror-symmetric, verified by re-integration; the turn branch to the
tightest turn; and the commands."""

from __future__ import annotations

import json
import math

import casadi as ca
import numpy as np
import pytest

from ornithopter_ocp import build_model
from ornithopter_ocp.analysis.turn import turn_branch, turn_quantities, turn_trim
from ornithopter_ocp.cli.main import main

RATE = math.radians(45.0)
SPEED = 8.0


@pytest.fixture(scope="module")
def m6(vehicle):
    return build_model(vehicle, dof=6)


@pytest.fixture(scope="module")
def right(m6):
    return turn_trim(m6, RATE, speed=SPEED, altitude=10.5)


@pytest.fixture(scope="module")
def left(m6, right):
    return turn_trim(m6, -RATE, speed=SPEED, altitude=10.5)


def test_a_turn_is_a_verified_coordinated_level_orbit(m6, right):
    assert right.success and right.periodicity_residual < 1e-8
    q = turn_quantities(m6, right)
    assert q["turn_rate_rad_s"] == pytest.approx(RATE, abs=1e-9)
    assert abs(q["sideslip_rad"]) < 1e-9
    assert right.means["airspeed"] == pytest.approx(SPEED, abs=1e-8)
    assert abs(right.means["climb_rate"]) < 1e-8
    # the coordinated-turn relation of a point mass, tan(bank) = V_h omega / g, to a few per cent
    g = m6.vehicle.air.gravity
    assert math.tan(q["bank_rad"]) == pytest.approx(q["horizontal_speed_mps"] * RATE / g, rel=0.08)
    assert q["radius_m"] == pytest.approx(q["horizontal_speed_mps"] / RATE)


def test_the_heading_advances_by_rate_times_period_in_an_independent_flight(m6, right):
    """CVODES from the orbit's start over one period: every body-axis state returns and psi has advanced by the
    mean turn rate times the period."""
    t, x = ca.SX.sym("t"), ca.SX.sym("x", 12)
    ode = m6.rhs(t, x, ca.DM(right.u), ca.DM(right.p))
    integ = ca.integrator("one_beat", "cvodes", {"x": x, "t": t, "ode": ode}, 0.0, [right.period_s],
                          {"abstol": 1e-12, "reltol": 1e-12})
    xT = np.array(integ(x0=right.x0)["xf"]).ravel()
    per = m6.description.indices("states", m6.description.periodic_states)
    assert np.abs(xT[per] - right.x0[per]).max() < 1e-7
    assert xT[5] - right.x0[5] == pytest.approx(RATE * right.period_s, abs=1e-8)


def test_left_and_right_turns_are_mirror_images(right, left):
    mirror = right.x0.copy()
    mirror[[1, 3, 5, 7, 9, 11]] *= -1
    assert np.abs(left.x0 - mirror).max() < 1e-8
    names = right.control_names
    for n in ("rudder", "flap_differential"):
        assert left.u[names.index(n)] == pytest.approx(-right.u[names.index(n)], abs=1e-9)
    assert left.tail_pitch == pytest.approx(right.tail_pitch, abs=1e-9)
    assert left.p == pytest.approx(right.p, abs=1e-9)


def test_a_right_turn_uses_right_rudder_and_more_right_wing(right):
    """Rudder trailing edge right (negative) and the right wing flapping more (negative differential), which
    rolls towards it: the controls a right turn needs on this vehicle."""
    names = right.control_names
    assert right.u[names.index("rudder")] < 0 and right.u[names.index("flap_differential")] < 0


def test_bad_turn_inputs_are_refused(m6):
    with pytest.raises(ValueError, match="turn_rate"):
        turn_trim(m6, math.nan, speed=8.0)
    with pytest.raises(ValueError, match="speed"):
        turn_trim(m6, RATE, speed=-1.0)
    planar = build_model(m6.vehicle, backend="sx")
    with pytest.raises(ValueError, match="dof = 6"):
        turn_trim(planar, RATE, speed=8.0)


@pytest.mark.slow  # about 9 s
def test_turn_branch_reaches_the_tightest_turn_and_says_why(m6):
    """At 8 m/s the family of coordinated turns ends where the flapping frequency would pass its 20 Hz bound; the
    straight flight's spiral divergence is gone in the tighter turns."""
    b = turn_branch(m6, speed=SPEED, step=math.radians(30.0), tol=math.radians(2.0))
    t = b.tightest
    assert t["reason"] == "bound" and t["bound"] == "frequency"
    assert t["rate_hi_rad_s"] - t["rate_lo_rad_s"] <= math.radians(2.0) + 1e-12
    assert math.radians(90) < t["rate_lo_rad_s"] < math.radians(130)
    assert not b.points[0]["stable"] and b.points[-1]["stable"]
    assert all(p["periodicity_residual"] < 1e-8 for p in b.points)
    assert b.success


def test_trim_turn_command(tmp_path, capsys):
    code = main(["trim", "--case", "turn", "--turn-rate-deg-s", "30", "--speed", "8", "--dof", "6", "--json",
                 "--out", str(tmp_path)])
    d = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert code == 0
    t = d["trim"]
    for key in ("x0", "period_s", "p", "param_names", "controls", "turn_rate_rad_s", "bank_rad", "radius_m",
                "sideslip_rad"):
        assert key in t
    assert t["turn_rate_rad_s"] == pytest.approx(math.radians(30), abs=1e-9)


@pytest.mark.parametrize("argv, words", [
    (["trim", "--case", "turn", "--turn-rate-deg-s", "30"], "--dof 6"),
    (["trim", "--case", "turn", "--dof", "6"], "--turn-rate-deg-s"),
    (["trim", "--turn-rate-deg-s", "30"], "--case turn"),
])
def test_turn_flags_are_checked_before_anything_runs(tmp_path, capsys, argv, words):
    out = tmp_path / "out"
    assert main(argv + ["--out", str(out)]) == 2
    assert words in capsys.readouterr().err
    assert not out.exists()
