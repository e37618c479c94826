#!/usr/bin/env python3
"""Independent cross-check of `ked modes` with Exudyn's eigenvalue solver.

The natural frequencies of a mechanism held at a crank angle (the crank's rotation fixed at its
pivot) from `ked modes` against those of the same mechanism built from Exudyn's geometrically
exact 2D beams (`compare_exudyn.build_model`, linearized by `mbs.ComputeODE2Eigenvalues`, which
eliminates the joints' constraints). At rest (no axial forces: every ked level has the same K)
about the undeformed configuration; with `--speed-rpm` about the static deflection under the
kineto-static loads of that crank speed (the rigid linkage's inertia loads as constant nodal
loads, Exudyn's nonlinear static solve), against `ked modes --level exact --speed-rpm`, the
exact beams' tangent about their quasi-static deflection (`--ked-level stiffened` shows that
level's K_G of the kineto-static axial forces). ked's N 3-node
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

HEADER = ("| mechanism, crank angle, speed | ked level, el./link | f1 .. f4 ked [Hz] "
          "| f1 .. f4 Exudyn, extrapolated [Hz] | largest gap [%] |")


class HeldCrank:
    """The crank held where the model is built (no change of its rotation)."""

    @staticmethod
    def angle(_t):
        return 0.0

    @staticmethod
    def speed(_t):
        return 0.0


def second_derivative(f, x, step=1e-2):
    """d2f/dx2 at x by the fourth-order central difference (f returns arrays)."""
    values = [np.asarray(f(x + k * step), dtype=float) for k in (-2, -1, 0, 1, 2)]
    return (-values[0] + 16.0 * values[1] - 30.0 * values[2] + 16.0 * values[3]
            - values[4]) / (12.0 * step * step)


def add_kineto_static_loads(mbs, desc, model, angle, omega):
    """The loads of the rigid linkage's inertia at crank angle `angle` [rad] and constant crank
    speed `omega` [rad/s] as constant nodal loads: -rho A a on every beam (consistent loads of
    the linear elements, exact for the rigid body's linear acceleration field), -rho I alpha on
    the rotations, -J alpha and -m a of the inertias, -m a of the sliders' blocks (the
    kineto-static loads of ked's quasi-static start at that speed). Links only."""
    if any(m["kind"] != "link" for m in desc.members):
        sys.exit("--speed-rpm: only descriptions of links (no welded bodies) are supported")
    kinematics = ce.RigidKinematics(desc)
    joints = sorted(kinematics.solve(angle)[0])

    def positions(theta):
        solved = kinematics.solve(theta)[0]
        return np.concatenate([solved[j] for j in joints])

    a = second_derivative(positions, angle) * omega * omega
    acceleration = {j: a[2 * k:2 * k + 2] for k, j in enumerate(joints)}
    at = kinematics.solve(angle)[0]

    def link_angle(theta, link):
        solved = kinematics.solve(theta)[0]
        d = solved[link["points"][1]] - solved[link["points"][0]]
        reference = at[link["points"][1]] - at[link["points"][0]]
        return math.remainder(math.atan2(d[1], d[0]) - math.atan2(reference[1], reference[0]),
                              2.0 * math.pi)

    alpha = {m["name"]: float(second_derivative(lambda t, m=m: link_angle(t, m), angle))
             * omega * omega for m in desc.members}
    loads = {}

    def add(node, coordinate, value):
        loads[(node, coordinate)] = loads.get((node, coordinate), 0.0) + value

    for b in desc.beams:
        material = desc.materials[b["material"]]
        area, inertia, _, _ = ce.section_properties(desc.sections[b["section"]], material)
        rho = material["density"]
        beam = model["beams"][b["name"]]
        nodes, n = beam["nodes"], beam["n"]
        p0, p1 = (at[p] for p in b["points"])
        a0, a1 = (acceleration[p] for p in b["points"])
        h = float(np.linalg.norm(p1 - p0)) / n
        node_acceleration = [a0 + (a1 - a0) * i / n for i in range(n + 1)]
        for i in range(n):
            ai, aj = node_acceleration[i], node_acceleration[i + 1]
            for c in range(2):
                add(nodes[i], c, -rho * area * h * (ai[c] / 3.0 + aj[c] / 6.0))
                add(nodes[i + 1], c, -rho * area * h * (ai[c] / 6.0 + aj[c] / 3.0))
            for node in (nodes[i], nodes[i + 1]):
                add(node, 2, -0.5 * rho * inertia * h * alpha[b["member"]])
    for item in desc.data.get("inertias", []):
        member = desc.member_of(item["link"])
        node = model["member_node"][(member["name"], item["joint"])]
        add(node, 2, -item["inertia"] * alpha[member["name"]])
        for c in range(2):
            add(node, c, -item.get("mass", 0.0) * acceleration[item["joint"]][c])
    for j, slider in desc.sliders.items():
        node = next(model["member_node"][(m["name"], j)] for m in desc.members
                    if j in m["points"])
        for c in range(2):
            add(node, c, -slider.get("mass", 0.0) * acceleration[j][c])
    for (node, c), value in loads.items():
        marker = mbs.AddMarker(ce.MarkerNodeCoordinate(nodeNumber=node, coordinate=c))
        mbs.AddLoad(ce.LoadCoordinate(markerNumber=marker, load=float(value)))


def exudyn_frequencies(desc, elements, angle_deg, count, rpm=0.0):
    """The `count` lowest natural frequencies [Hz] of `desc` held at `angle_deg`, with
    `elements` 2-node elements on every beam; at a crank speed `rpm` about the (geometrically
    exact) static deflection under the kineto-static loads of that speed."""
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    model = ce.build_model(mbs, desc, lambda _beam: elements, HeldCrank(),
                           start_angle=math.radians(angle_deg))
    if rpm != 0.0:
        add_kineto_static_loads(mbs, desc, model, math.radians(angle_deg), rpm * math.pi / 30.0)
    mbs.Assemble()
    if rpm != 0.0:
        # Newton's relative error stalls at the round-off of the stiffest beams (the
        # slider-crank's crank, E x 1000, near 6e-7): the tolerance is relaxed once if needed.
        for tolerance in (1e-8, 1e-6):
            settings = exu.SimulationSettings()
            settings.staticSolver.newton.relativeTolerance = tolerance
            settings.staticSolver.newton.absoluteTolerance = 1e-9
            settings.displayComputationTime = False
            settings.displayStatistics = False
            settings.staticSolver.verboseMode = 0
            settings.solutionSettings.writeSolutionToFile = False
            try:
                mbs.SolveStatic(settings)
                break
            except exu.SolverError:
                if tolerance == 1e-6:
                    raise
                mbs.systemData.SetSystemState(
                    systemStateList=mbs.systemData.GetSystemState(
                        configuration=exu.ConfigurationType.Initial),
                    configuration=exu.ConfigurationType.Current)
        # The eigenvalues are those of the initial state: the static one.
        state = mbs.systemData.GetSystemState(configuration=exu.ConfigurationType.Current)
        mbs.systemData.SetSystemState(systemStateList=state,
                                      configuration=exu.ConfigurationType.Initial)
    values, _ = mbs.ComputeODE2Eigenvalues()
    frequencies = np.sort(np.sqrt(np.abs(np.asarray(values, dtype=float)))) / (2.0 * math.pi)
    return frequencies[:count]


def ked_frequencies(ked_bin, mechanism, elements, angle_deg, count, rpm=0.0, level="linear"):
    """`ked modes --level LEVEL --speed-rpm RPM` at `angle_deg` with `elements` 3-node
    elements per link [Hz]."""
    cmd = [ked_bin, "modes", "--elements-per-link", str(elements), "--level", level,
           "--crank-angles", repr(float(angle_deg)), "--count", str(count),
           "--speed-rpm", repr(float(rpm))]
    if mechanism is not None:
        cmd += ["--mechanism", mechanism]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed:\n{proc.stderr}")
    row = proc.stdout.strip().splitlines()[-1].split(",")
    return np.array([float(x) for x in row[1:]])


def compare(ked_bin, mechanism, elements, factor, angle_deg, count, rpm=0.0, level="linear"):
    """ked's frequencies, Exudyn's on the coarse and the fine mesh, Exudyn's extrapolated and
    the largest relative gap of ked's to them [%]."""
    path = mechanism if mechanism is not None else ce.DEFAULT_MECHANISM
    desc = ce.Description(json.load(open(path)))
    fine_elements = elements * factor
    coarse = exudyn_frequencies(desc, fine_elements // 2, angle_deg, count, rpm)
    fine = exudyn_frequencies(desc, fine_elements, angle_deg, count, rpm)
    extrapolated = fine + (fine - coarse) / 3.0
    ked = ked_frequencies(ked_bin, mechanism, elements, angle_deg, count, rpm, level)
    gap = float(np.max(np.abs(ked / extrapolated - 1.0))) * 100.0
    return {"ked": ked, "coarse": coarse, "fine": fine, "extrapolated": extrapolated,
            "gap": gap, "fine_elements": fine_elements}


def label_of(mechanism):
    return "four-bar" if mechanism is None else f"`{os.path.splitext(os.path.basename(mechanism))[0]}`"


def row_of(mechanism, angle_deg, rpm, level, elements, result):
    def figures(values):
        return ", ".join(f"{v:.2f}" for v in values)

    return (f"| {label_of(mechanism)}, {angle_deg:g} deg, {rpm:g} rpm | {level}, {elements} "
            f"| {figures(result['ked'])} | {figures(result['extrapolated'])} "
            f"| {result['gap']:.4f} |")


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
        name, angle, rpm = cells[0].rsplit(", ", 2)
        name = name.strip("`")
        mechanism = None if name == "four-bar" else os.path.join(ce.REPOSITORY, "examples",
                                                                  f"{name}.json")
        level, elements = (c.strip() for c in cells[1].split(","))
        rows.append((mechanism, float(angle.removesuffix(" deg")),
                     float(rpm.removesuffix(" rpm")), level, int(elements), cells[2:]))
    return rows


def check(readme_path, ked_bin, factor):
    """Recomputes every row of the README's table; returns the number of drifted figures."""
    def half_unit(text):
        return 0.5 * 10.0 ** -(len(text.split(".")[1]) if "." in text else 0) * (1.0 + 1e-9)

    drifts = 0
    for mechanism, angle, rpm, level, elements, cells in readme_rows(readme_path):
        count = len(cells[0].split(","))
        result = compare(ked_bin, mechanism, elements, factor, angle, count, rpm, level)
        print(row_of(mechanism, angle, rpm, level, elements, result))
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
    parser.add_argument("--speed-rpm", type=float, default=0.0,
                        help="crank speed whose kineto-static loads deflect the held mechanism "
                             "(default 0: at rest; links only)")
    parser.add_argument("--ked-level", choices=ce.LEVELS, default=None,
                        help="ked's model level (default: linear at rest, exact at a speed)")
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
    level = args.ked_level or ("linear" if args.speed_rpm == 0.0 else "exact")
    for angle in (float(a) for a in args.crank_angles.split(",")):
        result = compare(args.ked, args.mechanism, args.elements_per_link, args.exudyn_factor,
                         angle, args.count, args.speed_rpm, level)
        print(row_of(args.mechanism, angle, args.speed_rpm, level, args.elements_per_link,
                     result))
        print(f"  Exudyn {result['fine_elements'] // 2} / {result['fine_elements']} el./link: "
              f"{', '.join(f'{v:.3f}' for v in result['coarse'])} / "
              f"{', '.join(f'{v:.3f}' for v in result['fine'])}", file=sys.stderr)


if __name__ == "__main__":
    main()
