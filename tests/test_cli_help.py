"""Every ``--help`` option says its default and unit, and every closed set of values is listed."""

import argparse
import math
import re
import subprocess
import sys

import pytest

from ornithopter_ocp.analysis.scenario import load_scenario
from ornithopter_ocp.analysis.trim import FREE_CHOICES
from ornithopter_ocp.cli.common import LIMITS
from ornithopter_ocp.cli.main import build_parser
from ornithopter_ocp.design.model import valid_design_keys
from ornithopter_ocp.study.plan import STAGES

#: options whose values form a closed set that is not given as argparse choices: (command, flag) -> the values
CLOSED_SETS = {("reproduce", "--only"): list(STAGES), ("branches", "--parameter"): list(FREE_CHOICES),
               ("design-map", "--vary"): [k for k in valid_design_keys() if k != "flapping.frequency_hz"],
               ("optimize-design", "--free"): valid_design_keys()}
#: actions that take no value (nothing to default)
FLAGS = (argparse._HelpAction, argparse._StoreTrueAction, argparse._StoreFalseAction, argparse._VersionAction)


def _subparsers():
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices


def _options():
    for name, sp in _subparsers().items():
        fmt = sp._get_formatter()
        for action in sp._actions:
            if action.option_strings and not isinstance(action, FLAGS):
                yield name, action, " ".join(fmt._expand_help(action).split())


def test_every_option_states_its_default():
    missing = [f"{name} {a.option_strings[0]}: {text!r}" for name, a, text in _options()
               if not a.required and "default" not in text]
    assert not missing, "options whose help gives no default:\n" + "\n".join(missing)


def test_every_default_of_the_scenario_shows_the_shipped_value():
    # "default: scenario" alone leaves the user to open the scenario file: the shipped one's value follows it
    bare = [f"{name} {a.option_strings[0]}: {text!r}" for name, a, text in _options()
            if re.search(r"default: scenario(?!, [^\s)])", text)]
    assert not bare, "scenario defaults without their value:\n" + "\n".join(bare)
    scen = load_scenario()
    texts = {(name, a.option_strings[0]): text for name, a, text in _options()}
    expected = {("trim", "--speed"): f"default: scenario, {scen.trim.level_airspeed_mps:g} m/s",
                ("modes", "--speed"): f"default: scenario, {scen.trim.level_airspeed_mps:g} m/s",
                ("levelup", "--duration"): f"default: scenario, {scen.levelup.duration_s:g} s",
                ("track", "--duration"): f"default: scenario, {scen.levelup.duration_s:g} s",
                ("levelup", "--replay-steps-deg"): "default: scenario, " + ", ".join(
                    f"{math.degrees(v):g}" for v in scen.levelup.replay_steps) + " deg",
                ("modes", "--continuation-steps"): f"default: scenario, {scen.modes.continuation_steps}",
                ("stabilize", "--gust-amplitude"): f"default: scenario, {scen.stabilize.gust_amplitude_mps:g} m/s",
                ("sweep", "--twist-range-deg"): "default: scenario, 0 to 40 deg, 41 values",
                ("design-map", "--speed"): f"default: the scenario's level airspeed, {scen.trim.level_airspeed_mps:g} m/s"}
    wrong = [f"{k}: {texts[k]!r} lacks {v!r}" for k, v in expected.items() if v not in texts[k]]
    assert not wrong, "\n".join(wrong)


def test_the_predictive_controllers_settings_state_their_accepted_range():
    texts = {a.option_strings[0]: text for name, a, text in _options() if name == "track"}
    for flag in ("--updates-per-beat", "--horizon-beats", "--substeps", "--sqp-iterations", "--max-commanded-rate"):
        assert "accepted: " in texts[flag], (flag, texts[flag])
    assert "accepted: 2, 4, 8, 16, 32 or 64" in texts["--updates-per-beat"]
    assert "accepted: an integer >= 1" in texts["--sqp-iterations"]


def test_every_number_option_states_its_unit():
    # counts (intervals, steps, workers ...) are integers and need none; every float has a unit in brackets
    missing = [f"{name} {a.option_strings[0]}" for name, a, text in _options() if a.type is float and "[" not in text]
    assert not missing, "float options without a [unit]:\n" + "\n".join(missing)


def test_every_checked_number_shows_its_accepted_range():
    missing = [f"{name} {a.option_strings[0]}" for name, a, text in _options()
               if a.dest in LIMITS and f"accepted: {LIMITS[a.dest][0]:g} to {LIMITS[a.dest][1]:g}" not in text]
    assert not missing, "checked numbers without their range:\n" + "\n".join(missing)


def test_every_closed_set_is_listed():
    missing = []
    for name, a, text in _options():
        if a.choices is not None and a.metavar is not None:  # argparse lists choices only without a metavar
            missing += [f"{name} {a.option_strings[0]}: {c}" for c in a.choices if str(c) not in text]
        for c in CLOSED_SETS.get((name, a.option_strings[0]), ()):
            if c not in text:
                missing.append(f"{name} {a.option_strings[0]}: {c}")
    assert not missing, "values not listed in the help:\n" + "\n".join(missing)
    seen = {(name, a.option_strings[0]) for name, a, _ in _options()}
    assert set(CLOSED_SETS) <= seen


def test_choices_appear_in_the_rendered_help():
    subs = _subparsers()
    text = subs["levelup"].format_help()
    assert "{paper,level}" in text and "--free-duration" in text
    text = subs["wing"].format_help()
    assert "{delaurier1993,extended}" in text and "(default: vehicle file)" in " ".join(text.split())


@pytest.mark.parametrize("command", ["levelup", "stabilize"])
def test_python_dash_m_help(command):
    out = subprocess.run([sys.executable, "-m", "ornithopter_ocp", command, "--help"], capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "--trim FILE" in out.stdout


def test_track_and_turn_say_when_their_out_may_be_left_out():
    texts = {(name, a.option_strings[0]): text for name, a, text in _options()}
    for command in ("track", "turn"):
        text = texts[(command, "--out")]
        assert "default: ./results" in text and "manifest.json" in text and "--out is required" in text, text
    assert "default" not in texts[("levelup", "--out")]  # the other commands require it
