"""Altitude-change planning: the optimal tail-pitch schedule from a trim orbit to the same orbit at another
altitude, in seconds, for climbs and descents and horizons of many wingbeats.

:class:`Planner` builds the NLP of :mod:`~ornithopter_ocp.control.planner.nlp` once for a trim, a number of
wingbeats and a mesh, and solves it for any target altitude (warm-started from the previous plan scaled
to the new altitude change, the natural use in a loop: measured on 160 wingbeats, 14.7 -> 17 -> 14.7 -> 12
-> 8 -> 15.2 m in 7-11 iterations each; the previous plan unscaled failed every jump after the first). IPOPT with MUMPS; one progress line per block of iterations; a Ctrl-C stops at once
(``KeyboardInterrupt``), with no fallback strategy and no result. The Hessian of the Lagrangian is exact (:mod:`~ornithopter_ocp.control.planner.hessian`). Every plan is
re-flown independently with CVODES (the schedule, linear between the beat knots,
from the trim's start state): the plan succeeds only when the re-flight ends within ``altitude_tol`` of the
target and back on the trim orbit (periodic states within ``orbit_tol``).
"""

from __future__ import annotations

import math
import sys
import time
import warnings
from collections import OrderedDict

import casadi as ca
import numpy as np

from ...analysis.trim_result import TrimResult
from ...core.interrupts import interruptible
from ...core.record import SolveRecord
from ...core.solver import IPOPT_DEFAULTS, SolverError
from ...periodic.linearize import beat_map, interval_maps
from .guess import collocated_deviation, lq_knots
from .hessian import PlannerHessian
from .jacobian import constraints_with_jacobian
from .nlp import PlannerNlp, PlannerSettings
from .progress import IpoptProgress
from .reach import reach_advice, steady_climb_rates
from .result import PlanResult
from .verification import ALTITUDE_TOL, ORBIT_TOL, plan_result, reflown

__all__ = ["PlanError", "PlanResult", "Planner", "plan_altitude_change", "PlannerSettings", "ALTITUDE_TOL",
           "ORBIT_TOL", "min_beats", "cached_planner", "PLANNER_CACHE_SIZE", "PLANNER_CACHE_BEATS"]

#: planners kept per model by :func:`cached_planner`, the most recent first ...
PLANNER_CACHE_SIZE = 4
#: ... with at most this many wingbeats together (measured: 63 MB for 160 wingbeats, 111 MB for 320)
PLANNER_CACHE_BEATS = 640


def min_beats(model) -> int:
    """The fewest wingbeats of a plan: one free tail-pitch knot per end condition (the periodic states and the
    altitude), the first and last knots being the trim's.

    Parameters
    ----------
    model : Model
        The planar model (with or without its tail servo).
    """
    return len(model.description.periodic_states) + 2


class PlanError(SolverError):
    """No verified plan (IPOPT status, iterations, worst residuals of the failed solve, the result, advice).

    Examples
    --------
    >>> import math
    >>> import ornithopter_ocp as oo
    >>> model = oo.build_model(oo.load_vehicle())          # the shipped Cybird-P1 vehicle
    >>> trim = oo.trim(model, tail_pitch=math.radians(9.6), altitude=10.5, guess_speed=8.0)
    >>> try:
    ...     plan = oo.plan_altitude_change(model, trim, target_altitude=60.0, duration=1.0, progress=None)
    ... except oo.PlanError as error:
    ...     print(error)                                    # why, and the climb rates the vehicle can reach
    """


class Planner:
    """An altitude-change NLP built once for a trim and a horizon, solved for any target altitude.

    Parameters
    ----------
    model : Model
    trim : TrimResult
        A verified trim (the start and end orbit; its start altitude is the start of the manoeuvre).
    beats : int
        Wingbeats of the horizon (the end has the start's flapping phase).
    settings : PlannerSettings
    ipopt_options : dict, optional
    progress : file or None
        Where the progress lines go (stderr by default; None: silent).
    progress_every : int
        Iterations per progress line.

    Examples
    --------
    >>> import math
    >>> import ornithopter_ocp as oo
    >>> model = oo.build_model(oo.load_vehicle())          # the shipped Cybird-P1 vehicle
    >>> trim = oo.trim(model, tail_pitch=math.radians(9.6), altitude=10.5, guess_speed=8.0)
    >>> planner = oo.Planner(model, trim, beats=40)         # 40 wingbeats = 5 s at 8 Hz
    >>> first = planner.solve(11.0)
    >>> second = planner.solve(11.5)                        # the same NLP, warm-started
    """

    def __init__(self, model, trim, beats: int, settings: PlannerSettings = PlannerSettings(), *,
                 ipopt_options: dict | None = None, progress=sys.stderr, progress_every: int = 5):
        if not getattr(trim, "success", False):
            raise ValueError("trim is not verified (success=False); expected a verified trim to plan from")
        if isinstance(beats, bool) or not isinstance(beats, (int, np.integer)) or not 1 <= beats <= 4000:
            raise ValueError(f"beats = {beats!r}; expected an integer number of wingbeats in [1, 4000]")
        fewest = min_beats(model)
        if beats < fewest:  # refused before anything is built: IPOPT would stop at once, over-determined
            raise ValueError(f"beats = {beats}: {beats - 1} free tail-pitch knots for {fewest - 1} end conditions "
                             f"(the periodic states and the altitude); expected at least {fewest} wingbeats "
                             f"({fewest * trim.period_s:g} s)")
        t0 = time.perf_counter()
        settings = settings.for_vehicle(model.vehicle)  # the rate limit of the vehicle's tail servo by default
        self.nlp = nlp = PlannerNlp(model, trim, int(beats), settings)
        self.g_fun, self.jacobian = constraints_with_jacobian(nlp, model.compiled_jacobian().function)
        g = self.g_fun(nlp.z, nlp.par)
        self.lbg, self.ubg = nlp.lbg, nlp.ubg
        self.groups = dict(nlp.groups)
        comp = model.compiled_hessian()
        self.hessian = PlannerHessian(nlp, comp.function, g.numel())  # the exact Hessian of the Lagrangian
        hess = self.hessian
        self.progress = IpoptProgress("planner_progress", nlp.z.numel(), g.numel(), self.lbg, self.ubg,
                                  progress_every, progress)
        # MUMPS' automatic ordering: METIS (the trims' choice) gave 10x slower and unreliable steps here
        # from the LQ guess the barrier starts small and decreases monotonically (measured: 9-10 iterations
        # against 14-24 with the adaptive strategy from mu = 0.1; from mu = 1e-7 rather than 1e-5, 8 against 9 for
        # 20 s to 14.7 m, 9 against 10 for 20 s to 8 m, 7 against 10 for 5 s to 11 m, 8 for 40 s either way, the
        # knots within 6e-5 deg); feasible plans converge in under 20 iterations, so 50 is a generous cap that
        # makes an unreachable target fail in seconds, not minutes
        opts = dict(IPOPT_DEFAULTS, mumps_pivot_order=7, tol=1e-6, constr_viol_tol=1e-8, acceptable_tol=1e-4,
                    max_iter=50, mu_strategy="monotone", mu_init=1e-7)
        opts.update(ipopt_options or {})
        self.solver = ca.nlpsol("planner", "ipopt", {"x": nlp.z, "p": nlp.par, "f": nlp.f_scaled, "g": g},
                                {"ipopt": opts, "print_time": False, "error_on_fail": False, "hess_lag": hess,
                                 "iteration_callback": self.progress})
        self.lbx, self.ubx = nlp.bounds()
        self.model, self.trim, self.beats, self.settings = model, trim, int(beats), settings
        self.build_time_s = time.perf_counter() - t0
        self._warm: tuple | None = None
        self._beat_map = None

    @property
    def duration(self) -> float:
        """Horizon [s]."""
        return self.beats * self.trim.period_s

    def start_vector(self) -> np.ndarray:
        """The trim itself: no deviation, the trim tail pitch, no overshoot."""
        nlp = self.nlp
        return np.concatenate([np.zeros(nlp.ny), np.full(nlp.nk, nlp.dtrim), np.zeros(self.beats)])

    def linear_guess(self, target_altitude: float) -> np.ndarray:
        """Initial guess from the linearisation: the knots of the equality-constrained LQ problem on the
        wingbeat map of the trim orbit (:mod:`~ornithopter_ocp.periodic.linearize`), clipped to the bounds, and the
        deviation that satisfies this mesh's collocation equations for them
        (:mod:`~ornithopter_ocp.control.planner.guess`).

        Parameters
        ----------
        target_altitude : float
            [m].
        """
        nlp = self.nlp
        if self._beat_map is None:
            self._beat_map = beat_map(interval_maps(self.model, self.trim))
        knots = lq_knots(self.model, self.trim, nlp, self._beat_map, target_altitude, self.lbx, self.ubx)
        Y = collocated_deviation(self, knots, target_altitude)
        h_beats = -(nlp.X_ref[nlp.iz_full, nlp.beat_nodes] + Y[nlp.iz, nlp.beat_nodes])
        sign = 1.0 if target_altitude >= float(self.model.altitude_of(self.trim.x0)) else -1.0
        slack = np.maximum(sign * (h_beats - target_altitude), 0.0)
        return np.concatenate([Y.T.ravel(), knots, slack])

    def solve(self, target_altitude: float, *, warm: bool = True, verify: bool = True,
              raise_on_failure: bool = True) -> PlanResult:
        """The optimal plan to ``target_altitude`` [m] (a climb or a descent).

        Parameters
        ----------
        target_altitude : float
            [m].
        warm : bool
            Start from this planner's previous converged plan, scaled to this altitude change, when there is
            one (and, should that solve fail, once more from the linearisation's guess).
        verify : bool
            Re-fly the schedule with CVODES (the checks of the result).
        raise_on_failure : bool
            Raise :class:`PlanError` when IPOPT fails or the re-flight misses.
        """
        if not (isinstance(target_altitude, (int, float, np.floating)) and math.isfinite(target_altitude)):
            raise ValueError(f"target_altitude = {target_altitude!r}; expected a finite altitude [m]")
        h0 = float(self.model.altitude_of(self.trim.x0))
        target = float(target_altitude)
        x0 = self._scaled_warm_start(target, h0) if warm else None
        z, sol, st, dt = self._ipopt(x0 if x0 is not None else self.linear_guess(target), target, h0)
        status = st.get("return_status", "unknown")
        iterations = int(st.get("iter_count", 0))
        if x0 is not None and status not in ("Solve_Succeeded", "Solved_To_Acceptable_Level"):
            # the previous plan, scaled, was not close enough: once more from the linearisation's guess
            z, sol, st, dt2 = self._ipopt(self.linear_guess(target), target, h0)
            status, dt = st.get("return_status", "unknown"), dt + dt2
            iterations += int(st.get("iter_count", 0))
        g = np.asarray(sol["g"], float).ravel()
        viol = np.maximum(np.maximum(self.lbg - g, g - self.ubg), 0.0)
        residuals = {k: float(viol[s].max()) for k, s in self.groups.items() if viol[s].size}
        converged = status in ("Solve_Succeeded", "Solved_To_Acceptable_Level") and bool(np.all(np.isfinite(z)))
        if converged:
            self._warm = (z, target)
        record = SolveRecord(converged=converged, status=status, method="ipopt (MUMPS, exact Hessian)",
                             iterations=iterations, solve_time_s=dt, build_time_s=self.build_time_s,
                             residuals=residuals)
        result = self._result(z, float(self.nlp.f_fun(z)), record, target, h0)
        if converged and verify:
            result = self._verified(result)
        if not result.success and raise_on_failure:
            raise PlanError(f"altitude change {h0:g} -> {target_altitude:g} m in {self.duration:g} s "
                            f"({self.beats} wingbeats)", result.record.describe(), record.iterations, residuals,
                            result, self._advice(float(target_altitude) - h0))
        return result

    def _scaled_warm_start(self, target: float, h0: float) -> np.ndarray | None:
        """The previous converged plan scaled to the new altitude change (exact for the linearised flight:
        the deviation from the trim, the knots' offsets and the overshoot slacks scale with the change), or
        None when there is none to scale."""
        if self._warm is None or abs(self._warm[1] - h0) < 1e-9:
            return None
        z, prev = self._warm
        r = (target - h0) / (prev - h0)
        nlp = self.nlp
        x0 = z.copy()
        x0[:nlp.ny] *= r
        x0[nlp.ny:nlp.ny + nlp.nk] = nlp.dtrim + r * (z[nlp.ny:nlp.ny + nlp.nk] - nlp.dtrim)
        x0[nlp.ny + nlp.nk:] *= abs(r)
        return np.clip(x0, self.lbx, self.ubx)

    def _ipopt(self, x0: np.ndarray, target: float, h0: float):
        """One IPOPT solve from ``x0``: (z, solution, stats, wall time [s])."""
        sign = 1.0 if target >= h0 else -1.0
        scale = 1.0 / max(float(self.nlp.f_fun(x0)), 1e-4)
        self.progress.iteration = 0
        t0 = time.perf_counter()
        with interruptible():
            sol = self.solver(x0=x0, p=[target, sign, scale], lbx=self.lbx, ubx=self.ubx, lbg=self.lbg,
                              ubg=self.ubg)
        st = dict(self.solver.stats())
        if not 0 <= int(st.get("iter_count", 0)) <= 10_000_000:  # IPOPT stopped before iterating: no count
            st["iter_count"] = 0
        return np.asarray(sol["x"], float).ravel(), sol, st, time.perf_counter() - t0

    def steady_climb_rates(self, samples: int = 17) -> list[tuple[float, float]]:
        """Mean climb rates of the periodic orbits at fixed tail pitch across the tail range (see
        :func:`~ornithopter_ocp.control.planner.reach.steady_climb_rates`).

        Parameters
        ----------
        samples : int
            Tail pitches across the range (odd: the trim's is one of them).
        """
        return steady_climb_rates(self.model, self.trim, self.settings.tail_range, samples)

    def _advice(self, change: float) -> str:
        return reach_advice(change, self.duration, self.steady_climb_rates(), self.settings)

    def _result(self, z, cost, record, target, h0) -> PlanResult:
        return plan_result(self, z, cost, record, target, h0)

    def _verified(self, plan: PlanResult) -> PlanResult:
        return reflown(self, plan)


def cached_planner(model, trim, beats: int, settings: PlannerSettings = PlannerSettings(), *,
                   ipopt_options: dict | None = None, progress=sys.stderr) -> Planner:
    """The :class:`Planner` of ``(trim, beats, settings, ipopt_options)``, built once per model and kept in its
    cache (the :data:`PLANNER_CACHE_SIZE` most recent, with :data:`PLANNER_CACHE_BEATS` wingbeats at most together:
    a longer planner is not kept), so that repeated plans skip the build of the NLP,
    its derivatives and the solver. Solved with ``warm=False`` it gives the plan of a new planner.

    Parameters
    ----------
    model : Model
    trim : TrimResult
        The very trim object (a planner is kept for it, not for an equal one).
    beats : int
    settings : PlannerSettings
    ipopt_options : dict, optional
    progress : file or None
        Where this planner's progress lines now go.

    Examples
    --------
    >>> import math
    >>> import ornithopter_ocp as oo
    >>> from ornithopter_ocp.control.planner.planner import cached_planner
    >>> model = oo.build_model(oo.load_vehicle())          # the shipped Cybird-P1 vehicle
    >>> trim = oo.trim(model, tail_pitch=math.radians(9.6), altitude=10.5, guess_speed=8.0)
    >>> cached_planner(model, trim, 40, progress=None) is cached_planner(model, trim, 40, progress=None)
    True
    """
    store = model.cache.setdefault("planners", OrderedDict())
    key = (id(trim), int(beats), settings, tuple(sorted((k, repr(v)) for k, v in (ipopt_options or {}).items())))
    planner = store.get(key)
    if planner is None or planner.trim is not trim:
        planner = Planner(model, trim, beats, settings, progress=progress, ipopt_options=ipopt_options)
        store.pop(key, None)
        if planner.beats <= PLANNER_CACHE_BEATS:
            store[key] = planner
        while len(store) > PLANNER_CACHE_SIZE or sum(p.beats for p in store.values()) > PLANNER_CACHE_BEATS:
            store.popitem(last=False)
    if key in store:
        store.move_to_end(key)
    planner.progress.stream = progress
    return planner


def plan_altitude_change(model, trim, *, target_altitude: float, duration: float,
                         settings: PlannerSettings = PlannerSettings(), free_durations=None, progress=sys.stderr,
                         raise_on_failure: bool = True, ipopt_options: dict | None = None) -> PlanResult:
    """The optimal tail-pitch schedule from ``trim`` to the same orbit at ``target_altitude``.

    Parameters
    ----------
    model : Model
    trim : TrimResult
        A verified trim; the manoeuvre starts at its start state (altitude) and flapping phase.
    target_altitude : float
        [m]; above (climb) or below (descent) the start.
    duration : float
        [s], rounded to whole wingbeats (the end has the start's flapping phase).
    settings : PlannerSettings
    free_durations : sequence of float, optional
        Free final time over these durations (whole wingbeats): each is planned and the cheapest verified
        plan is returned, with all candidates in ``info["free_time_candidates"]``.
    progress : file or None
    raise_on_failure : bool
    ipopt_options : dict, optional

    Returns
    -------
    PlanResult

    Examples
    --------
    >>> import math
    >>> import ornithopter_ocp as oo
    >>> model = oo.build_model(oo.load_vehicle())          # the shipped Cybird-P1 vehicle
    >>> trim = oo.trim(model, tail_pitch=math.radians(9.6), altitude=10.5, guess_speed=8.0)
    >>> plan = oo.plan_altitude_change(model, trim, target_altitude=11.0, duration=5.0, progress=None)
    >>> plan.success, round(plan.verification["final_altitude_m"], 2)   # re-flown by CVODES
    (True, 11.0)
    """
    if not isinstance(trim, TrimResult):
        raise TypeError(f"trim is a {type(trim).__name__}; expected a TrimResult (oo.trim)")
    T = trim.period_s
    durs = [duration] if free_durations is None else list(free_durations)
    beats_list = []
    for dur in durs:
        if not (isinstance(dur, (int, float, np.floating)) and math.isfinite(dur) and dur > 0):
            raise ValueError(f"duration = {dur!r}; expected a finite time > 0 [s]")
        b = int(round(dur / T))
        if b < 1:
            raise ValueError(f"duration = {dur!r} s is less than one wingbeat ({T:g} s)")
        if abs(b * T - dur) > 1e-9 * max(1.0, dur):
            warnings.warn(f"duration {dur:g} s -> {b} wingbeats ({b * T:g} s): plans span whole wingbeats",
                          UserWarning, stacklevel=2)
        beats_list.append(b)
    fewest = min_beats(model)
    short = [b * T for b in beats_list if b < fewest]
    if short:  # before any solve: a scan must not end half-way on one candidate
        raise ValueError(f"duration(s) {', '.join(f'{d:g} s' for d in short)} leave fewer free tail-pitch knots than "
                         f"end conditions; expected at least {fewest} wingbeats ({fewest * T:g} s)")
    best, cands, last_err = None, [], None
    for b in sorted(set(beats_list)):
        try:
            r = cached_planner(model, trim, b, settings, progress=progress, ipopt_options=ipopt_options).solve(
                target_altitude, warm=False, raise_on_failure=True)
        except PlanError as exc:
            cands.append({"duration_s": b * T, "success": False, "status": exc.status, "cost": None})
            last_err = exc
            continue
        cands.append({"duration_s": b * T, "success": True, "status": r.status, "cost": r.cost})
        if best is None or r.cost < best.cost:
            best = r
    if best is None:
        if free_durations is not None and len(cands) > 1:  # every candidate failed: say so for each
            last_err = PlanError(f"altitude change, free final time over {len(cands)} durations",
                                 "; ".join(f"{c['duration_s']:g} s: {c['status']}" for c in cands),
                                 last_err.iterations, last_err.residuals, last_err.result, last_err.advice)
        if raise_on_failure:
            raise last_err
        return last_err.result
    if free_durations is not None:
        best = PlanResult(**{**best.__dict__, "info": {**best.info, "free_time_candidates": cands,
                                                        "chosen_duration_s": float(best.t_s[-1])}})
    return best
