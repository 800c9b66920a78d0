"""The one servo model (first-order lag, rate limit, travel) and the 6-DOF stabilisation with servos in the loop:
the lag and the limit as specified, the model with servos trimming to the same orbit, a full-state periodic law
inside |mu| < 0.85 that never asks a servo for more than it can do, and the command that runs it."""

from __future__ import annotations

import copy
import json
import math

import casadi as ca
import numpy as np
import pytest

from ornithopter_ocp import build_model, floquet
from ornithopter_ocp.analysis.trim import TrimProblem
from ornithopter_ocp.cli.main import main
from ornithopter_ocp.control.stabilize.full_state import full_state_lqr
from ornithopter_ocp.control.stabilize.six_dof import stabilize_six_dof
from ornithopter_ocp.study.stages_trim import paper_trim
from ornithopter_ocp.vehicle.actuated import augment_trim_guess, with_servos
from ornithopter_ocp.vehicle.file import ConfigError, vehicle_from_dict
from ornithopter_ocp.vehicle.servo import DEFAULT_RATE_LIMIT_DEG_S, servo_of, servo_rate


def test_servo_is_a_lag_for_small_errors_and_rate_limited_for_large_ones(vehicle):
    s = servo_of(vehicle, "tail_pitch")
    small = float(servo_rate(1e-4, 0.0, s))
    assert small == pytest.approx(1e-4 / s.time_constant, rel=1e-6)
    for err in (1.0, 10.0):
        r = float(servo_rate(err, 0.0, s))
        assert 0.9 * s.rate_limit < r <= s.rate_limit
    assert float(servo_rate(-10.0, 0.0, s)) == pytest.approx(-float(servo_rate(10.0, 0.0, s)))
    assert (s.lower, s.upper) == vehicle.limits.of("tail_pitch")


def test_servo_section_is_read_in_si_and_defaults_apply_without_it(vehicle):
    from ornithopter_ocp.vehicle.file import load_vehicle  # the shipped file has a [servo] section

    shipped = load_vehicle()
    assert servo_of(shipped, "rudder").rate_limit == pytest.approx(math.radians(600.0))
    import tomllib
    from importlib import resources

    text = (resources.files("ornithopter_ocp") / "data" / "cybird_p1.toml").read_text()
    data = tomllib.loads(text)
    data.pop("servo")
    bare = vehicle_from_dict(copy.deepcopy(data))
    assert servo_of(bare, "tail_pitch").rate_limit == pytest.approx(math.radians(DEFAULT_RATE_LIMIT_DEG_S))
    data["servo"] = {"tail_pitch_rate_limit_deg_s": 300.0}
    assert servo_of(vehicle_from_dict(copy.deepcopy(data)), "tail_pitch").rate_limit == pytest.approx(math.radians(300))
    data["servo"] = {"tail_pitch_rate_limit_deg_s": -3.0}
    with pytest.raises(ConfigError, match="servo.tail_pitch_rate_limit_deg_s"):
        vehicle_from_dict(copy.deepcopy(data))
    data["servo"] = {"tail_pitch_gain": 1.0}
    with pytest.raises(ConfigError, match="unknown key 'servo.tail_pitch_gain'"):
        vehicle_from_dict(copy.deepcopy(data))


@pytest.fixture(scope="module")
def plain(vehicle):
    return build_model(vehicle, dof=6)


@pytest.fixture(scope="module")
def plant(plain):
    return with_servos(plain)


@pytest.fixture(scope="module")
def trims(plain, plant, scenario):
    t6 = paper_trim(plain, scenario, search_others=False)
    prob = TrimProblem(plant, free=t6.free, targets=tuple(t6.targets), mesh=t6.mesh)
    ta = prob.solve(tuple(t6.targets.values()), p=t6.p, tail_pitch=t6.tail_pitch, altitude=10.5,
                    guess=augment_trim_guess(t6, plant), cold_starts=False)
    return t6, ta


def test_the_model_with_servos_is_the_model_when_the_servos_sit_at_their_commands(plain, plant):
    rng = np.random.default_rng(2)
    x = np.concatenate([[0, 0, -5, 0.1, 0.15, 0.2, 8.0, 0.3, 1.0, 0.5, -0.2, 0.3]])
    u = np.array([0.15, 0.03, -0.02])
    for _ in range(3):
        t = rng.uniform(0, 0.125)
        a = np.array(plain.rhs(t, x, u, plain.default_p)).ravel()
        b = np.array(plant.rhs(t, np.concatenate([x, u]), u, plant.default_p)).ravel()
        assert np.abs(b[:12] - a).max() == 0.0 and np.abs(b[12:]).max() == 0.0


def test_a_small_servo_step_is_a_first_order_lag(plant):
    """From rest at the trim, a 0.5 deg step of the rudder command: after one time constant the rudder is at
    1 - 1/e of the step (the lag is linear well below tau * rate_limit = 24 deg)."""
    s = plant.options["servos"][1]
    t, x = ca.SX.sym("t"), ca.SX.sym("x", plant.nx)
    step = math.radians(0.5)
    ode = plant.rhs(t, x, ca.DM([0.1, step, 0.0]), ca.DM(plant.default_p))
    integ = ca.integrator("step", "cvodes", {"x": x, "t": t, "ode": ode}, 0.0, [s.time_constant],
                          {"abstol": 1e-12, "reltol": 1e-12})
    x0 = np.zeros(plant.nx)
    x0[6], x0[8], x0[12] = 8.0, 1.0, 0.1
    xT = np.array(integ(x0=x0)["xf"]).ravel()
    # the tanh's cubic term: (step / (tau rate_limit))^2 / 3 = 1.4e-4 relative at the start, less later
    assert xT[13] == pytest.approx(step * (1 - math.exp(-1)), rel=2e-4)


def test_the_trim_with_servos_is_the_trim_and_adds_the_servo_lag_modes(plain, plant, trims):
    t6, ta = trims
    assert ta.success and ta.tail_pitch == pytest.approx(t6.tail_pitch, abs=1e-10)
    f = floquet(plant, ta)
    lags = [m for m in f.modes if m.plane == "actuator"]
    assert len(lags) >= 1 and all(m.label.startswith("servo lag") for m in lags)
    tau = plant.options["servos"][0].time_constant
    assert abs(lags[0].multiplier) == pytest.approx(math.exp(-ta.period_s / tau), rel=1e-6)
    base = floquet(plain, t6)
    mu = np.asarray(f.multipliers[f.trivial:])
    for m in base.multipliers[base.trivial:]:  # every multiplier of the plain model is one of the plant's
        assert np.abs(mu - m).min() < 1e-8
    lag = math.exp(-ta.period_s / tau)
    assert np.sum(np.abs(mu - lag) < 1e-6) == 3  # and one servo lag per servo


def test_full_state_law_puts_every_multiplier_inside_the_target(plant, trims):
    law = full_state_lqr(plant, trims[1])
    assert law.success, law.record.describe()
    assert np.abs(law.open_loop_multipliers).max() > 1.0  # the spiral divergence
    assert law.max_abs_closed_loop < 0.85
    assert law.K.shape == (trims[1].mesh.intervals + 1, 3, 11)


def test_six_dof_stabilisation_holds_its_checks_and_the_servo_limits(plant, trims, vehicle):
    windy = with_servos(build_model(vehicle, dof=6, wind=True))
    res = stabilize_six_dof(plant, windy, trims[1], duration=3.0)
    assert res.success, res.record.describe()
    assert res.max_commanded_rate <= res.servo_rate_limit
    for f in res.flights.values():
        assert all(v <= res.servo_rate_limit for v in f.max_servo_rate.values())
    side_open, side_closed = res.flights["side_open"], res.flights["side_closed"]
    assert abs(side_closed.final["bank_rad"]) < abs(side_open.final["bank_rad"])
    assert res.decay_per_period <= res.law.max_abs_closed_loop + 0.05


@pytest.mark.slow  # about 20 s on a fresh compile cache
def test_stabilize_dof6_command(tmp_path, capsys):
    code = main(["stabilize", "--dof", "6", "--json", "--out", str(tmp_path)])
    d = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert code == 0
    for key in ("closed_loop_multipliers", "open_loop_multipliers", "max_commanded_tail_rate_rad_s",
                "servo_rate_limit_rad_s"):
        assert key in d
    assert max(math.hypot(*m) for m in d["closed_loop_multipliers"]) < 0.85
    assert d["max_commanded_tail_rate_rad_s"] <= d["servo_rate_limit_rad_s"]
    assert {c["gust"] for c in d["cases"]} == {"vertical", "side"}
    assert (tmp_path / "stabilize_6dof.png").exists()
