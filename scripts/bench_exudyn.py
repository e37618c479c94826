#!/usr/bin/env python3
"""Wall time per time step of ked and Exudyn on the same four-bar mesh, side by side in one run.

Both codes march the benchmark four-bar (resources/fourbar.json, ked's built-in description)
from rest through the same smooth speed ramp (scripts/compare_exudyn.py's CrankRamp: 0 to the
crank speed over one revolution of crank angle, 0.2 s at 600 rpm) and then --revolutions
revolutions at speed, with the same step h = one revolution / --steps-per-rev. The
repetitions alternate (ked's levels, then Exudyn's meshes, --repeats times) so that the load
of the shared machine falls on both alike; the tables give the median and the smallest time of
the repetitions, first in CPU time of the process (time.process_time: what the step costs,
hardly affected by other processes competing for the cores), then in wall time.

- ked: the angle-driven FMU (`ked export`, the built-in four-bar) through fmpy's FMU2Slave, as
  a user drives it: per communication step three fmi2SetReal (crank angle, speed and constant
  acceleration over the step, from the ramp), one fmi2DoStep and one fmi2GetReal of the crank
  torque and the two midspan stresses. Parameters mesh.elements_per_link, model.level (0
  linear, 1 stiffened, 2 exact), solver.max_step = h, init.steady_state = false (the
  quasi-static start). Timed: the loop of communication steps; not timed: instantiation,
  parameters and initialization (one-off). With --steps-per-call k each fmi2DoStep covers k
  time steps (k sub-steps inside the FMU): the difference to k = 1 is fmpy's cost per call.
- Exudyn: the model of scripts/compare_exudyn.py (ObjectBeamGeometricallyExact2D, 2-node
  elements; the crank rotation prescribed through Python offset user functions; sparse linear
  solver, generalized-alpha with spectral radius 0.9, the same Newton tolerances, Exudyn's
  default modified Newton, which keeps the Jacobian while the iteration contracts), without the
  pre-step sampling function, solution file or sensors. Timed: mbs.SolveDynamic (the march,
  including its own start: initial accelerations and the first factorization); not timed:
  building the items and mbs.Assemble (one-off). Exudyn's mesh per ked element count N:
  --exudyn-factors (default 2 and 1): factor 2 gives 2N 2-node elements per link, the same
  nodes and the same number of coordinates as ked's N 3-node elements (the "same mesh"),
  factor 1 gives N elements (half the coordinates: in Exudyn's favour).

Run it through scripts/compare-exudyn.sh's venv (.venv-compare, with Exudyn and fmpy from
requirements-compare.txt; compare-exudyn.sh installs them) after `cargo build --release`:
    .venv-compare/bin/python scripts/bench_exudyn.py --elements-per-link 8 16 --repeats 3
"""
import argparse
import json
import math
import os
import platform
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import compare_exudyn as ce  # noqa: E402
import exudyn as exu  # noqa: E402

LEVEL_VALUES = {"linear": 0, "stiffened": 1, "exact": 2}


class CountingRamp(ce.CrankRamp):
    """The crank ramp, counting how often Exudyn's user functions evaluate it."""

    def __init__(self, omega, t_ramp):
        super().__init__(omega, t_ramp)
        self.calls = 0

    def angle(self, t):
        self.calls += 1
        return super().angle(t)

    def speed(self, t):
        self.calls += 1
        return super().speed(t)


def schedule(rpm, steps_per_rev, revolutions):
    """(h [s], ramp time [s], number of steps) of the march: the ramp of compare_exudyn.py
    (one revolution of crank angle, over two revolution periods) and `revolutions` at speed."""
    omega = rpm * 2.0 * math.pi / 60.0
    h = 2.0 * math.pi / omega / steps_per_rev
    ramp_steps = 2 * steps_per_rev
    return omega, h, ramp_steps * h, ramp_steps + revolutions * steps_per_rev


def run_exudyn(desc, elements_per_link, omega, h, t_ramp, steps):
    """One Exudyn march; returns ((wall, CPU) seconds of SolveDynamic, set-up seconds,
    coordinates, user-function calls, rocker stress at the end [Pa])."""
    crank = CountingRamp(omega, t_ramp)
    t0 = time.perf_counter()
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    model = ce.build_model(mbs, desc, lambda b: elements_per_link, crank)
    mbs.Assemble()
    n_ode2 = len(mbs.systemData.GetODE2Coordinates())
    settings = exu.SimulationSettings()
    ti = settings.timeIntegration
    ti.endTime = steps * h
    ti.numberOfSteps = steps
    ti.verboseMode = 0
    ti.generalizedAlpha.spectralRadius = 0.9
    ti.newton.relativeTolerance = 1e-8
    ti.newton.absoluteTolerance = max(1e-5, 2e-13 * ce.max_axial_stiffness(desc))
    ti.automaticStepSize = False
    ti.adaptiveStep = False
    settings.solution.file.write = False
    settings.solution.sensors.active = False
    settings.show.statistics = False
    settings.show.computationTime = False
    settings.linearSolver.solverType = exu.LinearSolverType.EigenSparse
    setup = time.perf_counter() - t0
    crank.calls = 0
    t1, c1 = time.perf_counter(), time.process_time()
    mbs.SolveDynamic(settings, solverType=exu.DynamicSolverType.GeneralizedAlpha)
    march = (time.perf_counter() - t1, time.process_time() - c1)
    rocker = next(p for p in model["probes"] if p["name"] == "rocker.midspan")
    return march, setup, n_ode2, crank.calls, ce.probe_stress(mbs, rocker)


class KedFmu:
    """The angle-driven FMU through fmpy."""

    def __init__(self, path):
        from fmpy import extract, read_model_description

        self.md = read_model_description(path)
        self.dir = extract(path)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}

    def run(self, elements_per_link, level, omega, h, t_ramp, steps, steps_per_call):
        """One march; returns ((wall, CPU) seconds of the communication loop, set-up seconds,
        dofs, rocker stress at the end [Pa])."""
        from fmpy.fmi2 import FMU2Slave

        crank = ce.CrankRamp(omega, t_ramp)
        vr = self.vr
        t0 = time.perf_counter()
        fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                        modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName="bench")
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.setInteger([vr["mesh.elements_per_link"], vr["model.level"]],
                       [elements_per_link, LEVEL_VALUES[level]])
        fmu.setReal([vr["solver.max_step"]], [h * (1.0 + 1e-9)])
        fmu.setBoolean([vr["init.steady_state"]], [False])
        fmu.enterInitializationMode()
        inputs = [vr["crank.angle"], vr["crank.speed"], vr["crank.acceleration"]]
        fmu.setReal(inputs, [0.0, 0.0, 0.0])
        fmu.exitInitializationMode()
        dofs = fmu.getInteger([vr["mesh.dofs"]])[0]
        outputs = [vr["crank.torque"], vr["rocker.midspan.stress"], vr["coupler.midspan.stress"]]
        calls = steps // steps_per_call
        hc = h * steps_per_call
        times = [k * hc for k in range(calls + 1)]
        angles = [crank.angle(t) for t in times]
        speeds = [crank.speed(t) for t in times]
        setup = time.perf_counter() - t0
        t1, c1 = time.perf_counter(), time.process_time()
        for k in range(calls):
            # Constant acceleration over the step: the mean of the ramp's over it.
            fmu.setReal(inputs, [angles[k], speeds[k], (speeds[k + 1] - speeds[k]) / hc])
            fmu.doStep(currentCommunicationPoint=times[k], communicationStepSize=hc)
            values = fmu.getReal(outputs)
        march = (time.perf_counter() - t1, time.process_time() - c1)
        fmu.terminate()
        fmu.freeInstance()
        return march, setup, dofs, values[1]


def run_ked_steady(ked_bin, elements_per_link, level, rpm, steps_per_rev):
    """`ked steady` (the engine through the CLI, no Python in its steps); returns (CPU seconds
    of the child process, time steps marched: marches x steps per revolution)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    proc = subprocess.run([ked_bin, "steady", "--elements-per-link", str(elements_per_link),
                           "--level", level, "--speed-rpm", repr(rpm), "--steps-per-rev",
                           str(steps_per_rev), "-o", os.devnull],
                          capture_output=True, text=True, check=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    match = re.search(r"(\d+) marches of (\d+) steps", proc.stderr)
    if not match:
        sys.exit(f"cannot read the marches of `ked steady`: {proc.stderr}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return cpu, int(match[1]) * int(match[2])


def machine():
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            cpu = next(l.split(":", 1)[1].strip() for l in f if l.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return f"{cpu}, {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at the start"


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--elements-per-link", type=int, nargs="+", default=[8, 16],
                        help="ked 3-node elements per link N (default: 8 16)")
    parser.add_argument("--exudyn-factors", type=int, nargs="+", default=[2, 1],
                        help="Exudyn 2-node elements per ked element (default: 2 1; 2 = the same "
                             "nodes and coordinates)")
    parser.add_argument("--levels", nargs="+", choices=list(LEVEL_VALUES),
                        default=["exact", "stiffened", "linear"], help="ked model levels")
    parser.add_argument("--steps-per-call", type=int, nargs="+", default=[1],
                        help="time steps per fmi2DoStep (default: 1; e.g. 1 3)")
    parser.add_argument("--rpm", type=float, default=600.0, help="crank speed [rpm] (default: 600)")
    parser.add_argument("--steps-per-rev", type=int, default=1080,
                        help="time steps per revolution, both codes (default: 1080)")
    parser.add_argument("--revolutions", type=int, default=1,
                        help="revolutions at speed after the ramp (default: 1)")
    parser.add_argument("--repeats", type=int, default=3,
                        help="alternating repetitions (default: 3)")
    parser.add_argument("--no-cli", action="store_true",
                        help="do not time `ked steady` (the engine through the CLI)")
    parser.add_argument("--fmu", help="the angle-driven FMU (default: exported with "
                                      "target/release/ked into a temporary directory)")
    parser.add_argument("-o", "--output", help="CSV of every timed run")
    args = parser.parse_args()

    omega, h, t_ramp, steps = schedule(args.rpm, args.steps_per_rev, args.revolutions)
    with open(ce.DEFAULT_MECHANISM, encoding="utf-8") as f:
        desc = ce.Description(json.load(f))
    tmp = tempfile.TemporaryDirectory()
    fmu_path = args.fmu
    ked_bin = os.environ.get("KED_BIN", os.path.join(ce.REPOSITORY, "target", "release", "ked"))
    if fmu_path is None:
        fmu_path = os.path.join(tmp.name, "FourBarKED.fmu")
        subprocess.run([ked_bin, "export", "-o", fmu_path], check=True, capture_output=True)
    ked = KedFmu(fmu_path)
    print(f"machine: {machine()}; Exudyn {exu.__version__}, Python {platform.python_version()}")
    print(f"four-bar at {args.rpm:g} rpm, h = {h:.4e} s ({args.steps_per_rev} steps/rev), "
          f"{steps} steps: the ramp from rest ({t_ramp:.3f} s) and {args.revolutions} "
          f"revolution(s) at speed; {args.repeats} alternating repetitions", flush=True)

    cli = {}  # (n, level) -> CPU us per step of `ked steady`
    runs = []  # dicts: code, n, config, wall, cpu [s], setup, coordinates, extra, stress
    for rep in range(args.repeats):
        for n in args.elements_per_link:
            for level in args.levels:
                for k in args.steps_per_call:
                    (wall, cpu), setup, dofs, stress = ked.run(n, level, omega, h, t_ramp, steps, k)
                    runs.append({"code": "ked", "n": n, "config": f"{level} {k}/call",
                                 "level": level, "per_call": k, "wall": wall, "cpu": cpu,
                                 "setup": setup, "coordinates": dofs, "extra": "",
                                 "stress": stress})
                    print(f"  rep {rep + 1}: ked {level:9s} N={n:2d} ({dofs} dofs, {k} step(s) per "
                          f"fmi2DoStep): CPU {cpu / steps * 1e6:8.1f} us/step (wall "
                          f"{wall / steps * 1e6:8.1f}), rocker {stress / 1e6:8.3f} MPa at the end",
                          flush=True)
                if not args.no_cli:
                    cpu, marched = run_ked_steady(ked_bin, n, level, args.rpm, args.steps_per_rev)
                    cli.setdefault((n, level), []).append(cpu / marched * 1e6)
                    print(f"  rep {rep + 1}: ked steady {level:9s} N={n:2d}: CPU "
                          f"{cpu / marched * 1e6:8.1f} us/step ({marched} steps)", flush=True)
            for factor in args.exudyn_factors:
                (wall, cpu), setup, coords, calls, stress = run_exudyn(desc, n * factor, omega, h,
                                                                       t_ramp, steps)
                runs.append({"code": "exudyn", "n": n, "config": f"{n * factor} el./link",
                             "factor": factor, "wall": wall, "cpu": cpu, "setup": setup,
                             "coordinates": coords, "extra": f"{calls / steps:.1f}",
                             "stress": stress})
                print(f"  rep {rep + 1}: Exudyn {n * factor:3d} el./link ({coords} coordinates): "
                      f"CPU "
                      f"{cpu / steps * 1e6:8.1f} us/step (wall {wall / steps * 1e6:8.1f}), "
                      f"{calls / steps:.1f} user-function calls per step, rocker "
                      f"{stress / 1e6:8.3f} MPa at the end", flush=True)

    def per_step(selected, clock):
        t = [r[clock] / steps * 1e6 for r in selected]
        return statistics.median(t), min(t)

    for clock, title in (("cpu", "CPU time of the process"), ("wall", "wall time")):
        print()
        print(f"{title} per step [us], median (smallest) of {args.repeats} alternating runs, "
              f"{steps} steps each; ratio = Exudyn / ked of the medians (FMU, and / CLI)"
              + ("; `ked steady`: CPU of the child process over its marches' steps (shooting "
                 "and set-up included)" if clock == "cpu" and cli else ""))
        cli_col = clock == "cpu" and cli
        header = "| ked el./link | ked level | ked dofs | ked FMU (fmpy) us/step |"
        if cli_col:
            header += " ked steady (CLI) us/step |"
        for factor in args.exudyn_factors:
            header += f" Exudyn {factor}N el./link: coordinates, us/step | ratio |"
        print(header)
        print("|" + "---|" * (4 + bool(cli_col) + 2 * len(args.exudyn_factors)))
        for n in args.elements_per_link:
            exu_cells = {}
            for factor in args.exudyn_factors:
                sel = [r for r in runs if r["code"] == "exudyn" and r["n"] == n
                       and r["factor"] == factor]
                exu_cells[factor] = (sel[0]["coordinates"], *per_step(sel, clock))
            for level in args.levels:
                for k in args.steps_per_call:
                    sel = [r for r in runs if r["code"] == "ked" and r["n"] == n
                           and r["level"] == level and r["per_call"] == k]
                    med, low = per_step(sel, clock)
                    label = level if len(args.steps_per_call) == 1 else f"{level}, {k} step(s)/call"
                    row = f"| {n} | {label} | {sel[0]['coordinates']} | {med:.1f} ({low:.1f}) |"
                    if cli_col:
                        t = cli[(n, level)]
                        row += f" {statistics.median(t):.1f} ({min(t):.1f}) |"
                    for factor in args.exudyn_factors:
                        coords, e_med, e_low = exu_cells[factor]
                        ratio = f"{e_med / med:.1f}x"
                        if cli_col:
                            ratio += f" / {e_med / statistics.median(cli[(n, level)]):.0f}x"
                        row += f" {coords}, {e_med:.0f} ({e_low:.0f}) | {ratio} |"
                    print(row)
    if args.output:
        with open(args.output, "w", encoding="utf-8") as f:
            f.write("code,ked_elements_per_link,config,coordinates,steps,wall_s,cpu_s,setup_s,"
                    "cpu_us_per_step,exudyn_user_calls_per_step,rocker_stress_end_Pa\n")
            for r in runs:
                f.write(f"{r['code']},{r['n']},{r['config']},{r['coordinates']},{steps},"
                        f"{r['wall']:.6f},{r['cpu']:.6f},{r['setup']:.6f},"
                        f"{r['cpu'] / steps * 1e6:.3f},{r['extra']},{r['stress']:.6e}\n")
        print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
