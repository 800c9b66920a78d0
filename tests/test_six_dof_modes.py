"""Six-degree-of-freedom trim and Floquet modes: the symmetric trim is the planar one, the longitudinal
multipliers are the planar model's, the lateral modes are named from their eigenvectors and agree with an
independent finite-difference monodromy; and the commands that give them."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from ornithopter_ocp import build_model, floquet
from ornithopter_ocp.analysis.lateral import fd_monodromy, mode_plane
from ornithopter_ocp.cli.main import main
from ornithopter_ocp.periodic.floquet import match_nearest
from ornithopter_ocp.study.stages_trim import paper_trim as solve_paper_trim
from ornithopter_ocp.vehicle.dynamics6 import LATERAL_STATES, embed_planar


@pytest.fixture(scope="module")
def m6(vehicle):
    return build_model(vehicle, dof=6)


@pytest.fixture(scope="module")
def trim6(m6, scenario):
    return solve_paper_trim(m6, scenario, search_others=False)


@pytest.fixture(scope="module")
def modes6(m6, trim6):
    return floquet(m6, trim6)


def test_symmetric_trim_is_the_planar_trim(trim6, paper_trim, m6):
    """Same tail pitch and orbit, lateral states zero, verified by its own re-integration."""
    assert trim6.success
    assert trim6.tail_pitch == pytest.approx(paper_trim.tail_pitch, abs=1e-9)
    assert np.abs(trim6.x0 - embed_planar(paper_trim.x0, m6)).max() < 1e-8
    lat = m6.description.indices("states", LATERAL_STATES)
    assert np.abs(trim6.X[lat]).max() < 1e-9
    assert trim6.periodicity_residual < 1e-8
    assert trim6.orbit.periodic_states == ("phi", "theta", "u", "v", "w", "p", "q", "r")
    assert set(trim6.control_names) == {"tail_pitch", "rudder", "flap_differential"}


def test_longitudinal_multipliers_are_the_planar_ones_and_cyclic_ones_apart(modes6, paper_modes):
    lon = np.array([m.multiplier for m in modes6.modes if m.plane == "longitudinal"])
    ref = np.array([m.multiplier for m in paper_modes.modes])
    assert lon.size == ref.size == 2  # one mode per complex pair: phugoid, short period
    assert np.abs(lon - match_nearest(lon, ref)).max() < 1e-8
    assert modes6.trivial == 4
    assert np.abs(modes6.multipliers[:4] - 1.0).max() < 1e-9
    assert len(modes6.modes) == 5 and modes6.multipliers.size == 12


def test_lateral_modes_are_named_from_their_eigenvectors(modes6, m6):
    lat = {m.label: m for m in modes6.modes if m.plane == "lateral"}
    assert set(lat) == {"roll subsidence", "Dutch roll", "spiral"}
    roll, dutch, spiral = lat["roll subsidence"], lat["Dutch roll"], lat["spiral"]
    assert not math.isfinite(roll.period_s) and abs(roll.multiplier) < 0.01  # fast, real
    assert math.isfinite(dutch.period_s) and abs(dutch.multiplier.imag) > 0  # oscillatory
    assert not math.isfinite(spiral.period_s) and abs(abs(spiral.multiplier) - 1.0) < 0.1  # slow, real
    for m in modes6.modes:
        plane, share = mode_plane(m, m6.description)
        assert plane == m.plane and share > 1 - 1e-9  # the planes decouple exactly in symmetric flight


@pytest.mark.slow  # about 6 s (the slow modes --dof 6 test checks the same agreement through its JSON)
def test_lateral_multipliers_agree_with_a_finite_difference_monodromy(m6, trim6, modes6):
    """Central differences of independent CVODES re-integrations (BDF, SX right-hand side) against the
    collocation monodromy: the issue's 1e-6."""
    phi = fd_monodromy(m6, trim6)
    mu = np.array([m.multiplier for m in modes6.modes])
    fd = match_nearest(mu, np.linalg.eigvals(phi))
    lat = [k for k, m in enumerate(modes6.modes) if m.plane == "lateral"]
    assert np.abs(mu[lat] - fd[lat]).max() < 1e-6


@pytest.mark.slow  # about 4 s
def test_without_a_fin_the_spiral_still_diverges(vehicle, scenario):
    """Without dihedral the spiral diverges at about (g/U) L_r/|L_p| whatever the fin does; the fin is what
    damps the Dutch roll (checked on the SX backend: no compile)."""
    from dataclasses import replace

    m = build_model(replace(vehicle, fin=None), dof=6, backend="sx")
    t = solve_paper_trim(m, scenario, search_others=False)
    res = floquet(m, t)
    lat = {x.label: x for x in res.modes if x.plane == "lateral"}
    assert abs(lat["spiral"].multiplier) > 1.0


def _json_of(capsys, argv):
    code = main(argv)
    out = capsys.readouterr().out
    return code, json.loads(out.strip().splitlines()[-1])


def test_trim_dof6_command(tmp_path, capsys):
    code, d = _json_of(capsys, ["trim", "--dof", "6", "--json", "--out", str(tmp_path)])
    assert code == 0 and d["success"] and d["dof"] == 6
    assert len(d["x0"]) == 12 and d["state_names"][3:6] == ["phi", "theta", "psi"]
    assert set(d["controls"]) == {"tail_pitch", "rudder", "flap_differential"}
    assert (tmp_path / "trim_paper_6dof.json").exists()


def test_modes_dof6_command_writes_the_named_lateral_modes(tmp_path, capsys):
    code, d = _json_of(capsys, ["modes", "--dof", "6", "--fast", "--json", "--out", str(tmp_path)])
    assert code == 0
    t = d["trim"]
    assert len(t["x0"]) == 12 and len(t["state_names"]) == 12
    for key in ("tail_pitch_rad", "controls", "p", "param_names", "period_s"):
        assert key in t
    assert len(d["multipliers"]) == 12 and all(len(v) == 2 for v in d["multipliers"])
    labels = {m["label"]: m for m in d["modes"]}
    assert {"roll subsidence", "Dutch roll", "spiral", "phugoid", "short period"} <= set(labels)
    for m in d["modes"]:
        for key in ("label", "plane", "multiplier", "abs_multiplier", "period_s", "damping_ratio", "shape"):
            assert key in m
        assert ("time_to_half_s" in m) and ("time_to_double_s" in m)
    assert isinstance(d["checks"], list) and d["checks"]
    assert (tmp_path / "modes_lateral_shapes.png").exists()


@pytest.mark.slow  # about 40 s: every cross-check
def test_modes_dof6_with_every_check(tmp_path, capsys):
    code, d = _json_of(capsys, ["modes", "--dof", "6", "--json", "--out", str(tmp_path)])
    assert code == 0, d["record"]
    names = {c["name"]: c for c in d["checks"]}
    for n in ("method_agreement", "mesh_change", "growth", "fd_monodromy", "planar_agreement"):
        assert names[n]["passed"], names[n]
    lat = d["lateral"]
    assert lat["fd_lateral_multiplier_error"] < 1e-6
    assert len(lat["averaged_lateral_model"]["eigenvalues"]) == 4
    for m in lat["modes"]:
        if m["plane"] == "lateral" and m["label"] != "roll subsidence":
            # the simulated disturbance decays (or grows) at the Floquet rate
            assert m["simulated_decay_rate_per_s"] == pytest.approx(m["floquet_decay_rate_per_s"], abs=0.02)


def test_simulate_dof6_with_a_bank(tmp_path, capsys):
    code, d = _json_of(capsys, ["simulate", "--dof", "6", "--roll-deg", "5", "--duration", "1", "--tail-pitch-deg",
                                "9.6", "--json", "--out", str(tmp_path)])
    assert code == 0 and len(d["x"][0]) == 12
    assert d["bank_rad"][0] == pytest.approx(math.radians(5))
    assert (tmp_path / "simulation_lateral.png").exists()


def test_lateral_flags_need_six_degrees_of_freedom(tmp_path, capsys):
    assert main(["simulate", "--roll-deg", "5", "--out", str(tmp_path)]) == 2
    assert "--dof 6" in capsys.readouterr().err
