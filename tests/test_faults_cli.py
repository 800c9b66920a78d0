"""Command-line faults: every refused command leaves no output folder; a Ctrl-C (to the command, or to the whole
process group of a parallel ``reproduce``) ends in one line with exit 130, no traceback, no native warning wall and
nothing recorded as done."""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ornithopter_ocp.analysis.scenario import load_scenario
from ornithopter_ocp.cli.common import check_args
from ornithopter_ocp.cli.main import build_parser, main


def _bad_vehicle(folder: Path) -> Path:
    """The shipped vehicle file with a negative wing span."""
    text = Path(load_scenario().vehicle_path).read_text()
    bad = folder / "bad_vehicle.toml"
    bad.write_text(text.replace("span_m = 0.50", "span_m = -0.50", 1))
    return bad


@pytest.mark.parametrize("argv, needle", [
    (["design-map", "--vary", "body.mass_centre_x_m=-0.012:-0.008:2", "--speed", "-3"], "--speed"),
    (["design-map", "--vary", "bogus.key=1:2:2"], "bogus.key"),
    (["levelup", "--duration", "0.3"], "at least 7 wingbeats"),
    (["simulate", "--duration", "-1"], "--duration"),
    (["calibrate", "--intervals", "0"], "--intervals"),
    (["mass", "--config", "BAD"], "span_m"),
    (["optimize-design", "--free", "bogus.key"], "bogus.key"),
    (["optimize-design", "--free", "body.mass_centre_x_m", "--max-multiplier", "0"], "--max-multiplier"),
    (["reproduce", "--only", "bogus"], "--only bogus"),
    (["reproduce", "--jobs", "0"], "--jobs"),
    (["sweep", "--amplitudes-deg", "95", "--no-progress"], "--amplitudes-deg"),
    (["trim-curve", "--speeds", "-5", "12", "3"], "--speeds"),
])
def test_every_refused_command_leaves_no_folder(tmp_path, capsys, argv, needle):
    argv = [str(_bad_vehicle(tmp_path)) if a == "BAD" else a for a in argv]
    out = tmp_path / "never" / "made"
    assert main(argv + ["--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err
    assert not (tmp_path / "never").exists()


@pytest.mark.parametrize("argv, says", [
    (["simulate", "--tail-step", "0.1:100", "--duration", "0.5"], "--tail-step '0.1:100': tail pitch 100 deg"),
    (["levelup", "--replay-steps-deg", "100", "5"], "--replay-steps-deg = 100.0; expected a number in [-60, 60] deg"),
    (["levelup", "--replay-steps-deg", "nan", "5"], "--replay-steps-deg = nan"),
    (["sweep", "--amplitudes-deg", "10", "--twist-range-deg", "0", "0", "1", "--no-progress"], "COUNT >= 2"),
    (["turn", "--heading-change-deg", "90", "--duration-s", "0.5"], "--duration-s 0.5; expected at least 6 wingbeats"),
    (["optimize-design", "--free", "wing.span_m", "--max-iter", "0"], "--max-iter = 0"),
    (["design-map", "--vary", "body.mass_centre_x_m=-0.012:-0.008:2", "--chunk-size", "0"],
     "chunk size 0 (--chunk-size)"),
    (["trim", "--degree", "12"], "--degree = 12; expected a number in [1, 9]"),  # was a CasADi assertion traceback
    (["branches", "--parameter", "tail_pitch", "--from", "0.1", "--to", "0.2"], "expected --from-deg / --to-deg [deg]"),
    (["branches", "--parameter", "tail_pitch", "--from-deg", "1", "--to", "0.2"], "--to for --parameter tail_pitch"),
    (["branches", "--parameter", "mass_centre_x", "--from-deg", "1", "--to-deg", "2"], "expected --from / --to [m]"),
    (["branches", "--parameter", "mass_centre_x", "--to", "-0.005"],  # was the degrees' range, read as metres
     "--parameter mass_centre_x (in m) without --from; expected --from and --to [m]"),
])
def test_refusals_speak_the_flag_and_unit_the_user_typed(tmp_path, capsys, argv, says):
    """Each was refused in the library's terms (or, for --degree 12, not at all: CasADi failed an assertion)."""
    out = tmp_path / "never"
    assert main(argv + ["--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert says in err and len(err.splitlines()) == 1, err
    # not the library's names and units (radians, the schedule, the flag of another option, a bare argument name)
    assert not any(w in err for w in (" rad", "[rad]", "tail schedule", "--tail-pitch-deg", "duration = ", "max_iter"))
    assert not out.exists()


@pytest.mark.parametrize("command", [["turn", "--heading-change-deg", "90"], ["track"]])
def test_track_and_turn_without_out_never_write_into_a_studys_results(command, tmp_path, monkeypatch, capsys):
    study = tmp_path / "study"
    (study / "results").mkdir(parents=True)
    (study / "results" / "manifest.json").write_text('{"stages": {}}')
    monkeypatch.chdir(study)
    assert main(command) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--out not given" in err and "expected --out DIR" in err, err
    assert [p.name for p in (study / "results").iterdir()] == ["manifest.json"]
    monkeypatch.chdir(Path(__file__).resolve().parents[1])  # the repository's root: its tracked results/
    assert main(command) == 2 and "--out not given" in capsys.readouterr().err
    monkeypatch.chdir(tmp_path)  # elsewhere the old default stands (the scripts that relied on it keep working)
    args = build_parser().parse_args(command)
    check_args(args)
    assert args.out == Path("results") and not (tmp_path / "results").exists()
    monkeypatch.chdir(study)  # and an explicit --out results is the user's choice
    args = build_parser().parse_args([*command, "--out", "results"])
    check_args(args)
    assert args.out == Path("results")


def _interrupt(argv, out: Path, delay_s: float) -> tuple[int, str, str]:
    """Run the CLI in a process group of its own, SIGINT the whole group after ``delay_s``; (exit code, stdout,
    stderr). No process of the group may outlive it."""
    proc = subprocess.Popen([sys.executable, "-m", "ornithopter_ocp", *argv, "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, process_group=0,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    time.sleep(delay_s)
    os.killpg(proc.pid, signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    t0 = time.monotonic()  # every worker of the group ends with the command (within a few seconds)
    while _running_in_group(proc.pid) and time.monotonic() - t0 < 5.0:
        time.sleep(0.1)
    assert _running_in_group(proc.pid) == []
    return proc.returncode, stdout, stderr


def _running_in_group(pgid: int) -> list[str]:
    """The processes of the group that are not zombies (an exited child waiting for init is done)."""
    alive = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":
            alive.append(stat.parent.name)
    return alive


def _one_interrupt_line(code: int, stdout: str, stderr: str) -> None:
    assert code == 130, stderr[-1500:]
    assert "Traceback" not in stderr + stdout and "Traceback" not in stdout
    assert not any(w in stderr for w in ("CasADi", "Error in Function", "Input 0", "warning"))
    lines = [ln for ln in stderr.strip().splitlines() if "interrupted" in ln]
    assert len(lines) == 1 and stderr.strip().splitlines()[-1] == lines[0]


@pytest.mark.slow  # about 10 s each
@pytest.mark.parametrize("argv, delay_s, result", [
    (["optimize-design", "--free", "body.mass_centre_x_m"], 4.0, "design_optimum.json"),
    (["optimize-design", "--free", "body.mass_centre_x_m"], 12.0, "design_optimum.json"),
    (["calibrate"], 2.5, "calibration.json"),
    (["stabilize"], 4.0, "stabilize.json"),
    (["stabilize"], 8.0, "stabilize.json"),
])
def test_interrupting_a_long_command_is_one_line_and_writes_no_result(tmp_path, argv, delay_s, result):
    out = tmp_path / "o"
    _one_interrupt_line(*_interrupt(argv, out, delay_s))
    assert not (out / result).exists() and not list(out.glob("*.json")) if out.exists() else True


@pytest.mark.slow  # about 15 s
def test_ctrl_c_to_the_process_group_of_a_parallel_reproduce(tmp_path):
    out = tmp_path / "r"
    code, stdout, stderr = _interrupt(["reproduce", "--quick", "--jobs", "2"], out, 10.0)
    _one_interrupt_line(code, stdout, stderr)
    assert len(stderr.strip().splitlines()) == 1  # the workers print nothing of their own
    if (out / "manifest.json").exists():  # only stages that finished before the interrupt, each file verified
        for rec in json.loads((out / "manifest.json").read_text())["stages"].values():
            for name, digest in rec["files"].items():
                assert hashlib.sha256((out / name).read_bytes()).hexdigest() == digest
    assert not list(out.glob(".*.tmp")) if out.exists() else True


def test_a_failed_trim_advises_what_the_command_line_can_set(tmp_path, capsys):
    assert main(["trim", "--scheme", "radau", "--degree", "9", "--intervals", "1", "--out", str(tmp_path / "t")]) == 2
    err = capsys.readouterr().err
    # converged on one interval, the re-integration disagrees: the advice is the command's mesh options
    assert "checks failed" in err and "give more --intervals or a higher --degree" in err
    assert "guess_speed" not in err  # an argument of the library's trim(), not an option of the command
