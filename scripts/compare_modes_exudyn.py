#!/usr/bin/env python3
"""Independent cross-check of `ked modes` with Exudyn's eigenvalue solver.

The natural frequencies of a mechanism held at a crank angle (the crank's rotation fixed at its
pivot, at rest: no axial forces, so every ked level gives the same K) from `ked modes` against
those of the same mechanism built from Exudyn's geometrically exact 2D beams
(`compare_exudyn.build_model`, linearized about the undeformed configuration by
`mbs.ComputeODE2Eigenvalues`, which eliminates the joints' constraints). ked's N 3-node
elements per link have the nodes of 2N 2-node elements; Exudyn runs at N x FACTOR / 2 and
N x FACTOR 2-node elements per link (`--exudyn-factor`, default 4: 32 and 64 for ked's 16)
and its frequencies are extrapolated to the converged mesh (Richardson, second order in the
element length, the order of its linear elements).

Usage:
    .venv-compare/bin/python scripts/compare_modes_exudyn.py                  # the four-bar
    .venv-compare/bin/python scripts/compare_modes_exudyn.py \\
        --mechanism examples/six_bar.json --crank-angles 0 --count 4
    .venv-compare/bin/python scripts/compare_modes_exudyn.py --check-readme README.md

--check-readme recomputes every row of the README's table of this comparison (its mechanism,
crank angle and meshes from the row) and fails when a printed figure differs by more than half
a unit of its last digit.
"""
import argparse
import json
import math
import os
import subprocess
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import compare_exudyn as ce  # noqa: E402
import exudyn as exu  # noqa: E402

HEADER = ("| mechanism, crank angle | ked el./link | f1 .. f4 ked [Hz] "
          "| f1 .. f4 Exudyn, extrapolated [Hz] | largest gap [%] |")


class HeldCrank:
    """The crank held where the model is built (no change of its rotation)."""

    @staticmethod
    def angle(_t):
        return 0.0

    @staticmethod
    def speed(_t):
        return 0.0


def exudyn_frequencies(desc, elements, angle_deg, count):
    """The `count` lowest natural frequencies [Hz] of `desc` held at `angle_deg`, with
    `elements` 2-node elements on every beam."""
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    ce.build_model(mbs, desc, lambda _beam: elements, HeldCrank(),
                   start_angle=math.radians(angle_deg))
    mbs.Assemble()
    values, _ = mbs.ComputeODE2Eigenvalues()
    frequencies = np.sort(np.sqrt(np.abs(np.asarray(values, dtype=float)))) / (2.0 * math.pi)
    return frequencies[:count]


def ked_frequencies(ked_bin, mechanism, elements, angle_deg, count):
    """`ked modes` at `angle_deg` with `elements` 3-node elements per link [Hz]."""
    cmd = [ked_bin, "modes", "--elements-per-link", str(elements), "--level", "linear",
           "--crank-angles", repr(float(angle_deg)), "--count", str(count)]
    if mechanism is not None:
        cmd += ["--mechanism", mechanism]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed:\n{proc.stderr}")
    row = proc.stdout.strip().splitlines()[-1].split(",")
    return np.array([float(x) for x in row[1:]])


def compare(ked_bin, mechanism, elements, factor, angle_deg, count):
    """ked's frequencies, Exudyn's on the coarse and the fine mesh, Exudyn's extrapolated and
    the largest relative gap of ked's to them [%]."""
    path = mechanism if mechanism is not None else ce.DEFAULT_MECHANISM
    desc = ce.Description(json.load(open(path)))
    fine_elements = elements * factor
    coarse = exudyn_frequencies(desc, fine_elements // 2, angle_deg, count)
    fine = exudyn_frequencies(desc, fine_elements, angle_deg, count)
    extrapolated = fine + (fine - coarse) / 3.0
    ked = ked_frequencies(ked_bin, mechanism, elements, angle_deg, count)
    gap = float(np.max(np.abs(ked / extrapolated - 1.0))) * 100.0
    return {"ked": ked, "coarse": coarse, "fine": fine, "extrapolated": extrapolated,
            "gap": gap, "fine_elements": fine_elements}


def label_of(mechanism):
    return "four-bar" if mechanism is None else f"`{os.path.splitext(os.path.basename(mechanism))[0]}`"


def row_of(mechanism, angle_deg, elements, result):
    def figures(values):
        return ", ".join(f"{v:.2f}" for v in values)

    return (f"| {label_of(mechanism)}, {angle_deg:g} deg | {elements} | {figures(result['ked'])} "
            f"| {figures(result['extrapolated'])} | {result['gap']:.4f} |")


def readme_rows(readme_path):
    """(mechanism path or None, crank angle [deg], ked elements, printed cells) per row of the
    README's table."""
    lines = open(readme_path).read().splitlines()
    if HEADER not in lines:
        sys.exit(f"{readme_path} has no table headed {HEADER!r}")
    rows = []
    for line in lines[lines.index(HEADER) + 2:]:
        if not line.startswith("|"):
            break
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        name, angle = cells[0].rsplit(", ", 1)
        name = name.strip("`")
        mechanism = None if name == "four-bar" else os.path.join(ce.REPOSITORY, "examples",
                                                                  f"{name}.json")
        rows.append((mechanism, float(angle.removesuffix(" deg")), int(cells[1]), cells[2:]))
    return rows


def check(readme_path, ked_bin, factor):
    """Recomputes every row of the README's table; returns the number of drifted figures."""
    def half_unit(text):
        return 0.5 * 10.0 ** -(len(text.split(".")[1]) if "." in text else 0) * (1.0 + 1e-9)

    drifts = 0
    for mechanism, angle, elements, cells in readme_rows(readme_path):
        count = len(cells[0].split(","))
        result = compare(ked_bin, mechanism, elements, factor, angle, count)
        print(row_of(mechanism, angle, elements, result))
        stated = ([float(x) for x in cells[0].split(",")], [float(x) for x in cells[1].split(",")])
        texts = (cells[0].split(","), cells[1].split(","))
        for what, values, printed, computed in [("ked", stated[0], texts[0], result["ked"]),
                                                ("Exudyn", stated[1], texts[1],
                                                 result["extrapolated"])]:
            for k, (value, text, c) in enumerate(zip(values, printed, computed)):
                ok = abs(c - value) <= half_unit(text.strip())
                drifts += not ok
                if not ok:
                    print(f"  DRIFT {label_of(mechanism)} {angle:g} deg f{k + 1} {what}: "
                          f"README {value}, this run {c:.4f}")
        ok = abs(result["gap"] - float(cells[2])) <= half_unit(cells[2])
        drifts += not ok
        if not ok:
            print(f"  DRIFT {label_of(mechanism)} {angle:g} deg largest gap: README {cells[2]}, "
                  f"this run {result['gap']:.4f}")
    print("modes check:", "ok" if drifts == 0 else f"{drifts} figure(s) drifted")
    return drifts


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--mechanism", metavar="FILE.json", default=None,
                        help="mechanism description (default: the benchmark four-bar)")
    parser.add_argument("--elements-per-link", type=int, default=16,
                        help="ked's 3-node elements per link (default 16)")
    parser.add_argument("--exudyn-factor", type=int, default=4,
                        help="Exudyn's fine mesh: this many 2-node elements per ked element "
                             "(default 4; its coarse mesh has half as many)")
    parser.add_argument("--crank-angles", default="0,90", help="crank angles [deg] (default 0,90)")
    parser.add_argument("--count", type=int, default=4, help="frequencies per angle (default 4)")
    parser.add_argument("--ked", default=os.path.join(ce.REPOSITORY, "target", "release", "ked"),
                        help="the ked binary (default target/release/ked)")
    parser.add_argument("--check-readme", metavar="README",
                        help="recompute the README's table of this comparison and fail on drift")
    args = parser.parse_args()
    if args.exudyn_factor < 2 or args.exudyn_factor % 2:
        sys.exit("--exudyn-factor must be an even number of at least 2")
    if args.check_readme:
        sys.exit(1 if check(args.check_readme, args.ked, args.exudyn_factor) else 0)
    print(HEADER)
    print("|---|---|---|---|---|")
    for angle in (float(a) for a in args.crank_angles.split(",")):
        result = compare(args.ked, args.mechanism, args.elements_per_link, args.exudyn_factor,
                         angle, args.count)
        print(row_of(args.mechanism, angle, args.elements_per_link, result))
        print(f"  Exudyn {result['fine_elements'] // 2} / {result['fine_elements']} el./link: "
              f"{', '.join(f'{v:.3f}' for v in result['coarse'])} / "
              f"{', '.join(f'{v:.3f}' for v in result['fine'])}", file=sys.stderr)


if __name__ == "__main__":
    main()
