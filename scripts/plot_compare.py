#!/usr/bin/env python3
"""Plots the Exudyn cross-check (CSV files of scripts/compare_exudyn.py): a probe's stress and
the crank torque over one revolution of the periodic steady state, both codes.

    scripts/plot_compare.py "linear=a.csv" "stiffened=b.csv" -o docs/compare_exudyn.png
    scripts/plot_compare.py --probe rod_midspan --title "Slider-crank at 150 rad/s" \\
        "linear=docs/compare_exudyn_slider_crank_linear.csv" -o docs/compare_exudyn_slider_crank.png
"""
import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("csv", nargs="+", help="label=file.csv written by compare_exudyn.py")
    parser.add_argument("--probe", default="rocker_midspan",
                        help="probe column name ('.' as '_'; default: rocker_midspan)")
    parser.add_argument("--title", default="Periodic steady state at 600 rpm",
                        help="title before ': ked (solid) and Exudyn (dashed)'")
    parser.add_argument("-o", "--output", default="docs/compare_exudyn.png", help="PNG output")
    args = parser.parse_args()
    fig, (ax_s, ax_t) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    for k, item in enumerate(args.csv):
        label, path = item.split("=", 1)
        d = np.genfromtxt(path, delimiter=",", names=True)
        color = f"C{k}"
        ax_s.plot(d["crank_angle_deg"], d[f"ked_{args.probe}_stress_Pa"] / 1e6, color=color,
                  label=f"ked, {label}")
        ax_s.plot(d["crank_angle_deg"], d[f"exudyn_{args.probe}_stress_Pa"] / 1e6, color=color,
                  linestyle="--", label=f"Exudyn, {label}")
        ax_t.plot(d["crank_angle_deg"], d["ked_crank_torque_Nm"], color=color)
        ax_t.plot(d["crank_angle_deg"], d["exudyn_crank_torque_Nm"], color=color, linestyle="--")
    ax_s.set_ylabel(f"{args.probe.replace('_', ' ')} stress [MPa]")
    ax_t.set_ylabel("crank torque [N m]")
    ax_t.set_xlabel("crank angle [deg]")
    ax_s.set_title(f"{args.title}: ked (solid) and Exudyn (dashed)")
    ax_s.legend(fontsize=8)
    for ax in (ax_s, ax_t):
        ax.grid(True, alpha=0.3)
        ax.set_xlim(0, 360)
    fig.tight_layout()
    fig.savefig(args.output, dpi=110)
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
