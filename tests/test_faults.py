"""Library and command-line inputs that used to be silently replaced, truncated or refused only after real work:
each is now refused at once, naming the value and what was expected, and a refused command leaves no folder."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ornithopter_ocp import build_model, trim
from ornithopter_ocp.analysis.trim import TrimProblem
from ornithopter_ocp.cli.main import main
from ornithopter_ocp.control.planner.planner import Planner, min_beats


@pytest.mark.parametrize("kwargs, match", [({"intervals": 0}, "intervals = 0"), ({"degree": 0}, "degree = 0"),
                                           ({"intervals": 2.5}, "intervals = 2.5"), ({"degree": True}, "degree")])
def test_a_zero_or_fractional_mesh_is_refused_not_replaced_by_the_default(model, kwargs, match):
    with pytest.raises(ValueError, match=match):
        TrimProblem(model, **kwargs)


def test_a_fractional_strip_count_is_refused_not_truncated(vehicle):
    with pytest.raises(ValueError, match="strips = 2.5"):
        build_model(vehicle, strips=2.5)
    assert build_model(vehicle, strips=3).description is not None


@pytest.mark.parametrize("kwargs, match", [({"guess_speed": 0.0}, "guess_speed"), ({"guess_speed": 1e300}, "guess_speed"),
                                           ({"guess_speed": math.nan}, "guess_speed"), ({"guess_alpha": 2.0}, "guess_alpha"),
                                           ({"tol": math.nan}, "tol"), ({"tol": -1.0}, "tol"), ({"tol": 0.0}, "tol")])
def test_start_guesses_and_tolerances_are_checked_before_solving(model, kwargs, match):
    with pytest.raises(ValueError, match=match):
        trim(model, **kwargs)


def test_numpy_numbers_are_numbers(model):
    import numpy as np

    from ornithopter_ocp.analysis.trim import _check_start_guesses

    _check_start_guesses(np.float64(8.0), np.float32(0.2), np.float64(1e-8))
    _check_start_guesses(np.int64(8), None, 1e-8)
    with pytest.raises(ValueError, match="guess_speed"):
        _check_start_guesses(True, None, 1e-8)


def test_a_plan_with_fewer_knots_than_end_conditions_is_refused(model, paper_trim):
    n = min_beats(model)
    assert n == len(model.description.periodic_states) + 2
    with pytest.raises(ValueError, match=f"at least {n} wingbeats"):
        Planner(model, paper_trim, n - 1, progress=None)


@pytest.mark.parametrize("argv, needle", [
    (["simulate", "--tail-step", "50:5", "--duration", "1"], "after the end of the flight"),
    (["simulate", "--tail-step", "nan:5", "--duration", "1"], "step time >= 0"),
    (["trim-curve", "--speeds", "-5", "12", "3"], "--speeds -5 12 3"),
    (["levelup", "--free-duration", "-5", "20"], "--free-duration"),
    (["levelup", "--duration", "0.3"], "at least 7 wingbeats"),
    (["branches", "--parameter", "bogus"], "--parameter 'bogus'"),
    (["sweep", "--amplitudes-deg", "95", "--no-progress"], "--amplitudes-deg"),
    (["sweep", "--phase-range-deg", "0", "1000", "3", "--no-progress"], "--phase-range-deg"),
    (["turn", "--heading-change-deg", "0"], "--heading-change-deg"),
])
def test_refused_commands_name_the_flag_and_leave_no_folder(tmp_path, capsys, argv, needle):
    out = tmp_path / "never"
    assert main(argv + ["--out", str(out)]) == 2
    assert needle in capsys.readouterr().err
    assert not out.exists()


def test_too_few_samples_per_cycle_are_refused(capsys):
    assert main(["wing", "--samples", "2"]) == 2  # 2 samples miss the mean lift by 7 %
    assert "--samples" in capsys.readouterr().err
    assert main(["wing", "--samples", "16"]) == 0


def test_no_background_build_outlives_its_process_and_no_temp_file_is_left(tmp_path, capsys):
    import os
    import subprocess
    import time

    from ornithopter_ocp.core.codegen import BackgroundBuilds, _compile, clean_stale

    builds = BackgroundBuilds()
    temp = tmp_path / ".lib.so.123.bg.tmp"
    temp.write_text("half a library")
    proc = subprocess.Popen(["sleep", "60"], process_group=0)
    builds.add(proc, (temp,))
    assert builds.cancel() == 1
    assert proc.poll() is not None and not temp.exists()  # killed, its temp file removed
    err = capsys.readouterr().err
    assert "cancelled at exit" in err and "ornithopter-ocp compile" in err
    # a failed compile leaves no temp file; stale temp files of interrupted runs are removed after an hour
    bad = tmp_path / "bad.c"
    bad.write_text("this is not C")
    ok, err = _compile("gcc", ("-O0", "-fPIC", "-shared"), bad, tmp_path / "bad.so")
    assert not ok and err and not list(tmp_path.glob(".*.tmp"))
    old, new = tmp_path / ".x.so.9.tmp", tmp_path / ".y.so.9.tmp"
    old.write_text(""), new.write_text("")
    os.utime(old, (time.time() - 7200, time.time() - 7200))
    clean_stale(tmp_path)
    assert not old.exists() and new.exists()


@pytest.mark.slow  # a child process: about 3 s
def test_a_file_size_limit_ends_in_one_line_not_a_traceback(tmp_path):
    import resource
    import subprocess
    import sys

    def limit():  # 20 kB: the figure cannot be written
        resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, 20_000))

    out = subprocess.run([sys.executable, "-m", "ornithopter_ocp", "mass", "--out", str(tmp_path / "m")],
                         capture_output=True, text=True, timeout=120, preexec_fn=limit)
    assert out.returncode == 1
    assert "File too large" in out.stderr and "Traceback" not in out.stderr
    assert not list((tmp_path / "m").glob("*.tmp")) and not list((tmp_path / "m").glob(".*.tmp"))


@pytest.mark.parametrize("case", ["blows_up", "nan", "huge_period"])
def test_an_ode_that_blows_up_or_returns_nan_stops_at_once_with_an_orbit_error(case):
    import time

    import casadi as ca

    import ornithopter_ocp as oo

    t, x = ca.SX.sym("t"), ca.SX.sym("x")
    rhs = {"blows_up": x**2 + 1, "nan": ca.sqrt(-1 - x**2), "huge_period": -x + ca.sin(t)}[case]
    ode = ca.Function(f"ode_{case}", [t, x], [rhs])
    t0 = time.perf_counter()
    with pytest.raises(oo.OrbitError, match="x_guess"):
        oo.periodic_orbit(ode, [0.5], period=1e300 if case == "huge_period" else 1.0)
    assert time.perf_counter() - t0 < 10.0  # it used to run past 120 s, printing millions of warnings


_DAMAGED_RUN = """
import sys, casadi as ca, numpy as np
from ornithopter_ocp.core.codegen import compile_function
x = ca.SX.sym("x", 3)
fn = ca.Function("damage_probe", [x], [ca.sin(x) * 2.5])
msgs = []
cf = compile_function(fn, directory=sys.argv[1], log=msgs.append, background=False)
ok = np.allclose(np.asarray(cf.function([0.1, 0.2, 0.3])).ravel(), 2.5 * np.sin([0.1, 0.2, 0.3]))
print(cf.compiled, cf.cached, ok, "|".join(msgs))
"""


@pytest.mark.parametrize("damage", ["cut", pytest.param("random", marks=pytest.mark.slow)])
def test_a_damaged_library_with_a_forged_checksum_is_caught_in_a_child_and_rebuilt(tmp_path, damage):
    import hashlib
    import os
    import subprocess
    import sys

    import numpy as np

    run = [sys.executable, "-c", _DAMAGED_RUN, str(tmp_path)]
    first = subprocess.run(run, capture_output=True, text=True, timeout=120)
    assert first.returncode == 0 and first.stdout.startswith("True False True"), first.stderr[-500:]
    lib = next(tmp_path.glob("damage_probe_*.so"))
    data = lib.read_bytes()
    bad = data[: len(data) // 2] if damage == "cut" else np.random.default_rng(1).bytes(len(data))
    tmp = tmp_path / "bad.tmp.so"
    tmp.write_bytes(bad)
    os.replace(tmp, lib)
    lib.with_suffix(".sha256").write_text(f"{hashlib.sha256(bad).hexdigest()}  {lib.name}\n")  # forged to match
    again = subprocess.run(run, capture_output=True, text=True, timeout=120)
    assert again.returncode == 0, again.stderr[-500:]  # it used to die of a Bus error (exit 135)
    compiled, cached, ok, msgs = again.stdout.strip().split(" ", 3)
    assert (compiled, cached, ok) == ("True", "False", "True")  # rebuilt, right numbers
    assert "does not load (damaged)" in msgs


@pytest.mark.parametrize("delay", [0.2, pytest.param(0.6, marks=pytest.mark.slow)])
def test_ctrl_c_while_the_tool_starts_is_one_line_and_exit_130(tmp_path, delay):
    import signal
    import subprocess
    import sys
    import time

    proc = subprocess.Popen([sys.executable, "-m", "ornithopter_ocp", "modes", "--out", str(tmp_path / "m")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    time.sleep(delay)  # while the package imports (about a second), or just after
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err[-1000:]
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1 and "interrupted" in err
    assert not (tmp_path / "m" / "modes.json").exists()


@pytest.mark.slow  # a child process: about 4 s
def test_a_ctrl_c_inside_cvodes_prints_no_native_dump(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    script = ("import sys, numpy as np, casadi as ca\n"
              "from ornithopter_ocp.periodic.monodromy import monodromy_sensitivity\n"
              "t, x, p = ca.SX.sym('t'), ca.SX.sym('x', 2), ca.SX.sym('p', 1)\n"
              "ode = ca.Function('slow', [t, x, p], [ca.vertcat(x[1], -p[0] * ca.sin(x[0]) + 0.3 * ca.cos(40 * t))])\n"
              "print('START', flush=True)\n"
              "try:\n"
              "    monodromy_sensitivity(ode, [0.5, 0.0], [9.0], 0.0, 2.0e4, rtol=1e-12, atol=1e-12)\n"
              "except KeyboardInterrupt:\n"
              "    print('INTERRUPTED', flush=True)\n")
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    assert proc.stdout.readline().strip() == "START"
    time.sleep(1.0)  # inside CVODES
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert "INTERRUPTED" in out
    assert "Input 0" not in err and len(err.strip().splitlines()) <= 1, err[:800]


@pytest.fixture
def no_worker_cluster():
    distributed = pytest.importorskip("distributed")
    cluster = distributed.LocalCluster(n_workers=0, processes=False, dashboard_address=None, silence_logs=50)
    yield cluster
    try:
        cluster.close()
    except Exception:  # noqa: BLE001  (already closed by the test)
        pass


@pytest.mark.slow  # a Dask scheduler: about 10 s
def test_a_study_with_no_dask_worker_stops_within_the_stated_time(no_worker_cluster, monkeypatch):
    import time

    from ornithopter_ocp.design import executor
    from ornithopter_ocp.design.map import design_spec

    monkeypatch.setattr(executor, "NO_WORKER_TIMEOUT_S", 3.0)
    spec = design_spec(["body.mass_centre_x_m=-0.012:-0.008:2"], speed_mps=8.0, chunk_size=1)
    done = []
    t0 = time.monotonic()
    with pytest.raises(executor.SchedulerError, match="no Dask worker for 3 s with 2 chunk"):
        executor.run_chunks(spec, {0: [0], 1: [1]}, lambda n, r: done.append(n),
                            scheduler=no_worker_cluster.scheduler_address)
    assert 3.0 <= time.monotonic() - t0 < 20.0 and not done


@pytest.mark.slow  # a Dask scheduler: about 10 s
def test_an_unreachable_scheduler_is_one_line_within_seconds(tmp_path, capsys):
    import time

    pytest.importorskip("distributed")
    t0 = time.monotonic()
    code = main(["design-map", "--scheduler", "tcp://127.0.0.1:9", "--vary", "body.mass_centre_x_m=-0.012:-0.008:2",
                 "--out", str(tmp_path / "d")])
    assert code == 1 and time.monotonic() - t0 < 30.0
    err = capsys.readouterr().err
    assert "no Dask scheduler answered" in err and "Traceback" not in err


@pytest.mark.slow  # a Dask scheduler closed mid-study: about 10 s
def test_a_scheduler_lost_mid_study_is_one_error_and_keeps_the_finished_chunks():
    import threading
    import time

    distributed = pytest.importorskip("distributed")
    from ornithopter_ocp.design import executor
    from ornithopter_ocp.design.map import design_spec

    cluster = distributed.LocalCluster(n_workers=0, processes=True, dashboard_address=None, silence_logs=50)
    spec = design_spec(["body.mass_centre_x_m=-0.012:-0.008:2"], speed_mps=8.0, chunk_size=1)
    threading.Thread(target=lambda: (time.sleep(2.0), cluster.close()), daemon=True).start()
    with pytest.raises(executor.SchedulerError, match="lost the Dask scheduler with 2 chunk"):
        executor.run_chunks(spec, {0: [0], 1: [1]}, lambda n, r: None, scheduler=cluster.scheduler_address)


def test_casadis_report_of_a_caught_interrupt_is_dropped_and_the_rest_kept(capsys):
    """After a Ctrl-C inside a guard, the line CasADi writes about the KeyboardInterrupt it caught is dropped (the
    command says 'interrupted' once); other output, CasADi's too, passes."""
    import os
    import signal
    import sys
    import time

    from ornithopter_ocp.core.interrupts import interruptible

    previous = signal.signal(signal.SIGINT, signal.default_int_handler)  # also under nohup (SIGINT ignored)
    try:
        with pytest.raises(KeyboardInterrupt):
            with interruptible():
                try:
                    os.kill(os.getpid(), signal.SIGINT)
                    time.sleep(1.0)  # the handler runs here
                except KeyboardInterrupt:  # what CasADi does inside IPOPT, then reports it
                    sys.stderr.write("CasADi - 2026-12-24 11:21:12 WARNING(\"KeyboardInterruptException\") ")
                    sys.stderr.write("[.../casadi/interfaces/ipopt/ipopt_nlp.cpp:196]\n")
                    sys.stderr.write("CasADi - another warning\nplain text\n")
    finally:
        signal.signal(signal.SIGINT, previous)
    err = capsys.readouterr().err
    assert "KeyboardInterruptException" not in err
    assert "CasADi - another warning\n" in err and "plain text\n" in err
    assert not type(sys.stderr).__name__.startswith("_Interrupt")


def test_a_cancelled_build_leaves_no_process_of_its_group_not_even_a_zombie():
    import subprocess
    from pathlib import Path

    from ornithopter_ocp.core.codegen import stop_group

    # a shell running a driver that runs a child, as 'sh -c "gcc ..."' runs cc1
    proc = subprocess.Popen(["sh", "-c", "sh -c 'sleep 60; true'; true"], process_group=0)
    import time
    time.sleep(0.3)
    stop_group(proc)
    time.sleep(0.2)
    left = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            if int(stat[stat.rindex(")") + 2:].split()[2]) == proc.pid:
                left.append(stat[:60])
    assert proc.poll() is not None and left == []
