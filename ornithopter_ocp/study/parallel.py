"""Run a study's stages on several worker processes (``reproduce --jobs N``).

Each worker is a fresh (spawned) process with its own :class:`StudyContext`; a stage's upstream values
come from the upstream stages' files (their loaders), so a stage runs only after the stages it
``needs`` have finished. The parent schedules: among the stages whose needs are done, the one with the
longest remaining chain first (durations from the previous run's ``run_log.json``, else plan order). Every
manifest update stays in the parent, after the stage finished, exactly as in a serial run.

Measured on the 2-core machine: the paper study's stages take 2-45 s each and use one core for most of
their time (IPOPT, MUMPS, CVODES and Python are serial), so two workers finish the study in about 0.6 of
the serial time. Each worker evaluates its mapped functions on one thread (two workers share the two
cores).

A Ctrl-C stops the parent at once: the workers (which ignore SIGINT themselves) are terminated, the
running stages are not recorded, and the ``KeyboardInterrupt`` propagates (exit 130 in the CLI).
"""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import pickle
import queue
import signal
import sys
import threading
import time
import traceback
from dataclasses import replace
from pathlib import Path

from tqdm import tqdm

from ..analysis.scenario import load_scenario
from .context import StudyContext
from .plan import stage_plan

__all__ = ["StageFailed", "run_stages"]

#: seconds between the "still running" lines of the parent
HEARTBEAT_S = 15.0


class StageFailed(RuntimeError):
    """A stage raised in a worker (the worker's traceback is in the message)."""


def _worker(args: dict, tasks, results) -> None:
    """Worker loop: run the named stages until ``None`` arrives."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides; it terminates us on Ctrl-C
    os.environ["ORNITHOPTER_OCP_THREADS"] = "1"
    # a terminated worker runs no exit handler: it must start no background build that would outlive it
    os.environ["ORNITHOPTER_OCP_BACKGROUND_COMPILE"] = "0"

    tqdm.set_lock(threading.RLock())  # not tqdm's default process-shared lock, which a terminated worker leaks

    scen = load_scenario(args["scenario"], quick=args["quick"])
    if args["config"] is not None:
        scen = replace(scen, vehicle_path=Path(args["config"]))
    ctx = StudyContext(scen, args["out"], stream=sys.stdout, progress=False)
    plan = {s.name: s for s in stage_plan()}
    for s in plan.values():
        if s.load is not None:
            ctx.loaders[s.name] = s.load
    while True:
        name = tasks.get()
        if name is None:
            return
        stage = plan[name]
        t0 = time.perf_counter()
        try:
            ctx.load_needs(stage)
            res = stage.run(ctx)
            msg = {"name": name, "summary": res.summary, "files": res.files, "exit_code": res.exit_code,
                   "seconds": time.perf_counter() - t0, "log": ctx.log.entries}
        except Exception as exc:  # noqa: BLE001 -- reported to the parent, which raises
            tb = traceback.format_exc()
            try:
                pickle.dumps(exc)
                err = exc
            except Exception:  # noqa: BLE001
                err = None
            msg = {"name": name, "error": err, "traceback": tb}
        ctx.log.entries = {}
        results.put(msg)


def _priorities(plan, todo: list, out: Path) -> dict:
    """Longest remaining chain of each stage to run [s] (the previous run's durations; 1 s when unknown)."""
    seconds = {}
    try:
        seconds = {k: float(v.get("seconds", 1.0)) for k, v in
                   json.loads((out / "run_log.json").read_text()).get("stages", {}).items()}
    except (OSError, ValueError, AttributeError):
        pass
    names = set(todo)
    dependents = {s.name: [d.name for d in plan if s.name in d.needs and d.name in names] for s in plan}
    memo: dict = {}

    def chain(n):
        if n not in memo:
            memo[n] = seconds.get(n, 1.0) + max((chain(d) for d in dependents.get(n, [])), default=0.0)
        return memo[n]
    return {n: chain(n) for n in todo}


def _stop(procs) -> None:
    procs = [p for p in procs if p.pid is not None]  # an interrupt may come before every worker started
    for p in procs:
        if p.is_alive():
            p.terminate()
    for p in procs:
        p.join(2.0)
        if p.is_alive():
            p.kill()
            p.join()


def run_stages(plan, todo: list, *, jobs: int, args: dict, on_start, on_done, say) -> None:
    """Run the stages named in ``todo`` (plan order) on ``jobs`` worker processes.

    Parameters
    ----------
    plan : list of Stage
        The study's stages.
    todo : list of str
        The stages to run (the others are up to date or not chosen).
    jobs : int
        Worker processes.
    args : dict
        ``scenario``, ``config``, ``quick`` and ``out`` of the run (each worker loads them).
    on_start, on_done : callable
        ``on_start(name)``; ``on_done(message)`` with the stage's summary, files, exit code and seconds.
    say : callable
        Progress lines.
    """
    by = {s.name: s for s in plan}
    prio = _priorities(plan, todo, Path(args["out"]))
    ctxm = mp.get_context("spawn")
    tasks, results = ctxm.Queue(), ctxm.Queue()
    procs = [ctxm.Process(target=_worker, args=(args, tasks, results), daemon=True, name=f"stage-worker-{k}")
             for k in range(min(jobs, len(todo)))]
    for p in procs:
        p.start()
    pending, running, done = list(todo), {}, set()
    try:
        while pending or running:
            ready = [n for n in pending if all(d in done or d not in todo for d in by[n].needs)]
            for n in sorted(ready, key=lambda n: -prio[n])[:len(procs) - len(running)]:
                pending.remove(n)
                running[n] = time.perf_counter()
                on_start(n)
                tasks.put(n)
            try:
                msg = results.get(timeout=HEARTBEAT_S)
            except queue.Empty:
                dead = [p.name for p in procs if not p.is_alive()]
                if dead:
                    raise StageFailed(f"worker process(es) {dead} ended unexpectedly while running {list(running)}")
                now = time.perf_counter()
                say("  running: " + ", ".join(f"{n} ({now - t:.0f} s)" for n, t in running.items()))
                continue
            running.pop(msg["name"])
            if "traceback" in msg:
                if msg["error"] is not None:
                    msg["error"].add_note(f"(stage {msg['name']}, in a worker process)\n{msg['traceback']}")
                    raise msg["error"]
                raise StageFailed(f"stage {msg['name']} failed in a worker:\n{msg['traceback']}")
            done.add(msg["name"])
            on_done(msg)
        for _ in procs:
            tasks.put(None)
        for p in procs:
            p.join(10.0)
    finally:
        _stop(procs)
        for q in (tasks, results):
            q.close()
            q.join_thread()
        # drop every reference to the queues (the processes hold them too), so that their semaphores are
        # released now and not reported as leaked at exit when an interrupt's traceback keeps this frame
        procs.clear()
        del tasks, results, q
