"""fatrop against the library's real-time iteration (HPIPM) on the predictive controller's horizon OCP, at the same
states of one flight, in one run on this machine.

The flight: the nominal case of the 20 s level-up from the paper trim (10.5 -> 14.7 m, planned on the model with
its tail servo, as ``bench_mpc.py`` sets it up), flown for its first ``--flight`` seconds (default 4 s: 512
updates; ``--flight 20`` flies the whole plan) by the library's ``PredictiveController`` (16 updates per wingbeat,
16 intervals, 2 RK4 steps per interval, one SQP step per update with the plan's Jacobians, the QP by HPIPM), its
commands held over each update and the plant flown by CVODES (``plant.py``), as ``track_controller`` flies it.
Recorded per update: the state the controller measured, its command, its update time and, within it, the HPIPM QP's.
The controller is then replayed at the recorded states (a fresh one: its commands are the flight's), each update just
before fatrop's solves of that state, so that the ratios are taken over the same minutes of the machine's load; the
flight's own times are printed beside.

At each of those states the same horizon OCP is solved by fatrop (``nlpsol("fatrop")``, ``structure_detection
"manual"``: N = 16 stages, nx 8, nu 1 (0 at the end), one stage constraint):

* unknowns stage by stage, in deviations from the plan as the controller's QP: ``d_k = x_k - r_k`` (8: the
  states with the servo deflection and the altitude error's integral), ``e_k = u_k - v_k``, then ``d_N``;
* dynamics ``d_{k+1} - (F_k(r_k + d_k, v_k + e_k) - r_{k+1}) = 0`` (fatrop's ``x_{k+1} - F(x_k, u_k)``), ``F_k`` the
  controller's interval map (``prediction.py``: 2 RK4 steps on the compiled ``flow``, the integral appended);
* stage constraint ``-e_max <= u_k - s_k <= e_max`` (the servo's rate); bounds: ``d_0`` at the measured state,
  ``u_k`` in the controller's band;
* cost: the controller's (``W``, ``R``, rate weight and the Riccati cost-to-go ``P_N``), ``sum_k dt (d_k' W d_k +
  R e_k^2) + d_N' P_N d_N``; references, weights and bounds are the controller's own (``_refs``, ``W``, ``R``,
  ``u_bounds``, ``servo.linear_error``).

Derivatives (Gauss-Newton, as the controller's): the Jacobian of each interval map is the controller's exact RK4
sensitivity (``interval_function``), given to CasADi as the map's custom Jacobian, whose own derivatives are zero;
the Hessian of the Lagrangian is then the cost's. A converged Gauss-Newton solve ends at the same KKT point as an
exact-Hessian one; exact second derivatives were not pursued (CasADi's SX Hessian of one interval is about 690k
instructions, 5 ms per interval in the virtual machine: some 85 ms per horizon before any solve). The Jacobian's
library (the vehicle's ``flow_jac_xu``) is built at -O1 in a temporary folder (``--cache``), whatever the user's
compile cache holds; the values use the controller's own ``flow`` library.

Four fatrop solvers, each warm-started from its own previous solution shifted by one interval (the controller's
shift; the start replaced by the measured state; the multipliers are fatrop's own, as CasADi's interface passes
only the primal guess), all with the barrier started at 1e-5 (the warm start is near the solution; fatrop's default
start took one iteration more):

* converged to fatrop's default tolerance 1e-8: the converged OCP, the reference of the commands;
* converged to 1e-6 (its commands within 2e-7 rad of the 1e-8 ones on the nominal flight);
* ``max_iter`` 1: fatrop's counterpart of a real-time iteration. fatrop counts its iterations from 0 and stops after
  ``max_iter``, so this is two Newton steps (``max_iter`` 0 returns the guess): its fewest;
* ``max_iter`` 1 with the plan's Jacobians (the controller's frozen sensitivities, as parameters): the RTI's own
  derivative information, so that fatrop's iteration and HPIPM's QP are compared on equal terms.

Printed: per solver the update time (median, 95th percentile, largest; the scope of the controller's ``update``:
the arguments, the solve, the shift), fatrop's split (its own linear algebra, the function evaluations, and the time
after fatrop returns, where CasADi's interface evaluates ``nlp_grad`` after every solve: two Jacobians of the horizon
here), the iterations (fatrop's count), and the distance of the first command from the RTI's and from the converged
OCP's; the check that the converged point is the controller's OCP's (one SQP step of the library's HPIPM QP with the
Jacobians at fatrop's solution does not move it, to HPIPM's tolerances); a verdict line: which is faster per update,
by what ratio, and whether the converged solves fit in the update interval (0.125 s / 16 = 7.8 ms) and in a
wingbeat (0.125 s).

Run: ``python benchmarks/bench_mpc_solvers.py [--flight 4] [--duration 20] [--target 14.7] [--case nominal]``
(about 3 min at 4 s on 2 cores, the plan included); writes ``benchmarks/results/bench_mpc_solvers.json`` and the
printed output to ``benchmarks/results/bench_mpc_solvers_output.txt`` (another ``--case``: files named after it).
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
import tempfile
import time

import casadi as ca
import numpy as np
from _common import RESULTS, header, target_line, timed, write_results

import ornithopter_ocp as oo
from ornithopter_ocp.analysis.scenario import load_scenario
from ornithopter_ocp.control.predictive import predictive_setup
from ornithopter_ocp.control.predictive.plant import plant_interval
from ornithopter_ocp.control.predictive.prediction import interval_function, interval_value_function
from ornithopter_ocp.control.stabilize.law import Gust
from ornithopter_ocp.control.stabilize.track import default_cases, scaled_mass
from ornithopter_ocp.core.codegen import compile_function
from ornithopter_ocp.core.io import atomic_write_text
from ornithopter_ocp.study.stages_trim import paper_trim
from ornithopter_ocp.vehicle.actuated import wind_twin

#: fatrop's options for the converged solve (its barrier started low: the warm start is near the solution)
FATROP_CONVERGED = {"tolerance": 1e-8, "mu_init": 1e-5, "max_iter": 50, "print_level": 0}
#: the fatrop solvers: label, key, options (the first is the converged reference)
FATROP = (("fatrop, converged (tolerance 1e-8)", "converged", FATROP_CONVERGED),
          ("fatrop, converged (tolerance 1e-6)", "converged_1e-6", dict(FATROP_CONVERGED, tolerance=1e-6)),
          ("fatrop, max_iter 1 (two steps)", "max_iter_1", dict(FATROP_CONVERGED, max_iter=1)),
          ("fatrop, max_iter 1, the plan's Jacobians", "max_iter_1_plan_jacobians", dict(FATROP_CONVERGED, max_iter=1)))
#: updates (evenly spread over the flight) at which the converged point is checked by one library SQP step
CHECKS = 8


class _Tee:
    """stdout, and a copy of what was printed."""

    def __init__(self, stream) -> None:
        self.stream, self.parts = stream, []

    def write(self, text: str) -> int:
        self.parts.append(text)
        return self.stream.write(text)

    def flush(self) -> None:
        self.stream.flush()


class _JacobianModel:
    """What ``interval_function`` reads of a model (its description, size and Jacobian library), with the
    Jacobian library given: the controller's RK4 sensitivities on an -O1 build of the vehicle's ``flow_jac_xu``."""

    def __init__(self, model, compiled) -> None:
        self.description, self.nx, self.cache, self._compiled = model.description, model.nx, {}, compiled

    def compiled_jacobian(self):
        return self._compiled


def jacobian_library(model, folder: str):
    """The vehicle's ``flow_jac_xu`` compiled at -O1 in ``folder`` (loaded when cached) and the wall time [s]."""
    fn = model.jacobian_function()
    before = os.environ.get("ORNITHOPTER_OCP_COMPILE")
    os.environ["ORNITHOPTER_OCP_COMPILE"] = "optimised"  # the -O1 build at once (no -O0 first, no background)
    try:
        return timed(lambda: compile_function(fn, directory=folder, derivatives=False,
                                              flags=("-O1", "-fPIC", "-shared"), background=False))
    finally:
        if before is None:
            os.environ.pop("ORNITHOPTER_OCP_COMPILE", None)
        else:
            os.environ["ORNITHOPTER_OCP_COMPILE"] = before


class FatropHorizon:
    """The controller's horizon OCP (see the module docstring) for fatrop, with its warm start.

    Parameters
    ----------
    ctrl : PredictiveController
        The controller whose model, references, weights and bounds define the OCP.
    jac_model : _JacobianModel
        The Jacobian library of the interval maps.
    options : dict
        fatrop's options.
    name : str
        The nlpsol's name.
    plan_jacobians : bool
        The interval maps' Jacobians along the planned flight (the controller's frozen sensitivities, passed as
        parameters) instead of at the iterate: the RTI's own derivative information, so that fatrop's iteration is
        compared with HPIPM's QP on equal terms (its fixed point is then the controller's, not the OCP's).
    """

    def __init__(self, ctrl, jac_model, options: dict, name: str, plan_jacobians: bool = False) -> None:
        s = ctrl.s
        N, n = s.intervals, ctrl.nx
        self.ctrl, self.N, self.n, self.options, self.plan = ctrl, N, n, dict(options), bool(plan_jacobians)
        value = interval_value_function(ctrl.model, dt=ctrl.dt, substeps=s.substeps, intervals=1)
        x, u, t0, zr = ca.MX.sym("x", n), ca.MX.sym("u"), ca.MX.sym("t0"), ca.MX.sym("zr", 2)
        p = ca.MX.sym("p", ctrl.p.size)
        ins, names = [x, u, t0, zr, p], ["x", "u", "t0", "zr", "p"]
        if self.plan:  # the Jacobians are inputs: the plan's, at this interval
            ins, names = ins + [ca.MX.sym("a", n, n), ca.MX.sym("b", n)], names + ["a", "b"]
            A, B = ins[5], ins[6]
        else:
            _, A, B = interval_function(jac_model, dt=ctrl.dt, substeps=s.substeps)(x, u, t0, zr, p)
        blocks = [A, B] + [ca.MX(n, v.numel()) for v in ins[2:]]
        jac = ca.Function("jac_gn_interval", ins + [ca.MX.sym("out_x_next", n)], blocks, names + ["out_x_next"],
                          [f"jac_x_next_{v}" for v in names],
                          {"is_diff_in": [False] * (len(ins) + 1), "is_diff_out": [False] * len(ins)})
        F = ca.Function("gn_interval", ins, [value(x, u, t0, zr, p)], names, ["x_next"],
                        {"custom_jacobian": jac, "jac_penalty": 0})
        D = [ca.MX.sym(f"d_{k}", n) for k in range(N + 1)]
        E = [ca.MX.sym(f"e_{k}") for k in range(N)]
        Rf, V, PN = ca.MX.sym("r", n, N + 1), ca.MX.sym("v", N), ca.MX.sym("P_N", n, n)
        T0, ZR, OFF = ca.MX.sym("t0", N), ca.MX.sym("zr", 2, N), ca.MX.sym("off", N)
        AP, BP = ca.MX.sym("A_plan", n, n * N), ca.MX.sym("B_plan", n, N)
        W, R, rw, js, pp = ca.DM(ctrl.W), ctrl.R, ctrl.rate_weight, ctrl.servo_row, ca.DM(ctrl.p)
        w, g, f = [], [], 0
        for k in range(N):
            w += [D[k], E[k]]
            f += ctrl.dt * (ca.bilin(W, D[k], D[k]) + R * E[k] ** 2)
            if rw:  # the commanded servo rate's cost (none by default)
                f += ctrl.dt * rw * (E[k] - D[k][js] + OFF[k]) ** 2
            args = [Rf[:, k] + D[k], V[k] + E[k], T0[k], ZR[:, k], pp]
            if self.plan:
                args += [AP[:, k * n:(k + 1) * n], BP[:, k]]
            g += [D[k + 1] - (F(*args) - Rf[:, k + 1]), E[k] - D[k][js]]
        w.append(D[N])
        f += ca.bilin(PN, D[N], D[N])
        par = [ca.vec(Rf), V, ca.vec(PN), T0, ca.vec(ZR), OFF] + ([ca.vec(AP), ca.vec(BP)] if self.plan else [])
        self.nlp = {"x": ca.vertcat(*w), "p": ca.vertcat(*par), "f": f, "g": ca.vertcat(*g)}
        opts = {"structure_detection": "manual", "N": N, "nx": [n] * (N + 1), "nu": [1] * N + [0],
                "ng": [1] * N + [0], "fatrop": self.options, "print_time": False, "error_on_fail": False}
        self.solver, self.nlpsol_s = timed(lambda: ca.nlpsol(name, "fatrop", self.nlp, opts))
        self.xi = np.arange(N + 1) * (n + 1)
        self.ui = self.xi[:N] + n
        self.nv = (N + 1) * n + N
        self.X = self.U = None
        self.failures = 0

    def arguments(self, k: int, x) -> dict:
        """nlpsol's inputs at update ``k`` with the measured state ``x``: the warm start (the previous solution
        shifted, the reference at the first update), the references and the bounds."""
        c, N, n = self.ctrl, self.N, self.n
        r, v, PN, zr = c._refs(k)
        if self.X is None:
            self.X, self.U = r.copy(), v.copy()
        off = v - r[:-1, c.servo_row]
        d = self.X - r
        d[0] = np.asarray(x, float) - r[0]
        w0 = np.zeros(self.nv)
        w0[self.xi[:, None] + np.arange(n)] = d
        w0[self.ui] = self.U - v
        lbx, ubx = np.full(self.nv, -np.inf), np.full(self.nv, np.inf)
        lbx[:n] = ubx[:n] = d[0]
        lbx[self.ui], ubx[self.ui] = c.u_bounds[0] - v, c.u_bounds[1] - v
        e = c.servo.linear_error
        lbg, ubg = np.zeros(N * (n + 1)), np.zeros(N * (n + 1))
        lbg[n::n + 1], ubg[n::n + 1] = -e - off, e - off
        par = [r.ravel(), v, PN.T.ravel(), (k + np.arange(N)) * c.dt, zr.T.ravel(), off]
        if self.plan:  # A_plan = [A_k ... A_{k+N-1}] side by side, B_plan the B_k as columns (column-major vec)
            A, B = c._plan_jacobians()
            par += [A[k:k + N].transpose(0, 2, 1).ravel(), B[k:k + N, :, 0].ravel()]
        par = np.concatenate(par)
        return {"x0": w0, "p": par, "lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg}

    def solution(self, k: int, w) -> tuple[np.ndarray, np.ndarray]:
        """The states (N + 1, nx) and commands (N,) of the stage vector ``w`` at update ``k`` (absolute)."""
        r, v, _, _ = self.ctrl._refs(k)
        w = np.asarray(w, float).ravel()
        return w[self.xi[:, None] + np.arange(self.n)] + r, w[self.ui] + v

    def update(self, k: int, x) -> dict:
        """Solve at update ``k`` from the measured state ``x``; the first command, its wall time (the arguments,
        the solve, the shift) and fatrop's statistics."""
        tic = time.perf_counter()
        sol = self.solver(**self.arguments(k, x))
        X, U = self.solution(k, sol["x"])
        ok = bool(np.all(np.isfinite(X)) and np.all(np.isfinite(U)))
        if ok:  # shifted: the next update's guess (a non-finite solve keeps the shifted previous one)
            self.X, self.U = np.vstack([X[1:], X[-1:]]), np.append(U[1:], U[-1])
        else:
            self.failures += 1
            self.X, self.U = np.vstack([self.X[1:], self.X[-1:]]), np.append(self.U[1:], self.U[-1])
        wall = time.perf_counter() - tic
        st = self.solver.stats()
        fs = st.get("fatrop", {})
        evals = sum(float(fs.get(f"eval_{part}_time", 0.0)) for part in ("hess", "jac", "cv", "grad", "obj"))
        return {"u": float(U[0]) if ok else float("nan"), "wall_s": wall, "iterations": int(st.get("iter_count", -1)),
                "success": bool(st.get("success", False)), "return_flag": int(fs.get("return_flag", -99)),
                "fatrop_s": float(fs.get("time_total", np.nan)),
                "linear_algebra_s": float(fs.get("compute_sd_time", 0.0)), "evaluations_s": evals, "X": X, "U": U}


def timed_controller(setup):
    """A fresh library controller whose QP solves are timed (its own ``HorizonQp.solve``, wrapped on the
    instance), and the list the times go to."""
    ctrl = setup.controller()
    qp_times: list[float] = []
    solve = ctrl.qp.solve

    def timed_qp(**kw):
        tic = time.perf_counter()
        try:
            return solve(**kw)
        finally:
            qp_times.append(time.perf_counter() - tic)

    ctrl.qp.solve = timed_qp
    return ctrl, qp_times


def fly_rti(setup, case, K: int):
    """The library's controller over ``K`` updates of ``case`` (the loop of ``track_controller``): the measured
    states, the commands, the update times and the HPIPM QP's times within them."""
    ctrl, qp_times = timed_controller(setup)
    plant = wind_twin(setup.model, scaled_mass(setup.model.vehicle, case.mass_factor))
    p = np.array(setup.trim.p, float)
    p[setup.model.description.index("params", "mass_centre_x")] += case.mass_centre_shift_m
    F = plant_interval(plant, dt=ctrl.dt)
    g = case.gust
    gust = [g.amplitude, g.duration, g.start] if g is not None else [0.0, 1.0, 0.0]
    zref = setup.riccati.X[::ctrl.stride, setup.model.description.index("states", "z_E")]
    x = setup.start_state()
    xs, us = [], []
    for k in range(K):
        u = ctrl.update(k, x)
        xs.append(x)
        us.append(u)
        x = np.asarray(F(x, u, k * ctrl.dt, zref[k:k + 2], p, gust), float).ravel()
    return ctrl, np.array(xs), np.array(us), np.array(ctrl.times), np.array(qp_times), -x[ctrl.iz]


def sqp_step_check(ctrl, k: int, x, X, U) -> float:
    """|first command after one SQP step - fatrop's| [rad]: the library's HPIPM QP with the horizon's Jacobians at
    fatrop's converged solution (X, U) of update ``k`` (zero at a KKT point of the controller's OCP)."""
    r, v, PN, zr = ctrl._refs(k)
    N = ctrl.s.intervals
    xn, A, B = ctrl.F(X[:-1].T, U[None, :], (k + np.arange(N)) * ctrl.dt, zr, ctrl.p)
    xn, A = np.asarray(xn, float).T, np.asarray(A, float).reshape(ctrl.nx, N, ctrl.nx).transpose(1, 0, 2)
    B = np.asarray(B, float).T[:, :, None]
    c = xn - np.einsum("kij,kj->ki", A, X[:-1]) - B[:, :, 0] * U[:, None]
    _, Uq = ctrl.qp.solve(x0=x, A=A, B=B, c=c, W=np.broadcast_to(ctrl.W, (N,) + ctrl.W.shape), R=ctrl.R, PN=PN, r=r,
                          v=v, dt=ctrl.dt, u_bounds=ctrl.u_bounds, e_max=ctrl.servo.linear_error,
                          rate_weight=ctrl.rate_weight)
    return float(abs(Uq[0] - U[0]))


def fits(t: float, limit: float) -> str:
    """``yes`` when ``t < limit``."""
    return "yes" if t < limit else "no"


def summary(times) -> dict:
    """Median, 95th percentile and largest [s]."""
    t = np.asarray(times, float)
    return {"median_s": float(np.median(t)), "p95_s": float(np.percentile(t, 95)), "max_s": float(t.max()),
            "updates": int(t.size)}


def diff_summary(a, b) -> dict:
    """Median and largest |a - b| [rad]."""
    d = np.abs(np.asarray(a, float) - np.asarray(b, float))
    return {"median_rad": float(np.median(d)), "max_rad": float(d.max())}


def result_name(case: str) -> str:
    """``bench_mpc_solvers`` for the nominal case, else with the case's name appended."""
    if case == "nominal":
        return "bench_mpc_solvers"
    word = case.replace("+", " plus").replace("-", " minus").replace("%", " ")
    return "bench_mpc_solvers_" + "_".join("".join(ch if ch.isalnum() else " " for ch in word).split())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--flight", type=float, default=4.0, help="seconds flown and solved at every update")
    ap.add_argument("--duration", type=float, default=20.0, help="plan length [s]")
    ap.add_argument("--target", type=float, default=14.7, help="final altitude [m]")
    ap.add_argument("--case", default="nominal", help="tracking case flown (bench_mpc's names)")
    ap.add_argument("--cache", default=os.path.join(tempfile.gettempdir(), "ornithopter-ocp-bench-mpc-solvers"),
                    help="folder of the -O1 Jacobian library")
    args = ap.parse_args(argv)
    os.environ.setdefault("ORNITHOPTER_OCP_BACKGROUND_COMPILE", "0")  # no gcc competing with the timed loops
    tee = _Tee(sys.stdout)
    sys.stdout = tee
    try:
        code = run(args)
    finally:
        sys.stdout = tee.stream
    atomic_write_text(RESULTS / f"{result_name(args.case)}_output.txt", "".join(tee.parts))
    return code


def solver_row(label: str, rows: list[dict], u, u_rti, u_ref) -> dict:
    """One fatrop solver's table row from its per-update results."""
    it = np.array([r["iterations"] for r in rows])
    wall = np.array([r["wall_s"] for r in rows])
    fat = np.array([r["fatrop_s"] for r in rows])
    return {"solver": label, "time": summary(wall), "iterations_median": float(np.median(it)),
            "iterations_max": int(it.max()), "converged": int(sum(r["success"] for r in rows)),
            "non_finite": int(np.count_nonzero(~np.isfinite(u))), "fatrop_total": summary(fat),
            "linear_algebra": summary([r["linear_algebra_s"] for r in rows]),
            "evaluations": summary([r["evaluations_s"] for r in rows]), "after_fatrop": summary(wall - fat),
            "vs_rti": diff_summary(u, u_rti), "vs_converged": diff_summary(u, u_ref)}


def print_table(rows: list[dict]) -> None:
    print(f"\n{'solver':<42} {'median ms':>9} {'p95 ms':>8} {'max ms':>8} {'iter':>7} {'|u - u_RTI| rad':>19} "
          f"{'|u - u_conv| rad':>19}  notes")
    for r in rows:
        t, vr, vc = r["time"], r["vs_rti"], r["vs_converged"]
        it = f"{r['iterations_median']:g}/{r['iterations_max']}"
        note = (f"of which the HPIPM QP: median {r['qp']['median_s'] * 1e3:.2f} ms, p95 {r['qp']['p95_s'] * 1e3:.2f} ms"
                if "qp" in r else f"converged {r['converged']}/{t['updates']}, non-finite {r['non_finite']}")
        print(f"{r['solver']:<42} {t['median_s'] * 1e3:9.2f} {t['p95_s'] * 1e3:8.2f} {t['max_s'] * 1e3:8.2f} {it:>7} "
              f"{vr['median_rad']:8.1e} / {vr['max_rad']:7.1e} {vc['median_rad']:8.1e} / {vc['max_rad']:7.1e}  {note}")
    print("  iter: fatrop's count, median/largest; |u - ...|: the first command's distance, median / largest over the "
          "updates (u_conv: fatrop converged to 1e-8)")
    for r in (r for r in rows if "fatrop_total" in r):
        print(f"  {r['solver']:<40} median: fatrop {r['fatrop_total']['median_s'] * 1e3:.2f} ms, of which its linear "
              f"algebra {r['linear_algebra']['median_s'] * 1e3:.3f} ms and the function evaluations "
              f"{r['evaluations']['median_s'] * 1e3:.2f} ms; after fatrop returns "
              f"{r['after_fatrop']['median_s'] * 1e3:.2f} ms (CasADi's nlp_grad, the arguments, the shift)")


def run(args) -> int:
    t_script = time.perf_counter()
    print("command: python benchmarks/bench_mpc_solvers.py " + shlex.join(sys.argv[1:]))
    m = header("bench_mpc_solvers")
    scen = load_scenario()
    model = oo.build_model(scen.vehicle())
    trim = paper_trim(model, scen, search_others=False)
    setup, t_setup = timed(lambda: predictive_setup(model, trim, target_altitude=args.target, duration=args.duration))
    cases = {c.name: c for c in default_cases(0.10, 0.005, Gust(1.0, 0.5, 1.0))}
    if args.case not in cases:
        raise SystemExit(f"--case {args.case!r}; expected one of {list(cases)}")
    case = cases[args.case]
    dt = setup.model.period_of(setup.trim.p) / setup.settings.updates_per_beat
    K = round(min(args.flight, setup.duration) / dt)
    print(f"setup (servo trim, plan, periodic LQR, Riccati along the plan): {t_setup:.1f} s; {setup.settings}")
    print(f"flight: case {case.name!r}, the first {K * dt:g} s of the {setup.duration:g} s plan ({K} updates of "
          f"{dt * 1e3:.4f} ms; horizon {setup.settings.intervals} intervals, one wingbeat of "
          f"{setup.trim.period_s:g} s)")

    (ctrl, xs, u_rti, t_rti, t_qp, h_end), t_fly = timed(lambda: fly_rti(setup, case, K))
    print(f"RTI-HPIPM flight: {t_fly:.1f} s wall; altitude at {K * dt:g} s {h_end:.4f} m (plan "
          f"{float(setup.reference_altitude([K * dt])[0]):.4f} m); QP failures {ctrl.failures}")

    jac_lib, t_lib = jacobian_library(setup.model, args.cache)
    print(f"fatrop's Jacobian library: {jac_lib.message} (flags {' '.join(jac_lib.flags)}; this step {t_lib:.1f} s, "
          f"of which gcc {jac_lib.compile_time_s:.1f} s)")
    if not jac_lib.compiled:
        print("  warning: no compiled Jacobian library: the CasADi virtual machine evaluates the Jacobians")
    jm = _JacobianModel(setup.model, jac_lib)
    solvers, t_build = timed(lambda: [FatropHorizon(ctrl, jm, opts, "mpc_fatrop_" + key.replace("-", "_"),
                                                    plan_jacobians=key.endswith("plan_jacobians"))
                                      for _, key, opts in FATROP])
    ref = solvers[0]
    print(f"fatrop NLPs: {ref.nv} unknowns, {ref.nlp['g'].numel()} constraints; built in {t_build:.2f} s (nlpsol "
          f"{' + '.join(f'{s.nlpsol_s:.2f}' for s in solvers)} s); options:")
    for (label, _, opts) in FATROP:
        print(f"  {label}: {opts}")

    per = [[] for _ in solvers]
    check_at = set(np.linspace(0, K - 1, CHECKS).round().astype(int).tolist())
    checks = []
    replay, replay_qp = timed_controller(setup)  # the RTI again at the same states, interleaved with fatrop
    u_replay = []
    tic = time.perf_counter()
    for k in range(K):
        u_replay.append(replay.update(k, xs[k]))
        for i, s in enumerate(solvers):
            row = s.update(k, xs[k])
            if i == 0 and k in check_at and np.isfinite(row["u"]):
                checks.append({"update": k, "converged": row["success"],
                               "du_rad": sqp_step_check(ctrl, k, xs[k], row["X"], row["U"])})
            row.pop("X")
            row.pop("U")
            per[i].append(row)
    t_fatrop = time.perf_counter() - tic
    la = os.getloadavg()
    u_replay = np.array(u_replay)
    print(f"fatrop at the {K} states, each update after the RTI's replay: {t_fatrop:.1f} s wall (every solver, the "
          f"checks); load average now {la[0]:.2f} {la[1]:.2f} {la[2]:.2f}; the replayed RTI's commands differ from "
          f"the flight's by at most {np.max(np.abs(u_replay - u_rti)):.1e} rad")
    us = [np.array([r["u"] for r in rows]) for rows in per]
    u_ref = us[0]

    def rti_row(label, times, qp, u, failures):
        return {"solver": label, "time": summary(times), "qp": summary(qp), "iterations_median": 1.0,
                "iterations_max": 1, "vs_rti": diff_summary(u, u_rti), "vs_converged": diff_summary(u, u_ref),
                "qp_failures": failures}

    rti = rti_row("RTI-HPIPM, replayed beside fatrop", replay.times, replay_qp[:len(replay.times)], u_replay,
                  replay.failures)
    rows = [rti, *[solver_row(label, p, u, u_rti, u_ref) for (label, _, _), p, u in zip(FATROP, per, us, strict=True)],
            rti_row("RTI-HPIPM, in the flight", t_rti, t_qp, u_rti, ctrl.failures)]
    print_table(rows)
    done = [c["du_rad"] for c in checks if c["converged"]]
    print(f"the converged point is the controller's OCP's: one SQP step of the library's HPIPM QP with the Jacobians "
          f"at fatrop's solution (tolerance 1e-8) moves the first command by at most "
          f"{max(done) if done else float('nan'):.1e} rad at the {len(done)} of {len(checks)} checked updates where "
          f"fatrop converged (HPIPM's own tolerances)"
          + ("" if len(done) == len(checks) else
             f"; by {max(c['du_rad'] for c in checks if not c['converged']):.1e} rad where it stopped short"))
    fat_rows = rows[1:-1]

    interval, beat = float(ctrl.dt), float(ctrl.T)
    base = rti["time"]["median_s"]
    fastest = min([rti, *fat_rows], key=lambda r: r["time"]["median_s"])
    ratios = {r["solver"]: r["time"]["median_s"] / base for r in fat_rows}
    conv = [r for r in fat_rows if "converged" in r["solver"]]
    fit = "; ".join(f"{r['solver'].split('(')[-1].rstrip(')')}: median {r['time']['median_s'] * 1e3:.1f} ms, p95 "
                    f"{r['time']['p95_s'] * 1e3:.1f} ms, largest {r['time']['max_s'] * 1e3:.1f} ms -> update interval "
                    f"{fits(r['time']['max_s'], interval)} (median {fits(r['time']['median_s'], interval)}), wingbeat "
                    f"{fits(r['time']['max_s'], beat)} (median {fits(r['time']['median_s'], beat)})" for r in conv)
    print(f"\nverdict: {fastest['solver']} is the fastest per update (median "
          f"{fastest['time']['median_s'] * 1e3:.2f} ms); "
          + f"median update time / the replayed RTI-HPIPM's ({base * 1e3:.2f} ms): "
          + "; ".join(f"{name.removeprefix('fatrop, ')} {x:.1f}x" for name, x in ratios.items())
          + ". Converged fatrop against the update "
            f"interval ({interval * 1e3:.2f} ms) and a wingbeat ({beat * 1e3:.0f} ms), largest (and median): {fit}")
    c8, c6, one, frozen = (r["time"] for r in fat_rows)
    targets = [target_line("RTI-HPIPM update, median < update interval", base, interval, " s"),
               target_line("fatrop converged (1e-8), median < update interval", c8["median_s"], interval, " s"),
               target_line("fatrop converged (1e-6), median < update interval", c6["median_s"], interval, " s"),
               target_line("fatrop converged (1e-8), largest < one wingbeat", c8["max_s"], beat, " s"),
               target_line("fatrop max_iter 1, median < update interval", one["median_s"], interval, " s"),
               target_line("fatrop max_iter 1, plan's Jacobians, median < update interval", frozen["median_s"],
                           interval, " s"),
               target_line("fastest fatrop / RTI-HPIPM update time, median", min(ratios.values()), 1.0, "", rel="<")]
    total = time.perf_counter() - t_script
    print(f"total benchmark time {total:.0f} s")
    write_results(result_name(case.name), {
        "machine": m, "duration_s": setup.duration, "target_altitude_m": args.target, "case": case.to_json(),
        "flight_s": K * dt, "updates": K, "update_interval_s": interval, "wingbeat_s": beat, "setup_s": t_setup,
        "settings": setup.settings.to_json(), "fatrop_options": {key: opts for _, key, opts in FATROP},
        "jacobian_library": {"message": jac_lib.message, "flags": list(jac_lib.flags), "step_s": t_lib,
                             "gcc_s": jac_lib.compile_time_s, "cached": jac_lib.cached},
        "fatrop_build_s": t_build, "rti_flight_wall_s": t_fly, "fatrop_wall_s": t_fatrop, "rows": rows,
        "sqp_step_checks": checks, "ratios_to_rti": ratios, "fastest": fastest["solver"], "targets": targets,
        "total_s": total,
        "per_update": {"rti_s": t_rti, "rti_qp_s": t_qp, "u_rti": u_rti,
                       **{key: {f: [r[f] for r in p] for f in ("u", "wall_s", "iterations", "return_flag")}
                          for (_, key, _), p in zip(FATROP, per, strict=True)}}})
    return 0


if __name__ == "__main__":
    sys.exit(main())
