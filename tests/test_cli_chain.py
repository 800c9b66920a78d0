"""Commands chain through the trim file of ``trim --json --out``: ``modes``, ``levelup``, ``stabilize``, ``turn`` and
``track`` with ``--trim FILE`` start from that trim (no trim solved again) and give the answer they give without it; a file
of another vehicle, other degrees of freedom, a damaged or an unverified one is refused."""

import json
from pathlib import Path
from types import SimpleNamespace

import matplotlib.pyplot as plt
import numpy as np
import pytest

from ornithopter_ocp.analysis.scenario import load_scenario
from ornithopter_ocp.analysis.trim import TrimProblem
from ornithopter_ocp.cli import trims as cli_trims
from ornithopter_ocp.cli.common import check_args
from ornithopter_ocp.cli.main import build_parser, main
from ornithopter_ocp.control.heading.track import HeadingTracking
from ornithopter_ocp.control.planner.planner import PlanError
from ornithopter_ocp.core.record import Check, SolveRecord
from ornithopter_ocp.study import stages_control, stages_heading, stages_track
from ornithopter_ocp.study.context import StudyContext
from ornithopter_ocp.study.trim_file import trim_file_checksum
from ornithopter_ocp.vehicle.file import default_config_path


class Stop(Exception):
    """Raised by a stand-in to end a command once it has its trim."""


@pytest.fixture(scope="module")
def trim_file(tmp_path_factory):
    out = tmp_path_factory.mktemp("trim")
    assert main(["trim", "--json", "--out", str(out)]) == 0
    return out / "trim_paper.json"


@pytest.fixture(scope="module")
def level_trim_file(tmp_path_factory):
    """The level trim at 10 m/s (its notes: partly stalled, the vehicle file's frequency freed)."""
    out = tmp_path_factory.mktemp("level")
    assert main(["trim", "--case", "level", "--speed", "10", "--out", str(out)]) == 0
    return out / "trim_level.json"


@pytest.fixture
def cold_trims(monkeypatch):
    """The trims solved from scratch (no warm start) during the test, by their solve calls."""
    calls = []
    solve = TrimProblem.solve

    def counting(self, *args, **kw):
        if kw.get("guess") is None:
            calls.append(self.free)
        return solve(self, *args, **kw)

    monkeypatch.setattr(TrimProblem, "solve", counting)
    return calls


def _json(capsys):
    return json.loads(capsys.readouterr().out.strip().splitlines()[-1])


def test_trim_file_names_its_vehicle_and_checksum(trim_file, tmp_path, capsys, monkeypatch):
    d = json.loads(trim_file.read_text())
    assert d["case"] == "paper" and d["dof"] == 3 and len(d["vehicle"]["sha256"]) == 64
    assert d["sha256"] == trim_file_checksum(d)
    assert main(["trim", "--json", "--out", str(tmp_path)]) == 0  # its stdout is a trim file too (with wall times)
    stdout = tmp_path / "stdout.json"
    stdout.write_text(capsys.readouterr().out)
    assert json.loads(stdout.read_text())["sha256"] == d["sha256"]
    seen = {}

    def replay(model, trim, **kw):
        seen["trim"] = trim
        raise Stop

    monkeypatch.setattr(cli_trims, "replay", replay)
    with pytest.raises(Stop):
        main(["levelup", "--out", str(tmp_path), "--trim", str(stdout)])
    full = json.loads(stdout.read_text())["x0"]  # full precision; the file has 8 digits
    assert np.allclose(seen["trim"].x0, full, rtol=1e-10, atol=1e-12) and np.allclose(d["x0"], full, rtol=1e-7)


def test_modes_from_the_trim_file_is_the_same_and_trims_nothing(trim_file, tmp_path, capsys, cold_trims):
    assert main(["modes", "--fast", "--json", "--out", str(tmp_path / "a")]) == 0
    direct = _json(capsys)
    n_direct = len(cold_trims)
    assert main(["modes", "--fast", "--json", "--out", str(tmp_path / "b"), "--trim", str(trim_file)]) == 0
    chained = _json(capsys)
    assert n_direct >= 1 and len(cold_trims) == n_direct  # the chained run solved no trim
    assert chained["trim_file"] == str(trim_file) and chained["case"] == "paper"
    for a, b in zip(direct["modes"], chained["modes"]):
        assert a["label"] == b["label"]
        assert np.allclose(a["multiplier"], b["multiplier"], rtol=1e-9, atol=1e-12)  # the polished orbit: 1e-11
    assert np.allclose(direct["trim"]["x0"], chained["trim"]["x0"], rtol=1e-10, atol=1e-12)


def _refusal(args, capsys) -> str:
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def test_another_vehicle_is_refused_naming_both(trim_file, tmp_path, capsys):
    lines = default_config_path().read_text().splitlines()
    i = next(k for k, line in enumerate(lines) if line.startswith("[body]"))
    j = next(k for k in range(i, len(lines)) if lines[k].strip().startswith("radius_of_gyration_m"))
    lines[j] = f"radius_of_gyration_m = {1.05 * float(lines[j].split('=')[1].split('#')[0])!r}"  # another body
    heavier = tmp_path / "heavier.toml"
    heavier.write_text("\n".join(lines) + "\n")
    line = _refusal(["modes", "--fast", "--out", str(tmp_path / "o"), "--config", str(heavier), "--trim",
                     str(trim_file)], capsys)
    assert "is a trim of the vehicle" in line and "heavier.toml" in line and "cybird_p1.toml" in line


def test_damaged_unverified_and_other_dof_files_are_refused(trim_file, tmp_path, capsys):
    d = json.loads(trim_file.read_text())
    damaged = tmp_path / "damaged.json"
    damaged.write_text(json.dumps(dict(d, mean_airspeed_mps=d["mean_airspeed_mps"] + 0.1)))
    assert "damaged or was edited" in _refusal(["modes", "--fast", "--out", str(tmp_path / "o"), "--trim",
                                                str(damaged)], capsys)
    cut = tmp_path / "cut.json"
    cut.write_text(trim_file.read_text()[:500])
    assert "cannot be read as JSON" in _refusal(["levelup", "--out", str(tmp_path / "o"), "--trim", str(cut)], capsys)
    failed = dict(d, success=False, message="not trimmed: periodicity 1e-3 > 1e-8")
    failed["sha256"] = trim_file_checksum(failed)
    unverified = tmp_path / "unverified.json"
    unverified.write_text(json.dumps(failed))
    assert "not a verified trim" in _refusal(["modes", "--fast", "--out", str(tmp_path / "o"), "--trim",
                                              str(unverified)], capsys)
    assert "3-degree-of-freedom trim" in _refusal(["stabilize", "--dof", "6", "--out", str(tmp_path / "o"),
                                                   "--trim", str(trim_file)], capsys)
    assert "--trim" in _refusal(["levelup", "--out", str(tmp_path / "o"), "--trim", str(trim_file), "--speed",
                                 "8"], capsys)
    assert "--case paper" in _refusal(["levelup", "--out", str(tmp_path / "o"), "--speed", "8"], capsys)


def test_a_case_that_disagrees_with_the_trim_file_is_refused_naming_both(level_trim_file, tmp_path, capsys,
                                                                          monkeypatch):
    for command in (["levelup"], ["modes", "--fast"]):
        line = _refusal([*command, "--out", str(tmp_path / "o"), "--trim", str(level_trim_file), "--case", "paper"],
                        capsys)
        assert f"--trim {level_trim_file} with --case paper" in line and "a trim of --case level" in line
    assert not (tmp_path / "o").exists()
    seen = {}

    def replay(model, trim, **kw):
        seen["trim"] = trim
        raise Stop

    monkeypatch.setattr(cli_trims, "replay", replay)
    with pytest.raises(Stop):  # the file's own case is accepted
        main(["levelup", "--out", str(tmp_path), "--trim", str(level_trim_file), "--case", "level"])
    assert seen["trim"].means["airspeed"] == pytest.approx(10.0, abs=1e-6)
    with pytest.raises(Stop):  # no --case, no --trim: the paper case
        main(["levelup", "--out", str(tmp_path)])
    assert seen["trim"].means["airspeed"] == pytest.approx(8.0, abs=1e-3) and seen["trim"].free == ("tail_pitch",)
    turning = tmp_path / "turning.json"  # the file's case agrees: no turn rate asked for (the file fixes it)
    turning.write_text(json.dumps({"case": "turn"}))
    args = build_parser().parse_args(["modes", "--dof", "6", "--case", "turn", "--trim", str(turning), "--out",
                                      str(tmp_path / "o")])
    check_args(args)
    assert args.case == "turn"
    args = build_parser().parse_args(["modes", "--out", str(tmp_path / "o")])
    check_args(args)
    assert args.case == "paper"


def test_levelup_starts_from_the_trim_file(trim_file, tmp_path, monkeypatch, cold_trims):
    seen = {}

    def replay(model, trim, **kw):
        seen["trim"], seen["target"] = trim, kw["target_altitude"]
        raise Stop

    monkeypatch.setattr(cli_trims, "replay", replay)
    with pytest.raises(Stop):
        main(["levelup", "--out", str(tmp_path), "--trim", str(trim_file)])
    d = json.loads(trim_file.read_text())
    assert not cold_trims and np.allclose(seen["trim"].x0, d["x0"], rtol=1e-7)  # the file's orbit, polished
    with pytest.raises(Stop):  # the scenario's climb from another start altitude
        main(["levelup", "--out", str(tmp_path), "--start-altitude", "20"])
    scen = load_scenario()
    assert float(seen["trim"].model.altitude_of(seen["trim"].x0)) == pytest.approx(20.0, abs=1e-9)
    assert seen["target"] == pytest.approx(20.0 + scen.levelup.target_altitude_m - scen.trim.altitude_m)


def test_stabilize_starts_from_the_trim_file_with_its_gust_and_weights(trim_file, tmp_path, monkeypatch, cold_trims):
    seen = {}

    def stabilize(plant, trim, **kw):
        seen.update(kw, trim=trim)
        raise Stop

    monkeypatch.setattr(stages_control, "_plan", lambda ctx, trim: (None, None, "not planned in this test"))
    monkeypatch.setattr(stages_control, "stabilize", stabilize)
    with pytest.raises(Stop):
        main(["stabilize", "--out", str(tmp_path), "--trim", str(trim_file), "--gust-amplitude", "2",
              "--gust-duration", "0.25", "--max-pitch-deg", "5", "--max-tail-pitch-deg", "15"])
    assert not cold_trims
    assert (seen["gust"].amplitude, seen["gust"].duration) == (2.0, 0.25)
    assert seen["weights"].max_deviation["theta"] == pytest.approx(np.radians(5.0))
    assert seen["weights"].max_tail_pitch == pytest.approx(np.radians(15.0))
    d = json.loads(trim_file.read_text())
    assert np.allclose(seen["trim"].p, d["p"]) and seen["trim"].tail_pitch == pytest.approx(d["tail_pitch_rad"])


def _stand_in_replay(model, trim, **kw):
    """A replay that flies nothing: the level-up's start altitude, held."""
    alt = float(model.altitude_of(trim.x0))
    return SimpleNamespace(altitude=[alt, alt], cost=0.0, to_json=lambda: {"stand_in": True})


@pytest.mark.parametrize("plan_fails", [False, True])
def test_levelup_prints_the_trims_notes_whether_or_not_the_plan_fails(plan_fails, level_trim_file, tmp_path,
                                                                     monkeypatch, capsys):
    def plan(model, trim, **kw):
        if plan_fails:
            raise PlanError("altitude change", "Infeasible_Problem_Detected", 3, {"terminal": 1.0})
        return SimpleNamespace(verification={"final_altitude_m": kw["target_altitude"]}, cost=1.0, info={},
                               record=SimpleNamespace(iterations=3, solve_time_s=0.1), to_json=lambda: {})

    monkeypatch.setattr(cli_trims, "replay", _stand_in_replay)
    monkeypatch.setattr(cli_trims, "plan_altitude_change", plan)
    monkeypatch.setattr(cli_trims, "plot_levelup", lambda *a, **kw: plt.figure())
    assert main(["levelup", "--out", str(tmp_path), "--trim", str(level_trim_file)]) == (2 if plan_fails else 0)
    cap = capsys.readouterr()
    notes = [line for line in cap.out.splitlines() if line.startswith("  note: ")]
    assert any("frequency 8 Hz in the vehicle file" in n for n in notes) and any("stalled" in n for n in notes)
    assert ("NOT verified" in cap.out) == plan_fails and ("Infeasible_Problem_Detected" in cap.err) == plan_fails


def test_stabilize_names_the_trim_it_starts_from_and_records_its_case(level_trim_file, tmp_path, monkeypatch,
                                                                        capsys):
    monkeypatch.setattr(stages_control, "_plan", lambda ctx, trim: (None, None, "not planned in this test"))
    assert main(["stabilize", "--out", str(tmp_path), "--trim", str(level_trim_file)]) == 2  # no plan, no tracking
    out = capsys.readouterr().out
    assert f"periodic LQR on the level trim at 10 m/s of {level_trim_file} (verified)" in out
    assert "paper trim" not in out
    d = json.loads((tmp_path / "stabilize.json").read_text())
    assert d["trim_case"] == "level" and d["trim_file"] == str(level_trim_file)
    assert {"gust", "targets", "weights", "max_abs_closed_loop_multiplier"} <= set(d)  # the keys it had are kept


def test_the_default_stabilize_speaks_of_the_paper_trim(tmp_path):
    ctx = StudyContext(load_scenario(), tmp_path)
    trim = SimpleNamespace(means={"airspeed": 8.0000003})
    assert ctx.start_trim_words(trim) == ("paper", "the paper trim at 8 m/s")
    ctx.start_trim, ctx.start_trim_case, ctx.start_trim_file = trim, "level", "trim_level.json"
    assert ctx.start_trim_words(trim) == ("level", "the level trim at 8 m/s of trim_level.json")


def test_turn_starts_from_a_six_dof_trim_file(tmp_path, monkeypatch, cold_trims):
    assert main(["trim", "--dof", "6", "--out", str(tmp_path / "t")]) == 0
    n = len(cold_trims)
    seen = {}

    def plan(plant, trim, *args, **kw):
        seen["trim"] = trim
        raise Stop

    monkeypatch.setattr(stages_heading, "plan_heading_change", plan)
    with pytest.raises(Stop):
        main(["turn", "--heading-change-deg", "90", "--out", str(tmp_path / "o"), "--trim",
              str(tmp_path / "t" / "trim_paper_6dof.json")])
    assert len(cold_trims) == n and seen["trim"].success


def test_a_turn_that_misses_the_tracking_target_says_so_in_its_summary(tmp_path, monkeypatch, capsys):
    """The plan and its checks passed, the tracking missed the study's target (a heavier vehicle's turn): the summary's
    first line says both, with the target and the measured value, and the error line the same (exit 2)."""
    plan = SimpleNamespace(success=True, beats=48, duration=6.0, flight=None, to_json=lambda: {"stand_in": True},
                           record=SolveRecord(converged=True, status="solved", method="SQP", iterations=5,
                                              checks=(Check(name="reflight", value=1e-4, tolerance=1e-2),)),
                           verification={"heading_change_deg": 90.0, "altitude_error_m": 1e-3, "max_bank_rad": 0.5,
                                         "max_altitude_deviation_m": 0.1})
    flight = {"heading_error_deg": 1.0, "altitude_error_m": 0.1}
    case = {"name": "mass +10 %", "mass_factor": 1.1, "mass_centre_shift_m": 0.0, "improvement": 1 / 0.28,
            "open_loop": flight, "closed_loop": flight}
    tracking = HeadingTracking(cases=[case], info={"hold_s": 4.0, "min_improvement": 5.0}, record=SolveRecord(
        converged=True, status="tracked", checks=(Check(name="improvement", value=0.28, tolerance=0.2),
                                                  Check(name="servo_rate", value=0.5, tolerance=1.0))))
    monkeypatch.setattr(stages_heading, "servo_trim", lambda ctx: (None, None))
    monkeypatch.setattr(stages_heading, "plan_heading_change", lambda *a, **kw: plan)
    monkeypatch.setattr(stages_heading, "heading_tracking_law", lambda *a: None)
    monkeypatch.setattr(stages_heading, "track_heading_plan", lambda *a, **kw: tracking)
    monkeypatch.setattr(stages_heading, "build_model", lambda *a, **kw: None)
    monkeypatch.setattr(stages_heading, "with_servos", lambda m: m)
    assert main(["turn", "--heading-change-deg", "90", "--out", str(tmp_path)]) == 2
    cap = capsys.readouterr()
    first = cap.out.splitlines()[0]
    target = "tracking improvement (open- over closed-loop final error of the worst perturbed case) 3.57x, target " \
             "at least 5x"
    assert "the plan converged and its checks passed (reflight" in first and f"study's target was MISSED: {target}" \
        in first and "servo" not in first
    assert cap.err.strip() == f"ornithopter-ocp turn: error: the plan is verified, but the study's target was missed: " \
                              f"{target}"
    both = dict(tracking.to_json(), record=SolveRecord(converged=True, status="tracked", checks=(
        Check(name="improvement", value=0.28, tolerance=0.2), Check(name="servo_rate", value=1.5, tolerance=1.0))).to_json())
    assert stages_heading.missed_targets(both) == [target, "largest servo rate the closed loops ask 1.5 times the "
                                                           "servo's rate limit, target at most 1 times"]
    met = dict(both, record=SolveRecord(converged=True, status="tracked", checks=(
        Check(name="improvement", value=0.1, tolerance=0.2),)).to_json())
    assert stages_heading.missed_targets(met) == []


@pytest.mark.slow
def test_chained_turn_gives_the_same_answer(tmp_path, capsys):
    assert main(["trim", "--dof", "6", "--out", str(tmp_path / "t")]) == 0
    capsys.readouterr()
    turn = ["turn", "--heading-change-deg", "90", "--no-tracking", "--json"]
    assert main([*turn, "--out", str(tmp_path / "a")]) == 0
    direct = _json(capsys)
    assert main([*turn, "--out", str(tmp_path / "b"), "--trim", str(tmp_path / "t" / "trim_paper_6dof.json")]) == 0
    chained = _json(capsys)
    # the chained trim is the file's orbit solved again from its 8 digits (the same to 1e-11); the plan, converged to
    # its own tolerances (constraints 1e-8), carries that into the heading at 1e-8 (measured 7e-9) and the altitude
    assert direct["verification"]["heading_change_deg"] == pytest.approx(chained["verification"]["heading_change_deg"],
                                                                         rel=1e-7)
    assert direct["verification"]["altitude_error_m"] == pytest.approx(chained["verification"]["altitude_error_m"],
                                                                       abs=1e-7)  # 0.88 mm, measured 5e-9 m apart


@pytest.mark.slow
@pytest.mark.parametrize("command", [["levelup"], ["stabilize"]])
def test_chained_command_gives_the_same_answer(command, trim_file, tmp_path, capsys):
    assert main([*command, "--json", "--out", str(tmp_path / "a")]) in (0, 2)
    direct = _json(capsys)
    assert main([*command, "--json", "--out", str(tmp_path / "b"), "--trim", str(trim_file)]) in (0, 2)
    chained = _json(capsys)
    if command == ["levelup"]:
        a, b = direct["optimal"], chained["optimal"]
        assert a["cost"] == pytest.approx(b["cost"], rel=1e-9)
        assert np.allclose(a["tail_pitch_schedule"]["tail_pitch_rad"], b["tail_pitch_schedule"]["tail_pitch_rad"],
                           atol=1e-9)
    else:
        assert direct["max_abs_closed_loop_multiplier"] == pytest.approx(chained["max_abs_closed_loop_multiplier"],
                                                                         rel=1e-9)
        assert direct["gust"]["max_tail_deviation_rad"] == pytest.approx(chained["gust"]["max_tail_deviation_rad"],
                                                                         rel=1e-6)


def test_track_starts_from_the_trim_file_and_refuses_bad_settings(trim_file, tmp_path, monkeypatch, cold_trims,
                                                                   capsys):
    seen = {}

    def setup(model, trim, **kw):
        seen.update(kw, trim=trim)
        raise Stop

    monkeypatch.setattr(stages_track, "predictive_setup", setup)
    with pytest.raises(Stop):
        main(["track", "--out", str(tmp_path), "--trim", str(trim_file), "--duration", "2.5", "--horizon-beats", "3"])
    assert not cold_trims and seen["duration"] == 2.5 and seen["settings"].horizon_beats == 3
    d = json.loads(trim_file.read_text())
    assert np.allclose(seen["trim"].x0, d["x0"])
    assert main(["track", "--out", str(tmp_path), "--updates-per-beat", "5"]) == 2
    assert "--updates-per-beat 5; expected a divisor of 64" in capsys.readouterr().err
    assert main(["track", "--out", str(tmp_path), "--sqp-iterations", "0"]) == 2
    assert "--sqp-iterations = 0; expected an integer >= 1" in capsys.readouterr().err
    assert main(["track", "--out", str(tmp_path), "--disturbance-gain", "2"]) == 2
    assert "--disturbance-gain = 2.0; expected a gain in (0, 1]" in capsys.readouterr().err
    assert main(["track", "--out", str(tmp_path), "--disturbance-window", "-1"]) == 2
    assert "--disturbance-window = -1; expected an integer >= 0 [wingbeats] (0: no estimate)" in capsys.readouterr().err


@pytest.mark.slow
def test_track_mpc_from_the_command_line(trim_file, tmp_path, capsys):
    """The predictive controller from the command line: the issue's JSON keys, every check passed."""
    assert main(["track", "--controller", "mpc", "--json", "--out", str(tmp_path), "--trim", str(trim_file),
                 "--duration", "2.5", "--target-altitude", "10.7"]) == 0
    d = _json(capsys)
    assert d["controller"] == "mpc" and set(d["solve_time_s"]) == {"median", "p95", "max"}
    assert d["rate_limit_rad_s"] > 0 and len(d["cases"]) == 6 and d["qp_failures"] == 0
    assert all(c["max_tail_rate_rad_s"] <= d["rate_limit_rad_s"] for c in d["cases"])
    assert (tmp_path / "track_mpc.json").exists() and (tmp_path / "track_mpc.png").exists()


RESULTS = Path(__file__).resolve().parent.parent / "results"


@pytest.mark.parametrize("case", ["paper", "level"])
def test_the_shipped_trim_files_chain(case, tmp_path, capsys, cold_trims):
    """``reproduce`` writes its trims as trim files: ``modes --trim results/trim_<case>.json`` starts from them."""
    d = json.loads((RESULTS / f"trim_{case}.json").read_text())
    assert d["vehicle"]["path"] == "ornithopter_ocp/data/cybird_p1.toml"  # the same on every machine
    assert main(["modes", "--fast", "--json", "--out", str(tmp_path), "--trim", str(RESULTS / f"trim_{case}.json")]) == 0
    out = _json(capsys)
    assert not cold_trims and out["case"] == case
    assert np.allclose(out["trim"]["x0"], d["x0"], rtol=1e-7, atol=1e-9)
