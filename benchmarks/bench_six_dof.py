"""Six degrees of freedom: trim, Floquet and a first run on an empty compile cache, against the planar model.

Measured in one run on this machine, each against the same quantity of the planar model (the baseline):

* warm trim (the paper case from its own verified trim, re-solved and re-verified by CVODES);
* Floquet by collocation condensation (``floquet(model, trim)``, no cross-checks);
* a first run in a fresh process on an empty compile cache (``ORNITHOPTER_OCP_CACHE`` a new folder): build the
  model, compile its flow and Jacobian at -O0, trim, Floquet;
* the lateral multipliers against a finite-difference monodromy of independent CVODES re-integrations;
* a coordinated 45 deg/s turn at 8 m/s: from the level trim (continuation in three steps) and warm (re-solved from
  a turn at 40 deg/s), against the straight 6-DOF trim.

Run as ``python benchmarks/bench_six_dof.py [--repeat 5]`` (about 2 min on 2 cores).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

import numpy as np
from _common import header, stats, target_line, timed, write_results

import ornithopter_ocp as oo
from ornithopter_ocp.analysis.lateral import fd_monodromy
from ornithopter_ocp.analysis.scenario import load_scenario
from ornithopter_ocp.analysis.turn import turn_trim
from ornithopter_ocp.periodic.floquet import match_nearest
from ornithopter_ocp.study.stages_trim import paper_trim

_FIRST_RUN = """
import json, time, warnings
warnings.simplefilter("ignore")
t0 = time.perf_counter()
import ornithopter_ocp as oo
from ornithopter_ocp.analysis.scenario import load_scenario
from ornithopter_ocp.study.stages_trim import paper_trim
m = oo.build_model(dof={dof})
t = paper_trim(m, load_scenario(), search_others=False)
f = oo.floquet(m, t)
print(json.dumps({{"wall_s": time.perf_counter() - t0, "success": bool(t.success and f.success)}}))
"""


def _first_run(dof: int) -> dict:
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, ORNITHOPTER_OCP_CACHE=cache, ORNITHOPTER_OCP_BACKGROUND_COMPILE="0")
        out = subprocess.run([sys.executable, "-c", _FIRST_RUN.format(dof=dof)], env=env, capture_output=True,
                             text=True, timeout=900)
    if out.returncode != 0:
        raise RuntimeError(out.stderr[-2000:])
    return json.loads(out.stdout.strip().splitlines()[-1])


def _warm(model, trim, repeat: int):
    times = []
    for _ in range(repeat):
        r, dt = timed(lambda: oo.trim(model, guess=trim, tail_pitch=trim.tail_pitch, altitude=10.5))
        assert r.success
        times.append(dt)
    return stats(times)


def _floquet(model, trim, repeat: int):
    oo.floquet(model, trim)  # the Jacobian compiled and loaded
    times = []
    for _ in range(repeat):
        _, dt = timed(lambda: oo.floquet(model, trim))
        times.append(dt)
    return stats(times)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    m = header("bench_six_dof")
    scen = load_scenario()
    out = {"machine": m}
    for dof in (3, 6):
        model = oo.build_model(dof=dof)
        trim = paper_trim(model, scen, search_others=False)
        out[f"trim_warm_{dof}"] = _warm(model, trim, args.repeat)
        out[f"floquet_{dof}"] = _floquet(model, trim, args.repeat)
        if dof == 6:
            res = oo.floquet(model, trim)
            mu = np.array([x.multiplier for x in res.modes])
            fd = match_nearest(mu, np.linalg.eigvals(fd_monodromy(model, trim)))
            lat = [k for k, x in enumerate(res.modes) if x.plane == "lateral"]
            out["fd_lateral_error"] = float(np.abs(mu[lat] - fd[lat]).max())
        print(f"  {dof} DOF: warm trim median {out[f'trim_warm_{dof}']['median_s']:.3f} s, Floquet median "
              f"{out[f'floquet_{dof}']['median_s'] * 1e3:.1f} ms")
    model6 = oo.build_model(dof=6)
    rate = np.radians(45.0)
    turn, t_cold = timed(lambda: turn_trim(model6, rate, speed=8.0, altitude=10.5))
    near = turn_trim(model6, np.radians(40.0), speed=8.0, altitude=10.5)
    warm = []
    for _ in range(args.repeat):
        r, dt = timed(lambda: turn_trim(model6, rate, speed=8.0, altitude=10.5, guess=near))
        assert r.success
        warm.append(dt)
    out["turn_from_level_s"] = t_cold
    out["turn_warm"] = stats(warm)
    print(f"  45 deg/s turn: from the level trim {t_cold:.2f} s, warm median {out['turn_warm']['median_s']:.3f} s")
    for dof in (3, 6):
        out[f"first_run_{dof}"] = _first_run(dof)
        print(f"  {dof} DOF first run on an empty compile cache: {out[f'first_run_{dof}']['wall_s']:.1f} s")
    t3, t6 = out["trim_warm_3"]["median_s"], out["trim_warm_6"]["median_s"]
    f3, f6 = out["floquet_3"]["median_s"], out["floquet_6"]["median_s"]
    print(f"  ratios 6/3 DOF: warm trim {t6 / t3:.2f}x, Floquet {f6 / f3:.2f}x, first run "
          f"{out['first_run_6']['wall_s'] / out['first_run_3']['wall_s']:.2f}x")
    out["ratios_6_over_3"] = {"trim_warm": t6 / t3, "floquet": f6 / f3,
                              "first_run": out["first_run_6"]["wall_s"] / out["first_run_3"]["wall_s"]}
    out["targets"] = [
        target_line("6-DOF trim, warm (median)", t6, 2.0, " s"),
        target_line("6-DOF Floquet, collocation monodromy (median)", f6, 0.2, " s"),
        target_line("6-DOF first run on an empty compile cache", out["first_run_6"]["wall_s"], 60.0, " s"),
        target_line("turn trim, warm (median)", out["turn_warm"]["median_s"], 3.0, " s"),
        target_line("lateral multipliers vs finite-difference monodromy", out["fd_lateral_error"], 1e-6, "",
                    rel="<=", fmt=".2g"),
    ]
    write_results("bench_six_dof", out)
    return 0 if all(t["met"] for t in out["targets"]) else 1


if __name__ == "__main__":
    sys.exit(main())
