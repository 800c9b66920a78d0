"""The one base of every result (:class:`Result`): success only after the checks, the accuracy the result
measured of itself, a versioned JSON round trip and ``.plot()``.

A result is a frozen dataclass with a ``record: SolveRecord`` (:mod:`.record`): the solver's status and the
independent checks. ``success``, ``status``, ``message`` and ``accuracy`` are read off that record, so no
result re-declares them. ``to_json()`` wraps the subclass's :meth:`Result.json_fields` in an envelope
(``type``, ``schema_version``, ``success``, ``status``, ``message``); ``from_json`` refuses a newer schema than
the code knows, finds the subclass named by ``type`` when called on the base, and hands the fields to
:meth:`Result.from_json_fields`. A result that has a figure names its plotting function in ``PLOT``.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any, ClassVar, Mapping

from .io import to_jsonable

__all__ = ["Result", "result_type"]


def _subclasses(cls):
    for sub in cls.__subclasses__():
        yield sub
        yield from _subclasses(sub)


def result_type(name: str) -> type["Result"]:
    """The result class called ``name`` (any loaded subclass of :class:`Result`).

    Parameters
    ----------
    name : str
        The class name written in a result's JSON ``type``.

    Raises
    ------
    ValueError
        If no loaded result class has that name.
    """
    for sub in _subclasses(Result):
        if sub.__name__ == name:
            return sub
    known = sorted({s.__name__ for s in _subclasses(Result)})
    raise ValueError(f"JSON type {name!r}; expected one of the result types {known}")


@dataclass(frozen=True)
class Result:
    """Base of the result dataclasses (frozen; each has a ``record``, a field or a property).

    Subclasses implement :meth:`json_fields` (and :meth:`from_json_fields` when they can be read back) and
    may set ``PLOT`` to the name of the function of :mod:`ornithopter_ocp.plotting` that draws them.
    """

    #: version of the JSON layout of this type (raise it when a key changes meaning)
    SCHEMA_VERSION: ClassVar[int] = 1
    #: name of the ``plot_*`` function of ``ornithopter_ocp.plotting`` that draws this result (None: no figure)
    PLOT: ClassVar[str | None] = None

    def __init_subclass__(cls, **kwargs) -> None:
        super().__init_subclass__(**kwargs)
        if "__repr__" not in cls.__dict__:  # before @dataclass writes its field-by-field one
            cls.__repr__ = Result.__repr__

    def __repr__(self) -> str:
        """One line: the type and the record's summary (the arrays stay in the fields)."""
        try:
            msg = self.record.describe()
        except Exception as exc:  # noqa: BLE001  (a repr must not raise)
            msg = f"(no summary: {type(exc).__name__})"
        return f"<{type(self).__name__}: {msg}>"

    # ------------------------------------------------------------------ status, read off the record
    @property
    def success(self) -> bool:
        """Converged and every independent check passed."""
        return self.record.success

    @property
    def status(self) -> str:
        """The solver's status (``record.status``)."""
        return self.record.status

    @property
    def message(self) -> str:
        """That it succeeded, or why not, with the numbers."""
        return self.record.describe()

    @property
    def accuracy(self) -> dict[str, float]:
        """What the result measured of its own accuracy: every check's value, and the diagnostics
        (``mesh_change``, ``intervals`` ...) that are reported but not judged."""
        out = {c.name: float(c.value) for c in self.record.checks}
        out.update({k: float(v) for k, v in self.record.diagnostics.items()})
        return out

    # ------------------------------------------------------------------ JSON
    def json_fields(self, **options) -> dict:
        """The type's own JSON keys (without the envelope).

        Parameters
        ----------
        **options
            Type-specific switches (``histories=False`` ...).
        """
        raise TypeError(f"{type(self).__name__} has no JSON form")

    def to_json(self, **options) -> dict:
        """Public JSON, in plain JSON types: ``type``, ``schema_version``, ``success``, ``status``, ``message`` and the
        type's keys.

        Parameters
        ----------
        **options
            Passed to :meth:`json_fields`.
        """
        fields = self.json_fields(**options)
        head = {"type": type(self).__name__, "schema_version": self.SCHEMA_VERSION, "success": self.success,
                "status": self.status, "message": self.message}
        # plain JSON types (lists, floats, None for NaN): json.dumps takes it as it is
        return to_jsonable({**head, **{k: v for k, v in fields.items() if k not in head}})

    @classmethod
    def from_json_fields(cls, d: Mapping[str, Any], **context) -> "Result":
        """Build the result from its JSON keys (types that are only written do not override this).

        Parameters
        ----------
        d : mapping
            The JSON object.
        **context
            Objects the JSON cannot hold (a model, a system).
        """
        raise TypeError(f"{cls.__name__} is written to JSON but cannot be read back from it")

    @classmethod
    def from_json(cls, d: Mapping[str, Any], *args, **context) -> "Result":
        """The result of :meth:`to_json` (files written before the envelope existed are read too).

        Parameters
        ----------
        d : mapping
            The JSON object.
        *args, **context
            Passed to :meth:`from_json_fields` (for example a model or a system).

        Raises
        ------
        ValueError
            If the JSON is of another type, or of a newer schema than this code reads.
        """
        if not isinstance(d, Mapping):
            raise TypeError(f"from_json got a {type(d).__name__}; expected the JSON object (a dict: json.loads the text)")
        target = cls
        name = d.get("type")
        if name is None and cls is Result:
            raise ValueError("the JSON has no 'type'; call from_json on its result class (TrimResult.from_json, ...)")
        if name is not None and name != cls.__name__:
            target = result_type(name)
            if not issubclass(target, cls):
                raise ValueError(f"JSON type {name!r}; expected a {cls.__name__}")
        version = d.get("schema_version", 1)
        if not isinstance(version, int) or version > target.SCHEMA_VERSION:
            raise ValueError(f"{target.__name__} JSON schema_version {version!r}; this version of ornithopter-ocp "
                             f"reads up to {target.SCHEMA_VERSION}")
        return target.from_json_fields(d, *args, **context)

    # ------------------------------------------------------------------ figure
    def plot(self, ax=None, **kwargs):
        """Draw the result with its ``plot_*`` function; returns the matplotlib Figure.

        Parameters
        ----------
        ax : matplotlib Axes or array of Axes, optional
            Where to draw (a new figure when omitted).
        **kwargs
            Passed to the plotting function.
        """
        if self.PLOT is None:
            raise TypeError(f"{type(self).__name__} has no figure")
        # plotting is a layer above this one: looked up by name only when a figure is asked for
        plotting = importlib.import_module(__name__.split(".")[0] + ".plotting")
        fn = getattr(plotting, self.PLOT)
        return fn(self, ax, **kwargs)
