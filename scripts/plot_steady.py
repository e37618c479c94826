#!/usr/bin/env python3
"""Plots the benchmark's periodic steady state (rocker midspan stress and crank torque over
crank angle) for the seed's 18-dof model (one element per link) against a converged mesh,
with `ked steady`. Also draws the rigid-body (kineto-static) reference: E and G x1000.

Usage: plot_steady.py [--ked target/release/ked] [--fine 16] [--png docs/benchmark_stress.png]
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

import numpy as np


def steady(ked, *args):
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "steady.csv")
        subprocess.run([ked, "steady", "-o", out, *args], check=True)
        return np.genfromtxt(out, delimiter=",", names=True)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--ked", default="target/release/ked")
    parser.add_argument("--fine", type=int, default=16, help="elements per link of the converged mesh")
    parser.add_argument("--png", default="docs/benchmark_stress.png")
    args = parser.parse_args()

    print("solving the periodic steady states ...", file=sys.stderr)
    coarse = steady(args.ked)
    fine = steady(args.ked, "--elements-per-link", str(args.fine))
    mech = json.loads(subprocess.run([args.ked, "mechanism"], check=True, capture_output=True,
                                     text=True).stdout)
    for m in mech["materials"]:
        m["youngs_modulus"] *= 1000.0
        m["shear_modulus"] *= 1000.0
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
        json.dump(mech, f)
        stiff_path = f.name
    try:
        rigid = steady(args.ked, "--mechanism", stiff_path, "--elements-per-link", str(args.fine))
    finally:
        os.unlink(stiff_path)

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(8, 7.5), constrained_layout=True, sharex=True)
    ax = axes[0]
    ax.plot(coarse["crank_angle_deg"], coarse["rocker_midspan_stress_Pa"] / 1e6,
            label="1 element per link (seed's 18-dof model)")
    ax.plot(fine["crank_angle_deg"], fine["rocker_midspan_stress_Pa"] / 1e6,
            label=f"{args.fine} elements per link")
    ax.plot(rigid["crank_angle_deg"], rigid["rocker_midspan_stress_Pa"] / 1e6, ":",
            color="k", label="kineto-static (E, G x1000)")
    ax.set_ylabel("rocker midspan stress [MPa]")
    ax.grid(True)
    ax.legend(fontsize=8)
    ax.set_title("Nath & Ghosh four-bar, 600 rpm: periodic steady state (ked steady)")
    ax = axes[1]
    ax.plot(coarse["crank_angle_deg"], coarse["crank_torque_Nm"], label="1 element per link")
    ax.plot(fine["crank_angle_deg"], fine["crank_torque_Nm"], label=f"{args.fine} elements per link")
    ax.plot(rigid["crank_angle_deg"], rigid["crank_torque_Nm"], ":", color="k",
            label="rigid (E, G x1000)")
    ax.set_xlabel("crank angle [deg]")
    ax.set_ylabel("crank driving torque [N m]")
    ax.set_xlim(0, 360)
    ax.grid(True)
    ax.legend(fontsize=8)
    fig.savefig(args.png, dpi=100)
    print(f"wrote {args.png}", file=sys.stderr)


if __name__ == "__main__":
    main()
