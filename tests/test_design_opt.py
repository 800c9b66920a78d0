"""Stability-constrained design optimisation: exact sensitivities against finite differences, input
errors, and an optimisation that lowers the power within the multiplier bound."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ornithopter_ocp.analysis.modes import floquet
from ornithopter_ocp.analysis.trim import TrimProblem
from ornithopter_ocp.cli.main import main
from ornithopter_ocp.design.model import build_design_model, design_keys, design_p
from ornithopter_ocp.design.optimize import (
    LEVEL_FREE, LEVEL_TARGETS, _load, _reference, check_inputs, design_variables, optimize_design)
from ornithopter_ocp.design.sensitivity import trim_sensitivity
from ornithopter_ocp.periodic.floquet import analyse_orbit
from ornithopter_ocp.vehicle.schema import ConfigError

KEYS = ("body.mass_centre_x_m", "tail.hinge_x_m", "flapping.twist_phase_deg", "wing.incidence_deg")
# parameter, geometry, parameter, and a key that is both (the wing's incidence and the tail's downwash)


@pytest.fixture(scope="module")
def setup():
    data, veh, scen, _ = _load(None, None)
    keys = design_keys(KEYS)
    model = build_design_model(veh, keys)
    variables = design_variables(model, veh, keys)
    p0 = design_p(model, veh, keys)
    ref, fl = _reference(model, p0, 8.0, scen.trim)
    sens = trim_sensitivity(ref, {v.key.key: v.columns for v in variables})
    prob = TrimProblem(model, free=LEVEL_FREE, targets=LEVEL_TARGETS, mesh=ref.mesh)
    return {"model": model, "vars": variables, "p0": p0, "ref": ref, "fl": fl, "sens": sens, "prob": prob,
            "altitude": scen.trim.altitude_m}


def _resolved(setup, j, h):
    """(power, |mu| largest first, tail pitch, frequency) of the trim re-solved with key j moved by h [SI]."""
    p = setup["p0"].copy()
    for c in setup["vars"][j].columns:
        p[c] += h
    r = setup["prob"].solve([8.0, 0.0], p=p, guess=setup["ref"], altitude=setup["altitude"], check=False)
    fl = floquet(setup["model"], r)
    mu = np.sort(np.abs(fl.multipliers[fl.trivial:]))[::-1]
    return np.array([r.means["power"], *mu, r.tail_pitch, 1.0 / r.period_s])


def test_monodromy_matches_floquet(setup):
    """The sensitivities' monodromy is the condensation on the trim's own mesh (to rounding); floquet's,
    on that mesh with the intervals halved, agrees to the 48 x 6 mesh's discretisation error."""
    s, fl, ref = setup["sens"], setup["fl"], setup["ref"]
    model = setup["model"]
    d = model.description
    own = analyse_orbit(model.periodic_system(), t=ref.t, X=ref.X, p=ref.orbit.p, period=ref.period_s,
                        mesh=ref.mesh, periodic_states=d.periodic_states, autonomous=False)[0]
    assert np.abs(s.monodromy - own).max() < 1e-10
    assert np.abs(s.monodromy - fl.monodromy).max() < 1e-7
    assert s.abs_multipliers[0] == pytest.approx(fl.max_abs_multiplier, rel=1e-8)
    assert s.power == pytest.approx(setup["ref"].means["power"], rel=1e-10)


@pytest.mark.parametrize("j", range(len(KEYS)))
def test_trim_and_multiplier_sensitivity_match_finite_differences(setup, j):
    s = setup["sens"]
    h = 1e-3 * setup["vars"][j].scale * 10  # 1e-4 of the key's magnitude
    fd = (_resolved(setup, j, h) - _resolved(setup, j, -h)) / (2 * h)
    exact = np.array([s.dpower[j], *s.dabs_multipliers[:, j], s.dfree["tail_pitch"][j], s.dfree["frequency"][j]])
    scale = np.maximum(np.abs(fd), 1e-3 * np.abs(fd).max())
    assert np.max(np.abs(exact - fd) / scale) < 1e-4, (exact, fd)


@pytest.mark.parametrize("kw, match", [
    ({"objective": "drag"}, "--objective"),
    ({"speed_mps": -1.0}, "--speed"),
    ({"speed_mps": float("nan")}, "--speed"),
    ({"max_multiplier": 0.0}, "--max-multiplier"),
    ({"max_iter": 0}, "max_iter"),
    ({"free": ["flapping.frequency_hz"]}, "solves for the flapping frequency"),
    ({"free": ["wing.span_m"]}, "rebuild"),
    ({"free": ["tail.nonsense_m"]}, "expected one of"),
    ({"free": ["tail.hinge_x_m", "tail.hinge_x_m"]}, "each key once"),
    ({"free": []}, "1 to 8"),
])
def test_bad_inputs_rejected_before_any_solve(kw, match):
    args = {"free": ["body.mass_centre_x_m"], "objective": "power", "speed_mps": 8.0, "max_multiplier": 0.9,
            "max_iter": 10}
    args.update(kw)
    free = args.pop("free")
    with pytest.raises((ValueError, ConfigError), match=match):
        check_inputs(free, **args)
    with pytest.raises((ValueError, ConfigError), match=match):
        optimize_design(free, **args)


def test_cli_bad_input_exit_2(tmp_path, capsys):
    code = main(["optimize-design", "--free", "flapping.frequency_hz", "--out", str(tmp_path / "o")])
    assert code == 2
    assert "frequency" in capsys.readouterr().err


@pytest.mark.slow  # about 12 s: a design optimisation through the CLI
def test_one_key_optimisation_lowers_power_within_bound(tmp_path, capsys):
    # the mass centre forward lowers the power but raises the phugoid's |mu|: the bound is active
    bound = 0.966
    code = main(["optimize-design", "--free", "body.mass_centre_x_m", "--speed", "8", "--max-multiplier",
                 str(bound), "--out", str(tmp_path / "o"), "--json", "--no-progress"])
    assert code == 0
    res = json.loads(capsys.readouterr().out)
    assert res == json.loads((tmp_path / "o" / "design_opt.json").read_text())
    assert res["success"] and res["verification"]["success"]
    assert res["power_after_W"] < 0.95 * res["power_before_W"]
    assert res["verification"]["max_abs_multiplier"] <= bound
    assert res["verification"]["max_abs_multiplier"] > bound - 1e-3  # the bound is what stops it
    assert res["gradient_check"]["max_rel_error"] < 1e-4
    assert res["history"]


@pytest.mark.slow
def test_unreachable_bound_raises_with_the_result():
    from ornithopter_ocp.core.solver import SolverError
    from ornithopter_ocp.design.optimize import DesignOptError

    with pytest.raises(DesignOptError) as err:
        optimize_design(["body.mass_centre_x_m"], speed_mps=8.0, max_multiplier=0.5, max_iter=4,
                        check_gradients=False)
    exc = err.value
    assert isinstance(exc, SolverError) and exc.advice and exc.iterations >= 1
    assert not exc.result.success and "out of reach" in exc.result.reason
    assert exc.result.verification["trim_success"]  # the fresh verification ran; the bound failed
