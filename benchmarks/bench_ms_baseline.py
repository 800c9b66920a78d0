"""The vehicle's periodic orbit over a tail-pitch scan: the package's repeated ``oo.periodic_orbit`` (collocation,
Newton, CVODES verification) against a multiple-shooting Levenberg-Marquardt baseline (the method of multiflap,
:mod:`ms_lm`), on the same vehicle, the same orbits and the same starting guess, in one run on this machine.

The problem (what the package solves for a fixed tail pitch): the shipped vehicle
(``oo.build_model(oo.load_vehicle())``) at the paper trim's parameters (``oo.trim(model,
tail_pitch=radians(9.6), altitude=10.5, guess_speed=8.0)``), the tail pitch held at each value of
:data:`SCAN_DEG`; the forced orbit at the flapping period T = 1 / frequency in which the periodic states
(theta, u, w, q) repeat, the cyclic states x_E and z_E drift as they will (nothing depends on them: the
vehicle climbs or sinks away from 9.6 deg, its speed settles where it does). As a plain ODE: the periodic
states, ``xdot = flow(t, (0, -altitude, x), tail_pitch, p)`` restricted to them, the tail pitch its parameter.

Starting guess, the same for both: the paper trim's periodic states scaled by :data:`GUESS_SCALE`; the first
guess of each method is the flight of one period from it (``periodic_orbit(..., transient=0)``; multiflap's
points spread along the same flight).

Package: ``oo.periodic_orbit(ode, x_guess, period=T, p=[tail_pitch], transient=0)`` with the ODE calling the
model's compiled flow (built with the model, outside the timing); the first call after ``clear_engines()``
(it builds the collocation problems, the solvers and the integrators) and the repeated calls on the other tail
pitches (the engine kept by the ODE's content), :data:`ROUNDS` rounds, the medians reported.

Baseline: :class:`ms_lm.MultipleShooting`, N segments (N + 1 points) per period for each N of
:data:`SEGMENTS` (40 = the package's collocation intervals, the same mesh meaning; fewer, which this orbit
prefers, down to multiflap's default of M = 2 points, N = 1), the (d + d^2) variational system compiled to C, CVODES (Adams) at the loosest tolerance of
:data:`INTEG_TOLS` at which every orbit of the scan passes the accuracy below (the scan at that tolerance is
the one timed); LM until max |E| < :data:`LM_TOL`.
Built (and compiled) once outside the timing; a solve is timed from the guess to convergence.

Accuracy, the same for both: the package's own verification (``Reintegrator`` of the vehicle's periodic system,
CVODES at rtol = atol = 1e-12 over one period of all six states) gives max |x(T) - x(0)| of the periodic
states, at most :data:`PERIODICITY_TOL`; the two orbits' start states are compared.

Targets: repeated ``periodic_orbit`` at least :data:`FIRST_RATIO` x faster than the first call, at least
:data:`BASELINE_RATIO` x faster than the fastest multiple-shooting baseline (time per orbit, medians).

Run as ``python benchmarks/bench_ms_baseline.py [--rounds 2]`` (about two minutes; the compile of the variational
system, about 10 s, and the tolerance search included); writes ``benchmarks/results/bench_ms_baseline.json``.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time

import casadi as ca
import numpy as np
from _common import header, stats, target_line, timed, write_results
from ms_lm import MultipleShooting

import ornithopter_ocp as oo
from ornithopter_ocp.core.parallel import map_threads
from ornithopter_ocp.periodic.ode_system import clear_engines
from ornithopter_ocp.periodic.refine import PERIODICITY_TOL
from ornithopter_ocp.periodic.reintegrate import Reintegrator

SCAN_DEG = (9.0, 9.2, 9.4, 9.6, 9.8, 10.0, 10.2)
ALTITUDE = 10.5
GUESS_SCALE = 1.05
SEGMENTS = (40, 10, 4, 2, 1)
INTEG_TOLS = tuple(10.0**-k for k in range(8, 13))
LM_TOL = 0.1 * PERIODICITY_TOL
ROUNDS = 2
FIRST_RATIO = 4.0
BASELINE_RATIO = 10.0


def reduced_ode(model, p, fn: ca.Function, sym) -> ca.Function:
    """``ode(t, x_periodic, [tail_pitch]) -> xdot_periodic`` of ``fn`` (the model's flow or its compiled copy),
    the cyclic states at (0, -altitude), the other parameters fixed at ``p``."""
    d = model.description
    per = d.indices("states", d.periodic_states)
    t, x, delta = sym("t"), sym("x", len(per)), sym("p", 1)
    full = [None] * model.nx
    for name, v in model.position_start(ALTITUDE).items():
        full[d.index("states", name)] = v
    for k, i in enumerate(per):
        full[i] = x[k]
    xdot = fn(t, ca.vertcat(*full), delta, ca.DM(p))[0]
    return ca.Function("vehicle_periodic_states", [t, x, delta], [xdot[per]], ["t", "x", "p"], ["xdot"])


class Check:
    """The package's verification of a start state: CVODES over one period of the full vehicle."""

    def __init__(self, model, p):
        d = model.description
        self.model, self.p = model, np.asarray(p, float)
        self.per = d.indices("states", d.periodic_states)
        self.reint = Reintegrator(model.periodic_system(), ("airspeed", "climb_rate"))

    def __call__(self, x_periodic, tail_pitch: float) -> dict:
        x0 = np.zeros(self.model.nx)
        for name, v in self.model.position_start(ALTITUDE).items():
            x0[self.model.description.index("states", name)] = v
        x0[self.per] = x_periodic
        xT, means = self.reint(x0, np.concatenate([self.p, [tail_pitch]]), self.model.period_of(self.p))
        return {"periodicity": float(np.max(np.abs(xT[self.per] - x0[self.per]))), **means}


def library_scan(ode, T, x_guess, rounds: int) -> dict:
    """Each round: the first call after ``clear_engines()`` (the engine built) and the repeated calls over the rest
    of the scan."""
    rad = [math.radians(v) for v in SCAN_DEG]
    firsts, times, orbits, each = [], [], {}, {}
    for _ in range(rounds):
        clear_engines()
        for k, (deg, r) in enumerate(zip(SCAN_DEG, rad)):
            orbit, dt = timed(lambda r=r: oo.periodic_orbit(ode, x_guess, period=T, p=[r], transient=0.0))
            (firsts if k == 0 else times).append(dt)
            orbits.setdefault(deg, orbit)
            each.setdefault(deg, dt)
    return {"first": orbits[SCAN_DEG[0]], "first_s": statistics.median(firsts), "first_all_s": firsts,
            "repeated": stats(times), "orbits": orbits, "each_s": each}


def baseline(ode, T, N: int, x_guess, check: Check) -> dict:
    """The multiple-shooting LM baseline with N segments over the scan, at the loosest CVODES tolerance of
    :data:`INTEG_TOLS` at which every orbit of the scan passes the accuracy (the scan of that tolerance timed)."""
    build = 0.0
    for tol in INTEG_TOLS:
        ms, dt = timed(lambda tol=tol: MultipleShooting(ode, T, N, rtol=tol, atol=tol, threads=map_threads()))
        build += dt
        first = ms.solve(x_guess, [math.radians(SCAN_DEG[0])], tol=LM_TOL)
        if check(first.x0, math.radians(SCAN_DEG[0]))["periodicity"] > PERIODICITY_TOL:  # the scan would fail too
            print(f"    N = {N:2d}, CVODES tol {tol:.0e}: the first orbit misses the accuracy", flush=True)
            continue
        results = {deg: ms.solve(x_guess, [math.radians(deg)], tol=LM_TOL) for deg in SCAN_DEG}
        worst = max(check(r.x0, math.radians(deg))["periodicity"] for deg, r in results.items())
        its = [r.iterations for r in results.values()]
        print(f"    N = {N:2d}, CVODES tol {tol:.0e}: LM iterations {min(its)}-{max(its)}, median "
              f"{statistics.median([r.time_s for r in results.values()]):.3f} s per orbit, worst re-integrated "
              f"periodicity {worst:.1e}", flush=True)
        if all(r.success for r in results.values()) and worst <= PERIODICITY_TOL:
            return {"segments": N, "accuracy_reached": True, "tol": tol, "build_s": build, "results": results,
                    "per_orbit": stats([results[d].time_s for d in SCAN_DEG])}
    return {"segments": N, "accuracy_reached": False, "build_s": build}


def compare(lib: dict, base: dict, check: Check) -> tuple[list, bool]:
    """Per tail pitch: both methods' re-integration residuals and the difference of their start states."""
    rows, ok = [], True
    for deg in SCAN_DEG:
        o, r = lib["orbits"][deg], base["results"][deg]
        a_lib, a_ms = check(o.x0, math.radians(deg)), check(r.x0, math.radians(deg))
        diff = float(np.max(np.abs(o.x0 - r.x0)))
        ok &= o.success and r.success and max(a_lib["periodicity"], a_ms["periodicity"]) <= PERIODICITY_TOL
        rows.append({"tail_pitch_deg": deg, "library_time_s": lib["each_s"][deg], "airspeed_mps": a_lib["airspeed"], "climb_rate_mps": a_lib["climb_rate"],
                     "library_periodicity": a_lib["periodicity"], "library_newton_iterations": o.record.iterations,
                     "library_intervals": o.mesh.intervals, "baseline_periodicity": a_ms["periodicity"],
                     "baseline_lm_iterations": r.iterations, "baseline_time_s": r.time_s, "x0_difference": diff})
    return rows, bool(ok)


def table(lib: dict, out: dict) -> None:
    """Per tail pitch: the orbit's mean airspeed and climb rate, the package's Newton iterations and time (first
    round), each baseline's LM iterations and time."""
    print(f"  {'tail deg':>8} {'airspeed':>8} {'climb':>7} {'pkg it':>6} {'pkg ms':>6}" +
          "".join(f" {'N=' + str(N) + ' it':>8} {'s':>6}" for N in out))
    for i, deg in enumerate(SCAN_DEG):
        if not out:
            break
        r0 = next(iter(out.values()))["orbits"][i]
        print(f"  {deg:8.1f} {r0['airspeed_mps']:8.4f} {r0['climb_rate_mps']:7.3f} "
              f"{r0['library_newton_iterations']:6d} {lib['each_s'][deg] * 1e3:6.0f}"
              + "".join(f" {o['orbits'][i]['baseline_lm_iterations']:8d} {o['orbits'][i]['baseline_time_s']:6.3f}"
                        for o in out.values()))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=ROUNDS, help="rounds of the package's repeated calls")
    args = ap.parse_args(argv)
    t_script = time.perf_counter()
    mach = header("bench_ms_baseline")
    model = oo.build_model(oo.load_vehicle())
    trim = oo.trim(model, tail_pitch=math.radians(9.6), altitude=ALTITUDE, guess_speed=8.0)
    p, T = trim.p, model.period_of(trim.p)
    d = model.description
    x_guess = GUESS_SCALE * trim.x0[d.indices("states", d.periodic_states)]
    comp = model.compiled_flow()
    fast = comp.function if comp.compiled else model.flow
    lib_ode, ms_ode = reduced_ode(model, p, fast, ca.MX.sym), reduced_ode(model, p, model.flow, ca.SX.sym)
    check = Check(model, p)
    print(f"paper trim: tail pitch {math.degrees(trim.tail_pitch):.4f} deg, {trim.means['airspeed']:.4f} m/s, "
          f"period {T:g} s; guess: its periodic states x {GUESS_SCALE:g}; scan {SCAN_DEG[0]:g} ... "
          f"{SCAN_DEG[-1]:g} deg ({len(SCAN_DEG)} orbits); flow {'compiled' if comp.compiled else 'SX'}, the "
          f"baseline's segments mapped on {map_threads()} threads (the package's collocation points serially); "
          f"accuracy: re-integrated periodicity <= {PERIODICITY_TOL:g}")

    lib = library_scan(lib_ode, T, x_guess, args.rounds)
    med = lib["repeated"]["median_s"]
    print(f"package periodic_orbit: first call median {lib['first_s'] * 1e3:.0f} ms (build "
          f"{lib['first'].record.build_time_s * 1e3:.0f} ms), repeated median {med * 1e3:.0f} ms (best "
          f"{lib['repeated']['best_s'] * 1e3:.0f} ms, {lib['repeated']['runs']} calls): "
          f"{lib['first_s'] / med:.1f}x", flush=True)

    print("multiple-shooting Levenberg-Marquardt baseline (the scan at each tolerance until all orbits pass):")
    bases = [baseline(ms_ode, T, N, x_guess, check) for N in SEGMENTS]
    failed, out = [], {}
    for b in bases:
        N = b["segments"]
        if not b["accuracy_reached"]:
            print(f"  N = {N}: accuracy not reached at any tolerance")
            failed.append(f"baseline N={N}")
            continue
        rows, ok = compare(lib, b, check)
        if not ok:
            failed.append(f"scan N={N}")
        its = [r["baseline_lm_iterations"] for r in rows]
        b["ratio"] = b["per_orbit"]["median_s"] / med
        print(f"  N = {N:2d} (tol {b['tol']:.0e}): median {b['per_orbit']['median_s']:.3f} s per orbit, LM iterations "
              f"{min(its)}-{max(its)} (median {statistics.median(its):g}); baseline / package repeated "
              f"{b['ratio']:.1f}x; worst re-integrated periodicity: package "
              f"{max(r['library_periodicity'] for r in rows):.1e}, baseline "
              f"{max(r['baseline_periodicity'] for r in rows):.1e}; max |x0 difference| "
              f"{max(r['x0_difference'] for r in rows):.1e}; all verified {ok}")
        out[N] = {"tol": b["tol"], "build_s": b["build_s"], "per_orbit": b["per_orbit"], "ratio": b["ratio"],
                  "all_verified": ok, "orbits": rows}
    table(lib, out)
    fastest = min(out, key=lambda N: out[N]["per_orbit"]["median_s"]) if out else None
    ratio = out[fastest]["ratio"] if out else float("nan")
    targets = [target_line("repeated periodic_orbit, vehicle: first / repeated", lib["first_s"] / med, FIRST_RATIO,
                           "x", rel=">="),
               target_line(f"MS-LM baseline (fastest, N={fastest}) / repeated periodic_orbit", ratio, BASELINE_RATIO,
                           "x", rel=">=")]
    if SEGMENTS[0] in out and fastest != SEGMENTS[0]:
        targets.append(target_line(f"MS-LM baseline (N={SEGMENTS[0]}, the package's intervals) / repeated",
                                   out[SEGMENTS[0]]["ratio"], BASELINE_RATIO, "x", rel=">="))
    if failed:
        print(f"accuracy NOT reached by: {', '.join(failed)}")
    total = time.perf_counter() - t_script
    print(f"total benchmark time {total:.0f} s")
    write_results("bench_ms_baseline", {
        "benchmark": "bench_ms_baseline", "machine": mach, "scan_deg": list(SCAN_DEG), "period_s": T,
        "guess_scale": GUESS_SCALE, "accuracy_required": PERIODICITY_TOL, "lm_tol": LM_TOL,
        "library": {"first_s": lib["first_s"], "first_all_s": lib["first_all_s"], "first_build_s": lib["first"].record.build_time_s,
                    "first_intervals": lib["first"].mesh.intervals, "repeated": lib["repeated"],
                    "ratio_first_repeated": lib["first_s"] / med},
        "baselines": {str(N): v for N, v in out.items()}, "fastest_baseline_segments": fastest,
        "ratio_baseline_repeated": ratio, "targets": targets, "accuracy_failures": failed, "total_time_s": total})
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
