#!/usr/bin/env python3
"""Independent cross-check of the Nath & Ghosh four-bar benchmark with Exudyn.

The flexible four-bar (crank, coupler and rocker as flexible beams, flywheel on the rocker at its
ground pivot D, prescribed crank rotation, no gravity) is built from Exudyn's geometrically exact
2D beams (ObjectBeamGeometricallyExact2D: shear-deformable, large rotations, 2-node elements with
linear interpolation) and marched with Exudyn's implicit generalized-alpha solver from rest until
the rocker midspan stress repeats from one revolution to the next. The result is compared with the
project's direct periodic steady-state solver (`ked steady`), which is run via subprocess.

Modelling notes
- Each link has its own nodes (NodeRigidBody2D: x, y, rotation). The revolute joints at B and C
  couple the two links' end-node translations with ObjectConnectorCoordinate (rotations stay
  independent); the ground pivots A and D fix the end-node translations.
- Crank drive: the rotation coordinate of the crank's node at A is prescribed by a coordinate
  constraint with a time-dependent offset. The crank speed is ramped smoothly from 0 to the
  nominal speed over --ramp seconds (cosine ramp of the speed, zero jerk at its start and end)
  starting from the undeformed configuration at crank angle 0 at rest. With the default ramp of
  0.2 s at 600 rpm, the crank angle at the end of the ramp is exactly one revolution.
- Flywheel: an ObjectRigidBody2D with zero mass and rotary inertia J attached to the rocker's
  node at D, so it rotates with the rocker's beam cross-section at D.
- Damping: the project's stiffness-proportional damping beta*K is objective (it acts on each
  link's rate of deformation, not on the part of the elastic velocity that only turns with the
  link). Exudyn's beam damps the strain rates; the same dissipation is obtained with
  bendingDamping = beta*EI, axialDamping = beta*EA, shearDamping = beta*kGA (k = 5/6). The two
  agree for small deflections; Exudyn's acts on its nonlinear strain rates.
- Exudyn's beams are geometrically nonlinear (geometric stiffening from the axial forces is
  included), the project's model is linear (small deflections on the rigid-body motion; compare
  with --ked-geometric-stiffening to include the kineto-static axial-force stiffening). The
  project's elements are quadratic 3-node Timoshenko elements: N elements per link there have
  the same number of nodes as 2N linear Exudyn elements (see --exudyn-factor).
- Stress: sigma = E*c*kappa at the rocker midspan, kappa the curvature with the rocker's local
  x running from D to C; sigma > 0 is tension in the fibre on the local -y side (y = e_z x x),
  the project's sign convention. With linear elements the curvature is constant per element; at
  a midspan node the two adjacent element values are averaged (central difference of the
  cross-section rotations).
- Crank torque: the Lagrange multiplier of the crank rotation constraint (sign chosen as the
  torque applied by the driver to the crank, counter-clockwise positive).

Usage example:
    python scripts/compare_exudyn.py --elements-per-link 8 -o out/compare_exudyn.csv
"""
import argparse
import math
import os
import re
import subprocess
import sys
import tempfile
import time

import numpy as np

import exudyn as exu
from exudyn.itemInterface import (MarkerNodeCoordinate, NodePointGround, NodeRigidBody2D,
                                  ObjectBeamGeometricallyExact2D, ObjectConnectorCoordinate,
                                  ObjectRigidBody2D)

# --- Benchmark data (Nath & Ghosh four-bar, SI units; as resources/fourbar.json) ---------------
GROUND_A = np.array([0.0, 0.0])
GROUND_D = np.array([0.9144, 0.0])
CRANK_LENGTH = 0.3048
COUPLER_LENGTH = 0.9144
ROCKER_LENGTH = 0.762
YOUNGS_MODULUS = 7.03e10
SHEAR_MODULUS = 2.712e10
DENSITY = 2796.0
SECTION_WIDTH = 0.0254
SECTION_HEIGHT = 0.0254
SHEAR_CORRECTION = 5.0 / 6.0
FLYWHEEL_INERTIA = 8.065e-2
BETA_DEFAULT = 1.4e-4

AREA = SECTION_WIDTH * SECTION_HEIGHT
SECOND_MOMENT = SECTION_WIDTH * SECTION_HEIGHT**3 / 12.0
OUTER_FIBRE = 0.5 * SECTION_HEIGHT


def assembly_point_c():
    """Coupler-rocker joint C of the open assembly (C above AD) at crank angle 0."""
    b = GROUND_A + np.array([CRANK_LENGTH, 0.0])
    d = GROUND_D
    dist = np.linalg.norm(d - b)
    # Circle intersection of |C - B| = coupler and |C - D| = rocker.
    along = (dist**2 + COUPLER_LENGTH**2 - ROCKER_LENGTH**2) / (2.0 * dist)
    height = math.sqrt(COUPLER_LENGTH**2 - along**2)
    e = (d - b) / dist
    n = np.array([-e[1], e[0]])
    c = b + along * e + height * n
    if c[1] < 0.0:
        c = b + along * e - height * n
    return b, c


class CrankRamp:
    """Crank angle with a cosine ramp of the speed from 0 to omega over t_ramp, then constant."""

    def __init__(self, omega, t_ramp):
        self.omega = omega
        self.t_ramp = t_ramp

    def angle(self, t):
        if self.t_ramp <= 0.0:
            return self.omega * t
        if t < self.t_ramp:
            # speed = omega/2 (1 - cos(pi t / T)) -> angle = omega/2 (t - T/pi sin(pi t / T))
            return 0.5 * self.omega * (t - self.t_ramp / math.pi * math.sin(math.pi * t / self.t_ramp))
        return self.omega * (t - 0.5 * self.t_ramp)

    def speed(self, t):
        if self.t_ramp <= 0.0 or t >= self.t_ramp:
            return self.omega
        return 0.5 * self.omega * (1.0 - math.cos(math.pi * t / self.t_ramp))


def build_model(mbs, elements, beta, crank):
    """Builds the flexible four-bar; returns a dict of the items needed for output."""
    ei = YOUNGS_MODULUS * SECOND_MOMENT
    ea = YOUNGS_MODULUS * AREA
    kga = SHEAR_CORRECTION * SHEAR_MODULUS * AREA

    ground = mbs.AddNode(NodePointGround(referenceCoordinates=[0.0, 0.0, 0.0]))
    m_ground = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=ground, coordinate=0))

    def coordinate_marker(node, coordinate):
        return mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=node, coordinate=coordinate))

    def add_link(p0, p1, n_el):
        """Straight beam from p0 to p1 with n_el elements; returns (nodes, elements, h)."""
        length = np.linalg.norm(p1 - p0)
        h = length / n_el
        nodes = [mbs.AddNode(NodeRigidBody2D(referenceCoordinates=[*(p0 + (p1 - p0) * i / n_el), 0.0]))
                 for i in range(n_el + 1)]
        beams = [mbs.AddObject(ObjectBeamGeometricallyExact2D(
            nodeNumbers=[nodes[i], nodes[i + 1]], length=h,
            massPerLength=DENSITY * AREA, crossSectionInertia=DENSITY * SECOND_MOMENT,
            bendingStiffness=ei, axialStiffness=ea, shearStiffness=kga,
            bendingDamping=beta * ei, axialDamping=beta * ea, shearDamping=beta * kga,
            includeReferenceRotations=False)) for i in range(n_el)]
        return nodes, beams, h

    def fix_translation(node):
        for k in range(2):
            mbs.AddObject(ObjectConnectorCoordinate(markerNumbers=[m_ground, coordinate_marker(node, k)]))

    def pin(node0, node1):
        """Revolute joint: equal translations (displacements) of two nodes at the same point."""
        for k in range(2):
            mbs.AddObject(ObjectConnectorCoordinate(
                markerNumbers=[coordinate_marker(node0, k), coordinate_marker(node1, k)]))

    b, c = assembly_point_c()
    crank_nodes, _, _ = add_link(GROUND_A, b, elements[0])
    coupler_nodes, _, _ = add_link(b, c, elements[1])
    rocker_nodes, rocker_beams, _ = add_link(GROUND_D, c, elements[2])

    fix_translation(crank_nodes[0])
    fix_translation(rocker_nodes[0])
    pin(crank_nodes[-1], coupler_nodes[0])
    pin(coupler_nodes[-1], rocker_nodes[-1])

    # Prescribed crank rotation at A; the rotation coordinate is the change from the reference.
    def crank_offset(mbs, t, item, offset):
        return crank.angle(t)

    def crank_offset_t(mbs, t, item, offset):
        return crank.speed(t)

    drive = mbs.AddObject(ObjectConnectorCoordinate(
        markerNumbers=[m_ground, coordinate_marker(crank_nodes[0], 2)],
        offsetUserFunction=crank_offset, offsetUserFunction_t=crank_offset_t))

    # Flywheel: rigid rotary inertia on the rocker's node at D (translations fixed there).
    mbs.AddObject(ObjectRigidBody2D(nodeNumber=rocker_nodes[0], mass=0.0, inertia=FLYWHEEL_INERTIA))

    # Elements whose curvature gives the midspan value: the two adjacent to the midspan node
    # (even count) or the one containing the midspan (odd count).
    n_r = elements[2]
    mid = [rocker_beams[n_r // 2 - 1], rocker_beams[n_r // 2]] if n_r % 2 == 0 else [rocker_beams[n_r // 2]]
    return {"drive": drive, "rocker_mid_elements": mid}


def midspan_stress(mbs, model):
    kappa = [mbs.GetObjectOutputBody(e, exu.OutputVariableType.CurvatureLocal, localPosition=[0.0, 0.0, 0.0])
             for e in model["rocker_mid_elements"]]
    kappa = np.mean([np.asarray(k).ravel()[-1] for k in kappa])
    return YOUNGS_MODULUS * OUTER_FIBRE * kappa


def run_ked(ked_bin, elements, rpm, beta, geometric_stiffening):
    """Runs `ked steady`; returns (crank_angle_deg, stress, torque, wall_time_s, stderr line)."""
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "ked.csv")
        cmd = [ked_bin, "steady", "--elements-per-link", str(elements), "--speed-rpm", str(rpm),
               "--beta", repr(beta), "-o", out]
        if geometric_stiffening:
            cmd.append("--geometric-stiffening")
        proc = subprocess.run(cmd, capture_output=True, text=True, check=True)
        data = np.genfromtxt(out, delimiter=",", names=True)
    line = next((l for l in proc.stderr.splitlines() if "periodic steady state" in l), "")
    match = re.search(r",\s*([0-9.eE+-]+)\s*s\s*$", line)
    wall = float(match.group(1)) if match else float("nan")
    return (np.asarray(data["crank_angle_deg"]), np.asarray(data["rocker_midspan_stress_Pa"]),
            np.asarray(data["crank_torque_Nm"]), wall, line.strip())


def readme_figures(readme, geometric_stiffening, ked_elements, exudyn_elements):
    """The figures the README's cross-check states for one configuration, each as
    (what, value, half a unit of its last printed digit): the table row of the configuration
    (peak rocker stress of ked and Exudyn [MPa], their difference [%], the Exudyn step count
    where given) and, for the geometric-stiffening row, the figures of the text below the
    table (pointwise and RMS stress difference [% of the peak], largest torque difference and
    peak torque [N m]). Wall times are machine-dependent and not checked."""
    def half_unit(text):
        return 0.5 * 10.0 ** -(len(text.split(".")[1]) if "." in text else 0)

    label = (f"geometric stiffening, {ked_elements} el./link" if geometric_stiffening
             else f"linear, {ked_elements} el./link")
    rows = [line for line in readme.splitlines() if line.startswith(f"| {label} |")]
    if len(rows) != 1:
        raise SystemExit(f"README: {len(rows)} rows of the cross-check table start with '| {label} |'")
    cells = [c.strip() for c in rows[0].strip().strip("|").split("|")]
    if int(cells[1]) != exudyn_elements:
        raise SystemExit(f"README row '{label}': {cells[1]} Exudyn elements per link, this run "
                         f"{exudyn_elements}")
    match = re.fullmatch(r"([0-9.]+) / ([0-9.]+) MPa \(([+-][0-9.]+) %\)", cells[2])
    if not match:
        raise SystemExit(f"README row '{label}': cannot read the peak stresses {cells[2]!r}")
    figures = [("peak rocker stress ked [MPa]", match[1]),
               ("peak rocker stress Exudyn [MPa]", match[2]),
               ("peak stress ked vs Exudyn [%]", match[3])]
    steps = re.search(r"\(([0-9]+) steps", cells[4])
    if steps:
        figures.append(("Exudyn steps to the steady state", steps[1]))
    if geometric_stiffening:
        text = " ".join(readme.split())
        curves = re.search(r"the stress curves to ([0-9.]+) % of the peak pointwise "
                           r"\(RMS ([0-9.]+) %\)", text)
        torque = re.search(r"differ by up to ([0-9.]+) N m \(of ([0-9.]+) N m\)", text)
        if not curves or not torque:
            raise SystemExit("README: the text on the stress curves and torques below the "
                             "cross-check table is not found")
        figures += [("max |stress difference| [% of ked's peak]", curves[1]),
                    ("RMS stress difference [% of ked's peak]", curves[2]),
                    ("max |torque difference| [N m]", torque[1]),
                    ("peak |torque| Exudyn [N m]", torque[2])]
    # Integers of the prose ("320 N m", "1350 N m") are stated to their tens.
    def tolerance(what, text):
        if what.endswith("[N m]") and "." not in text and text.endswith("0"):
            return 5.0
        return half_unit(text)

    return label, [(what, float(text), tolerance(what, text)) for what, text in figures]


def check_readme(readme_path, label, figures, measured):
    """Prints each README figure against this run; returns the number of drifts."""
    drifts = 0
    print(f"check against {readme_path}, row '{label}':")
    for what, stated, tolerance in figures:
        value = measured[what]
        ok = abs(value - stated) <= tolerance * (1.0 + 1e-9)
        drifts += not ok
        print(f"  {'ok   ' if ok else 'DRIFT'} {what}: README {stated:g}, this run {value:.4f} "
              f"(allowed +- {tolerance:g})")
    return drifts


def main():
    parser = argparse.ArgumentParser(
        description="Cross-check of the four-bar benchmark with Exudyn: march to the periodic "
                    "steady state and compare the rocker midspan stress with `ked steady`.")
    parser.add_argument("--elements-per-link", type=int, default=8,
                        help="ked elements per link N (3-node); Exudyn uses N*factor 2-node elements "
                             "per link (default: 8)")
    parser.add_argument("--exudyn-factor", type=int, default=2,
                        help="Exudyn 2-node elements per ked 3-node element (default: 2, same nodes)")
    parser.add_argument("--rpm", type=float, default=600.0, help="crank speed [rpm] (default: 600)")
    parser.add_argument("--beta", type=float, default=BETA_DEFAULT,
                        help="stiffness-proportional damping beta [s] (default: 1.4e-4)")
    parser.add_argument("--steps-per-rev", type=int, default=1080,
                        help="time steps per revolution, a multiple of 360 (default: 1080)")
    parser.add_argument("--ramp", type=float, default=0.2,
                        help="duration of the smooth speed ramp from rest [s] (default: 0.2)")
    parser.add_argument("--tolerance", type=float, default=1e-3,
                        help="steady state when the per-revolution stress curve changes by less than "
                             "this fraction of its peak (default: 1e-3)")
    parser.add_argument("--max-revs", type=int, default=60,
                        help="maximum revolutions after the ramp (default: 60)")
    parser.add_argument("--spectral-radius", type=float, default=0.9,
                        help="generalized-alpha spectral radius at infinity (default: 0.9)")
    parser.add_argument("--newton-tolerance", type=float, default=1e-8,
                        help="relative Newton tolerance of Exudyn (default: 1e-8)")
    parser.add_argument("--verbose", type=int, default=0, help="Exudyn solver verbose mode (default: 0)")
    parser.add_argument("--linear-solver", choices=["dense", "sparse"], default="sparse",
                        help="Exudyn linear solver (default: sparse)")
    parser.add_argument("--newton-abs-tolerance", type=float, default=1e-5,
                        help="absolute Newton tolerance of Exudyn (default: 1e-5; the round-off floor of the "
                             "residual is about 1e-6 with the stiff axial terms)")
    parser.add_argument("--ked-geometric-stiffening", action="store_true",
                        help="run ked with --geometric-stiffening")
    parser.add_argument("--no-ked", action="store_true", help="do not run ked")
    parser.add_argument("--check-readme", metavar="README",
                        help="fail (exit code 1) when the figures of this configuration differ "
                             "from those the README's cross-check states by more than half a "
                             "unit of their last printed digit")
    parser.add_argument("-o", "--output", default="out/compare_exudyn.csv",
                        help="CSV output (default: out/compare_exudyn.csv)")
    args = parser.parse_args()
    if args.check_readme and args.no_ked:
        parser.error("--check-readme needs the ked run (drop --no-ked)")

    if args.steps_per_rev % 360 != 0:
        parser.error("--steps-per-rev must be a multiple of 360")
    n_ked = args.elements_per_link
    n_exu = n_ked * args.exudyn_factor
    omega = args.rpm * 2.0 * math.pi / 60.0
    t_rev = 2.0 * math.pi / omega
    h = t_rev / args.steps_per_rev
    ramp_steps = int(round(args.ramp / h))
    t_ramp = ramp_steps * h
    crank = CrankRamp(omega, t_ramp)

    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    model = build_model(mbs, [n_exu] * 3, args.beta, crank)
    mbs.Assemble()
    n_ode2 = len(mbs.systemData.GetODE2Coordinates())
    n_ae = len(mbs.systemData.GetAECoordinates())

    n = args.steps_per_rev
    steps_per_degree = n // 360
    state = {"step": 0, "rev_stress": [], "rev_torque": [], "stress": np.zeros(n),
             "torque": np.zeros(n), "converged": False, "t_rev_start": None}

    def record(mbs, t):
        """Samples the state at time t (called before each step and once at the end)."""
        k = int(round(t / h)) - ramp_steps
        if k < 0:
            return True
        i = k % n
        state["stress"][i] = midspan_stress(mbs, model)
        # Lagrange multiplier of the drive constraint, negated: the torque applied by the driver
        # to the crank, counter-clockwise positive (sign checked against ked).
        state["torque"][i] = -float(np.asarray(
            mbs.GetObjectOutput(model["drive"], exu.OutputVariableType.Force)).ravel()[0])
        if i == n - 1:
            rev = len(state["rev_stress"]) + 1
            cur = state["stress"].copy()
            state["rev_stress"].append(cur)
            state["rev_torque"].append(state["torque"].copy())
            peak = np.max(np.abs(cur))
            if rev > 1:
                change = np.max(np.abs(cur - state["rev_stress"][-2])) / peak
            else:
                change = float("nan")
            print(f"revolution {rev:3d}: peak |sigma| = {peak / 1e6:9.4f} MPa, "
                  f"change = {change:.3e}, wall {time.perf_counter() - state['t0']:.3f} s",
                  flush=True)
            if rev > 1 and change < args.tolerance:
                state["converged"] = True
                return False
            if rev >= args.max_revs:
                return False
        return True

    mbs.SetPreStepUserFunction(record)

    settings = exu.SimulationSettings()
    ti = settings.timeIntegration
    ti.endTime = t_ramp + (args.max_revs + 1) * t_rev
    ti.numberOfSteps = ramp_steps + (args.max_revs + 1) * n
    ti.verboseMode = args.verbose
    ti.generalizedAlpha.spectralRadius = args.spectral_radius
    ti.newton.relativeTolerance = args.newton_tolerance
    ti.newton.absoluteTolerance = args.newton_abs_tolerance
    ti.automaticStepSize = False  # constant step h, as in ked
    ti.adaptiveStep = False  # fail rather than silently reduce the step
    settings.solution.file.write = False
    settings.solution.sensors.active = False
    settings.show.statistics = False
    settings.show.computationTime = False
    settings.linearSolver.solverType = (exu.LinearSolverType.EigenSparse if args.linear_solver == "sparse"
                                        else exu.LinearSolverType.EXUdense)

    print(f"Exudyn {exu.__version__}: {n_exu} beam elements per link, {n_ode2} ODE2 coordinates, "
          f"{n_ae} constraints; h = {h:.4e} s, ramp {t_ramp:.3f} s ({ramp_steps} steps)", flush=True)
    state["t0"] = time.perf_counter()
    mbs.SolveDynamic(settings, solverType=exu.DynamicSolverType.GeneralizedAlpha)
    wall = time.perf_counter() - state["t0"]

    revs = len(state["rev_stress"])
    if revs == 0:
        sys.exit("no complete revolution was marched")
    steps = ramp_steps + revs * n
    stress = state["rev_stress"][-1][::steps_per_degree]
    torque = state["rev_torque"][-1][::steps_per_degree]
    angle = np.arange(360, dtype=float)
    i_peak = int(np.argmax(np.abs(stress)))
    print()
    print(f"Exudyn: {'converged' if state['converged'] else 'NOT converged'} after {revs} "
          f"revolutions after the ramp ({steps} steps), wall time {wall:.3f} s, "
          f"{wall / steps * 1e6:.1f} us/step")
    print(f"Exudyn: peak |sigma| over the last revolution {abs(stress[i_peak]) / 1e6:.3f} MPa "
          f"(sigma = {stress[i_peak] / 1e6:+.3f} MPa at {angle[i_peak]:.0f} deg); "
          f"peak |torque| {np.max(np.abs(torque)):.1f} N m")

    columns = [angle, stress, torque]
    header = "crank_angle_deg,exudyn_rocker_midspan_stress_Pa,exudyn_crank_torque_Nm"
    if not args.no_ked:
        repository = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
        ked_bin = os.environ.get("KED_BIN", os.path.join(repository, "target", "release", "ked"))
        k_angle, k_stress, k_torque, k_wall, k_line = run_ked(
            ked_bin, n_ked, args.rpm, args.beta, args.ked_geometric_stiffening)
        if len(k_angle) != 360 or np.any(np.abs(k_angle - angle) > 1e-9):
            sys.exit("unexpected crank angles in the ked output")
        k_peak = np.max(np.abs(k_stress))
        e_peak = np.max(np.abs(stress))
        j_peak = int(np.argmax(np.abs(k_stress)))
        print(f"ked ({n_ked} elements/link): {k_line}")
        print(f"ked: peak |sigma| {k_peak / 1e6:.3f} MPa (sigma = {k_stress[j_peak] / 1e6:+.3f} MPa "
              f"at {angle[j_peak]:.0f} deg); peak |torque| {np.max(np.abs(k_torque)):.1f} N m")
        print(f"peak |sigma|: Exudyn - ked = {(e_peak - k_peak) / 1e6:+.3f} MPa "
              f"({(e_peak - k_peak) / k_peak * 100:+.2f} %); max |difference of curves| = "
              f"{np.max(np.abs(stress - k_stress)) / k_peak * 100:.2f} % of ked's peak")
        print(f"torque: max |Exudyn - ked| = {np.max(np.abs(torque - k_torque)):.1f} N m")
        print(f"wall time to the periodic steady state: Exudyn {wall:.3f} s, ked {k_wall:.3f} s "
              f"(ratio {wall / k_wall:.0f})")
        columns += [k_stress, k_torque]
        header += ",ked_rocker_midspan_stress_Pa,ked_crank_torque_Nm"
        measured = {
            "peak rocker stress ked [MPa]": k_peak / 1e6,
            "peak rocker stress Exudyn [MPa]": e_peak / 1e6,
            "peak stress ked vs Exudyn [%]": (k_peak - e_peak) / e_peak * 100,
            "Exudyn steps to the steady state": steps,
            "max |stress difference| [% of ked's peak]":
                np.max(np.abs(stress - k_stress)) / k_peak * 100,
            "RMS stress difference [% of ked's peak]":
                np.sqrt(np.mean((stress - k_stress) ** 2)) / k_peak * 100,
            "max |torque difference| [N m]": np.max(np.abs(torque - k_torque)),
            "peak |torque| Exudyn [N m]": np.max(np.abs(torque)),
        }

    out_dir = os.path.dirname(args.output)
    if out_dir:
        os.makedirs(out_dir, exist_ok=True)
    np.savetxt(args.output, np.column_stack(columns), delimiter=",", header=header, comments="",
               fmt=["%.0f"] + ["%.9e"] * (len(columns) - 1))
    print(f"wrote {args.output}")
    if args.check_readme:
        with open(args.check_readme, encoding="utf-8") as f:
            readme = f.read()
        label, figures = readme_figures(readme, args.ked_geometric_stiffening, n_ked, n_exu)
        if not state["converged"]:
            sys.exit("Exudyn did not reach the steady state: nothing to check")
        drifts = check_readme(args.check_readme, label, figures, measured)
        if drifts:
            sys.exit(f"{drifts} figure(s) of the README's cross-check drifted")


if __name__ == "__main__":
    main()
