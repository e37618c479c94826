#!/usr/bin/env python3
"""Mesh convergence of the peak stresses of every shipped example: the table behind the
default mesh rule (README, "Defaults").

For every example (the built-in benchmark four-bar and examples/*.json, each at its design
speed), every model level asked for and every element count per link, runs `ked steady
--elements-per-link N --level LEVEL` (1080 steps per revolution) and takes the peak |stress|
of every probe over the periodic revolution. The reference, the mesh-converged peak, is the
Richardson extrapolation of the two finest counts n1 < n2 for an error falling as 1/n^2 (the
peaks do: the gap shrinks by 4.0 to 4.1 per doubling from 8 elements on), p2 + (p2 - p1) /
((n2 / n1)^2 - 1). Prints a Markdown table of the peaks [MPa] and their deviation from the
reference [%], and the largest deviation of each element count over all examples, probes and
levels: the default rule needs that to stay below 1 %. (At 64 elements per link the
slider-crank's periodic state, with its practically rigid crank, stops 1.4e-8 short of the
shooting tolerance: keep the finest count at 32.)

Usage: mesh_convergence.py [--ked target/release/ked] [--elements 1,4,6,8,10,12,16,32]
                           [--levels linear,stiffened] [--examples four_bar,six_bar,...]
"""
import argparse
import csv
import io
import os
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# Name, description (None: the built-in benchmark), design speed [rpm].
EXAMPLES = [
    ("four_bar", None, 600.0),
    ("four_bar_loaded", "examples/four_bar_loaded.json", 600.0),
    ("slider_crank", "examples/slider_crank.json", 1432.394488),
    ("slider_crank_gas", "examples/slider_crank_gas.json", 1432.394488),
    ("six_bar", "examples/six_bar.json", 300.0),
    ("six_bar_ternary", "examples/six_bar_ternary.json", 300.0),
]


def peaks(ked, mechanism, rpm, elements, level):
    """Peak |stress| [Pa] of every probe of the periodic steady state, by probe name."""
    command = [ked, "steady", "--speed-rpm", repr(rpm), "--elements-per-link", str(elements),
               "--level", level]
    if mechanism:
        command += ["--mechanism", os.path.join(ROOT, mechanism)]
    text = subprocess.run(command, check=True, capture_output=True, text=True).stdout
    rows = list(csv.reader(io.StringIO(text)))
    header, data = rows[0], rows[1:]
    out = {}
    for j, name in enumerate(header):
        if name.endswith("_stress_Pa"):
            out[name[: -len("_stress_Pa")]] = max(abs(float(r[j])) for r in data)
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--ked", default=os.path.join(ROOT, "target/release/ked"))
    parser.add_argument("--elements", default="1,4,6,8,10,12,16,32")
    parser.add_argument("--levels", default="linear,stiffened")
    parser.add_argument("--examples", default=",".join(e[0] for e in EXAMPLES))
    args = parser.parse_args()
    counts = sorted(int(n) for n in args.elements.split(","))
    levels = args.levels.split(",")
    wanted = args.examples.split(",")
    n1, n2 = counts[-2], counts[-1]

    worst = {n: (0.0, "") for n in counts}
    print(f"Peak |stress| [MPa] of the periodic steady state (1080 steps/rev) and its deviation "
          f"from the mesh-converged peak (extrapolated from {n1} and {n2} elements per link)")
    print()
    print("| example, probe | level | " + " | ".join(f"{n} el." for n in counts)
          + " | converged |")
    print("|---|---|" + "---|" * (len(counts) + 1))
    for name, mechanism, rpm in EXAMPLES:
        if name not in wanted:
            continue
        for level in levels:
            table = {}
            for n in counts:
                started = time.perf_counter()
                table[n] = peaks(args.ked, mechanism, rpm, n, level)
                print(f"  {name} {level} {n} el./link: {time.perf_counter() - started:.1f} s",
                      file=sys.stderr)
            for probe, p2 in table[n2].items():
                p1 = table[n1][probe]
                ref = p2 + (p2 - p1) / ((n2 / n1) ** 2 - 1.0)
                cells = []
                for n in counts:
                    value = table[n][probe]
                    deviation = 100.0 * (value - ref) / ref
                    cells.append(f"{value / 1e6:.2f} ({deviation:+.2f} %)")
                    if abs(deviation) > abs(worst[n][0]):
                        worst[n] = (deviation, f"{name} {probe} {level}")
                print(f"| {name} ({rpm:g} rpm), {probe} | {level} | " + " | ".join(cells)
                      + f" | {ref / 1e6:.2f} |", flush=True)
    print()
    print("Largest deviation from the mesh-converged peak per element count:")
    for n in counts:
        deviation, where = worst[n]
        print(f"  {n:3d} elements per link: {deviation:+.2f} % ({where})")


if __name__ == "__main__":
    main()
