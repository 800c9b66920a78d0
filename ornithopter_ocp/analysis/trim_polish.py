"""A trim read back from a file, solved again from its written digits.

A trim file keeps its inputs exactly (the fixed parameters and controls, the targets, the start position) and the
solved values (the orbit's nodes, the free quantities, the period) to the digits that a rerun on another machine
reproduces (8 significant digits): the trim equations hold for the written orbit only to about 1e-8, while the
analyses that start from a trim (Floquet multipliers and their growth check, the linearisation of the
stabilisation) need the orbit to about 1e-12. :func:`polish_trim` restores that accuracy: one or two Newton steps of
the same collocation problem (same mesh, free quantities and targets) from the written orbit. The solution is the
one the file was written from, to the accuracy of the solve (measured: 1e-11 in the states for the reference
trims), so a stage that reads the trim back gives the numbers of the run that wrote it.

The trim's record (its status, the re-integration checks, the mesh history) is the file's: the polished orbit is the
verified orbit, its last digits restored, and its distance from the written one is bounded (:data:`MAX_CHANGE`).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..periodic.bvp import NodeGuess
from ..periodic.refine import solve_once
from .trim import TrimProblem
from .trim_result import TrimResult, orbit_means

__all__ = ["MAX_CHANGE", "TrimPolishError", "polish_trim"]

#: the largest change of a solved value (relative to the state's scale, or to the value for the parameters and the
#: period) that a polish may make: 8 written digits round by at most 5e-9, and the equations amplify that by the
#: conditioning of the problem; a larger change means that the written orbit is not a solution of its trim
MAX_CHANGE = 1e-5


class TrimPolishError(ValueError):
    """The written orbit of a trim does not solve its trim equations (Newton's method does not converge from it, or
    moves it by more than :data:`MAX_CHANGE`)."""


def polish_trim(trim: TrimResult, model, *, tol: float = 1e-10) -> TrimResult:
    """The trim solved again, from its orbit as read back, on its own mesh, free quantities and targets.

    Parameters
    ----------
    trim : TrimResult
        A verified trim read back from a file (:meth:`TrimResult.from_json`); its other trims are polished too.
    model : Model
        The model it is a trim of (the vehicle of the file).
    tol : float
        Residual tolerance of Newton's method [SI] (the trims' own).

    Returns
    -------
    TrimResult
        The trim with its orbit, free values, period and cycle means from the new solve; its record, notes and
        start are the file's.

    Raises
    ------
    TrimPolishError
        Newton's method does not converge from the written orbit, or changes it by more than :data:`MAX_CHANGE`.
    """
    prob = TrimProblem(model, free=trim.free, targets=tuple(trim.targets), mesh=trim.mesh, objective=trim.objective)
    bvp = prob.cache.problem(prob.mesh, **prob._kw())
    desc = prob.cache.system.description
    theta = np.concatenate([trim.p, trim.u])
    guess = NodeGuess(s=trim.t / trim.period_s, X=trim.X, p=theta, period=trim.period_s, mesh=trim.mesh, z=None)
    start = np.array([trim.x0[desc.index("states", n)] for n in desc.cyclic])
    sol = solve_once(bvp, guess, theta, list(trim.targets.values()), start, tol, fallback=False)
    if not sol.converged:
        raise TrimPolishError(f"the written orbit does not solve its trim equations ({sol.status} after "
                              f"{sol.iterations} iterations from it)")
    scale = desc.scales("states")
    change = max(float(np.max(np.abs(sol.X - trim.X) / scale[:, None])),
                 float(np.max(np.abs(sol.p - theta) / np.maximum(1.0, np.abs(theta)))),
                 abs(sol.period - trim.period_s) / trim.period_s)
    if change > MAX_CHANGE:
        raise TrimPolishError(f"solving the trim equations again moved the written orbit by {change:.1e} "
                              f"(relative); expected at most {MAX_CHANGE:g} (the written digits)")
    orbit = dataclasses.replace(trim.orbit, x0=sol.X[:, 0].copy(), period_s=sol.period, p=sol.p,
                                t=sol.s * sol.period, X=sol.X, means=sol.means, system=prob.cache.system)
    means = orbit_means(prob.cache.system, orbit)
    others = tuple(polish_trim(o, model, tol=tol) for o in trim.other_trims)
    return trim.replace(orbit=orbit, means=means, z=sol.z, other_trims=others, model=model)
