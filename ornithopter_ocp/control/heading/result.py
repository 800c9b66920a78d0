"""The result of a heading-change plan (:class:`HeadingPlan`) and its JSON form."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ...core.record import SolveRecord
from ...core.result import Result

__all__ = ["HeadingPlan"]


@dataclass(frozen=True, kw_only=True)
class HeadingPlan(Result):
    """A planned heading change and its independent re-flight.

    Attributes
    ----------
    t_s : ndarray (beats + 1,)
        Beat boundaries [s].
    commands : ndarray (beats + 1, n_controls)
        The servo commands at the boundaries [rad], linear between them.
    controls : tuple of str
        Their names.
    beat_states : ndarray (beats + 1, n_states)
        The planned states at the boundaries (SI).
    state_names : tuple of str
        Their names (the positions x_E, y_E are not planned).
    heading_change : float
        The requested change [rad], right turn +.
    cost : float
        The objective (order one).
    record : SolveRecord
        The SQP's status and the checks of the re-flight.
    verification : dict
        The re-flight: ``heading_change_deg``, ``altitude_error_m``, ``max_bank_rad`` and more (see
        :func:`~ornithopter_ocp.control.heading.plan.plan_heading_change`).
    flight : dict
        The re-flown flight, sampled: ``t_s``, ``x_E_m``, ``y_E_m``, ``altitude_m``, ``bank_rad``, ``heading_rad``,
        ``airspeed_mps``, ``sideslip_rad``, ``commands_rad`` (by control) and ``samples`` (empty when the SQP did not
        converge).
    settings : object
        The :class:`~ornithopter_ocp.control.heading.plan.HeadingSettings` used.
    info : dict
        The iteration history and the straight trim it started from.
    """

    PLOT = "plot_heading_change"

    t_s: np.ndarray
    commands: np.ndarray
    controls: tuple
    beat_states: np.ndarray
    state_names: tuple
    heading_change: float
    cost: float
    record: SolveRecord
    verification: dict
    flight: dict
    settings: object
    info: dict = field(default_factory=dict)

    @property
    def beats(self) -> int:
        """Wingbeats of the manoeuvre."""
        return int(self.t_s.size - 1)

    @property
    def duration(self) -> float:
        """[s]."""
        return float(self.t_s[-1])

    def schedule(self) -> dict:
        """The commands by name: ``{control: (times [s], knots [rad])}``, linear between the knots."""
        return {c: (self.t_s.copy(), self.commands[:, i].copy()) for i, c in enumerate(self.controls)}

    def json_fields(self, **options) -> dict:
        """``heading_change_deg``, ``duration_s``, ``beats``, ``plan`` (knot times and commands by name, the planned
        boundary states), ``verification``, ``flight``, ``record``, ``settings``, ``info``."""
        return {"heading_change_deg": math.degrees(self.heading_change), "duration_s": self.duration,
                "beats": self.beats, "cost": self.cost,
                "plan": {"t_s": self.t_s, "commands_rad": {c: self.commands[:, i] for i, c in enumerate(self.controls)},
                         "state_names": list(self.state_names), "beat_states": self.beat_states},
                "verification": self.verification, "flight": self.flight, "record": self.record.to_json(),
                "settings": self.settings.to_json(), "info": self.info}
