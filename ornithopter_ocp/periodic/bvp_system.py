"""The data of periodic boundary-value problems: the ODE prepared for them (:class:`PeriodicSystem`), a
starting orbit (:class:`NodeGuess`) and one solve's outcome (:class:`BvpSolution`). The problems
themselves are :class:`ornithopter_ocp.periodic.bvp.PeriodicBVP`. Nothing here knows about ornithopters.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..core.system import PeriodicSystem
from .collocation import Mesh

__all__ = ["PeriodicSystem", "NodeGuess", "BvpSolution"]


@dataclass
class NodeGuess:
    """A starting orbit: states at normalised times ``s`` in [0, 1], parameters and the period."""

    s: np.ndarray
    X: np.ndarray  #: nx x len(s)
    p: np.ndarray  #: all parameters
    period: float
    mesh: Mesh | None = None  #: set when X holds the nodes of a collocation solution on this mesh
    z: np.ndarray | None = None  #: the decision vector when the mesh and problem layout match


@dataclass
class BvpSolution:
    """One solve of a :class:`PeriodicBVP`."""

    z: np.ndarray
    converged: bool
    status: str
    method: str
    iterations: int
    solve_time_s: float
    residuals: dict
    s: np.ndarray
    X: np.ndarray  #: nx x points (the ODE states, quadratures removed)
    p: np.ndarray  #: every parameter, free ones at their solved values
    period: float
    means: dict  #: cycle means of the quadrature outputs
    lu: object = field(default=None, repr=False)
    par: np.ndarray | None = field(default=None, repr=False)  #: the parameter vector of the equations solved
