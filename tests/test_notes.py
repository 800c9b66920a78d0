"""What a result tells its user: one-line reprs, named parameters, the facade's names, an under-determined trim
refused or minimised (and said so), advice read off the residuals, and the notes of trims and modes (stall,
freed vehicle-file values, a fold nearby, inverted flight)."""

import json
import math
import subprocess
import sys
import types
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import ornithopter_ocp as oo
from ornithopter_ocp.analysis.notes import FOLD_DISTANCE, floquet_notes, stall_share, trim_notes
from ornithopter_ocp.analysis.trim import TrimProblem, trim_advice
from ornithopter_ocp.cli.main import main
from ornithopter_ocp.control.stabilize.law import Flight
from ornithopter_ocp.core.result import Result, _subclasses
from ornithopter_ocp.study.stages_trim import paper_trim as scenario_paper_trim

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def level7(model):
    """Level cruise at 7 m/s: frequency freed (8 Hz in the file), the wings largely stalled."""
    return oo.trim(model, free=("tail_pitch", "frequency"), targets={"mean_airspeed": 7.0, "mean_climb_rate": 0.0},
                   altitude=10.5, guess_speed=7.0, search_others=False)


# ------------------------------------------------------------------ item 3: reprs, names, the facade
def test_reprs_are_one_line_summaries(paper_trim, model):
    res = oo.floquet(model, paper_trim)
    sim = oo.simulate(model, paper_trim.x0, paper_trim.period_s, paper_trim.tail_pitch, p=paper_trim.p)
    for r in (paper_trim, res, sim):
        text = repr(r)
        assert "\n" not in text and len(text) < 400 and "array(" not in text, text
        assert text.startswith(f"<{type(r).__name__}: ")
    assert "periodicity" in repr(paper_trim)
    for cls in _subclasses(Result):  # every result type: the record's summary unless it writes its own one line
        assert cls.__repr__ is Result.__repr__ or "__repr__" in cls.__dict__, cls
    fl = Flight(name="gust", t=np.linspace(0, 1, 5), x=np.zeros((5, 6)), tail_pitch=np.zeros(5),
                tail_command=np.zeros(5), wind_z=np.zeros(5), altitude=np.full(5, 10.5), tail_lower=-0.5,
                tail_upper=0.5, limit_violation=0.0, saturated_fraction=0.0, steps_per_period=64)
    assert repr(fl) == "<Flight 'gust': 1 s, final altitude 10.500 m, tail saturated 0.0 % of the time>"


def test_trimmed_parameters_by_name(level7):
    assert level7.params["frequency"] == level7.p[list(level7.param_names).index("frequency")]
    assert level7.params["frequency"] == pytest.approx(11.45, abs=0.01)
    assert set(level7.params) == set(level7.param_names) and level7.controls["tail_pitch"] == level7.tail_pitch


def test_the_facade_exports_only_its_all():
    code = ("import ornithopter_ocp as oo; print(' '.join(sorted(n for n in dir(oo) if not n.startswith('_') "
            "and n not in oo.__all__)))")
    fresh = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert fresh.stdout.split() == ["analysis", "control", "core", "design", "periodic", "vehicle"]  # subpackages
    public = {n for n in dir(oo) if not n.startswith("_")}
    # here, after other tests: also the old module paths a test imported (modules, bound by the import system)
    assert all(isinstance(getattr(oo, n), types.ModuleType) for n in public - set(oo.__all__))
    assert not {"version", "PackageNotFoundError", "annotations"} & public
    assert all(hasattr(oo, n) for n in oo.__all__)


# ------------------------------------------------------------------ item 4: under-determined trims, advice
def test_an_under_determined_trim_is_refused_before_solving_with_the_count(model):
    with pytest.raises(ValueError) as err:
        oo.trim(model, free=("tail_pitch", "frequency"), targets={"mean_climb_rate": 0.0})
    text = str(err.value)
    assert "2 free quantities" in text and "1 targets" in text and "1 more unknown than equations" in text
    assert "objective='mean_power'" in text
    with pytest.raises(ValueError, match="expected one of"):
        TrimProblem(model, free=("tail_pitch", "frequency"), targets=("mean_climb_rate",), objective="mean_nothing")


def test_with_an_objective_the_trim_minimises_it_and_says_so(model, paper_trim):
    targets = {"mean_airspeed": 8.0, "mean_climb_rate": 0.0}
    best = oo.trim(model, free=("tail_pitch", "frequency", "amplitude"), targets=targets, objective="mean_power",
                   altitude=10.5, guess=paper_trim)
    assert best.success and best.objective == "mean_power"
    assert any("mean power is minimised over the 1 left free" in n for n in best.notes)
    assert "frequency at its upper bound 20 Hz ([limits] of the vehicle file): the trim would go further if it " \
           "could" in best.notes
    i = list(model.param_names).index("amplitude")
    trimmed = 0
    for da in (-2.0, 2.0):  # the same targets with the amplitude fixed beside the optimum cost more power (or
        p = best.p.copy()   # cannot be met: the optimum flaps at the frequency's upper bound)
        p[i] += math.radians(da)
        other = TrimProblem(model, free=("tail_pitch", "frequency"), targets=tuple(targets)).solve(
            tuple(targets.values()), p=p, altitude=10.5, guess=best, raise_on_failure=False, cold_starts=False,
            fallback=False)  # from the optimum only: a side that cannot be met fails in seconds
        if other.success:
            trimmed += 1
            assert other.means["power"] > best.means["power"]
    assert trimmed >= 1 and best.means["power"] < paper_trim.means["power"]  # and less than at the file's amplitude
    back = oo.TrimResult.from_json(json.loads(json.dumps(best.to_json())))
    assert back.objective == "mean_power"


def test_advice_reads_the_residuals(paper_trim):
    rec = paper_trim.record
    stopped = paper_trim.replace(record=replace(rec, converged=False, status="ipopt: Maximum_Iterations_Exceeded",
                                                residuals={"collocation": 3e-13, "targets": 1e-13}))
    assert "every residual is ~3e-13: the equations are met" in trim_advice(stopped).lower()
    far = paper_trim.replace(record=replace(rec, converged=False, status="newton: damping failed",
                                            residuals={"collocation": 1e-6, "periodicity": 2e-7, "targets": 0.8}))
    text = trim_advice(far)
    assert "nearly periodic" in text and "outside reach" in text
    lost = paper_trim.replace(record=replace(rec, converged=False, status="newton: damping failed",
                                             residuals={"collocation": 0.7, "periodicity": 0.2, "targets": 3.0}))
    assert "No periodic orbit was found from the start (worst residual: targets 3.0e+00)" in trim_advice(lost)


# ------------------------------------------------------------------ item 5: notes
def test_a_stalled_trim_is_noted_with_its_share_of_strip_time(model, level7):
    share, peak = stall_share(model, level7)
    assert share > 0.4 and peak > model.vehicle.aero.stall_angle
    note = next(n for n in level7.notes if n.startswith("stalled"))
    assert f"{100 * share:.0f} % of the wing's strip-time" in note and "stall angle 13 deg" in note


def test_a_freed_vehicle_file_value_is_noted(level7):
    assert "frequency 8 Hz in the vehicle file, trimmed 11.45 Hz" in level7.notes


def test_a_fold_nearby_is_noted(model, scenario):
    r = scenario_paper_trim(model, scenario)  # its twin at 10.8 m/s: the family folds near 9 m/s ('branches')
    assert any(n.startswith("a fold nearby: another trim of the same problem flies at 10.8") for n in r.notes)
    res = SimpleNamespace(orbit=SimpleNamespace(notes=("carried",)), trivial=1,
                          multipliers=np.array([1.0, 1.0 - FOLD_DISTANCE / 2, 0.5 + 0.2j]))
    notes = floquet_notes(res)
    assert notes[0] == "carried" and len(notes) == 2 and "0.9900 is within 0.02 of +1" in notes[1]


def test_inverted_flight_is_noted(model):
    d = json.loads((ROOT / "results" / "branches.json").read_text())["inverted_trims"][0]
    inverted = oo.TrimResult.from_json(d, model)
    assert any(n.startswith("inverted flight: mean pitch attitude -193.5 deg") for n in trim_notes(model, inverted))


def test_the_heavier_vehicle_trims_stalled_and_the_cli_prints_notes(tmp_path, capsys):
    assert main(["trim", "--config", str(ROOT / "problems" / "big_ornithopter.toml"), "--out", str(tmp_path)]) == 0
    assert "  note: stalled: separated flow on" in capsys.readouterr().out
    assert main(["trim", "--case", "level", "--speed", "7", "--out", str(tmp_path)]) == 0
    assert "  note: frequency 8 Hz in the vehicle file, trimmed 11.45 Hz" in capsys.readouterr().out
    assert main(["modes", "--fast", "--trim", str(tmp_path / "trim_level.json"), "--out", str(tmp_path)]) == 0
    assert "  note: frequency 8 Hz in the vehicle file" in capsys.readouterr().out


def test_the_least_power_level_trim_is_found_and_is_a_minimum_over_speed(model):
    """Two free quantities, one target: the cycle-mean power is minimised along the level-flight family (the least-
    power speed); the level trims at the speeds beside it cost more."""
    best = oo.trim(model, free=("tail_pitch", "frequency"), targets={"mean_climb_rate": 0.0}, objective="mean_power",
                   altitude=10.5, guess_speed=9.0, search_others=False)
    assert best.success and best.record.residuals["collocation"] < 1e-10
    v = best.means["airspeed"]
    level = TrimProblem(model, free=("tail_pitch", "frequency"), targets=("mean_airspeed", "mean_climb_rate"))
    for dv in (-0.5, 0.5):
        other = level.solve((v + dv, 0.0), altitude=10.5, guess=best, cold_starts=False)
        assert other.means["power"] > best.means["power"]
