#!/usr/bin/env python3
"""Drives the packaged FMU through fmpy on the default benchmark: the crank is driven at a
constant speed (default 600 rpm) by input signals (crank.angle, crank.speed,
crank.acceleration), starting from rest-consistent quasi-static deflection, for a number of
revolutions until the transients have decayed. Writes the time history as CSV (units in the
header) and a PNG of the rocker midspan stress over the crank angle of the last revolution,
compared with the engine's periodic steady state if a `ked steady` CSV is given.

Usage: simulate_benchmark.py FMU [--rpm 600] [--revolutions 20] [--steady steady.csv]
                             [--csv out.csv] [--png out.png]
"""
import argparse
import math
import sys
import time

import numpy as np


def crank_inputs(rpm, stop_time):
    omega = rpm * 2.0 * math.pi / 60.0
    t = np.array([0.0, stop_time])
    signals = np.zeros(2, dtype=[("time", np.float64), ("crank.angle", np.float64),
                                 ("crank.speed", np.float64), ("crank.acceleration", np.float64)])
    signals["time"] = t
    signals["crank.angle"] = omega * t
    signals["crank.speed"] = omega
    signals["crank.acceleration"] = 0.0
    return omega, signals


OUTPUTS = ["crank.angle", "crank.torque", "rocker.midspan.deflection", "rocker.midspan.stress",
           "coupler.midspan.deflection", "coupler.midspan.stress"]
UNITS = {"crank.angle": "rad", "crank.torque": "N.m", "rocker.midspan.deflection": "m",
         "rocker.midspan.stress": "Pa", "coupler.midspan.deflection": "m",
         "coupler.midspan.stress": "Pa"}


def simulate(fmu, rpm=600.0, revolutions=20, steps_per_degree=1, start_values=None):
    """Simulates `revolutions` crank revolutions; returns fmpy's structured result array."""
    from fmpy import simulate_fmu

    period = 60.0 / rpm
    stop = revolutions * period
    step = period / (360 * steps_per_degree)
    _, signals = crank_inputs(rpm, stop)
    # The input signals are piecewise linear: the angle is exact at every communication point.
    return simulate_fmu(fmu, start_time=0.0, stop_time=stop, output_interval=step,
                        input=signals, output=["time"] + [o for o in OUTPUTS if o != "crank.angle"],
                        start_values=start_values or {}, fmi_call_logger=None)


def last_revolution(result, rpm):
    period = 60.0 / rpm
    t = result["time"]
    mask = t >= t[-1] - period - 1e-12
    angle = np.degrees((t[mask] * rpm * 2.0 * math.pi / 60.0) % (2.0 * math.pi))
    return mask, angle


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("fmu")
    parser.add_argument("--rpm", type=float, default=600.0)
    parser.add_argument("--revolutions", type=int, default=20)
    parser.add_argument("--steady", help="CSV of `ked steady` to compare with")
    parser.add_argument("--csv", default="out/benchmark.csv")
    parser.add_argument("--png", default="out/benchmark.png")
    args = parser.parse_args()

    started = time.perf_counter()
    print(f"simulating {args.revolutions} revolutions at {args.rpm} rpm through fmpy ...",
          file=sys.stderr)
    result = simulate(args.fmu, args.rpm, args.revolutions)
    elapsed = time.perf_counter() - started
    print(f"done in {elapsed:.2f} s wall time ({elapsed / args.revolutions * 1e3:.1f} ms per revolution)",
          file=sys.stderr)

    names = [n for n in result.dtype.names]
    header = ",".join(f"{n}[{UNITS.get(n, 's')}]" for n in names)
    np.savetxt(args.csv, np.column_stack([result[n] for n in names]), delimiter=",",
               header=header, comments="", fmt="%.9e")
    print(f"wrote {args.csv}", file=sys.stderr)

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    mask, angle = last_revolution(result, args.rpm)
    order = np.argsort(angle)
    fig, axes = plt.subplots(2, 1, figsize=(8, 7), constrained_layout=True)
    ax = axes[0]
    ax.plot(angle[order], result["rocker.midspan.stress"][mask][order] / 1e6,
            label=f"FMU through fmpy, revolution {args.revolutions}")
    if args.steady:
        steady = np.genfromtxt(args.steady, delimiter=",", names=True)
        ax.plot(steady["crank_angle_deg"], steady["rocker_midspan_stress_Pa"] / 1e6, "--",
                label="ked steady (periodic steady state)")
    ax.set_xlabel("crank angle [deg]")
    ax.set_ylabel("rocker midspan stress [MPa]")
    ax.set_xlim(0, 360)
    ax.grid(True)
    ax.legend()
    ax.set_title(f"Nath & Ghosh four-bar at {args.rpm:g} rpm: outer-fibre bending stress at the rocker midpoint")
    ax = axes[1]
    ax.plot(result["time"], result["rocker.midspan.stress"] / 1e6, lw=0.6)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("rocker midspan stress [MPa]")
    ax.set_title(f"quasi-static start at {args.rpm:g} rpm (kineto-static deflection): decay of the transient")
    ax.grid(True)
    fig.savefig(args.png, dpi=110)
    print(f"wrote {args.png}", file=sys.stderr)
    peak = np.max(np.abs(result["rocker.midspan.stress"][mask]))
    print(f"peak |rocker midspan stress| over the last revolution: {peak / 1e6:.3f} MPa")


if __name__ == "__main__":
    main()
