"""The optimised builds a process starts in the background: at the lowest CPU priority, in a process group of their
own, cancelled from their leaves up when the process exits (so that no build, not even a zombie, outlives the command
that started it)."""

from __future__ import annotations

import atexit
import os
import shlex
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

__all__ = ["BackgroundBuilds", "BACKGROUND", "stop_group", "clean_stale", "background_build"]


class BackgroundBuilds:
    """The optimised builds this process started: each is cancelled (its process group killed, its temp files
    removed) when the process exits, so that no build outlives the command that started it; one line then says
    how to build them for good (``ornithopter-ocp compile``)."""

    def __init__(self):
        self.running: list[tuple[subprocess.Popen, tuple[Path, ...]]] = []
        atexit.register(self.cancel)

    def add(self, proc: subprocess.Popen, files: tuple[Path, ...]) -> None:
        """Track a started build and the temp files it writes."""
        self.running.append((proc, files))

    def cancel(self) -> int:
        """Kill the builds still running and remove their files; the number cancelled."""
        n = 0
        for proc, files in self.running:
            if proc.poll() is None:
                n += 1
                stop_group(proc)
                for f in files:
                    f.unlink(missing_ok=True)
        self.running.clear()
        if n:
            try:
                print(f"ornithopter-ocp: {n} optimised (-O1) background build(s) cancelled at exit; the -O0 libraries "
                      "stay in use (about 2x slower). `ornithopter-ocp compile` builds the optimised ones once "
                      "(several minutes).", file=sys.stderr)
            except (AttributeError, OSError, ValueError):  # no stderr left at exit
                pass
        return n


def _group(pgid: int) -> dict[int, int] | None:
    """The live processes of process group ``pgid`` (pid -> parent pid), from /proc; None without /proc."""
    try:
        entries = [d for d in os.listdir("/proc") if d.isdigit()]
    except OSError:
        return None
    out = {}
    for d in entries:
        try:
            stat = Path(f"/proc/{d}/stat").read_text()
        except OSError:
            continue
        state, ppid, pgrp = stat[stat.rindex(")") + 2:].split()[:3]
        if int(pgrp) == pgid and state != "Z":
            out[int(d)] = int(ppid)
    return out


def stop_group(proc: subprocess.Popen, timeout: float = 3.0) -> None:
    """Stop a build's process group from its leaves up: each killed process is reaped by its parent in the group
    (the compiler driver reaps its compiler, the shell the driver, this process the shell), so none is left as an
    orphan for init to reap (killing the whole group at once leaves the compiler's zombie with parent 1 for seconds).
    Without /proc, or when the group does not end within ``timeout`` [s], the whole group is killed.

    Parameters
    ----------
    proc : subprocess.Popen
        The group's leader (started with ``process_group=0``).
    timeout : float
        Seconds before the whole group is killed.
    """
    deadline = time.monotonic() + timeout
    while proc.poll() is None and time.monotonic() < deadline:
        members = _group(proc.pid)
        if members is None:
            break
        parents = set(members.values())
        leaves = [p for p in members if p not in parents and p != proc.pid] or [proc.pid]
        for p in leaves:
            try:
                os.kill(p, signal.SIGKILL)
            except OSError:
                pass
        time.sleep(0.01)
    try:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=5)
    except (OSError, subprocess.TimeoutExpired):
        pass


#: this process's background builds (a process resource: cancelled at exit)
BACKGROUND = BackgroundBuilds()


def clean_stale(folder: Path, age_s: float = 3600.0) -> None:
    """Remove temp files and background sources older than ``age_s`` left by interrupted runs."""
    now = time.time()
    for pattern in (".*.tmp", ".*.tmp.sum", "*.bg.c"):
        for f in folder.glob(pattern):
            try:
                if now - f.stat().st_mtime > age_s:
                    f.unlink()
            except OSError:
                pass


def background_build(compiler: str, flags, src: Path, lib: Path, lock: Path | None = None) -> None:
    """Start a compile of ``src`` into ``lib`` (with its sidecar) at the lowest CPU priority; it is cancelled
    when this process exits if it has not finished (:class:`BackgroundBuilds`). Its two renames are done holding
    ``lock`` (the library's build lock, when ``flock`` is installed): a reader never sees one without the other."""
    tmp = lib.with_name(f".{lib.name}.{os.getpid()}.bg.tmp")  # one per process: concurrent runs do not collide
    q = shlex.quote
    side_tmp = Path(f"{tmp}.sha256")
    # the sidecar written whole and renamed first, then the library (as in the foreground build)
    renames = f"mv {q(str(side_tmp))} {q(str(lib.with_suffix('.sha256')))} && mv {q(str(tmp))} {q(str(lib))}"
    if lock is not None and shutil.which("flock"):
        renames = f"flock {q(str(lock))} sh -c {q(renames)}"
    script = (f"{q(compiler)} {' '.join(q(f) for f in flags)} {q(str(src))} -o {q(str(tmp))} -lm && "
              f"chmod 644 {q(str(tmp))} && "
              f"echo \"$(sha256sum {q(str(tmp))} | cut -d' ' -f1)  {q(lib.name)}\" > {q(str(side_tmp))} && "
              f"{renames} ; rm -f {q(str(tmp))} {q(str(side_tmp))} {q(str(src))}")
    # at the lowest priority, so that it takes only CPU time the foreground work leaves; in a process group of
    # its own (a Ctrl-C to the foreground job does not stop it) but in this session: a new session would be a
    # new scheduler autogroup, where nice does not count against this one (measured: three such builds took
    # 50-70 % of a core each during a first `reproduce`)
    nice = ["nice", "-n", "19"] if shutil.which("nice") else []
    try:
        proc = subprocess.Popen([*nice, "sh", "-c", script], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                process_group=0)
    except OSError:
        return
    BACKGROUND.add(proc, (tmp, side_tmp, src))
