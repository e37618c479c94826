#!/usr/bin/env python3
"""Plots the links' deflected shapes in the periodic steady state (`ked shapes`): the rigid
mechanism dashed, the deformed one with the elastic displacements magnified, at several crank
angles.

Usage: plot_shapes.py [--ked target/release/ked] [--mechanism FILE.json] [--elements 8]
                      [--scale 5] [--rpm 600] [--png docs/deflection_shapes.png]
"""
import argparse
import os
import subprocess
import sys
import tempfile

import numpy as np


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--ked", default="target/release/ked")
    parser.add_argument("--mechanism", help="mechanism description (default: the benchmark)")
    parser.add_argument("--elements", type=int, default=8, help="elements per link")
    parser.add_argument("--scale", type=float, default=5.0, help="magnification")
    parser.add_argument("--rpm", type=float, default=600.0)
    parser.add_argument("--png", default="docs/deflection_shapes.png")
    args = parser.parse_args()

    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "shapes.csv")
        mechanism = ["--mechanism", args.mechanism] if args.mechanism else []
        subprocess.run([args.ked, "shapes", *mechanism, "--elements-per-link", str(args.elements),
                        "--speed-rpm", str(args.rpm), "--scale", str(args.scale), "-o", path],
                       check=True)
        data = np.genfromtxt(path, delimiter=",", names=True, dtype=None, encoding="utf-8")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    angles = sorted(set(data["crank_angle_deg"]))
    links = list(dict.fromkeys(data["link"]))
    columns = 4
    rows = (len(angles) + columns - 1) // columns
    fig, axes = plt.subplots(rows, columns, figsize=(3.2 * columns, 3.0 * rows),
                             constrained_layout=True, squeeze=False)
    colours = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown",
               "tab:pink", "tab:olive", "tab:cyan"]
    if args.mechanism:
        # Limits around every position the plot shows, with a margin.
        xs = np.concatenate([data["x_m"], data["rigid_x_m"]])
        ys = np.concatenate([data["y_m"], data["rigid_y_m"]])
        margin = 0.05 * max(np.ptp(xs), np.ptp(ys))
        xlim = (xs.min() - margin, xs.max() + margin)
        ylim = (ys.min() - margin, ys.max() + margin)
    else:
        xlim, ylim = (-0.4, 1.3), (-0.45, 1.1)
    for ax, angle in zip(axes.flat, angles):
        for i, link in enumerate(links):
            sel = (data["crank_angle_deg"] == angle) & (data["link"] == link)
            ax.plot(data["rigid_x_m"][sel], data["rigid_y_m"][sel], "--", color="0.6", lw=1)
            ax.plot(data["x_m"][sel], data["y_m"][sel], "-o", ms=2,
                    color=colours[i % len(colours)], label=link)
        ax.set_title(f"crank {angle:g} deg")
        ax.set_aspect("equal")
        ax.set_xlim(*xlim)
        ax.set_ylim(*ylim)
        ax.grid(True, lw=0.3)
    for ax in list(axes.flat)[len(angles):]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=7, loc="upper right")
    fig.suptitle(f"Deflected shapes in the periodic steady state at {args.rpm:g} rpm "
                 f"({args.elements} elements per link; elastic displacements x{args.scale:g}; "
                 "rigid dashed)")
    fig.savefig(args.png, dpi=100)
    print(f"wrote {args.png}", file=sys.stderr)


if __name__ == "__main__":
    main()
