"""Heading changes in six degrees of freedom with servos: the beat maps' derivatives, the SQP on a problem with a
known answer, the plan (verified by an independent CVODES re-flight, mirror-symmetric), its refusals and failures,
and the wingbeat-rate TV-LQR tracking under model error."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import scipy.sparse as sps

from ornithopter_ocp import build_model
from ornithopter_ocp.analysis.trim import TrimProblem
from ornithopter_ocp.cli.main import main
from ornithopter_ocp.control.heading import HeadingPlanError, HeadingSettings, default_beats, plan_heading_change
from ornithopter_ocp.control.heading.beats import BeatShooting
from ornithopter_ocp.control.heading.sqp import sqp
from ornithopter_ocp.control.heading.track import heading_tracking_law, track_heading_plan
from ornithopter_ocp.control.stabilize.track import scaled_mass
from ornithopter_ocp.study.stages_trim import paper_trim as scenario_paper_trim
from ornithopter_ocp.vehicle.actuated import augment_trim_guess, with_servos

H = math.radians(15.0)


@pytest.fixture(scope="module")
def plant_trim(vehicle, scenario):
    m6 = build_model(vehicle, dof=6)
    t6 = scenario_paper_trim(m6, scenario, search_others=False)
    plant = with_servos(m6)
    prob = TrimProblem(plant, free=t6.free, targets=tuple(t6.targets), mesh=t6.mesh)
    tr = prob.solve(tuple(t6.targets.values()), p=t6.p, tail_pitch=t6.tail_pitch, altitude=10.5,
                    guess=augment_trim_guess(t6, plant), cold_starts=False)
    assert tr.success
    return plant, tr


@pytest.fixture(scope="module")
def right(plant_trim):
    return plan_heading_change(*plant_trim, H, progress=None)


@pytest.fixture(scope="module")
def left(plant_trim):
    return plan_heading_change(*plant_trim, -H, progress=None)


def test_beat_map_derivatives_match_finite_differences(plant_trim):
    plant, tr = plant_trim
    d = plant.description
    st = [i for i, n in enumerate(plant.state_names) if n not in ("x_E", "y_E")]
    ci = d.indices("controls", ("tail_pitch", "rudder", "flap_differential"))
    shoot = BeatShooting(plant, tr.p, tr.u, st, ci, 2, 16)
    rng = np.random.default_rng(3)
    S = tr.x0[st][:, None] + 0.02 * rng.standard_normal((len(st), 2)) * d.scales("states")[st][:, None]
    C0 = np.asarray(tr.u)[ci][:, None] + 0.03 * rng.standard_normal((3, 2))
    C1 = C0 + 0.02
    end, dS, dC0, dC1 = shoot(S, C0, C1)
    assert np.allclose(end, shoot(S, C0, C1, derivatives=False), rtol=0, atol=1e-14)
    eps = 1e-6
    for k, (arg, jac) in enumerate(((S, dS), (C0, dC0), (C1, dC1))):
        for j in range(0, arg.shape[0], 3):
            plus, minus = [a.copy() for a in (S, C0, C1)], [a.copy() for a in (S, C0, C1)]
            plus[k][j] += eps
            minus[k][j] -= eps
            fd = (shoot(*plus, derivatives=False) - shoot(*minus, derivatives=False)) / (2 * eps)
            for b in range(2):
                assert np.abs(fd[:, b] - jac[b][:, j]).max() < 1e-6 * max(1.0, np.abs(jac[b][:, j]).max())


def test_the_beat_map_of_the_trim_returns_to_its_start(plant_trim):
    plant, tr = plant_trim
    st = [i for i, n in enumerate(plant.state_names) if n not in ("x_E", "y_E")]
    ci = plant.description.indices("controls", ("tail_pitch", "rudder", "flap_differential"))
    errs = []
    for M in (24, 48, 96):
        c = np.asarray(tr.u)[ci][:, None]
        end = BeatShooting(plant, tr.p, tr.u, st, ci, 1, M)(tr.x0[st][:, None], c, c, derivatives=False)
        errs.append(np.abs(end[:, 0] - tr.x0[st]).max())
    assert errs[0] > errs[1] > errs[2] and errs[2] < 1e-5  # RK4 converges onto the collocated orbit


def test_sqp_finds_the_known_minimum_on_a_circle():
    # min (z0 - 2)^2 + z1^2 subject to z0^2 + z1^2 = 1: the minimum is (1, 0), the multiplier 1
    def objective(z):
        return (z[0] - 2.0) ** 2 + z[1] ** 2, np.array([2 * (z[0] - 2.0), 2 * z[1]])

    def constraints(z, derivatives):
        c = np.array([z @ z - 1.0])
        return c, (sps.csc_matrix(2 * z[None, :]) if derivatives else None)

    out = sqp(np.array([0.3, 0.8]), objective, constraints, sps.identity(2) * 2.0, tol=1e-12, step_tol=1e-10)
    assert out.converged
    assert np.allclose(out.z, [1.0, 0.0], atol=1e-8)
    assert abs(abs(out.lam[0]) - 1.0) < 1e-6


def test_a_heading_change_is_planned_and_verified_by_an_independent_reflight(right, plant_trim):
    assert right.success, right.message
    v = right.verification
    assert abs(v["heading_change_deg"] - 15.0) < 0.5 and abs(v["altitude_error_m"]) < 0.05
    assert v["terminal_orbit_residual"] < 0.05
    assert 0.02 < v["max_bank_rad"] < 0.5  # it banks to turn
    assert right.beats == default_beats(H, plant_trim[1].period_s, HeadingSettings())
    # within the servos: travel and rate (the ratio of the largest asked rate to the limit)
    checks = {c.name: c for c in right.record.checks}
    assert checks["servo_rate"].passed and checks["servo_travel"].passed
    # the commands start and end at the trim's; the plan's own defects are tiny
    assert np.allclose(right.commands[0], right.commands[-1]) and right.record.residuals["shooting"] < 1e-8


@pytest.mark.slow  # about 5 s: a second plan
def test_left_and_right_heading_changes_are_mirror_images(right, left):
    assert left.success
    i = {c: k for k, c in enumerate(right.controls)}
    assert np.allclose(left.commands[:, i["tail_pitch"]], right.commands[:, i["tail_pitch"]], atol=1e-7)
    for c in ("rudder", "flap_differential"):
        assert np.allclose(left.commands[:, i[c]], -right.commands[:, i[c]], atol=1e-7)
    assert left.verification["heading_change_deg"] == pytest.approx(-right.verification["heading_change_deg"],
                                                                    abs=1e-6)
    assert left.verification["altitude_error_m"] == pytest.approx(right.verification["altitude_error_m"], abs=1e-6)


def test_the_plan_writes_and_plots(right, tmp_path):
    d = json.loads(json.dumps(right.to_json()))
    assert d["type"] == "HeadingPlan" and d["success"] is True
    assert {"heading_change_deg", "altitude_error_m", "max_bank_rad"} <= set(d["verification"])
    assert len(d["plan"]["t_s"]) == right.beats + 1 and set(d["plan"]["commands_rad"]) == set(right.controls)
    fig = right.plot()
    assert len(fig.axes) >= 4


def test_bad_requests_are_refused_before_any_solve(plant_trim, vehicle):
    plant, tr = plant_trim
    with pytest.raises(ValueError, match="heading_change"):
        plan_heading_change(plant, tr, 0.0)
    with pytest.raises(ValueError, match="heading_change"):
        plan_heading_change(plant, tr, math.radians(270.0))
    with pytest.raises(ValueError, match="duration"):
        plan_heading_change(plant, tr, H, duration=0.2)
    with pytest.raises(ValueError, match="at least 6 wingbeats"):  # fewer knots than end conditions
        plan_heading_change(plant, tr, H, duration=5 * tr.period_s)
    with pytest.raises(ValueError, match="servos"):
        plan_heading_change(build_model(vehicle, dof=6), tr, H)
    with pytest.raises(ValueError, match="HeadingSettings.steps_per_beat"):
        HeadingSettings(steps_per_beat=4)


def test_an_impossible_heading_change_fails_with_status_and_advice(plant_trim):
    plant, tr = plant_trim
    with pytest.raises(HeadingPlanError) as err:
        plan_heading_change(plant, tr, math.radians(120.0), duration=1.0, progress=None,
                            settings=HeadingSettings(max_iter=2))
    e = err.value
    assert e.status in ("iteration limit", "line search failed") and e.iterations >= 1
    assert "shooting" in e.residuals and "longer" in e.advice
    assert e.result is not None and not e.result.success


def test_turn_command_refuses_zero_and_names_the_flag(capsys):
    assert main(["turn", "--heading-change-deg", "0", "--no-tracking"]) == 2
    assert "--heading-change-deg" in capsys.readouterr().err
    assert main(["turn", "--heading-change-deg", "200", "--no-tracking"]) == 2
    assert "--heading-change-deg" in capsys.readouterr().err


@pytest.mark.slow  # about 1 min: a 30 deg plan, a heavier vehicle compiled, six CVODES flights
def test_tracking_beats_the_open_loop_under_model_error(plant_trim, vehicle):
    plant, tr = plant_trim
    plan = plan_heading_change(plant, tr, math.radians(30.0), progress=None)
    law = heading_tracking_law(plant, tr, plan)
    heavy = with_servos(build_model(scaled_mass(vehicle, 1.1), dof=6))
    res = track_heading_plan(plan, tr, [("nominal", 1.0, 0.0, plant), ("mass +10 %", 1.1, 0.0, heavy),
                                         ("mass centre +5 mm", 1.0, 0.005, plant)], law=law)
    assert res.success, res.message
    assert res.worst_improvement >= 5.0
    by = {c["name"]: c for c in res.cases}
    assert by["nominal"]["closed_loop"]["final_error"] < 1e-2
    for name in ("mass +10 %", "mass centre +5 mm"):
        assert abs(by[name]["closed_loop"]["heading_error_deg"]) < 0.2 * abs(by[name]["open_loop"]["heading_error_deg"])


@pytest.mark.slow  # about 40 s: the CLI's plan, re-flight and JSON
def test_turn_command_writes_the_verification(tmp_path, capsys):
    code = main(["turn", "--heading-change-deg", "20", "--no-tracking", "--json", "--out", str(tmp_path)])
    assert code == 0
    d = json.loads(capsys.readouterr().out)
    v = d["verification"]
    assert abs(v["heading_change_deg"] - 20.0) < 0.5 and abs(v["altitude_error_m"]) < 0.05 and v["max_bank_rad"] > 0
    assert (tmp_path / "heading_change.json").exists() and (tmp_path / "heading_change.png").exists()
