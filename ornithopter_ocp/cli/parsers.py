"""The subcommands' arguments (every option with a help text; defaults shown by ``--help``)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from ..analysis.trim import FREE_CHOICES, TRIM_MESH
from ..control.planner.nlp import PlannerSettings
from ..periodic.riccati import DEFAULT_MAX_DEVIATIONS
from ..study.plan import STAGES
from .bifurcation import add_boundary_command
from .common import DEFAULT_OUT, LEVEL_AIRSPEED, shipped_value
from .common import scenario_default as _sd
from .design import add_design_commands
from .track import add_track_command

__all__ = ["add_subcommands"]

_PLAN = PlannerSettings()
#: how the help names a default of the scenario's [trim]
_ALTITUDE = "the scenario's trim altitude"
#: the default of --case with --trim FILE
_CASE_OF_TRIM = "with --trim, the file's case, and another --case is refused"


def _out_folder(text: str) -> Path:
    """``--out``: a non-empty path (whether it is a writable folder is checked before computing)."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"{text!r}: expected an output folder")
    return Path(text)


def _common(p, *, out: bool = True, scenario: bool = False, json_flag: bool = False, required_out: bool = True,
            guarded_out: bool = False):
    """The shared flags; ``guarded_out``: ``--out`` may be left out, for ``./results`` unless that is a study's results
    folder (:func:`~ornithopter_ocp.cli.common.default_out`)."""
    p.add_argument("--config", type=Path, default=None, help="vehicle TOML file (default: the scenario's, "
                   "the shipped problems/cybird_p1.toml)")
    if scenario:
        p.add_argument("--scenario", type=Path, default=None,
                       help="study scenario TOML file (default: the shipped problems/paper.toml)")
    if guarded_out:
        p.add_argument("--out", type=_out_folder, default=None,
                       help=f"output folder (created; checked writable before computing) (default: ./{DEFAULT_OUT}, "
                            "kept for the scripts that rely on it, unless that folder holds a study's "
                            "results, the manifest.json of 'reproduce' (as the repository's tracked results/ does): "
                            "then --out is required, as for the other commands, and '--out results' writes there)")
    elif out:
        p.add_argument("--out", type=_out_folder, required=required_out, default=None if required_out else Path("results"),
                       help="output folder (created; checked writable before computing)")
    if json_flag:
        p.add_argument("--json", action="store_true", help="print the result as one JSON object on stdout")


def _trim_file(p):
    p.add_argument("--trim", type=Path, default=None, metavar="FILE",
                   help="start from this trim instead of trimming: the JSON of 'trim --json --out' (its "
                        "trim_<case>.json, or its stdout); refused unless it is a verified trim of this command's "
                        "vehicle and degrees of freedom (default: trim here)")


def _mesh(p):
    p.add_argument("--intervals", type=int, default=TRIM_MESH.intervals, help="collocation intervals per period "
                   "(refined automatically until the periodicity residual is at most 1e-8)")
    p.add_argument("--degree", type=int, default=TRIM_MESH.degree, help="collocation degree")
    p.add_argument("--scheme", choices=["legendre", "radau"], default=TRIM_MESH.scheme, help="collocation points")
    p.add_argument("--backend", choices=["compiled", "sx"], default="compiled",
                   help="right-hand side compiled to C (cached) or run by the CasADi virtual machine")


def _dof(p):
    p.add_argument("--dof", type=int, choices=[3, 6], default=3,
                   help="degrees of freedom: 3, longitudinal (x_E, z_E, theta); 6, the full vehicle with per-side "
                        "wings, fin and rudder (lateral modes)")


def _climb() -> str:
    """The shipped scenario's climb of the level-up, from its trim altitude to its target."""
    start, target = shipped_value("trim", "altitude_m"), shipped_value("levelup", "target_altitude_m")
    return f"{target - start:+.4g} m ({start:g} to {target:g} m)"


def _wing(sub, fmt):
    w = sub.add_parser("wing", help="cycle-mean wing loads in a frozen free stream", formatter_class=fmt,
                       description="Cycle-mean lift, thrust, input power and separated fraction of the two wings in a "
                                   "frozen free stream (the wind-tunnel view of the flapping wing).")
    _common(w, out=False, json_flag=True)
    w.add_argument("--fidelity", choices=["delaurier1993", "extended"], default="extended",
                   help="strip theory: DeLaurier 1993 as published, or the flight-coupled large-angle model")
    w.add_argument("--speed", type=float, default=8.0, help="free stream U [m/s]")
    w.add_argument("--frequency", type=float, default=None, help="flapping frequency [Hz] (default: vehicle file)")
    w.add_argument("--amplitude-deg", type=float, default=None, help="flapping amplitude theta1_max [deg] (default: vehicle file)")
    w.add_argument("--twist-deg", type=float, default=None, help="tip twist amplitude beta0_max [deg] (default: vehicle file)")
    w.add_argument("--phase-deg", type=float, default=None, help="twist phase psi [deg] (default: vehicle file)")
    w.add_argument("--axis-angle-deg", type=float, default=None, help="flapping-axis angle theta_a [deg] (default: vehicle file)")
    w.add_argument("--incidence-deg", type=float, default=None, help="wing incidence theta_w [deg] (default: vehicle file)")
    w.add_argument("--strips", type=int, default=None, help="strips per wing (default: vehicle file; at most 200)")
    w.add_argument("--samples", type=int, default=400, help="time samples per cycle (at most 20000)")
    w.add_argument("--export-polar", metavar="FILE.csv", default=None,
                   help="write the analytic section law as a polar table (alpha_deg, cl, cd, cm every 0.2 deg through "
                        "360 deg, at the Reynolds number of --speed) that, named in [aero] section_polar, reproduces the "
                        "analytic model; nothing else is computed (default: none, the wing loads are computed)")
    w.add_argument("--export-surface", choices=["wing", "tail"], default="wing",
                   help="whose section law --export-polar writes (default: wing)")


def _sweep(sub, fmt):
    s = sub.add_parser("sweep", help="parametric study of mean lift and thrust (paper Figs. 5, 6)", formatter_class=fmt,
                       description="Cycle-mean lift and thrust over amplitude x twist x phase in a frozen free stream, "
                                   "and the automatically selected cruise condition.")
    _common(s, scenario=True)
    s.add_argument("--fidelity", choices=["delaurier1993", "extended"], default="extended", help="strip theory")
    s.add_argument("--speed", type=float, default=None,
                   help=f"free stream U [m/s] ({_sd('sweep', 'speed_mps', 'm/s')})")
    s.add_argument("--frequency", type=float, default=None,
                   help=f"flapping frequency [Hz] ({_sd('sweep', 'frequency_hz', 'Hz')})")
    s.add_argument("--axis-angle-deg", type=float, default=None,
                   help=f"flapping-axis angle [deg] ({_sd('sweep', 'axis_angle_deg', 'deg')})")
    s.add_argument("--amplitudes-deg", type=float, nargs="+", default=None,
                   help=f"flapping amplitudes [deg] ({_sd('sweep', 'amplitudes_deg', 'deg')})")
    s.add_argument("--twist-range-deg", type=float, nargs=3, default=None, metavar=("START", "STOP", "COUNT"),
                   help=f"tip twist amplitudes [deg] ({_sd('sweep', 'twist_range_deg', 'deg')})")
    s.add_argument("--phase-range-deg", type=float, nargs=3, default=None, metavar=("START", "STOP", "COUNT"),
                   help=f"twist phases [deg] ({_sd('sweep', 'phase_range_deg', 'deg')})")
    s.add_argument("--strips", type=int, default=None, help=f"strips per wing ({_sd('sweep', 'strips')})")
    s.add_argument("--samples", type=int, default=None, help=f"time samples per cycle ({_sd('sweep', 'samples')})")
    s.add_argument("--threads", type=int, default=2, help="threads of the mapped evaluation")
    s.add_argument("--no-progress", action="store_true", help="no progress bar")


def _flight(sub, fmt):
    m = sub.add_parser("mass", help="system mass centre and pitch inertia over a flapping cycle (Figs. 2, 3)",
                       formatter_class=fmt, description="Mass properties over one flapping cycle.")
    _common(m)
    sm = sub.add_parser("simulate", help="fly the vehicle in time (RK4 or CVODES)", formatter_class=fmt,
                        description="Flight from level flight with a constant or stepped tail pitch.")
    _common(sm, json_flag=True)
    sm.add_argument("--tail-pitch-deg", type=float, default=5.0, help="tail pitch (trailing edge up +) [deg]")
    sm.add_argument("--tail-step", action="append", default=[], metavar="TIME:DEG",
                    help="from TIME [s] on, tail pitch DEG [deg] (repeatable)")
    sm.add_argument("--duration", type=float, default=20.0, help="flight time [s] (at most 3600)")
    sm.add_argument("--speed", type=float, default=8.0, help="initial airspeed [m/s] (level flight)")
    sm.add_argument("--alpha-deg", type=float, default=10.0, help="initial angle of attack = pitch attitude [deg]")
    sm.add_argument("--altitude", type=float, default=10.5, help="initial altitude [m]")
    sm.add_argument("--method", choices=["rk4", "cvodes"], default="rk4", help="integrator")
    sm.add_argument("--steps-per-period", type=int, default=64, help="RK4 steps per wingbeat (8 to 4096)")
    _dof(sm)
    sm.add_argument("--roll-deg", type=float, default=0.0, help="initial bank angle, right wing down + [deg] "
                    "(--dof 6)")
    sm.add_argument("--sideslip-deg", type=float, default=0.0, help="initial sideslip, air from the right + [deg] "
                    "(--dof 6)")
    sm.add_argument("--rudder-deg", type=float, default=0.0, help="rudder, trailing edge left + [deg] (--dof 6, "
                    "a vehicle with a [fin])")
    sm.add_argument("--flap-differential-deg", type=float, default=0.0,
                    help="flapping amplitude left minus right [deg] (--dof 6)")


def _trims(sub, fmt):
    for name, helptext in (("trim", "periodic-orbit trim (paper case or level cruise)"),
                           ("modes", "Floquet modes of the trimmed orbit (phugoid, short period; with --dof 6 also "
                                     "roll subsidence, Dutch roll, spiral)"),
                           ("trim-curve", "level-flight trim continued over mean airspeed"),
                           ("calibrate", "reproduce the calibration (twist phase and body mass-centre x)")):
        tp = sub.add_parser(name, help=helptext, formatter_class=fmt, description=helptext[0].upper() + helptext[1:] + ".")
        _common(tp, scenario=True, json_flag=name in ("trim", "modes", "calibrate"))
        _mesh(tp)
        if name in ("trim", "modes"):
            _dof(tp)
            tp.add_argument("--case", choices=["paper", "level", "turn"], default="paper" if name == "trim" else None,
                            help="paper: free tail pitch, level flight from the paper's start; level: free tail pitch "
                                 "and frequency at --speed; turn (--dof 6): a steady level turn at "
                                 "--turn-rate-deg-s and --speed, coordinated (tail pitch, rudder, differential "
                                 "amplitude and frequency free)" + ("" if name == "trim" else
                                 f" (default: paper; {_CASE_OF_TRIM})"))
            tp.add_argument("--turn-rate-deg-s", type=float, default=None,
                            help="mean heading rate of --case turn [deg/s], right turn + (required with it; default: none)")
            tp.add_argument("--speed", type=float, default=None, help="level-cruise mean airspeed [m/s] "
                            f"({_sd('trim', 'level_airspeed_mps', 'm/s')})")
        if name == "modes":
            _trim_file(tp)
            tp.add_argument("--continuation-steps", type=int, default=None,
                            help="steps of the amplitude continuation that cross-checks the branches "
                                 f"({_sd('modes', 'continuation_steps')})")
            tp.add_argument("--fast", action="store_true",
                            help="condensation and harmonic branches only (no CVODES, mesh and continuation checks)")
        if name == "trim-curve":
            tp.add_argument("--speeds", type=float, nargs=3, default=None, metavar=("FROM", "TO", "COUNT"),
                            help=f"mean airspeeds [m/s] ({_sd('trim_curve', 'speeds_mps', 'm/s')})")
        if name == "calibrate":
            tp.add_argument("--write", type=Path, default=None, metavar="FILE",
                            help="store the calibrated twist phase and mass-centre x in this existing vehicle "
                                 "file (a copy of problems/cybird_p1.toml, say); never the installed package's own (default: not written)")


def _levelup(sub, fmt):
    lu = sub.add_parser("levelup", help="level-up manoeuvre: tail steps replayed, and the optimal plan (Fig. 9)",
                        formatter_class=fmt, description="The paper's level-up replayed with tail-pitch steps and the "
                        "optimal tail-pitch plan between trims at two altitudes, verified by a CVODES re-flight.")
    _common(lu, scenario=True, json_flag=True)
    _trim_file(lu)
    lu.add_argument("--case", choices=["paper", "level"], default=None,
                    help="the trim flown from: paper, free tail pitch from the paper's start; level, free tail pitch "
                         f"and frequency at --speed (default: paper; {_CASE_OF_TRIM})")
    lu.add_argument("--speed", type=float, default=None, help="mean airspeed of --case level [m/s] "
                    f"({_sd('trim', 'level_airspeed_mps', 'm/s', words=LEVEL_AIRSPEED)})")
    lu.add_argument("--start-altitude", type=float, default=None, help="altitude of the trim flown from [m] "
                    f"({_sd('trim', 'altitude_m', 'm', words=_ALTITUDE)})")
    lu.add_argument("--target-altitude", type=float, default=None, help="final altitude [m] (default: the start "
                    f"altitude plus the scenario's climb, {_climb()})")
    lu.add_argument("--duration", type=float, default=None,
                    help=f"[s], whole wingbeats ({_sd('levelup', 'duration_s', 's')})")
    lu.add_argument("--replay-steps-deg", type=float, nargs=2, default=None, metavar=("FIRST", "SECOND"),
                    help="replay tail pitch relative to the trim from each step time [deg] "
                         f"({_sd('levelup', 'replay_steps_deg', 'deg')}; the steps at "
                         f"{', '.join(f'{t:g}' for t in shipped_value('levelup', 'step_times_s'))} s)")
    lu.add_argument("--intervals-per-beat", type=int, default=_PLAN.intervals_per_beat,
                    help="planner collocation intervals per wingbeat")
    lu.add_argument("--degree", type=int, default=_PLAN.degree, help="planner collocation degree")
    lu.add_argument("--delta-range-deg", type=float, default=10.0, help="|tail pitch - trim| bound [deg]")
    lu.add_argument("--rate-limit-deg-s", type=float, default=None, help="|tail pitch rate| bound [deg/s] "
                    "(default: the vehicle's tail servo, [servo] in the vehicle file: 600 deg/s for the shipped one)")
    lu.add_argument("--free-duration", type=float, nargs="+", default=None, metavar="SECONDS",
                    help="free final time: plan each of these durations [s] (whole wingbeats), keep the cheapest (default: "
                         "the one --duration)")


def _compile(sub, fmt):
    c = sub.add_parser("compile", help="build the optimised compiled libraries of a vehicle's models once",
                       formatter_class=fmt, description="Compile the vehicle's right-hand sides and their derivatives "
                       "at -O1 in the foreground, once (cached; measured for the shipped vehicle on 2 cores: 5.3 min for the "
                       "eight 3-DOF libraries, longer for 6 DOF). Without it, the "
                       "first run of a model builds at -O0 at once and starts the -O1 build in the background, "
                       "cancelled when the command exits if it has not finished.")
    _common(c, out=False, scenario=True)
    c.add_argument("--dof", type=int, nargs="+", choices=[3, 6], default=[3, 6],
                   help="degrees-of-freedom counts of the models to build")


def _turn(sub, fmt):
    tu = sub.add_parser("turn", help="heading change: planned turn from straight trim to straight trim, re-flown, "
                        "tracked (6 DOF, servos)", formatter_class=fmt,
                        description="A heading change from the straight paper trim to the same trim on the new heading "
                        "at the same altitude, with the vehicle's servos in the model: planned by multiple shooting "
                        "over wingbeats, re-flown by CVODES (heading, altitude, bank), and tracked by a wingbeat-rate "
                        "time-varying LQR on vehicles with the scenario's mass and mass-centre errors.")
    _common(tu, scenario=True, json_flag=True, guarded_out=True)
    _trim_file(tu)
    tu.add_argument("--heading-change-deg", type=float, required=True,
                    help="heading change [deg], right turn +, 0 < |H| <= 180")
    tu.add_argument("--duration-s", type=float, default=None, help="manoeuvre time [s], whole wingbeats (default: "
                    "2.5 s plus the change at 25 deg/s)")
    tu.add_argument("--no-tracking", action="store_true", help="plan and re-fly only (no tracking flights)")


def _study(sub, fmt):
    b = sub.add_parser("branches", help="every trim: periodic orbits continued in a parameter, with stability",
                       formatter_class=fmt, description="Pseudo-arclength continuation of periodic orbits in a "
                       "control or parameter (folds, period doublings and Neimark-Sacker points located, largest "
                       "|multiplier| and pitch attitude along the branch), with every zero-climb crossing refined "
                       "into a verified trim, upright or inverted, and the paper trim's fold margins.")
    _common(b, scenario=True, json_flag=True)
    b.add_argument("--case", choices=["paper", "turn"], default="paper",
                   help="paper: the paper case continued in --parameter; turn: steady level turns at --speed from "
                        "straight flight to the tightest one, in six degrees of freedom")
    b.add_argument("--speed", type=float, default=None, help="mean airspeed of --case turn [m/s] "
                   f"({_sd('trim', 'level_airspeed_mps', 'm/s', words=LEVEL_AIRSPEED)})")
    b.add_argument("--max-turn-rate-deg-s", type=float, default=180.0, help="largest turn rate of --case turn "
                   "[deg/s]")
    b.add_argument("--turn-step-deg-s", type=float, default=10.0, help="turn-rate step of --case turn [deg/s]")
    b.add_argument("--parameter", default=None, help="control or parameter to continue, one of "
                   f"{', '.join(FREE_CHOICES)} ({_sd('branches', 'parameter')})")
    b.add_argument("--from-deg", type=float, default=None,
                   help=f"start of the range [deg] (angles; {_sd('branches', 'from_deg', 'deg')})")
    b.add_argument("--to-deg", type=float, default=None,
                   help=f"end of the range [deg] (angles; {_sd('branches', 'to_deg', 'deg')})")
    not_angle = ("the parameters that are not angles, and required for them: the scenario's range, from_deg and "
                 "to_deg, is an angle's; default: none")
    b.add_argument("--from", dest="from_value", type=float, default=None,
                   help=f"start of the range [SI] ({not_angle})")
    b.add_argument("--to", dest="to_value", type=float, default=None, help=f"end of the range [SI] ({not_angle})")
    b.add_argument("--include-inverted", action="store_true",
                   help="count level trims flying on the back (mean pitch beyond 90 deg) among the level trims")
    b.add_argument("--no-margins", action="store_true",
                   help="skip the fold margins of the paper trim (twist phase, frequency, tail pitch; about 50 s)")
    st = sub.add_parser("stabilize", help="periodic LQR tail feedback: gains, closed-loop multipliers, gust, tracking",
                        formatter_class=fmt, description="Phase-scheduled (periodic) LQR of the tail pitch on the "
                        "paper trim, its closed-loop Floquet multipliers, a 1-cosine gust and a tracked manoeuvre "
                        "under model error.")
    _common(st, scenario=True, json_flag=True)
    _dof(st)
    _trim_file(st)
    _stabilize_options(st)
    r = sub.add_parser("reproduce", help="run every stage of the study, writing to --out", formatter_class=fmt,
                       description="Every stage in order, resumable (verified files are skipped), and REPORT.md.")
    _common(r, scenario=True, required_out=False)
    r.add_argument("--force", action="store_true", help="rerun stages even if their inputs and files are unchanged")
    r.add_argument("--quick", action="store_true", help="the scenario's reduced grids and meshes (for tests)")
    r.add_argument("--only", nargs="+", default=None, metavar="STAGE",
                   help=f"run only these stages, of {', '.join(STAGES)} (default: every stage)")
    r.add_argument("--jobs", type=int, default=None, metavar="N",
                   help="stages run at once, each in a worker process; 1: in order in this process (default: "
                        "$ORNITHOPTER_OCP_JOBS, else the CPUs available, at most 2)")


def _stabilize_options(st):
    """``stabilize``: the gust and the Bryson weights of the periodic law (largest acceptable deviations)."""
    st.add_argument("--gust-amplitude", type=float, default=None, help="1-cosine vertical gust peak [m/s], up + "
                    f"({_sd('stabilize', 'gust_amplitude_mps', 'm/s')})")
    st.add_argument("--gust-duration", type=float, default=None,
                    help=f"gust length [s] ({_sd('stabilize', 'gust_duration_s', 's')})")
    st.add_argument("--gust-start", type=float, default=None,
                    help=f"gust onset [s] ({_sd('stabilize', 'gust_start_s', 's')})")
    dev = DEFAULT_MAX_DEVIATIONS
    st.add_argument("--max-pitch-deg", type=float, default=None, help="Bryson weight: largest acceptable pitch "
                    f"deviation [deg] (default: {math.degrees(dev['theta']):.3g} deg; 3 DOF)")
    st.add_argument("--max-u", type=float, default=None, help="Bryson weight: largest acceptable forward-velocity "
                    f"deviation [m/s] (default: {dev['u']:g} m/s; 3 DOF)")
    st.add_argument("--max-w", type=float, default=None, help="Bryson weight: largest acceptable normal-velocity "
                    f"deviation [m/s] (default: {dev['w']:g} m/s; 3 DOF)")
    st.add_argument("--max-pitch-rate-deg-s", type=float, default=None, help="Bryson weight: largest acceptable "
                    f"pitch-rate deviation [deg/s] (default: {math.degrees(dev['q']):.3g} deg/s; 3 DOF)")
    st.add_argument("--max-tail-pitch-deg", type=float, default=None, help="Bryson weight: largest acceptable "
                    "tail-pitch deviation from trim [deg] (default: 10 deg; 3 DOF)")


def add_subcommands(sub, fmt) -> None:
    """Add every subcommand to ``sub``."""
    for add in (_wing, _sweep, _flight, _trims, _levelup, _turn, _study, _compile):
        add(sub, fmt)
    add_design_commands(sub, fmt, _common)
    add_boundary_command(sub, fmt, _common)
    add_track_command(sub, fmt, _common, _trim_file)
