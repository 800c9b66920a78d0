"""Tracked result files keep the digits a rerun reproduces: values that differ only in their last digits are written
as the same text, with the documented significant digits, and the hash a stage records is that of the bytes written."""

from __future__ import annotations

import hashlib
import json
import math
import random

import pytest

from ornithopter_ocp.study.digits import DIGITS, FLOOR, MEASURED_FLOOR, RESOLUTION, round_bound, round_float, round_for_file
from ornithopter_ocp.study.io import stable_csv, stable_json, write_stable_csv, write_stable_json
from ornithopter_ocp.study.trim_file import trim_file_checksum


def _noisy(x: float, rel: float = 1e-13) -> float:
    return x * (1.0 + rel)


def test_values_differing_in_their_last_digits_write_the_same_text():
    data = {"mean_power_W": 2.978158250144361, "x0": [2.2e-25, 8.013456789123, 0.1234567890123],
            "mean_climb_rate_mps": -1.2582132669189568e-13, "periodicity_residual": 2.9e-10,
            "record": {"checks": [{"name": "growth", "value": 8.47e-05, "tolerance": 1e-3}]},
            "message": "converged; checks passed: periodicity 2.9e-10 <= 1e-08; growth 8.5e-05 <= 0.001"}
    other = {"mean_power_W": 2.9781582501446957, "x0": [1.3e-24, _noisy(8.013456789123), _noisy(0.1234567890123)],
             "mean_climb_rate_mps": -1.2538939071077282e-13, "periodicity_residual": 4.6e-10,
             "record": {"checks": [{"name": "growth", "value": 5.85e-05, "tolerance": 1e-3}]},
             "message": "converged; checks passed: periodicity 4.6e-10 <= 1e-08; growth 5.9e-05 <= 0.001"}
    a, b = stable_json(data)[0], stable_json(other)[0]
    assert a == b
    d = json.loads(a)
    assert d["mean_power_W"] == 2.9781583 and d["x0"] == [0.0, 8.0134568, 0.12345679]
    assert d["mean_climb_rate_mps"] == 0.0  # zero to the accuracy of the solve
    assert d["periodicity_residual"] == 1e-9 and d["record"]["checks"][0] == {"name": "growth", "value": 1e-4,
                                                                                "tolerance": 1e-3}
    assert d["message"] == "converged; checks passed: periodicity 1e-09 <= 1e-08; growth 0.0001 <= 0.001"


@pytest.mark.parametrize("x", [math.pi, -math.e * 1e3, 6.02214076e23, 1.2345678949e-5, 0.30518538488])
def test_a_number_keeps_the_documented_significant_digits(x):
    y = round_float(x)
    assert y == float(f"{x:.{DIGITS - 1}e}") or abs(x) < 1e-3  # small ones: no digit below the resolution
    assert abs(y - x) <= 0.5 * max(abs(x) * 10.0 ** (1 - DIGITS), RESOLUTION) * (1 + 1e-12)


def test_small_numbers_keep_no_digit_below_the_resolution_and_tolerances_are_written_as_given():
    assert round_float(-2.6126879788535007e-06) == -2.6127e-06
    assert round_float(3e-11) == 0.0 and round_float(-7e-11) == -RESOLUTION
    d = round_for_file({"tolerance": 1e-12, "tol": 1e-14, "settings": {"rtol": 1e-13}, "liouville_error": 5e-12})
    assert d == {"tolerance": 1e-12, "tol": 1e-14, "settings": {"rtol": 1e-13}, "liouville_error": FLOOR}


def test_accuracy_measures_are_written_as_their_bound():
    assert [round_bound(x) for x in (0.0, 5e-12, 1e-9, 2.9e-10, 4.6e-10, 1e-7, 1.2e-7, -3.6e-9)] == \
        [FLOOR, FLOOR, FLOOR, 1e-9, 1e-9, 1e-7, 1e-6, -1e-8]
    assert round_bound(-140.60123456789) == -141.0  # a large error (a heading error in degrees): 3 digits
    assert round_bound(-0.0028176526) == round_bound(-0.0028177061) == -0.00282  # a flown error, two BLAS kernels


def test_measures_of_a_flight_or_a_finite_difference_keep_no_digit_of_their_noise():
    # measured with two BLAS kernels: the same checks, an order of magnitude apart below the measured floor
    a = round_for_file({"fd_monodromy_difference": 2.406e-06, "fd_difference": 1e-07, "growth_error": 1e-09})
    b = round_for_file({"fd_monodromy_difference": 5.55e-06, "fd_difference": 1e-08, "growth_error": 1e-08})
    assert a == b == {"fd_monodromy_difference": 1e-05, "fd_difference": MEASURED_FLOOR, "growth_error": MEASURED_FLOOR}
    assert round_for_file({"growth_error": 3e-4})["growth_error"] == 1e-3  # a bound at any size
    assert round_for_file({"fd_multiplier": [0.93820312, 1e-12]}) == {"fd_multiplier": [0.94, 0.0]}  # a value


def test_a_zero_has_no_sign():
    assert math.copysign(1.0, round_float(-0.0)) == 1.0 and round_for_file({"x": [-0.0, -1e-13]}) == {"x": [0.0, 0.0]}
    assert math.copysign(1.0, round_for_file({"x": -3e-11})["x"]) == 1.0


def test_the_rounding_is_idempotent():
    rng = random.Random(7)
    for _ in range(3000):
        x = rng.choice((-1, 1)) * 10.0 ** rng.uniform(-14, 6)
        assert round_float(round_float(x)) == round_float(x)
        assert round_bound(round_bound(x)) == round_bound(x)
    d = {"orbit": {"X": [[rng.uniform(-9, 9) for _ in range(5)]]}, "residuals": {"start": 3e-27}}
    once = round_for_file(d)
    assert round_for_file(once) == once


def test_the_hash_recorded_is_that_of_the_rounded_file(tmp_path):
    data = {"a": 1.0 / 3.0, "b": [0.1 + 0.2], "wall_time_s": 12.3}
    digest = write_stable_json(tmp_path / "r.json", data)
    raw = (tmp_path / "r.json").read_bytes()
    assert digest == hashlib.sha256(raw).hexdigest() and json.loads(raw) == {"a": 0.33333333, "b": [0.3]}
    rows = [(1.0 / 3.0, "x", 3), (2.0 / 3.0 + 1e-15, "y", 4)]
    digest = write_stable_csv(tmp_path / "t.csv", ["speed_mps", "name", "n"], rows)
    raw = (tmp_path / "t.csv").read_bytes()
    assert digest == hashlib.sha256(raw).hexdigest() and raw == stable_csv(["speed_mps", "name", "n"], rows)
    assert raw.decode().splitlines() == ["speed_mps,name,n", "0.33333333,x,3", "0.66666667,y,4"]


def test_a_trim_files_checksum_is_the_same_at_full_precision_and_as_written():
    full = {"type": "TrimResult", "x0": [8.013456789123456, 1e-26], "periodicity_residual": 3.1e-10,
            "mean_power_W": 2.978158250144361}
    written = json.loads(stable_json(full, trim_file=True)[0])  # as the trim command writes trim_<case>.json
    assert written != full and trim_file_checksum(written) == trim_file_checksum(full)


def test_a_trim_file_keeps_its_inputs_as_given_and_rounds_its_solution():
    names = ["frequency", "twist_phase", "tail_pitch"]
    orbit = {"type": "PeriodicOrbit", "x0": [8.013456789123456, 1e-26], "p": [8.000000478058649, 4.347107049012742,
             0.16755163389546535], "param_names": names, "period_s": 0.12499999253033406,
             "orbit": {"X": [[0.1234567890123456]], "t_s": [0.0]}, "record": {"residuals": {"start": 3e-27}},
             "means": {"airspeed": 8.000000000012345}}
    trim = {"type": "TrimResult", "orbit_record": orbit, "x0": orbit["x0"], "free": ["tail_pitch", "frequency"],
            "targets": {"mean_airspeed": 7.123456789012345}, "param_names": names[:2], "p": orbit["p"][:2],
            "parameters": dict(zip(names[:2], orbit["p"][:2])), "u": orbit["p"][2],
            "controls": {"tail_pitch": orbit["p"][2]}}
    kept = json.loads(stable_json(trim, trim_file=True)[0])
    rec = kept["orbit_record"]
    # the inputs as given: the fixed parameter (twist phase) and the targets
    assert rec["p"] == [8.0000005, 4.347107049012742, 0.16755163] and kept["p"] == [8.0000005, 4.347107049012742]
    assert kept["parameters"] == {"frequency": 8.0000005, "twist_phase": 4.347107049012742}
    assert kept["targets"] == trim["targets"]
    # the solved values rounded: the free quantities, the orbit, the period, the start
    assert kept["u"] == kept["controls"]["tail_pitch"] == 0.16755163 and rec["period_s"] == 0.12499999
    assert rec["x0"] == kept["x0"] == [8.0134568, 0.0] and rec["orbit"]["X"] == [[0.12345679]]
    assert rec["record"]["residuals"]["start"] == FLOOR and rec["means"]["airspeed"] == 8.0
    fixed_tail = dict(trim, free=["frequency"])
    assert json.loads(stable_json(fixed_tail, trim_file=True)[0])["u"] == orbit["p"][2]
    assert json.loads(stable_json(trim)[0])["targets"] == {"mean_airspeed": 7.1234568}  # not a trim file
    once = json.loads(stable_json(trim, trim_file=True)[0])
    assert json.loads(stable_json(once, trim_file=True)[0]) == once  # idempotent
