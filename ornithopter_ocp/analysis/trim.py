"""Vehicle trim: a periodic orbit of the flight dynamics with targets and free quantities.

The trim is the periodic boundary-value problem of :mod:`~ornithopter_ocp.periodic.bvp` applied to the vehicle
model (:meth:`~ornithopter_ocp.vehicle.dynamics.Model.periodic_system`): the periodic states repeat over one
flapping period under constant controls, the cyclic states start at the given position, and each
target fixes the cycle mean of a named output (``mean_climb_rate``, ``mean_airspeed``, ...). Free
quantities are the controls and parameters named in ``free``. With as many free quantities as targets
the problem is square and Newton's method solves it; with more, it is under-determined and refused before
solving unless an ``objective`` is named (``objective="mean_power"``: the cycle-mean input power is minimised
by IPOPT over the extra freedom, and the result's ``notes`` say so). Every trim is verified by CVODES re-integration (periodicity and each target) and the mesh is
refined until the periodicity residual is at most 1e-8.

A cold solve starts from one period of simulated flight from level flight at a start speed and angle
of attack (the caller's, else speeds derived from the vehicle's wing loading), first on a coarse mesh.
``trim`` also solves from the other start speeds and reports every distinct trim it finds
(``other_trims``), warning when the one returned is not the one nearest the caller's start.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from ..core.interrupts import interruptible
from ..periodic.bvp import NodeGuess
from ..periodic.collocation import Mesh
from ..periodic.orbit import orbit_from
from ..periodic.refine import PERIODICITY_TOL, ProblemCache, solve_verified
from .notes import trim_notes
from .trim_others import with_other_trims
# public here too:
from .trim_result import MEAN_KEYS, TrimError, TrimResult, TrimWarning, orbit_means, trim_advice  # noqa: F401
from .trim_start import COARSE_MESH, MAX_GUESS_SPEED, START_SPEED_FACTORS, cold_guess, cold_starts  # noqa: F401
from .trim_start import check_start_guesses as _check_start_guesses

cold_start_pairs = cold_starts  # the module's name for the function (``solve`` has an option of that name)

__all__ = ["TARGETS", "FREE_CHOICES", "TRIM_MESH", "COARSE_MESH", "TrimError", "TrimWarning", "TrimResult",
           "TrimProblem", "trim", "trim_advice", "cold_starts", "cold_guess"]

#: the default trim mesh (periodicity residual ~1e-9 for the reference vehicle; refined automatically)
TRIM_MESH = Mesh(48, 6)
#: targets of the reference model (any ``mean_<output>`` of a model is accepted)
TARGETS = ("mean_airspeed", "mean_climb_rate", "mean_flight_path_angle", "mean_alpha", "mean_power",
           "mean_pitch", "mean_altitude")
FREE_CHOICES = ("tail_pitch", "frequency", "amplitude", "twist_amplitude", "twist_phase", "incidence",
                "mass_centre_x")


def problem_cache(model, compiled: bool) -> ProblemCache:
    """The model's cache of trim problems (one per compiled flag), kept on the model.

    Parameters
    ----------
    model : Model
        The vehicle model.
    compiled : bool
        Problems on the compiled flow (else on the SX flow).
    """
    key = ("trim_cache", compiled)
    if key not in model.cache:
        model.cache[key] = ProblemCache(model.periodic_system(compiled=compiled))
    return model.cache[key]


class TrimProblem:
    """A trim definition (free quantities, targets, mesh) solved for any target values and starts.

    Parameters
    ----------
    model : Model
    free : sequence of str
        Free quantities: the model's controls and parameters by name.
    targets : sequence of str
        ``"mean_<output>"`` of the model's outputs.
    intervals, degree, scheme :
        The collocation mesh (default :data:`TRIM_MESH`); ``mesh`` gives it as one object.
    backend : {"compiled", "sx"}
        ``"compiled"``: the model's ``flow`` compiled to C (cached) in MX problems; ``"sx"``: everything
        expanded to SX and run by the CasADi VM (no compiler).
    ipopt_options : dict, optional
        For problems with more free quantities than targets (IPOPT minimises the ``objective``).
    objective : str, optional
        The minimised mean (``"mean_power"``, any ``"mean_<output>"``) when there are more free quantities than
        targets; required then (an under-determined trim is refused without it, naming the counts), ignored
        for a square problem.
    mesh : Mesh, optional
        The collocation mesh as one object (overrides ``scheme``).

    Examples
    --------
    >>> import math
    >>> import ornithopter_ocp as oo
    >>> model = oo.build_model(oo.load_vehicle())
    >>> level = oo.TrimProblem(model, free=("tail_pitch", "frequency"), targets=("mean_airspeed", "mean_climb_rate"))
    >>> cruise = level.solve([8.0, 0.0], tail_pitch=math.radians(9.6), altitude=10.5, guess_speed=8.0,
    ...                      guess_alpha=math.radians(10.0))
    >>> round(cruise.means["airspeed"], 6)
    8.0
    """

    def __init__(self, model, *, free=("tail_pitch",), targets=("mean_climb_rate",), intervals: int | None = None,
                 degree: int | None = None, scheme: str = "legendre", backend: str = "compiled",
                 ipopt_options: dict | None = None, mesh: Mesh | None = None, objective: str | None = None):
        free, targets = tuple(free), tuple(targets)
        desc = model.description
        choices = (*desc.control_names, *desc.param_names)
        for f in free:
            if f not in choices:
                raise ValueError(f"free = {f!r}; expected names among {list(choices)}")
        valid = tuple(f"mean_{o}" for o in desc.output_names)
        for g in targets:
            if g not in valid:
                raise ValueError(f"target = {g!r}; expected names among {list(valid)}")
        if len(set(free)) != len(free) or len(set(targets)) != len(targets):
            raise ValueError(f"free = {free}, targets = {targets}; expected no repeated names")
        if len(free) < len(targets):
            raise ValueError(f"{len(free)} free quantities {free} for {len(targets)} targets {targets}; "
                             "expected at least as many free quantities as targets")
        if len(free) > len(targets) and objective is None:
            extra = len(free) - len(targets)
            raise ValueError(f"{len(free)} free quantities {list(free)} for {len(targets)} targets {list(targets)}: "
                             f"{extra} more unknown{'s' if extra > 1 else ''} than equations, so the trim is not "
                             f"unique; give {extra} more target{'s' if extra > 1 else ''} (or fix "
                             f"{'them' if extra > 1 else 'one'}), or objective='mean_power' to minimise the "
                             "cycle-mean power over the rest (IPOPT)")
        if objective is not None and objective not in valid:
            raise ValueError(f"objective = {objective!r}; expected one of {list(valid)}")
        if backend not in ("compiled", "sx"):
            raise ValueError(f"backend = {backend!r}; expected 'compiled' or 'sx'")
        base = mesh or TRIM_MESH
        for name, v in (("intervals", intervals), ("degree", degree)):  # 0 is an error, not the default
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1):
                raise ValueError(f"{name} = {v!r}; expected an integer >= 1 (or None: the default mesh's)")
        self.mesh = Mesh(base.intervals if intervals is None else int(intervals),
                         base.degree if degree is None else int(degree), scheme if mesh is None else mesh.scheme)
        self.model, self.free, self.targets, self.backend = model, free, targets, backend
        self.square = len(free) == len(targets)
        self.objective = None if self.square else objective
        self.ipopt_options = ipopt_options
        self.cache = problem_cache(model, backend == "compiled")
        self.build_time_s = self.cache.problem(self.mesh, **self._kw()).build_time_s

    def _kw(self) -> dict:
        return dict(free=self.free, targets=self.targets, objective=self.objective, ipopt_options=self.ipopt_options)

    @property
    def intervals(self) -> int:
        """Collocation intervals N."""
        return self.mesh.intervals

    @property
    def degree(self) -> int:
        """Collocation degree d."""
        return self.mesh.degree

    # ------------------------------------------------------------------------------------------
    def _theta(self, p, tail_pitch, guess) -> np.ndarray:
        model = self.model
        npar = len(model.param_names)
        p = model.default_p if p is None else np.asarray(p, dtype=float).ravel()
        if p.size != npar or not np.all(np.isfinite(p)):
            raise ValueError(f"p = {np.asarray(p).tolist()}; expected {npar} finite values {list(model.param_names)}")
        i_tail = model.control_names.index("tail_pitch")
        if tail_pitch is None:
            tail_pitch = guess.tail_pitch if guess is not None else float(model.default_u[i_tail])
        if not (isinstance(tail_pitch, (int, float, np.floating)) and math.isfinite(tail_pitch)):
            raise ValueError(f"tail_pitch = {tail_pitch!r}; expected a finite angle [rad]")
        u = np.array(model.default_u, dtype=float).ravel()
        if guess is not None and u.size > 1 and len(getattr(guess, "control_names", ())) == u.size:
            u = np.array(guess.u, dtype=float)  # the guess's other controls (rudder, differential amplitude)
        u[i_tail] = float(tail_pitch)
        theta = np.concatenate([p, u])
        names = (*model.param_names, *model.control_names)
        if guess is not None:
            g_names = (*getattr(guess, "param_names", model.param_names),
                       *getattr(guess, "control_names", model.control_names))
            for n in self.free:
                if n in g_names and g_names.index(n) < len(guess.orbit.p):
                    theta[names.index(n)] = guess.orbit.p[g_names.index(n)]
        desc = self.cache.system.description
        for n in self.free:
            v = desc.params[desc.index("params", n)]
            val = theta[names.index(n)]
            if not v.lower <= val <= v.upper:
                raise ValueError(f"starting value of free {n} = {val!r}; expected within [{v.lower:g}, {v.upper:g}]")
        return theta

    def _tail(self, theta) -> float:
        return float(theta[len(self.model.param_names) + self.model.control_names.index("tail_pitch")])

    def _targets(self, target_values) -> dict:
        tv = np.asarray(target_values, dtype=float).ravel()
        if tv.size != len(self.targets) or not np.all(np.isfinite(tv)):
            raise ValueError(f"target_values = {tv.tolist()}; expected {len(self.targets)} finite values for "
                             f"{list(self.targets)}")
        if "mean_airspeed" in self.targets and tv[self.targets.index("mean_airspeed")] <= 0:
            raise ValueError(f"mean_airspeed target = {tv[self.targets.index('mean_airspeed')]}; expected > 0 [m/s]")
        return dict(zip(self.targets, tv.tolist()))

    def _start(self, altitude: float) -> np.ndarray:
        if isinstance(altitude, bool) or not isinstance(altitude, numbers.Real) or not math.isfinite(altitude):
            raise ValueError(f"altitude = {altitude!r}; expected a finite altitude [m]")
        pos = self.model.position_start(altitude)
        return np.array([pos[n] for n in self.cache.system.description.cyclic])

    def _warm_guess(self, guess: TrimResult, theta, altitude) -> NodeGuess:
        """The earlier orbit moved to this start position (and its decision vector when the layout matches)."""
        d = self.model.description
        shifts = {d.index("states", n): v - guess.X[d.index("states", n), 0]
                  for n, v in self.model.position_start(altitude).items()}
        X = guess.X.copy()
        for i, dv in shifts.items():
            X[i] += dv
        prob = self.cache.problem(self.mesh, **self._kw())
        z = None
        if guess.mesh == self.mesh and guess.free == self.free and guess.z is not None and guess.z.size == prob.nz:
            z = guess.z.copy()
            for i, dv in shifts.items():
                z[i:prob.nw:prob.nxa] += dv
        T = self.model.period_of(theta[:len(self.model.param_names)])
        return NodeGuess(s=guess.t / guess.period_s, X=X, p=theta, period=T, mesh=guess.mesh, z=z)

    def solve(self, target_values=(), *, p=None, tail_pitch: float | None = None, altitude: float = 0.0,
              guess: TrimResult | None = None, guess_speed: float | None = None, guess_alpha: float | None = None,
              raise_on_failure: bool = True, check: bool = True, tol: float = PERIODICITY_TOL,
              search_others: bool = False, cold_starts: bool = True, fallback: bool = True) -> TrimResult:
        """Solve the trim.

        Parameters
        ----------
        target_values : sequence of float
            One value per target (SI: m/s, rad, W).
        p : array_like, optional
            Model parameters (fixed values, and the starting values of the free ones).
        tail_pitch : float, optional
            Tail pitch [rad] (fixed value, or the starting value when free); the guess's or the model's
            default when omitted.
        altitude : float
            Altitude at t = 0 [m].
        guess : TrimResult, optional
            Warm start (its orbit and free values).
        guess_speed, guess_alpha : float, optional
            The cold start [m/s, rad] (first of the cold starts tried).
        raise_on_failure : bool
            Raise :class:`TrimError` on failure (default); otherwise return ``success=False``.
        check : bool
            Verify by CVODES re-integration and refine the mesh until the periodicity residual is at most
            ``tol`` (default). Without it the record has no checks, so ``success`` means only that the
            solver converged; use it for intermediate solves whose result is checked later.
        tol : float
            Periodicity tolerance [SI].
        search_others : bool
            Also solve from the other cold starts and report the distinct trims found (``other_trims``).
        cold_starts : bool
            After a warm start that fails, try the cold starts (default); False: fail at once (a continuation's
            steps, where a failure means the family ends).
        fallback : bool
            Back a failed Newton solve up with IPOPT (default).
        """
        _check_start_guesses(guess_speed, guess_alpha, tol)
        targets = self._targets(target_values)
        theta = self._theta(p, tail_pitch, guess)
        start = self._start(altitude)
        kw = dict(mesh=self.mesh, p=theta, start=start, targets=targets, tol=tol, verify=check, free=self.free,
                  objective=self.objective, ipopt_options=self.ipopt_options)
        # one guard over every attempt: an interrupt that a solver swallowed still ends the trim here
        with interruptible() as guard:
            res, used = None, {}
            if guess is not None:
                res = solve_verified(self.cache, self._warm_guess(guess, theta, altitude), fallback=fallback, **kw)
                used = {"warm_start": 1.0}
            starts = cold_start_pairs(self.model, guess_speed, guess_alpha)
            if (res is None or not res.record.converged) and (cold_starts or guess is None):
                for k, (speed, alpha) in enumerate(starts):
                    guard.check()
                    # IPOPT backs Newton up from the caller's own start only (the guess when one is given, else
                    # the first cold start): the other starts are cheap Newton attempts, so that an impossible
                    # trim fails in seconds
                    res = solve_verified(self.cache, cold_guess(self.model, theta, speed, alpha, altitude),
                                         coarse=COARSE_MESH, fallback=k == 0 and guess is None, **kw)
                    used = {"airspeed": speed, "alpha": alpha, "tail_pitch": self._tail(theta)}
                    if res.record.converged:
                        break
            result = self._result(res, targets, used)
            if result.success and check:  # what the user must know: stall, freed file values, inverted flight
                result = result.replace(notes=tuple(result.notes) + trim_notes(self.model, result))
            if search_others and result.success:
                result = with_other_trims(self, result, targets, theta, altitude, starts, kw)
        if not result.success and raise_on_failure:
            hint = trim_advice(result)
            raise TrimError(f"trim (free {list(self.free)}, targets {targets})", result.record.describe(),
                            result.record.iterations, dict(result.record.residuals), result, hint)
        return result

    def _result(self, res, targets, start) -> TrimResult:
        orbit = orbit_from(res, self.cache.system, autonomous=False)
        means = orbit_means(self.cache.system, orbit)
        notes = ()
        if self.objective is not None:
            extra = len(self.free) - len(self.targets)
            notes = (f"{len(self.free)} free quantities {list(self.free)} for {len(self.targets)} targets: the "
                     f"cycle {self.objective.replace('_', ' ')} is minimised over the {extra} left free (IPOPT)",)
        return TrimResult(orbit=orbit, free=self.free, targets=targets, means=means, record=res.record,
                          param_names=tuple(self.model.param_names), control_names=tuple(self.model.control_names),
                          start=start, method=res.record.method, model=self.model, z=res.solution.z, notes=notes,
                          objective=self.objective)


def trim(model, *, free=("tail_pitch",), targets: dict | None = None, p=None, tail_pitch: float | None = None,
         altitude: float = 0.0, intervals: int | None = None, degree: int | None = None, scheme: str = "legendre",
         backend: str = "compiled", guess: TrimResult | None = None, guess_speed: float | None = None,
         guess_alpha: float | None = None, raise_on_failure: bool = True, ipopt_options: dict | None = None,
         mesh: Mesh | None = None, search_others: bool = True, tol: float = PERIODICITY_TOL,
         objective: str | None = None) -> TrimResult:
    """Trim the vehicle on a verified periodic orbit (builds a :class:`TrimProblem` and solves it).

    Parameters
    ----------
    model : Model
    free : sequence of str
        Free quantities (controls and parameters by name).
    targets : dict, optional
        ``"mean_<output>" -> value`` (SI); default ``{"mean_climb_rate": 0.0}`` (level flight).
    p, tail_pitch, altitude, guess, guess_speed, guess_alpha, raise_on_failure, tol :
        See :meth:`TrimProblem.solve`.
    intervals, degree, scheme, mesh :
        The collocation mesh (default :data:`TRIM_MESH`).
    backend : {"compiled", "sx"}
    ipopt_options : dict, optional
    search_others : bool
        Also solve from the other cold starts and report other trims (``other_trims``), warning with
        :class:`TrimWarning` when the one returned is not the one nearest the start.
    objective : str, optional
        With more free quantities than targets, the mean minimised over the extra freedom (``"mean_power"``);
        without it such a trim is refused before solving (ValueError with the counts).

    Returns
    -------
    TrimResult

    Raises
    ------
    TrimError
        If no verified trim is found and ``raise_on_failure`` is True.

    Examples
    --------
    >>> import math
    >>> import ornithopter_ocp as oo
    >>> model = oo.build_model(oo.load_vehicle())          # the shipped Cybird-P1 vehicle
    >>> trim = oo.trim(model, tail_pitch=math.radians(9.6), altitude=10.5, guess_speed=8.0)
    >>> trim.success, round(trim.means["airspeed"], 2)
    (True, 8.0)
    >>> cruise = oo.trim(model, free=("tail_pitch", "frequency"),
    ...                  targets={"mean_airspeed": 8.0, "mean_climb_rate": 0.0}, altitude=10.5, guess_speed=8.0)
    """
    targets = {"mean_climb_rate": 0.0} if targets is None else dict(targets)
    with interruptible():  # building the problem (and loading compiled functions) included
        prob = TrimProblem(model, free=free, targets=tuple(targets), intervals=intervals, degree=degree,
                           scheme=scheme, backend=backend, ipopt_options=ipopt_options, mesh=mesh, objective=objective)
        return prob.solve(tuple(targets.values()), p=p, tail_pitch=tail_pitch, altitude=altitude, guess=guess,
                          guess_speed=guess_speed, guess_alpha=guess_alpha, raise_on_failure=raise_on_failure,
                          search_others=search_others and guess is None, tol=tol)
