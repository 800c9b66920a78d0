"""The altitude-change planner: bounds and rate limit respected, a re-flight by an independent integrator
reaches the target on the trim orbit, climbs and descents, warm starts, no chatter, the replay of steps
costs more, an unreachable target fails with advice, and bad requests are rejected before any solve."""

import math

import numpy as np
import pytest

from ornithopter_ocp.control.maneuver import ManeuverError, cost_of, optimal_levelup, replay
from ornithopter_ocp.control.planner.planner import (
    ALTITUDE_TOL, PlanError, Planner, PlannerSettings, cached_planner, plan_altitude_change)

D = math.radians
DURATION = 2.5  # 20 wingbeats keeps the tests short
CLIMB = 0.25  # [m] in 2.5 s: 0.1 m/s, inside the steady climb range of the tail


@pytest.fixture(scope="module")
def planner(model, paper_trim):
    return Planner(model, paper_trim, int(round(DURATION / paper_trim.period_s)), progress=None)


@pytest.fixture(scope="module")
def h0(model, paper_trim):
    return float(model.altitude_of(paper_trim.x0))


@pytest.fixture(scope="module")
def climb(planner, h0):
    return planner.solve(h0 + CLIMB)


def test_schedule_respects_range_rate_limit_and_starts_and_ends_at_trim(climb, paper_trim):
    s = climb.settings  # resolved: the rate limit of the vehicle's tail servo
    assert s.rate_limit == pytest.approx(math.radians(600.0)) and s.rate_scale == pytest.approx(math.radians(30.0))
    d = climb.tail_pitch - paper_trim.tail_pitch
    assert climb.success, climb.record.describe()
    assert np.abs(d).max() <= s.tail_range + 1e-9
    assert np.abs(np.diff(climb.tail_pitch) / np.diff(climb.t_s)).max() <= s.rate_limit * (1 + 1e-6)
    assert d[0] == pytest.approx(0.0, abs=1e-9)
    assert climb.beats == 20 and climb.t_s[-1] == pytest.approx(20 * paper_trim.period_s)


def test_an_independent_reflight_reaches_the_target_on_the_trim_orbit(climb, h0):
    v = climb.verification
    assert abs(v["final_altitude_error_m"]) < ALTITUDE_TOL
    assert v["terminal_periodicity_residual"] < 1e-3
    assert climb.altitude[-1] == pytest.approx(h0 + CLIMB, abs=1e-6)  # the plan itself ends on target
    assert {c.name for c in climb.record.checks} == {"final_altitude", "terminal_orbit"}
    assert climb.record.iterations < 40


def test_a_descent_mirrors_the_climb(planner, climb, h0, paper_trim):
    down = planner.solve(h0 - CLIMB, warm=False)
    assert down.success and abs(down.verification["final_altitude_error_m"]) < ALTITUDE_TOL
    # the tail goes the other way first: nose down (tail pitch up relative to trim, as the climb's sign flips)
    assert np.sign(np.mean(down.tail_pitch - paper_trim.tail_pitch)) == -np.sign(
        np.mean(climb.tail_pitch - paper_trim.tail_pitch))


@pytest.mark.slow  # about 6 s: two plans
def test_a_warm_start_from_a_nearby_target_needs_fewer_iterations(planner, climb, h0):
    cold = planner.solve(h0 + CLIMB + 0.02, warm=False, verify=False)
    planner.solve(h0 + CLIMB, verify=False)  # sets the warm start
    warm = planner.solve(h0 + CLIMB + 0.02, warm=True, verify=False)
    assert warm.record.converged and cold.record.converged
    assert warm.record.iterations <= cold.record.iterations
    assert np.abs(warm.tail_pitch - cold.tail_pitch).max() < 1e-5


@pytest.mark.slow  # about 14 s: six plans in a loop
def test_warm_starts_in_a_loop_over_climbs_and_descents(planner, h0):
    """Each plan starts from the previous one scaled to the new change (also across climb -> descent) and
    lands on the plan a cold start finds."""
    for target in (h0 + CLIMB, h0 + 0.6 * CLIMB, h0 - CLIMB, h0 + 0.5 * CLIMB):
        warm = planner.solve(target, verify=False)
        cold = planner.solve(target, warm=False, verify=False)
        assert warm.record.converged and cold.record.converged, (target, warm.record.describe())
        assert warm.record.iterations <= 20
        assert np.abs(warm.tail_pitch - cold.tail_pitch).max() < 1e-5
        planner.solve(target, verify=False)  # the next warm start scales this target's plan


def test_the_schedule_does_not_chatter(climb):
    """Piecewise linear per beat with a rate penalty: the tail rate reverses a few times, not every beat (the
    20 s benchmark's final-second total variation is reported in benchmarks/bench_levelup.py)."""
    rate = np.diff(climb.tail_pitch)
    rate = rate[np.abs(rate) > 1e-6]
    assert np.count_nonzero(np.diff(np.sign(rate))) <= 4
    tv = climb.verification["tail_pitch_total_variation_final_second_deg"]
    last = climb.t_s >= climb.t_s[-1] - 1.0 - 1e-9
    assert tv == pytest.approx(math.degrees(np.abs(np.diff(climb.tail_pitch[last])).sum()))


def test_the_plan_costs_no_more_than_a_replay_of_steps(model, paper_trim, climb, h0):
    T = paper_trim.period_s
    rp = replay(model, paper_trim, steps_deg=(-2.0, 0.0), times=(4 * T, 12 * T), duration=climb.t_s[-1],
                target_altitude=h0 + CLIMB)
    t = np.linspace(0.0, climb.t_s[-1], 2001)
    alt = np.interp(t, climb.t_nodes, climb.altitude)
    ours = cost_of(t, climb.tail_pitch_at(t), alt, paper_trim.tail_pitch, h0 + CLIMB, climb.settings, T)
    assert rp.cost == pytest.approx(cost_of(rp.t, rp.tail_pitch, rp.altitude, paper_trim.tail_pitch, h0 + CLIMB,
                                            climb.settings, T))
    assert ours < rp.cost


def test_a_finer_mesh_moves_the_schedule_little(model, paper_trim, climb, h0):
    fine = Planner(model, paper_trim, climb.beats, PlannerSettings(intervals_per_beat=16), progress=None).solve(
        h0 + CLIMB, verify=False)
    assert np.abs(fine.tail_pitch - climb.tail_pitch).max() < D(0.05)


def test_the_earlier_entry_point_still_works(model, paper_trim, climb, h0):
    r = optimal_levelup(model, paper_trim, target_altitude=h0 + CLIMB, duration=DURATION, intervals_per_beat=10,
                        degree=4)
    assert r.success and np.abs(r.tail_pitch - climb.tail_pitch).max() < 1e-6
    with pytest.raises(TypeError, match="unexpected keyword"):
        optimal_levelup(model, paper_trim, target_altitude=h0 + CLIMB, duration=DURATION, mesh_size=3)
    assert ManeuverError is PlanError


def test_a_repeated_plan_keeps_its_planner_and_gives_the_same_plan(model, paper_trim, climb, h0):
    first = plan_altitude_change(model, paper_trim, target_altitude=h0 + CLIMB, duration=DURATION, progress=None)
    kept = cached_planner(model, paper_trim, first.beats, progress=None)
    again = plan_altitude_change(model, paper_trim, target_altitude=h0 + CLIMB, duration=DURATION, progress=None)
    assert cached_planner(model, paper_trim, first.beats, progress=None) is kept
    assert np.abs(again.tail_pitch - first.tail_pitch).max() < 1e-12  # from the LQ guess each time, not warm
    assert np.abs(first.tail_pitch - climb.tail_pitch).max() < D(1e-3)  # the plan of a new planner


def test_an_unreachable_target_fails_with_advice(model, paper_trim, h0):
    with pytest.raises(PlanError) as err:
        plan_altitude_change(model, paper_trim, target_altitude=h0 + 5.0, duration=1.0, progress=None)
    e = err.value
    assert e.result is not None and not e.result.success
    assert "mean climb rate of +5.000 m/s" in e.advice and "steady flight" in e.advice
    assert "the change takes at least" in e.advice
    assert e.iterations > 0 and e.residuals


@pytest.mark.slow  # about 10 s: several failing plans
def test_free_durations_that_all_fail_are_each_reported_and_rounding_warns(model, paper_trim, h0):
    T = paper_trim.period_s
    with pytest.warns(UserWarning, match=r"duration 1.03 s -> 8 wingbeats \(1 s\)"):
        with pytest.raises(PlanError) as err:
            plan_altitude_change(model, paper_trim, target_altitude=h0 + 5.0, duration=1.0,
                                 free_durations=[1.03, 6 * T], progress=None)
    e = err.value
    assert "free final time over 2 durations" in str(e)
    assert "0.75 s: " in e.status and "1 s: " in e.status
    assert "the change takes at least" in e.advice


def test_steady_climb_rates_span_the_tail_range_through_the_trim(planner, paper_trim):
    """The fixed-tail orbits: the trim's own tail pitch is level; a little less tail pitch climbs (the trim
    is on the slow side of the climb maximum), more descends."""
    rates = planner.steady_climb_rates(samples=9)
    tails = np.array([d for d, _ in rates])
    climb = np.array([v for _, v in rates])
    assert np.all(np.diff(tails) > 0) and len(rates) >= 8
    k = int(np.argmin(np.abs(tails - paper_trim.tail_pitch)))
    assert abs(tails[k] - paper_trim.tail_pitch) < 1e-12 and abs(climb[k]) < 1e-3  # the coarse mesh's level flight
    half = PlannerSettings().tail_range / 2
    assert climb[np.argmin(np.abs(tails - (paper_trim.tail_pitch - half)))] > 0.05
    assert climb[np.argmin(np.abs(tails - (paper_trim.tail_pitch + half)))] < -0.1


@pytest.mark.parametrize("kwargs,match", [
    (dict(duration=0.01), "less than one wingbeat"),
    (dict(duration=float("nan")), "duration"),
    (dict(target_altitude=float("inf")), "target_altitude"),
])
def test_bad_requests_are_rejected_before_any_solve(model, paper_trim, h0, kwargs, match):
    args = dict(target_altitude=h0 + 0.1, duration=DURATION, progress=None) | kwargs
    with pytest.raises(ValueError, match=match):
        plan_altitude_change(model, paper_trim, **args)
    with pytest.raises(ValueError, match="steps_deg"):
        replay(model, paper_trim, steps_deg=(-4.0,))
    with pytest.raises(ValueError, match="intervals_per_beat"):
        PlannerSettings(intervals_per_beat=0)


def test_a_plan_round_trips_through_json(climb):
    from ornithopter_ocp.control.planner.planner import PlanResult
    from ornithopter_ocp.core.io import to_jsonable

    d = to_jsonable(climb.to_json())
    back = PlanResult.from_json(d)
    assert back.success == climb.success and back.record == climb.record
    assert np.array_equal(back.tail_pitch, climb.tail_pitch) and np.array_equal(back.altitude, climb.altitude)
    assert back.settings == climb.settings and back.verification == dict(climb.verification)
    assert to_jsonable(back.to_json()) == d


def test_the_earlier_keywords_map_onto_the_settings_or_warn(model, paper_trim, h0):
    import warnings

    from ornithopter_ocp.control.maneuver import _settings

    s, passed = _settings(PlannerSettings(), {"delta_range_deg": 8.0, "rate_limit_deg_s": 20.0, "ipopt_options": {},
                                              "raise_on_failure": False})
    assert s.tail_range == pytest.approx(D(8.0)) and s.rate_limit == pytest.approx(D(20.0))
    assert passed == {"ipopt_options": {}, "raise_on_failure": False}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        _settings(PlannerSettings(), {"verify": False, "continuation_steps": 3})
    assert any("ignored by the planner" in str(w.message) for w in caught)
