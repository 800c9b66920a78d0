"""Ctrl-C that stops at once, even inside CasADi.

CasADi catches ``KeyboardInterrupt`` inside IPOPT and CVODES: IPOPT then returns
``NonIpopt_Exception_Thrown`` and CVODES raises a ``RuntimeError``, so a caller that only looks at
the status would record an interrupted solve as a failure and try its next strategy. Every call into
a CasADi solver runs inside :func:`interruptible`, which notes a SIGINT and re-raises it as
``KeyboardInterrupt`` as soon as the solver returns. Once a Ctrl-C has arrived, CasADi's report of the
``KeyboardInterruptException`` it caught (one warning line on ``sys.stderr``) is dropped until the guard ends: the
user pressed the key and is told so once, by the command.
"""

from __future__ import annotations

import os
import signal
import sys
import tempfile
import threading
from contextlib import contextmanager

__all__ = ["interruptible", "InterruptState", "native_output_held"]


class InterruptState:
    """Whether a SIGINT arrived while the guard was active."""

    def __init__(self) -> None:
        self.hit = False

    def check(self) -> None:
        """Raise ``KeyboardInterrupt`` if a SIGINT arrived."""
        if self.hit:
            raise KeyboardInterrupt


class _InterruptReportDropped:
    """``sys.stderr`` after a Ctrl-C: a line from CasADi that reports the ``KeyboardInterrupt`` it caught is
    dropped; everything else passes (a line that starts with ``CasADi - `` is held until it ends, to be judged)."""

    def __init__(self, stream) -> None:
        self.stream = stream
        self._held = ""

    def write(self, text: str) -> int:
        if not (self._held or text.startswith("CasADi - ")):
            return self.stream.write(text)
        self._held += text
        while "\n" in self._held:
            line, _, self._held = self._held.partition("\n")
            if "KeyboardInterrupt" not in line:
                self.stream.write(line + "\n")
            if self._held and not self._held.startswith("CasADi - "):
                self.stream.write(self._held)
                self._held = ""
        return len(text)

    def flush(self) -> None:
        if self._held and "KeyboardInterrupt" not in self._held:
            self.stream.write(self._held)
        self._held = ""
        self.stream.flush()

    def __getattr__(self, name):
        return getattr(self.stream, name)


@contextmanager
def interruptible():
    """Run a block that calls into CasADi; a Ctrl-C inside it ends as ``KeyboardInterrupt``.

    Guards nest: an interrupt inside an inner guard is also noted by the enclosing ones, so that an outer
    guard (a whole trim, a CLI command) still ends as ``KeyboardInterrupt`` if a solver swallowed it, at its
    next :meth:`InterruptState.check` or when it exits. Outside the main thread (where signal handlers cannot
    be installed), and in a process that ignores SIGINT, the block runs unguarded.
    """
    state = InterruptState()
    if threading.current_thread() is not threading.main_thread():
        yield state
        return
    previous = signal.getsignal(signal.SIGINT)
    if previous is signal.SIG_IGN:  # a process that ignores SIGINT (nohup, a background job) keeps ignoring it
        yield state
        return

    outer = getattr(previous, "interrupt_state", None)  # an enclosing guard: it learns of the interrupt too
    if outer is not None and outer.hit:  # interrupted already (and swallowed on the way): stop before more work
        raise KeyboardInterrupt

    installed = []

    def handler(signum, frame):
        state.hit = True
        if outer is not None:
            outer.hit = True
        if not isinstance(sys.stderr, _InterruptReportDropped):
            sys.stderr = _InterruptReportDropped(sys.stderr)
            installed.append(sys.stderr)
        raise KeyboardInterrupt

    handler.interrupt_state = state

    signal.signal(signal.SIGINT, handler)
    try:
        yield state
    except KeyboardInterrupt:
        raise
    except Exception as exc:  # a solver that turned the interrupt into an error
        if state.hit:
            raise KeyboardInterrupt from exc
        raise
    finally:
        signal.signal(signal.SIGINT, previous)
        if installed and sys.stderr is installed[0]:
            sys.stderr.flush()
            sys.stderr = installed[0].stream
    state.check()


#: the process's stderr file descriptor, where native code writes
_NATIVE_STDERR = 2


def _flush_streams() -> None:
    for stream in (sys.stderr, sys.__stderr__):
        try:
            stream.flush()
        except (AttributeError, OSError, ValueError):
            pass


@contextmanager
def native_output_held(state: InterruptState | None = None):
    """Hold what native code (CVODES, CasADi's C++) writes to the process's stderr (file descriptor 2) during the
    block: replayed when the block ends normally or with an error, dropped when it ends by a Ctrl-C (an
    interrupted CVODES run prints its failure and every input of the failing Function, some sixty lines, before
    the interrupt can end the run). Only in the main thread (the descriptor is the whole process's); without a
    temp file to hold it in, the block runs unheld.

    Parameters
    ----------
    state : InterruptState, optional
        The guard's state: when it noted a SIGINT, the held output is dropped even if the block returned.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    try:
        hold = tempfile.TemporaryFile()
        saved = os.dup(_NATIVE_STDERR)
    except OSError:  # no temp space or no descriptor 2: run unheld
        yield
        return
    interrupted = False
    try:
        _flush_streams()
        os.dup2(hold.fileno(), _NATIVE_STDERR)
        yield
    except KeyboardInterrupt:
        interrupted = True
        raise
    finally:
        _flush_streams()
        os.dup2(saved, _NATIVE_STDERR)  # first: whatever else fails below, stderr is back
        os.close(saved)
        try:
            if not interrupted and not (state is not None and state.hit):
                hold.seek(0)
                data = hold.read()
                if data:
                    os.write(_NATIVE_STDERR, data)
        finally:
            hold.close()
