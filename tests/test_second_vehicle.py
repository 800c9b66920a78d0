"""A second vehicle of other geometry (problems/big_ornithopter.toml: 0.64 m span, 140 g, 7 Hz, longer tail
arm) runs through trim, modes and the level-up with no code change: only its file differs."""

import json
import math
from pathlib import Path

import pytest

from ornithopter_ocp import load_vehicle
from ornithopter_ocp.cli.main import main

FILE = Path(__file__).resolve().parent.parent / "problems" / "big_ornithopter.toml"


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    return tmp_path_factory.mktemp("big")


def _run(capsys, *argv) -> dict:
    assert main([*argv, "--config", str(FILE), "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_it_is_another_vehicle():
    big, ref = load_vehicle(FILE), load_vehicle()
    assert big.wing.span == 0.64 and ref.wing.span == 0.50
    assert big.mass == pytest.approx(0.140) and big.flapping.frequency == 7.0
    assert big.tail.hinge_x != ref.tail.hinge_x


@pytest.mark.slow  # about 17 s: trim, modes and a level-up of a second vehicle
def test_trim_modes_and_levelup(out, capsys):
    trim = _run(capsys, "trim", "--out", str(out))
    assert trim["success"] and trim["periodicity_residual"] < 1e-8
    assert abs(trim["mean_climb_rate_mps"]) < 1e-9
    assert trim["frequency_hz"] == pytest.approx(7.0)
    assert 5.0 < trim["mean_airspeed_mps"] < 12.0  # its own trim, not the Cybird's 8.00 m/s
    assert trim["mean_airspeed_mps"] != pytest.approx(8.0, abs=0.05)

    modes = _run(capsys, "modes", "--out", str(out))
    assert modes["success"]
    labels = {m["label"]: m for m in modes["modes"]}
    ph, sp = labels["phugoid"], labels["short period"]
    speed = trim["mean_airspeed_mps"]
    assert ph["period_s"] == pytest.approx(math.pi * math.sqrt(2) * speed / 9.81, rel=0.25)  # Lanchester
    assert sp["period_s"] < ph["period_s"] and not sp["branch_ambiguous"]

    h0 = 10.5
    # 5.03 s is not whole wingbeats at 7 Hz: the replay and the plan both fly 35 beats (5 s), and say so
    assert main(["levelup", "--out", str(out), "--target-altitude", str(h0 + 0.5), "--duration", "5.03",
                 "--config", str(FILE), "--json"]) == 0
    captured = capsys.readouterr()
    lv = json.loads(captured.out)
    assert "duration 5.03 s -> 35 wingbeats (5 s)" in captured.err
    opt = lv["optimal"]
    assert opt["success"]
    assert opt["duration_s"] == pytest.approx(5.0) and lv["replay"]["t_s"][-1] == pytest.approx(5.0)
    assert abs(opt["verification"]["final_altitude_error_m"]) < 0.01
    assert lv["start_altitude_m"] == pytest.approx(h0)
