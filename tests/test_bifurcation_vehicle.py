"""Bifurcations of the vehicle's trims: the generic continuation on the vehicle's periodic system, its level
trims held by targets, checked against the design map's independent bisection."""

from __future__ import annotations

import math

import numpy as np
import pytest

import ornithopter_ocp as oo
from ornithopter_ocp.design.boundary import refine_boundary

LEVEL_AT_8 = {"free": ("tail_pitch", "frequency"), "targets": {"mean_airspeed": 8.0, "mean_climb_rate": 0.0}}


@pytest.mark.slow  # about 13 s: a continuation and a bisection of the vehicle
def test_the_divergence_of_level_trims_in_mass_centre_matches_the_design_map_bisection(paper_trim):
    """Level flight at 8 m/s with tail pitch and frequency free, the body mass centre moved aft: a real multiplier
    passes +1 (the trims go on, aperiodically unstable). The design map finds the same point by bisecting between
    two separately trimmed designs."""
    assert abs(paper_trim.means["airspeed"] - 8.0) < 1e-6
    branch = oo.continue_orbit(paper_trim.orbit, "mass_centre_x", -0.06, step=0.2, until=("divergence",),
                               **LEVEL_AT_8)
    assert branch.record.status == "reached a divergence"
    (div,) = branch.of_kind("divergence")
    assert abs(div.critical - 1.0) < 1e-6 and div.orbit.success
    assert abs(div.orbit.means["airspeed"] - 8.0) < 1e-6 and abs(div.orbit.means["climb_rate"]) < 1e-6
    assert branch.points[div.between[0]].stable and not branch.points[div.between[1]].stable
    grid = oo.design_map(oo.design_spec(["body.mass_centre_x_m=-0.039512:-0.049512:2"], speed_mps=8.0, chunk_size=2))
    (bis,) = refine_boundary(grid, progress=None)
    lo, hi = bis["bracket"]
    assert lo - 1e-9 <= div.parameter <= hi + 1e-9, (div.parameter, bis["bracket"])


@pytest.mark.slow  # about 16 s
def test_the_paper_trim_ends_at_a_fold_in_twist_phase(paper_trim):
    """The paper case (8 Hz, tail pitch free for level flight): level trims exist down to a fold in the twist
    phase, a few degrees below the calibrated value; beyond it the vehicle cannot fly level at any tail pitch."""
    i = paper_trim.orbit.param_names.index("twist_phase")
    phase = paper_trim.orbit.p[i]
    branch = oo.continue_orbit(paper_trim.orbit, "twist_phase", phase - math.radians(10.0), max_points=100, step=0.5,
                               free=("tail_pitch",), targets={"mean_climb_rate": 0.0})
    folds = branch.of_kind("fold")
    assert folds, branch.record.status
    fold = folds[0]
    assert -math.radians(8.0) < fold.parameter - phase < -math.radians(2.0)
    assert fold.orbit.success and math.isnan(fold.critical.real)  # a fold of the family, not of the orbit
    # the family turns back there: the orbits after it have larger twist phase again
    after = branch.points[fold.between[1]:]
    assert max(q.parameter for q in after) > fold.parameter
    assert np.isclose(min(q.parameter for q in branch.points), fold.parameter, atol=math.radians(0.05))


@pytest.mark.slow  # about 16 s
def test_the_boundary_command_follows_the_first_loss_of_stability(tmp_path, capsys):
    """mass-centre x aft, then the boundary followed in the frequency: JSON, figures, exit 0 (every located orbit
    re-integrated to 1e-8 on the default 96-interval mesh)."""
    import json

    from ornithopter_ocp.cli.main import main

    rc = main(["boundary", "--vary", "mass_centre_x=-0.07", "--vary", "frequency=8.5:2", "--out", str(tmp_path),
               "--json"])
    out = capsys.readouterr()
    assert rc == 0, out.err
    d = json.loads(out.out)
    assert d["type"] == "StabilityBoundary" and d["success"] and d["parameters"] == ["mass_centre_x", "frequency"]
    assert d["kind"] in ("neimark_sacker", "divergence", "period_doubling")
    kinds = [b["kind"] for b in d["branch"]["bifurcations"]]
    assert kinds == [d["kind"]]  # the family is followed to its first loss of stability, which is the one followed
    assert [round(r[1], 9) for r in d["curve"]] == [8.0, 8.5] and all(-0.07 < r[0] < -0.0095 for r in d["curve"])
    for name in ("boundary.json", "boundary.png", "boundary_branch.png"):
        assert (tmp_path / name).stat().st_size > 0


def test_the_boundary_command_refuses_bad_flags_before_computing(tmp_path, capsys):
    from ornithopter_ocp.cli.main import main

    for flags, msg in ((["--vary", "mass_centre_x=-0.07"], "expected twice"),
                       (["--vary", "bogus=1", "--vary", "frequency=9:3"], "'bogus' is not a parameter"),
                       (["--vary", "twist_phase=4", "--vary", "frequency=9:3"], "give it in degrees as twist_phase_deg"),
                       (["--vary", "mass_centre_x=-0.07", "--vary", "frequency=9"], "NAME=STOP:N"),
                       (["--vary", "tail_pitch_deg=20", "--vary", "frequency=9:3"], "freed by the 'paper' case"),
                       (["--vary", "mass_centre_x=-0.07", "--vary", "frequency=nan:3"], "STOP = nan"),
                       (["--vary", "mass_centre_x=-0.07", "--vary", "frequency=9:3", "--speed", "8"],
                        "--speed 8 with --case paper")):
        assert main(["boundary", *flags, "--out", str(tmp_path / "b")]) == 2
        assert msg in capsys.readouterr().err
        assert not (tmp_path / "b").exists()  # refused before anything was created


def test_with_no_vertical_offsets_a_trim_mirrors_onto_an_exact_inverted_one():
    """The flat plate and a vehicle with every z_b offset zero are symmetric under z_b -> -z_b; with x_E -> -x_E
    (gravity keeps its direction) an upright trim maps onto an inverted one: theta -> pi - theta, w -> -w,
    q -> -q, the tail pitch negated and the wing motion half a wingbeat on (the flapping and twist angles change
    sign). The inverted trim solved from that image is the image, to the solver's accuracy."""
    from dataclasses import replace
    from types import SimpleNamespace

    from ornithopter_ocp.analysis.branches import attitude_of
    from ornithopter_ocp.analysis.trim import TrimProblem

    v = oo.load_vehicle()
    model = oo.build_model(replace(v, body=replace(v.body, mass_centre_z=0.0)))
    up = oo.trim(model, tail_pitch=math.radians(9.6), altitude=10.5, guess_speed=8.0, search_others=False)
    d = model.description
    i = {k: d.index("states", k) for k in d.state_names}
    n = up.mesh.points - 1
    Xs = up.X[:, (np.arange(up.mesh.points) + n // 2) % n]  # half a wingbeat on (the mesh is symmetric)
    image = Xs.copy()
    image[i["x_E"]] = -(Xs[i["x_E"]] - Xs[i["x_E"], 0])
    image[i["z_E"]] = Xs[i["z_E"]] - Xs[i["z_E"], 0] + up.X[i["z_E"], 0]
    image[i["theta"]] = math.pi - Xs[i["theta"]]
    image[i["w"]], image[i["q"]] = -Xs[i["w"]], -Xs[i["q"]]
    theta = up.orbit.p.copy()
    theta[-1] = -up.tail_pitch
    guess = SimpleNamespace(X=image, t=up.t, period_s=up.period_s, mesh=up.mesh, free=(), z=None,
                            orbit=SimpleNamespace(p=theta), tail_pitch=-up.tail_pitch)
    inv = TrimProblem(model, free=("tail_pitch",), targets=("mean_climb_rate",)).solve(
        (0.0,), p=up.p, tail_pitch=-up.tail_pitch, altitude=10.5, guess=guess)
    assert inv.success and inv.record.iterations <= 2
    per = d.indices("states", d.periodic_states)
    assert np.abs(inv.X[per] - image[per]).max() < 1e-8
    assert abs(inv.tail_pitch + up.tail_pitch) < 1e-9 and abs(inv.means["airspeed"] - up.means["airspeed"]) < 1e-8
    assert attitude_of(inv.means["theta"]) == "inverted" and attitude_of(up.means["theta"]) == "upright"
    assert abs(math.remainder(inv.means["theta"] + up.means["theta"] - math.pi, 2 * math.pi)) < 1e-8
