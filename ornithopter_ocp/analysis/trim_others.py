"""The other trims of a trim problem: solved from the other cold starts, kept when distinct and verified, with a
warning when the trim returned is not the one nearest the caller's start (:func:`~ornithopter_ocp.analysis.trim.trim`,
``search_others``)."""

from __future__ import annotations

import math
import warnings

import numpy as np

from ..periodic.refine import solve_verified
from .notes import fold_notes
from .trim_result import TrimResult, TrimWarning
from .trim_start import COARSE_MESH, cold_guess

__all__ = ["with_other_trims"]


def with_other_trims(problem, result: TrimResult, targets, theta, altitude, starts, kw) -> TrimResult:
    """``result`` with the other trims of the same problem found from the other cold starts (``other_trims``), a
    :class:`TrimWarning` (and a note) when the trim returned is not the one nearest the caller's start, and the notes
    of a fold nearby.

    Parameters
    ----------
    problem : TrimProblem
        The trim problem solved.
    result : TrimResult
        Its verified trim.
    targets : dict
        ``"mean_<output>" -> value`` (SI).
    theta : ndarray
        Parameters and controls of the solve (the free ones: starting values).
    altitude : float
        Altitude at t = 0 [m].
    starts : sequence of (float, float)
        The cold starts, (airspeed [m/s], angle of attack [rad]).
    kw : dict
        The keywords of the verified solve (mesh, tolerance, targets, ...).
    """
    found = [result]
    coarse_kw = dict(kw, mesh=COARSE_MESH, verify=False, fallback=False)
    for speed, alpha in starts:
        r = solve_verified(problem.cache, cold_guess(problem.model, theta, speed, alpha, altitude), **coarse_kw)
        if not r.record.converged or not _inside(problem.cache, r.solution):
            continue
        cand = problem._result(r, targets, {"airspeed": speed, "alpha": alpha, "tail_pitch": problem._tail(theta)})
        if any(_same_trim(cand, f) for f in found):
            continue
        fine = solve_verified(problem.cache, problem._warm_guess(cand, cand.orbit.p, altitude), **kw)
        fine_r = problem._result(fine, targets, cand.start)
        if fine_r.success and not any(_same_trim(fine_r, f) for f in found):
            found.append(fine_r)
    others = tuple(found[1:])
    notes = list(result.notes)
    v0 = result.start.get("airspeed")
    if others and v0 is not None:
        nearest = min(found, key=lambda r: abs(r.means["airspeed"] - v0))
        if nearest is not result:
            note = (f"the trim returned flies at {result.means['airspeed']:.3f} m/s, but another trim at "
                    f"{nearest.means['airspeed']:.3f} m/s (tail pitch {math.degrees(nearest.tail_pitch):.3f} deg) "
                    f"is nearer the start {v0:.3f} m/s; see other_trims")
            warnings.warn(note, TrimWarning, stacklevel=3)
            notes.append(note)
    notes += fold_notes(result, others)
    return result.replace(other_trims=others, notes=tuple(notes))


def _inside(cache, sol) -> bool:
    desc = cache.system.description
    return all(desc.params[i].lower <= sol.p[i] <= desc.params[i].upper for i in range(len(desc.params)))


def _same_trim(a: TrimResult, b: TrimResult) -> bool:
    return (abs(a.means["airspeed"] - b.means["airspeed"]) < 1e-3 * max(1.0, b.means["airspeed"])
            and np.allclose(a.orbit.p, b.orbit.p, rtol=1e-4, atol=1e-6))
