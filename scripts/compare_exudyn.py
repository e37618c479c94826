#!/usr/bin/env python3
"""Independent cross-check of ked's mechanism descriptions with Exudyn.

Any ked mechanism description (`--mechanism FILE.json`; default resources/fourbar.json, the
Nath & Ghosh four-bar benchmark) is built from Exudyn's geometrically exact 2D beams
(ObjectBeamGeometricallyExact2D: shear-deformable, large rotations, 2-node elements with linear
interpolation), marched with Exudyn's implicit generalized-alpha solver from rest until every
probe's stress repeats from one revolution to the next, and compared with the project's direct
periodic steady-state solver (`ked steady`), which is run via subprocess.

Modelling notes
- Links and the beams of welded bodies: each is a straight chain of 2-node elements between its
  points (N ked elements -> N * --exudyn-factor Exudyn elements; the ked 3-node elements have
  the same node count as twice as many 2-node elements). Section and material per ked's rules:
  rectangle, circle, tube or general; shear correction k = 5/6 (rectangle), Cowper's for the
  circle and the tube with nu = E / (2 G) - 1, or the section's `shear_correction`.
- Nodes are NodeRigidBody2D (x, y, rotation); the beams use includeReferenceRotations=False,
  so a node's rotation coordinate is the change of the cross-section rotation and one node can
  be shared by beams of different directions.
- Joints: every link (and every body) has its own node at each of its joints. A moving
  revolute joint couples the translations of all these nodes (ObjectConnectorCoordinate on x
  and y, rotations independent); a ground pivot fixes each of their translations; a slider
  (prismatic joint on a ground guide) constrains the first node at its joint to the guide line
  through `point` along `direction` (ObjectConnectorCoordinateVector, n . x = n . point with the
  guide normal n; frictionless), the other nodes there being pinned to it, and puts the block
  mass on that node (ObjectRigidBody2D with mass m and no rotary inertia: it translates with it).
- Welded bodies (`bodies`: points in a body frame and beams between them): all beams of a body
  meeting at one of its points share that point's node (translation and rotation welded). A
  point named like a joint is that joint; other points are internal corners. The body's
  placement comes from the rigid kinematics (its frame is an unknown of the loop closure).
- Inertias: ObjectRigidBody2D (rotary inertia J and mass m) on the node of the named link or body
  at the joint, so it turns with that end's cross-section.
- Crank drive: the rotation coordinate of the driver link's node at its first joint (a ground
  pivot) is prescribed by a coordinate constraint with a time-dependent offset; the speed is
  ramped smoothly from 0 to the nominal speed (cosine ramp of the speed, zero jerk at its ends)
  over a whole number of revolutions: the ramp time is rounded so that the crank angle at its end
  is a multiple of 2 pi (0.2 s at 600 rpm: one revolution; see --ramp).
- Initial configuration: the rigid linkage at crank angle 0 at rest, solved here by Newton's
  method (least squares) on the loop-closure equations from the joints' `guess` positions at
  `driver.reference_angle`, continued in small steps of the crank angle to 0.
- Gravity: the consistent nodal loads of the linear elements (rho A h g / 2 per element end) and
  m g on the lumped masses. Loads: constant force and moment at a joint on a link (without
  `link`: on the first link in the description's order ending at the joint, then the bodies'
  beams) or at a fraction `position` of a link (the consistent nodal loads of the element there,
  linear shape functions, moments on the rotation coordinates); the periodic crank-angle table
  in degrees, linearly interpolated, through a load user function of the prescribed crank angle.
  Constant loads and gravity act from t = 0 (the start transient dies with the damping).
- Damping: ked's stiffness-proportional damping beta*K is objective (it acts on each link's rate
  of deformation, not on the part of the elastic velocity that only turns with the link).
  Exudyn's beam damps the strain rates; the same dissipation is obtained with
  bendingDamping = beta*EI, axialDamping = beta*EA, shearDamping = beta*kGA. The two agree for
  small deflections; Exudyn's acts on its nonlinear strain rates. Mass-proportional damping
  (alpha != 0) has no counterpart on Exudyn's beams: such a description is refused.
- Exudyn's beams are geometrically nonlinear (geometric stiffening from the axial forces is
  included). ked is run at the model level --ked-level: `linear` (the default: small
  deflections on the rigid-body motion), `stiffened` (with the geometric stiffness of the
  kineto-static axial forces; --ked-geometric-stiffening is its synonym) or `exact`
  (geometrically exact Reissner beams on ked's 3-node elements, the counterpart of Exudyn's
  beams; angle drive only). The level is named in the report and in the CSV's column
  `ked_level`.
- Stress at a probe: sigma = E*c*kappa, kappa the curvature with the beam's local x running from
  its first joint (point) to its second; sigma > 0 is tension in the fibre on the local -y side
  (y = e_z x x), ked's sign convention (ked steady's `<probe>_stress_Pa`, '.' -> '_'). With
  linear elements the curvature is constant per element; at a node the two adjacent element
  values are averaged (central difference of the cross-section rotations).
- Crank torque: the Lagrange multiplier of the crank rotation constraint, negated: the torque
  applied by the driver to the crank, counter-clockwise positive (ked's `crank_torque_Nm`).
- Sampling: Exudyn's pre-step user function is called with the time t_(n+1) of the coming step
  and the state of t_n; each sample is labelled with t_n. (Labelled with t_(n+1), one step late,
  as the README's tables of the linear and stiffened models first were, the samples lag by
  360/steps-per-rev degrees, worth 2.3 MPa of RMS gap at the four-bar's rocker at 1080 steps
  per revolution.)
- Crank speed: --speed-rpm, else the `--speed-rpm X` of the description's own run command in its
  `description` text (the examples state their design speed there), else 600 rpm.

Usage examples:
    python scripts/compare_exudyn.py --elements-per-link 8 -o out/compare_exudyn.csv
    python scripts/compare_exudyn.py --mechanism examples/slider_crank.json --elements-per-link 8
    python scripts/compare_exudyn.py --elements-per-link 16 --exudyn-factor 4 --beta 1.5e-4 \
        --ked-level exact -o out/compare_exudyn_exact.csv
    # Exudyn's mesh error: ked's curves against Exudyn's at 64 and 128 elements extrapolated
    python scripts/compare_exudyn.py --richardson out/compare_exudyn_exact.csv \
        out/compare_exudyn_exact.csv out/exudyn128.csv   # the last from --exudyn-factor 8 --no-ked
    # the crank torque of each ked level split by energy flow (FMU through fmpy, no Exudyn)
    python scripts/compare_exudyn.py --energy-split --elements-per-link 16 --beta 1.5e-4
"""
import argparse
import json
import math
import os
import re
import subprocess
import sys
import tempfile
import time

import numpy as np

import exudyn as exu
from exudyn.itemInterface import (LoadCoordinate, MarkerNodeCoordinate, MarkerNodeCoordinates,
                                  NodePointGround, NodeRigidBody2D, ObjectBeamGeometricallyExact2D,
                                  ObjectConnectorCoordinate, ObjectConnectorCoordinateVector,
                                  ObjectRigidBody2D)

LEVELS = ("linear", "stiffened", "exact")
# The level's name in the README's tables (the rows --check-readme reads).
LEVEL_LABELS = {"linear": "linear", "stiffened": "geometric stiffening", "exact": "exact"}

REPOSITORY = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEFAULT_MECHANISM = os.path.join(REPOSITORY, "resources", "fourbar.json")


# --- Description ------------------------------------------------------------------------------
def section_properties(section, material):
    """(A, I, c, k) of a section per ked's rules (src/mechanism.rs, Section::properties)."""
    nu = material["youngs_modulus"] / (2.0 * material["shear_modulus"]) - 1.0

    def cowper(m):
        q = (1.0 + m * m) ** 2
        return 6.0 * (1.0 + nu) * q / ((7.0 + 6.0 * nu) * q + (20.0 + 12.0 * nu) * m * m)

    shape = section["shape"]
    if shape == "rectangle":
        b, h = section["width"], section["height"]
        a, i, c, k = b * h, b * h**3 / 12.0, h / 2.0, 5.0 / 6.0
    elif shape == "circle":
        d = section["diameter"]
        a, i, c, k = math.pi * d * d / 4.0, math.pi * d**4 / 64.0, d / 2.0, cowper(0.0)
    elif shape == "tube":
        do, di = section["outer_diameter"], section["inner_diameter"]
        a = math.pi * (do * do - di * di) / 4.0
        i = math.pi * (do**4 - di**4) / 64.0
        c, k = do / 2.0, cowper(di / do)
    elif shape == "general":
        a, i, c, k = section["area"], section["second_moment"], section["outer_fibre"], float("nan")
    else:
        raise SystemExit(f"sections[{section['name']}].shape = {shape!r} is not known")
    k = section.get("shear_correction", k)
    if not math.isfinite(k):
        raise SystemExit(f"sections[{section['name']}]: a general section needs shear_correction")
    return a, i, c, k


def load_table_value(table, angle):
    """(F_x, F_y, M) of a load table at crank angle `angle` [rad] (ked's LoadTable::value:
    linear, periodic in one revolution, the last point joining the first at +360 deg)."""
    angles = table["crank_angle_deg"]
    first = angles[0]
    phase = (math.degrees(angle % (2.0 * math.pi)) - first) % 360.0 + first
    k = max(int(np.searchsorted(angles, phase, side="right")) - 1, 0)
    n = len(angles)
    nxt, nxt_angle = (k + 1, angles[k + 1]) if k + 1 < n else (0, first + 360.0)
    span = nxt_angle - angles[k]
    t = min(max((phase - angles[k]) / span, 0.0), 1.0) if span > 0.0 else 0.0

    def at(name):
        col = table.get(name) or []
        return col[k] + t * (col[nxt] - col[k]) if col else 0.0

    return at("force_x"), at("force_y"), at("moment")


class Description:
    """A ked mechanism description, with the members (links and welded bodies) and beams
    resolved to plain lists. A member has points (name -> local position for bodies) and
    joints; a beam belongs to a member and runs between two of its points."""

    def __init__(self, data):
        self.data = data
        self.joints = {j["name"]: j for j in data["joints"]}
        self.materials = {m["name"]: m for m in data["materials"]}
        self.sections = {s["name"]: s for s in data["sections"]}
        self.members = []  # dicts: name, kind ('link'/'body'), points [names], local {name: xy}
        self.beams = []  # dicts: name, member, points (p0, p1), section, material, elements
        for link in data.get("links", []):
            self.members.append({"name": link["name"], "kind": "link", "points": list(link["joints"]),
                                 "length": link["length"]})
            self.beams.append({"name": link["name"], "member": link["name"],
                               "points": list(link["joints"]), "section": link["section"],
                               "material": link["material"], "elements": link.get("elements", 1)})
        for body in data.get("bodies", []):
            local = {p["name"]: np.array(p["local"], dtype=float) for p in body["points"]}
            self.members.append({"name": body["name"], "kind": "body", "points": list(local),
                                 "local": local})
            for beam in body["beams"]:
                for p in beam["points"]:
                    if p not in local:
                        raise SystemExit(f"bodies[{body['name']}].beams[{beam['name']}] names the "
                                         f"point '{p}', which the body does not have")
                self.beams.append({"name": beam["name"], "member": body["name"],
                                   "points": list(beam["points"]), "section": beam["section"],
                                   "material": beam["material"], "elements": beam.get("elements", 1)})
        self.member_index = {m["name"]: k for k, m in enumerate(self.members)}
        self.beam_index = {b["name"]: k for k, b in enumerate(self.beams)}
        for m in self.members:
            m["joints"] = [p for p in m["points"] if p in self.joints]
        self.sliders = {s["joint"]: s for s in data.get("sliders", [])}
        damping = data.get("damping", {})
        self.alpha = damping.get("alpha", 0.0)
        self.beta = damping.get("beta", 0.0)
        driver = data["driver"]["link"]
        if driver not in self.beam_index:
            raise SystemExit(f"driver.link names '{driver}', which is no link or body beam")
        self.driver = self.beams[self.beam_index[driver]]
        pivot = self.driver["points"][0]
        if "ground" not in self.joints.get(pivot, {}):
            raise SystemExit(f"driver.link '{driver}': its first point '{pivot}' is no ground pivot")
        self.reference_angle = data["driver"].get("reference_angle", 0.0)

    def member_of(self, name):
        """The member named `name` (a link, a body, or a body's beam -> its body)."""
        if name in self.member_index:
            return self.members[self.member_index[name]]
        if name in self.beam_index:
            return self.members[self.member_index[self.beams[self.beam_index[name]]["member"]]]
        raise SystemExit(f"'{name}' is no link, body or body beam of the description")

    def beam(self, name):
        if name not in self.beam_index:
            raise SystemExit(f"'{name}' is no link or body beam of the description")
        return self.beams[self.beam_index[name]]

    def design_speed_rpm(self):
        """The `--speed-rpm X` of the description's own run command, if it states one."""
        match = re.search(r"--speed-rpm\s+([0-9.]+)", self.data.get("description", ""))
        return float(match[1]) if match else None


# --- Rigid kinematics -------------------------------------------------------------------------
def rotation(phi):
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[c, -s], [s, c]])


class RigidKinematics:
    """Loop closure of the rigid linkage at a crank angle: unknowns are the moving joints'
    positions and each body's frame (origin, angle); equations: the driver's second point at
    the crank angle (a link: P1 = P0 + L (cos t, sin t); a body beam: the body's beam direction
    at t), each other link's length, each body's joints at their local positions, each slider's
    joint on its guide."""

    def __init__(self, desc):
        self.desc = desc
        self.moving = [j for j in desc.joints if "ground" not in desc.joints[j]]
        self.bodies = [m for m in desc.members if m["kind"] == "body"]
        self.n = 2 * len(self.moving) + 3 * len(self.bodies)

    def unpack(self, x):
        pos = {name: np.array(j["ground"], dtype=float)
               for name, j in self.desc.joints.items() if "ground" in j}
        for k, name in enumerate(self.moving):
            pos[name] = x[2 * k:2 * k + 2]
        frames = {}
        o = 2 * len(self.moving)
        for k, body in enumerate(self.bodies):
            frames[body["name"]] = (x[o + 3 * k:o + 3 * k + 2], x[o + 3 * k + 2])
        return pos, frames

    def residual(self, x, angle):
        desc = self.desc
        pos, frames = self.unpack(x)
        r = []
        drv = desc.driver
        for m in desc.members:
            if m["kind"] == "link":
                p0, p1 = pos[m["points"][0]], pos[m["points"][1]]
                if m["name"] == drv["name"]:
                    r += list(p1 - p0 - m["length"] * np.array([math.cos(angle), math.sin(angle)]))
                else:
                    r.append(np.linalg.norm(p1 - p0) - m["length"])
            else:
                origin, phi = frames[m["name"]]
                for j in m["joints"]:
                    r += list(origin + rotation(phi) @ m["local"][j] - pos[j])
                if drv["member"] == m["name"]:
                    d = m["local"][drv["points"][1]] - m["local"][drv["points"][0]]
                    r.append(math.remainder(phi + math.atan2(d[1], d[0]) - angle, 2.0 * math.pi))
        for j, s in desc.sliders.items():
            d = np.array(s["direction"], dtype=float)
            n = np.array([-d[1], d[0]]) / np.linalg.norm(d)
            r.append(n @ (pos[j] - np.array(s["point"], dtype=float)))
        return np.array(r)

    def initial_guess(self):
        desc = self.desc
        x = np.zeros(self.n)
        drv = desc.driver
        theta = desc.reference_angle
        guesses = {}
        for k, name in enumerate(self.moving):
            j = desc.joints[name]
            if "guess" in j:
                guesses[name] = np.array(j["guess"], dtype=float)
            elif drv["member"] in desc.member_index and desc.members[desc.member_index[drv["member"]]]["kind"] == "link" \
                    and name == drv["points"][1]:
                pivot = np.array(desc.joints[drv["points"][0]]["ground"], dtype=float)
                length = desc.members[desc.member_index[drv["name"]]]["length"]
                guesses[name] = pivot + length * np.array([math.cos(theta), math.sin(theta)])
            else:
                raise SystemExit(f"joints[{name}]: a moving joint needs a 'guess' position")
            x[2 * k:2 * k + 2] = guesses[name]
        known = {name: np.array(j["ground"], dtype=float)
                 for name, j in desc.joints.items() if "ground" in j}
        known.update(guesses)
        o = 2 * len(self.moving)
        for k, body in enumerate(self.bodies):
            # Rigid fit (Procrustes) of the body's joints' local positions to their guesses.
            loc = np.array([body["local"][j] for j in body["joints"]])
            glo = np.array([known[j] for j in body["joints"]])
            if len(loc) == 0:
                raise SystemExit(f"bodies[{body['name']}] has no point at a joint")
            lc, gc = loc.mean(axis=0), glo.mean(axis=0)
            hmat = (loc - lc).T @ (glo - gc)
            phi = math.atan2(hmat[0, 1] - hmat[1, 0], hmat[0, 0] + hmat[1, 1]) if len(loc) > 1 else 0.0
            x[o + 3 * k:o + 3 * k + 2] = gc - rotation(phi) @ lc
            x[o + 3 * k + 2] = phi
        return x

    def newton(self, x, angle, tolerance=1e-13, max_iterations=50):
        for _ in range(max_iterations):
            r = self.residual(x, angle)
            jac = np.zeros((len(r), self.n))
            for i in range(self.n):
                dx = np.zeros(self.n)
                dx[i] = 1e-7
                jac[:, i] = (self.residual(x + dx, angle) - self.residual(x - dx, angle)) / 2e-7
            step = np.linalg.lstsq(jac, -r, rcond=None)[0]
            x = x + step
            if np.max(np.abs(step)) < tolerance and np.max(np.abs(r)) < 1e-9:
                return x
        r = self.residual(x, angle)
        if np.max(np.abs(r)) > 1e-10:
            raise SystemExit(f"rigid kinematics: no assembly at crank angle {math.degrees(angle):.3f} "
                             f"deg (loop-closure residual {np.max(np.abs(r)):.3e})")
        return x

    def solve(self, angle):
        """Joint positions {name: xy} and body frames {name: (origin, phi)} at crank angle
        `angle` [rad], continued from the guesses at the reference angle in steps <= 2 deg."""
        x = self.newton(self.initial_guess(), self.desc.reference_angle)
        span = angle - self.desc.reference_angle
        steps = max(1, int(math.ceil(abs(span) / math.radians(2.0))))
        for s in range(1, steps + 1):
            x = self.newton(x, self.desc.reference_angle + span * s / steps)
        return self.unpack(x)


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


# --- Exudyn model -----------------------------------------------------------------------------
def element_at(n_el, position):
    """(element indices whose curvature gives the value at `position` (fraction of the beam),
    element index and local coordinate in [0, 1] for a point load there)."""
    along = min(max(position, 0.0), 1.0) * n_el
    node = round(along)
    if abs(along - node) < 1e-9 and 0 < node < n_el:
        curvature = [node - 1, node]
    else:
        curvature = [min(int(math.floor(along)), n_el - 1)]
    k = min(int(math.floor(along)), n_el - 1)
    return curvature, k, along - k


def build_model(mbs, desc, elements_of, crank, start_angle=0.0):
    """Builds the flexible mechanism at rest in its rigid configuration at crank angle
    `start_angle` [rad]; `elements_of(beam)` is the number of 2-node elements of a beam.
    Returns a dict of the items needed for output."""
    if desc.alpha != 0.0:
        raise SystemExit(f"damping.alpha = {desc.alpha} is not supported: Exudyn's beams have no "
                         "mass-proportional damping of the deformation")
    positions, frames = RigidKinematics(desc).solve(start_angle)
    gravity = np.array(desc.data.get("gravity", [0.0, 0.0]), dtype=float)

    ground = mbs.AddNode(NodePointGround(referenceCoordinates=[0.0, 0.0, 0.0]))
    m_ground = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=ground, coordinate=0))
    markers = {}

    def coordinate_marker(node, coordinate):
        key = (node, coordinate)
        if key not in markers:
            markers[key] = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=node, coordinate=coordinate))
        return markers[key]

    node_force = {}  # (node, coordinate) -> constant generalized force

    def add_force(node, coordinate, value):
        if value != 0.0:
            node_force[(node, coordinate)] = node_force.get((node, coordinate), 0.0) + value

    def add_node(xy):
        return mbs.AddNode(NodeRigidBody2D(referenceCoordinates=[float(xy[0]), float(xy[1]), 0.0]))

    # Nodes at the members' points: a link's two ends, a body's points (shared by its beams).
    member_node = {}
    for m in desc.members:
        if m["kind"] == "link":
            for j in m["points"]:
                member_node[(m["name"], j)] = add_node(positions[j])
        else:
            origin, phi = frames[m["name"]]
            for p, local in m["local"].items():
                member_node[(m["name"], p)] = add_node(origin + rotation(phi) @ local)

    def point_position(member, point):
        if member["kind"] == "link":
            return positions[point]
        origin, phi = frames[member["name"]]
        return origin + rotation(phi) @ member["local"][point]

    beams = {}
    for b in desc.beams:
        member = desc.members[desc.member_index[b["member"]]]
        p0, p1 = (point_position(member, p) for p in b["points"])
        material = desc.materials[b["material"]]
        area, inertia, fibre, k_shear = section_properties(desc.sections[b["section"]], material)
        e_mod, g_mod, rho = material["youngs_modulus"], material["shear_modulus"], material["density"]
        ei, ea, kga = e_mod * inertia, e_mod * area, k_shear * g_mod * area
        n_el = elements_of(b)
        h = np.linalg.norm(p1 - p0) / n_el
        nodes = ([member_node[(b["member"], b["points"][0])]]
                 + [add_node(p0 + (p1 - p0) * i / n_el) for i in range(1, n_el)]
                 + [member_node[(b["member"], b["points"][1])]])
        elements = [mbs.AddObject(ObjectBeamGeometricallyExact2D(
            nodeNumbers=[nodes[i], nodes[i + 1]], length=h,
            massPerLength=rho * area, crossSectionInertia=rho * inertia,
            bendingStiffness=ei, axialStiffness=ea, shearStiffness=kga,
            bendingDamping=desc.beta * ei, axialDamping=desc.beta * ea, shearDamping=desc.beta * kga,
            includeReferenceRotations=False)) for i in range(n_el)]
        for i in range(n_el):  # consistent gravity loads of the linear elements
            for node in (nodes[i], nodes[i + 1]):
                for c in range(2):
                    add_force(node, c, 0.5 * rho * area * h * gravity[c])
        beams[b["name"]] = {"nodes": nodes, "elements": elements, "E": e_mod, "c": fibre,
                            "n": n_el, "EA": ea}

    def fix_translation(node):
        for c in range(2):
            mbs.AddObject(ObjectConnectorCoordinate(markerNumbers=[m_ground, coordinate_marker(node, c)]))

    def pin(node0, node1):
        """Revolute joint: equal translations (displacements) of two nodes at the same point."""
        for c in range(2):
            mbs.AddObject(ObjectConnectorCoordinate(
                markerNumbers=[coordinate_marker(node0, c), coordinate_marker(node1, c)]))

    joint_nodes = {j: [member_node[(m["name"], j)] for m in desc.members if j in m["points"]]
                   for j in desc.joints}
    for j, nodes in joint_nodes.items():
        if not nodes:
            continue
        if "ground" in desc.joints[j]:
            for node in nodes:
                fix_translation(node)
        else:
            for node in nodes[1:]:
                pin(nodes[0], node)
        if j in desc.sliders:
            s = desc.sliders[j]
            d = np.array(s["direction"], dtype=float)
            normal = np.array([-d[1], d[0]]) / np.linalg.norm(d)
            # n . x = n . point on the node's coordinates (with their reference values); the
            # second marker (same node, zero scaling) only completes the connector.
            m_node = [mbs.AddMarker(MarkerNodeCoordinates(nodeNumber=nodes[0])) for _ in range(2)]
            mbs.AddObject(ObjectConnectorCoordinateVector(
                markerNumbers=m_node, scalingMarker0=[[normal[0], normal[1], 0.0]],
                scalingMarker1=[[0.0, 0.0, 0.0]],
                offset=[-float(normal @ np.array(s["point"], dtype=float))]))
            mass = s.get("mass", 0.0)
            if mass > 0.0:
                mbs.AddObject(ObjectRigidBody2D(nodeNumber=nodes[0], mass=mass, inertia=0.0))
                for c in range(2):
                    add_force(nodes[0], c, mass * gravity[c])

    # Prescribed crank rotation at the driver's pivot; the coordinate is the change of rotation.
    drive_node = member_node[(desc.driver["member"], desc.driver["points"][0])]

    def crank_offset(mbs, t, item, offset):
        return crank.angle(t)

    def crank_offset_t(mbs, t, item, offset):
        return crank.speed(t)

    drive = mbs.AddObject(ObjectConnectorCoordinate(
        markerNumbers=[m_ground, coordinate_marker(drive_node, 2)],
        offsetUserFunction=crank_offset, offsetUserFunction_t=crank_offset_t))

    for item in desc.data.get("inertias", []):
        member = desc.member_of(item["link"])
        key = (member["name"], item["joint"])
        if key not in member_node:
            raise SystemExit(f"inertias[{item['name']}]: '{item['link']}' has no point '{item['joint']}'")
        mass = item.get("mass", 0.0)
        mbs.AddObject(ObjectRigidBody2D(nodeNumber=member_node[key], mass=mass, inertia=item["inertia"]))
        for c in range(2):
            add_force(member_node[key], c, mass * gravity[c])

    # Loads: list of (node, coordinate, weight) per load.
    table_loads = []
    for load in desc.data.get("loads", []):
        if load.get("joint") is not None:
            j = load["joint"]
            if load.get("link") is not None:
                member = desc.member_of(load["link"])
            else:
                member = next((m for m in desc.members if j in m["points"]), None)
                if member is None:
                    raise SystemExit(f"loads[{load['name']}]: no link ends at joint '{j}'")
            if (member["name"], j) not in member_node:
                raise SystemExit(f"loads[{load['name']}]: '{member['name']}' has no point '{j}'")
            targets = [(member_node[(member["name"], j)], 1.0)]
        else:
            beam = beams[desc.beam(load["link"])["name"]]
            _, k, xi = element_at(beam["n"], load["position"])
            targets = [(beam["nodes"][k], 1.0 - xi), (beam["nodes"][k + 1], xi)]
        force = load.get("force", [0.0, 0.0])
        constant = [force[0], force[1], load.get("moment", 0.0)]
        for node, weight in targets:
            for c in range(3):
                add_force(node, c, weight * constant[c])
            if load.get("table"):
                for c in range(3):
                    table_loads.append((load["table"], c, node, weight))

    for (node, c), value in node_force.items():
        mbs.AddLoad(LoadCoordinate(markerNumber=coordinate_marker(node, c), load=value))
    for table, c, node, weight in table_loads:
        column = ("force_x", "force_y", "moment")[c]
        if not table.get(column):
            continue

        def table_load(mbs, t, load, table=table, c=c, weight=weight):
            return weight * load_table_value(table, start_angle + crank.angle(t))[c]

        mbs.AddLoad(LoadCoordinate(markerNumber=coordinate_marker(node, c), load=0.0,
                                   loadUserFunction=table_load))

    probes = []
    for probe in desc.data.get("probes", []):
        beam = beams[desc.beam(probe["link"])["name"]]
        curvature, _, _ = element_at(beam["n"], probe["position"])
        probes.append({"name": probe["name"], "column": probe["name"].replace(".", "_"),
                       "elements": [beam["elements"][i] for i in curvature],
                       "E": beam["E"], "c": beam["c"]})
    if not probes:
        raise SystemExit("the description has no probe: nothing to compare")
    return {"drive": drive, "probes": probes, "member_node": member_node, "beams": beams}


def probe_stress(mbs, probe):
    kappa = [np.asarray(mbs.GetObjectOutputBody(e, exu.OutputVariableType.CurvatureLocal,
                                                localPosition=[0.0, 0.0, 0.0])).ravel()[-1]
             for e in probe["elements"]]
    return probe["E"] * probe["c"] * float(np.mean(kappa))


# --- March to the periodic steady state --------------------------------------------------------
def simulate(desc, elements_of, rpm, args):
    """Marches from rest to the periodic steady state; returns a dict with the last
    revolution's stresses per probe and torque at 1-degree steps, and the statistics. When
    Exudyn's Newton iteration stalls at the residual's round-off floor (its relative error
    stops falling above the tolerance: large models, very stiff links) before the absolute
    tolerance is reached, the march is restarted with ten times the absolute tolerance, at
    most twice (said in the output and in the result)."""
    tolerance = args.newton_abs_tolerance
    for attempt in range(3):
        try:
            return simulate_once(desc, elements_of, rpm, args, tolerance)
        except exu.SolverError:
            if attempt == 2:
                raise
            tolerance = 10.0 * (tolerance if tolerance is not None else
                                max(1e-5, 2e-13 * max_axial_stiffness(desc)))
            print(f"Exudyn's Newton iteration failed: restarting with the absolute tolerance "
                  f"{tolerance:.0e} N", flush=True)
    raise AssertionError("unreachable")


def max_axial_stiffness(desc):
    """Largest EA of the description's beams [N]."""
    return max(desc.materials[b["material"]]["youngs_modulus"]
               * section_properties(desc.sections[b["section"]], desc.materials[b["material"]])[0]
               for b in desc.beams)


def simulate_once(desc, elements_of, rpm, args, absolute_tolerance):
    """One march (see simulate) with the Newton absolute tolerance `absolute_tolerance` [N]
    (None: 2e-13 times the largest EA, at least 1e-5)."""
    omega = rpm * 2.0 * math.pi / 60.0
    t_rev = 2.0 * math.pi / omega
    n = args.steps_per_rev
    h = t_rev / n
    # The ramp of the speed covers the crank angle omega T / 2: a whole number of revolutions.
    ramp_revs = max(1, round(args.ramp * omega / (4.0 * math.pi))) if args.ramp > 0.0 else 0
    ramp_steps = 2 * ramp_revs * n
    t_ramp = ramp_steps * h
    crank = CrankRamp(omega, t_ramp)

    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    model = build_model(mbs, desc, elements_of, crank)
    mbs.Assemble()
    n_ode2 = len(mbs.systemData.GetODE2Coordinates())
    n_ae = len(mbs.systemData.GetAECoordinates())
    probes = model["probes"]

    steps_per_degree = n // 360
    state = {"rev_stress": [], "rev_torque": [], "stress": np.zeros((len(probes), n)),
             "torque": np.zeros(n), "converged": False}

    # Exudyn calls the pre-step function with the time t_(n+1) of the step it is about to
    # compute while the state is still that of t_n (checked: the drive node's rotation there is
    # the prescribed crank angle at t - h to the last digit), so the state sampled at t is the
    # one of step round(t / h) - 1.

    def record(mbs, t):
        """Samples the state of step round(t / h) - 1 (called before each step)."""
        k = int(round(t / h)) - 1 - ramp_steps
        if k < 0:
            return True
        i = k % n
        for p, probe in enumerate(probes):
            state["stress"][p, i] = probe_stress(mbs, probe)
        # Lagrange multiplier of the drive constraint, negated: the torque applied by the driver
        # to the crank, counter-clockwise positive (sign checked against ked).
        state["torque"][i] = -float(np.asarray(
            mbs.GetObjectOutput(model["drive"], exu.OutputVariableType.Force)).ravel()[0])
        if i == n - 1:
            rev = len(state["rev_stress"]) + 1
            cur = state["stress"].copy()
            state["rev_stress"].append(cur)
            state["rev_torque"].append(state["torque"].copy())
            peaks = np.max(np.abs(cur), axis=1)
            if rev > 1:
                prev = state["rev_stress"][-2]
                change = max(np.max(np.abs(cur[p] - prev[p])) / peaks[p]
                             for p in range(len(probes)))
            else:
                change = float("nan")
            print(f"revolution {rev:3d}: peak |sigma| = {peaks[0] / 1e6:9.4f} MPa "
                  f"({probes[0]['name']}), change = {change:.3e}, "
                  f"wall {time.perf_counter() - state['t0']:.3f} s", flush=True)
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
    if absolute_tolerance is None:
        absolute_tolerance = max(1e-5, 2e-13 * max_axial_stiffness(desc))
    ti.newton.absoluteTolerance = absolute_tolerance
    ti.automaticStepSize = False  # constant step h, as in ked
    ti.adaptiveStep = False  # fail rather than silently reduce the step
    settings.solution.file.write = False
    settings.solution.sensors.active = False
    settings.show.statistics = False
    settings.show.computationTime = False
    settings.linearSolver.solverType = (exu.LinearSolverType.EigenSparse if args.linear_solver == "sparse"
                                        else exu.LinearSolverType.EXUdense)

    per_beam = ", ".join(f"{b['name']} {elements_of(b)}" for b in desc.beams)
    print(f"Exudyn {exu.__version__}: {sum(elements_of(b) for b in desc.beams)} beam elements "
          f"({per_beam}), {n_ode2} ODE2 "
          f"coordinates, {n_ae} constraints; {rpm:g} rpm, h = {h:.4e} s, ramp {t_ramp:.4f} s "
          f"({ramp_steps} steps, {ramp_revs} revolution(s)); Newton absolute tolerance "
          f"{absolute_tolerance:.1e} N", flush=True)
    state["t0"] = time.perf_counter()
    mbs.SolveDynamic(settings, solverType=exu.DynamicSolverType.GeneralizedAlpha)
    wall = time.perf_counter() - state["t0"]

    revs = len(state["rev_stress"])
    if revs == 0:
        sys.exit("no complete revolution was marched")
    return {"stress": state["rev_stress"][-1][:, ::steps_per_degree],
            "torque": state["rev_torque"][-1][::steps_per_degree],
            "probes": [p["name"] for p in probes], "columns": [p["column"] for p in probes],
            "converged": state["converged"], "revs": revs, "steps": ramp_steps + revs * n,
            "wall": wall, "newton_abs_tolerance": absolute_tolerance}


def run_ked(ked_bin, mechanism, elements, rpm, beta, level, columns, steps_per_rev,
            integrator=None, rho_inf=None):
    """Runs `ked steady --level LEVEL --steps-per-rev STEPS_PER_REV` (with `--integrator
    INTEGRATOR` and, for generalized-alpha, `--rho-inf RHO_INF` where given); returns (crank_angle_deg, stresses [probe, angle], torque, wall_time_s,
    stderr line)."""
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "ked.csv")
        cmd = [ked_bin, "steady", "--speed-rpm", repr(rpm), "-o", out]
        if mechanism is not None:
            cmd += ["--mechanism", mechanism]
        if elements is not None:
            cmd += ["--elements-per-link", str(elements)]
        else:
            # Each link's own count, as the Exudyn model is built (ked's default is its rule).
            cmd += ["--described-mesh"]
        if beta is not None:
            cmd += ["--beta", repr(beta)]
        cmd += ["--level", level, "--steps-per-rev", str(steps_per_rev)]
        if integrator is not None:
            cmd += ["--integrator", integrator]
            if integrator == "generalized-alpha" and rho_inf is not None:
                cmd += ["--rho-inf", repr(rho_inf)]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            sys.exit(f"{' '.join(cmd)} failed:\n{proc.stderr}")
        data = np.genfromtxt(out, delimiter=",", names=True)
    # The summary line (the progress lines of a long solve are indented).
    line = next((l for l in proc.stderr.splitlines() if l.startswith("periodic steady state:")),
                "")
    match = re.search(r",\s*([0-9.eE+-]+)\s*s\s*$", line)
    wall = float(match.group(1)) if match else float("nan")
    stress = np.array([np.asarray(data[f"{c}_stress_Pa"]) for c in columns])
    return (np.asarray(data["crank_angle_deg"]), stress, np.asarray(data["crank_torque_Nm"]), wall,
            line.strip())


# --- Self-test of the builder (welded bodies, which ked does not read yet) --------------------
def march(desc, elements_of, rpm, steps, steps_per_rev=1080, ramp=0.2, start_angle=0.0,
          absolute_tolerance=1e-7):
    """Marches `steps` steps from rest at crank angle `start_angle` [rad] (Newton to the
    residual `absolute_tolerance` [N]); returns the probes' stresses at the end [Pa]."""
    omega = rpm * 2.0 * math.pi / 60.0
    h = 2.0 * math.pi / omega / steps_per_rev
    crank = CrankRamp(omega, ramp)
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    model = build_model(mbs, desc, elements_of, crank, start_angle)
    mbs.Assemble()
    settings = exu.SimulationSettings()
    ti = settings.timeIntegration
    ti.endTime = steps * h
    ti.numberOfSteps = steps
    ti.verboseMode = 0
    ti.generalizedAlpha.spectralRadius = 0.9
    ti.newton.relativeTolerance = 1e-10
    ti.newton.absoluteTolerance = absolute_tolerance
    ti.automaticStepSize = False
    ti.adaptiveStep = False
    settings.solution.file.write = False
    settings.solution.sensors.active = False
    settings.show.statistics = False
    settings.show.computationTime = False
    mbs.SolveDynamic(settings, solverType=exu.DynamicSolverType.GeneralizedAlpha)
    return np.array([probe_stress(mbs, p) for p in model["probes"]])


def self_test():
    """Checks of the builder's welded bodies without ked; returns the number of failures.
    1. The welded L-frame of docs/compare_exudyn_welded_frame.json (driver = the arm, held at
       angle 0: a cantilever clamped at A) under its tip force, solved statically, against
       beam theory: tip displacement P b^3/(3 EI) + P a b^2/EI + P a/EA + P b/(k G A), the arm's
       stress -P b c/I (moment P b, clockwise), the upright's at a quarter from K
       -P (3 b / 4) c/I.
    2. The benchmark four-bar with its coupler given as a one-beam welded body: the stresses
       after 300 steps of the start ramp equal the links-only model's to 1e-9 of their size.
    3. The four-bar with a welded triangular coupler plate B-C-G (three beams, corners shared):
       the rigid kinematics keeps B and C of the four-bar and G at its local position, and the
       model marches 300 steps with finite stresses (a smoke test only)."""
    failures = 0

    def report(ok, text):
        nonlocal failures
        failures += not ok
        print(f"  {'ok  ' if ok else 'FAIL'} {text}")

    print("self-test 1: welded L-frame cantilever, static, against beam theory")
    with open(os.path.join(REPOSITORY, "docs", "compare_exudyn_welded_frame.json"), encoding="utf-8") as f:
        frame = Description(json.load(f))
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    model = build_model(mbs, frame, lambda b: 2 * b["elements"], CrankRamp(0.0, 0.0))
    mbs.Assemble()
    settings = exu.SimulationSettings()
    # Residual [N]: its round-off floor is about 2e-6 N with this frame's axial stiffness.
    settings.staticSolver.newton.absoluteTolerance = 1e-5
    settings.solution.file.write = False
    settings.show.statistics = False
    settings.show.computationTime = False
    mbs.SolveStatic(settings)
    mat = frame.materials["steel"]
    a_len, b_len = 0.4, 0.3
    area, inertia, fibre, k_shear = section_properties(frame.sections["bar"], mat)
    ei, ea, kga = mat["youngs_modulus"] * inertia, mat["youngs_modulus"] * area, k_shear * mat["shear_modulus"] * area
    force = frame.data["loads"][0]["force"][0]
    expected = (force * b_len**3 / (3 * ei) + force * a_len * b_len**2 / ei + force * a_len / ea
                + force * b_len / kga)
    tip = model["member_node"][("frame", "T")]
    ux = float(np.asarray(mbs.GetNodeOutput(tip, exu.OutputVariableType.Displacement)).ravel()[0])
    report(abs(ux / expected - 1.0) < 1e-3,
           f"tip displacement {ux * 1e3:.5f} mm, beam theory {expected * 1e3:.5f} mm "
           f"({(ux / expected - 1.0) * 100:+.3f} %)")
    stresses = [probe_stress(mbs, p) for p in model["probes"]]
    for value, moment, name in ((stresses[0], force * b_len, "arm.midspan"),
                                (stresses[1], force * 0.75 * b_len, "upright.quarter")):
        theory = -moment * fibre / inertia
        report(abs(value / theory - 1.0) < 1e-3,
               f"{name} stress {value / 1e6:.4f} MPa, beam theory {theory / 1e6:.4f} MPa")

    print("self-test 2: four-bar with the coupler as a one-beam welded body = links only")
    with open(DEFAULT_MECHANISM, encoding="utf-8") as f:
        base = json.load(f)
    as_body = json.loads(json.dumps(base))
    coupler = next(l for l in as_body["links"] if l["name"] == "coupler")
    as_body["links"] = [l for l in as_body["links"] if l["name"] != "coupler"]
    as_body["bodies"] = [{"name": "coupler_body",
                          "points": [{"name": "B", "local": [0.0, 0.0]},
                                     {"name": "C", "local": [coupler["length"], 0.0]}],
                          "beams": [{"name": "coupler", "points": ["B", "C"], "section": coupler["section"],
                                     "material": coupler["material"], "elements": 1}]}]
    two = lambda b: 2  # noqa: E731
    # Same beam order in both (crank, rocker, coupler) so that the probes compare one to one.
    links_only = json.loads(json.dumps(base))
    links_only["links"] = [l for l in base["links"] if l["name"] != "coupler"] + [coupler]
    s_links = march(Description(links_only), two, 600.0, 300)
    s_body = march(Description(as_body), two, 600.0, 300)
    gap = np.max(np.abs(s_body - s_links)) / np.max(np.abs(s_links))
    report(gap < 1e-9, f"stresses after 300 steps: links {s_links / 1e6} MPa, body {s_body / 1e6} MPa, "
                       f"relative gap {gap:.1e}")

    print("self-test 3: four-bar with a welded triangular coupler plate B-C-G")
    plate = json.loads(json.dumps(as_body))
    g_local = np.array([0.45, 0.2])
    plate["bodies"][0]["points"].append({"name": "G", "local": list(g_local)})
    for name, pts in (("plate_cg", ["C", "G"]), ("plate_gb", ["G", "B"])):
        plate["bodies"][0]["beams"].append({"name": name, "points": pts, "section": coupler["section"],
                                            "material": coupler["material"], "elements": 1})
    plate["probes"].append({"name": "plate.cg", "link": "plate_cg", "position": 0.5})
    d_plate = Description(plate)
    pos_plate, frames = RigidKinematics(d_plate).solve(0.0)
    pos_links, _ = RigidKinematics(Description(base)).solve(0.0)
    origin, phi = frames["coupler_body"]
    g = origin + rotation(phi) @ g_local
    gap = max(np.max(np.abs(pos_plate[j] - pos_links[j])) for j in ("B", "C"))
    report(gap < 1e-10 and abs(np.linalg.norm(g - pos_plate["B"]) - np.linalg.norm(g_local)) < 1e-10,
           f"B, C as the four-bar's to {gap:.1e} m; G at {g.round(5)} m, |GB| kept")
    s_plate = march(d_plate, two, 600.0, 300)
    report(bool(np.all(np.isfinite(s_plate))),
           f"marched (a smoke test): rocker stress {s_plate[0] / 1e6:.3f} MPa (links-only four-bar "
           f"{s_links[0] / 1e6:.3f} MPa: the plate adds mass), plate beam {s_plate[2] / 1e6:.3f} MPa")

    print("self-test 4: slider-crank with its gas force on a guide turned by 30 deg and moved")
    with open(os.path.join(REPOSITORY, "examples", "slider_crank_gas.json"), encoding="utf-8") as f:
        original = json.load(f)
    turned = json.loads(json.dumps(original))
    turn = math.radians(30.0)
    shift = np.array([0.1, 0.2])

    def place(p):
        return list(shift + rotation(turn) @ np.array(p, dtype=float))

    for j in turned["joints"]:
        for key in ("ground", "guess"):
            if key in j:
                j[key] = place(j[key])
    for s in turned["sliders"]:
        s["point"] = place(s["point"])
        s["direction"] = list(rotation(turn) @ np.array(s["direction"], dtype=float))
    for load in turned["loads"]:  # the gas force turns with the guide, its table is by angle
        table = load["table"]
        fx = np.array(table.get("force_x") or [0.0] * len(table["crank_angle_deg"]))
        fy = np.array(table.get("force_y") or [0.0] * len(fx))
        table["force_x"], table["force_y"] = (list(math.cos(turn) * fx - math.sin(turn) * fy),
                                              list(math.sin(turn) * fx + math.cos(turn) * fy))
        table["crank_angle_deg"] = [a + 30.0 for a in table["crank_angle_deg"]]
    turned["driver"]["reference_angle"] = turn
    # The nearly rigid crank's EA = 5.7e9 N sets the residual's round-off floor near 1e-4 N.
    s_original = march(Description(original), two, 1432.394488, 300, absolute_tolerance=1e-3)
    s_turned = march(Description(turned), two, 1432.394488, 300, start_angle=turn,
                     absolute_tolerance=1e-3)
    gap = np.max(np.abs(s_turned - s_original)) / np.max(np.abs(s_original))
    report(gap < 1e-6, f"rod stress after 300 steps: original {s_original[0] / 1e6:.6f} MPa, turned "
                       f"{s_turned[0] / 1e6:.6f} MPa, relative gap {gap:.1e}")
    return failures


# --- README figures -------------------------------------------------------------------------
def readme_figures(readme, level, ked_elements, exudyn_elements):
    """The figures the README's cross-check states for one configuration, each as
    (what, value, half a unit of its last printed digit): the table row of the configuration
    (peak rocker stress of ked and Exudyn [MPa], their difference [%], the Exudyn step count
    where given) and, for the geometric-stiffening row, the figures of the text below the
    table (pointwise and RMS stress difference [% of the peak], largest torque difference and
    peak torque [N m]). Wall times are machine-dependent and not checked."""
    def half_unit(text):
        return 0.5 * 10.0 ** -(len(text.split(".")[1]) if "." in text else 0)

    label = f"{LEVEL_LABELS[level]}, {ked_elements} el./link"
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
    if level == "stiffened":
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


def significant(x, digits):
    """x printed to `digits` significant digits, fixed-point."""
    if x == 0.0 or not math.isfinite(x):
        return f"{x:.{max(digits - 1, 0)}f}"
    decimals = max(0, digits - 1 - int(math.floor(math.log10(abs(x)))))
    return f"{x:.{decimals}f}"


def example_rows(stem, rpm, label, n_exu, probes, metrics):
    """The rows of the README's examples table for one example and configuration."""
    rows = []
    for p, name in enumerate(probes):
        m = metrics["probes"][p]
        torque = ""
        if p == 0:
            t = metrics["torque"]
            torque = (f"{significant(t['rms'], 3)} / {significant(t['max'], 3)} "
                      f"(of {significant(t['peak'], 3)})")
        rows.append(f"| `{stem}`, {rpm:g} rpm | {label} | {n_exu} | {name} | "
                    f"{significant(m['peak_ked'], 4)} / {significant(m['peak_exudyn'], 4)} | "
                    f"{significant(m['rms'], 3)} ({significant(m['rms_pp'], 2)} %) | {torque} |")
    return rows


def example_figures(readme, stem, label, n_exu, probes):
    """The figures the README's examples table states for one example and configuration, as
    (what, value, half a unit of its last printed digit)."""
    def half_unit(text):
        return 0.5 * 10.0 ** -(len(text.split(".")[1]) if "." in text else 0)

    figures = []
    for p, name in enumerate(probes):
        rows = []
        for line in readme.splitlines():
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if (line.startswith(f"| `{stem}`,") and len(cells) == 7 and cells[1] == label
                    and cells[3] == name):
                rows.append(cells)
        if len(rows) != 1:
            raise SystemExit(f"README: {len(rows)} rows of the examples' cross-check table for "
                             f"`{stem}`, '{label}', probe {name}")
        cells = rows[0]
        if int(cells[2]) != n_exu:
            raise SystemExit(f"README row `{stem}` '{label}' {name}: {cells[2]} Exudyn elements per "
                             f"link, this run {n_exu}")
        peaks = re.fullmatch(r"([0-9.]+) / ([0-9.]+)", cells[4])
        gap = re.fullmatch(r"([0-9.]+) \(([0-9.]+) %\)", cells[5])
        if not peaks or not gap:
            raise SystemExit(f"README row `{stem}` '{label}' {name}: cannot read {cells[4]!r}, {cells[5]!r}")
        figures += [(f"{name} peak |stress| ked [MPa]", peaks[1]),
                    (f"{name} peak |stress| Exudyn [MPa]", peaks[2]),
                    (f"{name} RMS stress gap [MPa]", gap[1]),
                    (f"{name} RMS stress gap [% of ked's peak-to-peak]", gap[2])]
        if p == 0:
            torque = re.fullmatch(r"([0-9.]+) / ([0-9.]+) \(of ([0-9.]+)\)", cells[6])
            if not torque:
                raise SystemExit(f"README row `{stem}` '{label}' {name}: cannot read the torque "
                                 f"gaps {cells[6]!r}")
            figures += [("crank torque RMS gap [N m]", torque[1]),
                        ("crank torque max gap [N m]", torque[2]),
                        ("crank torque peak |ked| [N m]", torque[3])]
    return [(what, float(text), half_unit(text)) for what, text in figures]


def comparison_metrics(stress, torque, k_stress, k_torque):
    """Per probe: peaks [MPa], RMS gap [MPa] and in % of ked's peak-to-peak; torque gaps [N m]."""
    probes = []
    for p in range(len(stress)):
        e, k = stress[p], k_stress[p]
        rms = math.sqrt(float(np.mean((e - k) ** 2)))
        probes.append({"peak_ked": np.max(np.abs(k)) / 1e6, "peak_exudyn": np.max(np.abs(e)) / 1e6,
                       "rms": rms / 1e6, "rms_pp": rms / (np.max(k) - np.min(k)) * 100.0,
                       "max": np.max(np.abs(e - k)) / 1e6})
    dt = torque - k_torque
    return {"probes": probes,
            "torque": {"rms": math.sqrt(float(np.mean(dt**2))), "max": float(np.max(np.abs(dt))),
                       "peak": float(np.max(np.abs(k_torque)))}}


def gap_harmonics(exudyn, ked, count=4):
    """Where in the crank harmonics the gap between two periodic curves (360 samples) lies: the
    `count` harmonics with the largest share of its mean square, and the amplitude ratio
    ked / Exudyn of harmonics 1 to 3."""
    gap = np.fft.rfft(ked - exudyn)
    k, e = np.fft.rfft(ked), np.fft.rfft(exudyn)
    power = np.abs(gap[1:]) ** 2
    top = np.argsort(power)[::-1][:count]
    shares = ", ".join(f"{h + 1}: {power[h] / np.sum(power) * 100:.0f} %" for h in top)
    ratios = ", ".join(f"{abs(k[h]) / abs(e[h]):.3f}" if abs(e[h]) > 0 else "-" for h in (1, 2, 3))
    return (f"share of the gap's mean square by crank harmonic {shares}; amplitude ked / Exudyn "
            f"of harmonics 1 to 3: {ratios}")


def example_measured(probes, metrics):
    measured = {}
    for p, name in enumerate(probes):
        m = metrics["probes"][p]
        measured[f"{name} peak |stress| ked [MPa]"] = m["peak_ked"]
        measured[f"{name} peak |stress| Exudyn [MPa]"] = m["peak_exudyn"]
        measured[f"{name} RMS stress gap [MPa]"] = m["rms"]
        measured[f"{name} RMS stress gap [% of ked's peak-to-peak]"] = m["rms_pp"]
    measured["crank torque RMS gap [N m]"] = metrics["torque"]["rms"]
    measured["crank torque max gap [N m]"] = metrics["torque"]["max"]
    measured["crank torque peak |ked| [N m]"] = metrics["torque"]["peak"]
    return measured


# --- Where the torque gap lies -----------------------------------------------------------------
GAP_COLUMNS = ("rocker_midspan_stress_Pa", "coupler_midspan_stress_Pa", "crank_torque_Nm")


def read_curves(path, who):
    """The four-bar's curves of `who` ('ked' or 'exudyn') in a CSV of this script, or the plain
    `ked steady` columns when `who` is 'ked' and the CSV has no ked_ prefix."""
    data = np.genfromtxt(path, delimiter=",", names=True)
    names = data.dtype.names
    prefix = f"{who}_" if f"{who}_{GAP_COLUMNS[0]}" in names else ""
    if prefix == "" and who != "ked":
        raise SystemExit(f"{path} has no Exudyn columns")
    return {c: np.asarray(data[prefix + c]) for c in GAP_COLUMNS}


def print_gaps(label, a, b):
    rms = [math.sqrt(float(np.mean((a[c] - b[c]) ** 2))) for c in GAP_COLUMNS]
    worst = float(np.max(np.abs(a[GAP_COLUMNS[2]] - b[GAP_COLUMNS[2]])))
    print(f"{label}: RMS gap rocker {rms[0] / 1e6:.3f} MPa, coupler {rms[1] / 1e6:.3f} MPa, "
          f"torque {rms[2]:.3f} N m (max {worst:.2f} N m)")


def richardson(ked_csv, coarse_csv, fine_csv, ratio=2.0, order=2.0):
    """The benchmark's stress and torque curves of Exudyn at two meshes (the CSVs of two runs
    of this script, the fine mesh `ratio` times the coarse one) extrapolated to a converged mesh
    (error ~ h^order, Exudyn's 2-node elements: order 2) and compared with ked's curves."""
    ked = read_curves(ked_csv, "ked")
    coarse, fine = read_curves(coarse_csv, "exudyn"), read_curves(fine_csv, "exudyn")
    factor = 1.0 / (ratio**order - 1.0)
    limit = {c: fine[c] + (fine[c] - coarse[c]) * factor for c in GAP_COLUMNS}
    print_gaps("ked against Exudyn, coarse mesh", ked, coarse)
    print_gaps("ked against Exudyn, fine mesh", ked, fine)
    print_gaps("Exudyn, coarse against fine mesh", coarse, fine)
    print_gaps("ked against Exudyn extrapolated", ked, limit)
    gap = ked[GAP_COLUMNS[2]] - fine[GAP_COLUMNS[2]]
    change = (fine[GAP_COLUMNS[2]] - coarse[GAP_COLUMNS[2]]) * factor
    print(f"torque: correlation of ked - Exudyn (fine) with Exudyn's own remaining error "
          f"(its coarse-to-fine change / {1.0 / factor:g}): {np.corrcoef(gap, change)[0, 1]:.4f}; "
          f"mean torque ked {np.mean(ked[GAP_COLUMNS[2]]):.3f}, Exudyn coarse "
          f"{np.mean(coarse[GAP_COLUMNS[2]]):.3f}, fine {np.mean(fine[GAP_COLUMNS[2]]):.3f}, "
          f"extrapolated {np.mean(limit[GAP_COLUMNS[2]]):.3f} N m")


def energy_split(ked_bin, elements, beta, rpm, steps_per_rev):
    """Per model level: the crank torque of the benchmark's periodic steady state split by where
    the driver's power goes, tau omega = dT/dt + dU/dt + D (kinetic and strain energy, the
    dissipation rate; the angle-driven FMU's energy outputs through fmpy at every step of one
    revolution, central differences), the rest being what the level's torque leaves out of its
    own energy books; prints each part's RMS difference to the exact level [N m]."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    omega = rpm * 2.0 * math.pi / 60.0
    n = steps_per_rev
    h = 2.0 * math.pi / omega / n
    names = ["crank.torque", "energy.kinetic", "energy.strain", "energy.damping_work",
             "energy.driver_work"]
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "FourBarKED.fmu")
        subprocess.run([ked_bin, "export", "-o", path], check=True, capture_output=True)
        md = read_model_description(path)
        unzipped = extract(path, unzipdir=os.path.join(tmp, "fmu"))
        vr = {v.name: v.valueReference for v in md.modelVariables}
        parts = {}
        for level, number in (("exact", 2), ("stiffened", 1), ("linear", 0)):
            fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                            modelIdentifier=md.coSimulation.modelIdentifier, instanceName=level)
            fmu.instantiate()
            fmu.setupExperiment(startTime=0.0)
            fmu.setInteger([vr["mesh.elements_per_link"], vr["model.level"]], [elements, number])
            fmu.setReal([vr["solver.max_step"]], [h * (1.0 + 1e-9)])
            if beta is not None:
                fmu.setReal([vr["damping.beta"]], [beta])
            fmu.setBoolean([vr["init.steady_state"]], [True])
            fmu.enterInitializationMode()
            fmu.setReal([vr["crank.angle"], vr["crank.speed"], vr["crank.acceleration"]],
                        [0.0, omega, 0.0])
            fmu.exitInitializationMode()
            rows = []
            for k in range(n + 1):
                rows.append(fmu.getReal([vr[x] for x in names]))
                if k < n:  # the inputs carry the constant speed on from the start
                    fmu.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
            fmu.terminate()
            fmu.freeInstance()
            a = np.array(rows)
            torque, kinetic, strain, damping, driver = (a[:, j] for j in range(5))

            def rate(x):  # periodic central difference over the revolution, per crank speed
                return (np.roll(x[:n], -1) - np.roll(x[:n], 1)) / (2.0 * h * omega)

            # The damping work is cumulative: central differences of it, ends one-sided.
            dw = np.empty(n)
            dw[1:] = (damping[2:] - damping[:-2]) / (2.0 * h * omega)
            dw[0] = (damping[1] - damping[0]) / (h * omega)
            split = {"torque": torque[:n], "kinetic": rate(kinetic), "strain": rate(strain),
                     "dissipation": dw}
            split["left out"] = split["torque"] - split["kinetic"] - split["strain"] - dw
            parts[level] = split
            print(f"{level}: mean torque {np.mean(torque[:n]):.3f} N m; per revolution driver work "
                  f"{driver[n] - driver[0]:.2f} J, dissipated {damping[n] - damping[0]:.2f} J; "
                  f"left out of the books RMS "
                  f"{math.sqrt(float(np.mean(split['left out'] ** 2))):.3f} N m", flush=True)
    print("| level - exact | torque | kinetic dT/dt / omega | strain dU/dt / omega | "
          "dissipation D / omega (mean) | left out of the books (mean) |")
    print("|---|---|---|---|---|---|")
    for level in ("linear", "stiffened"):
        cells = []
        for part in ("torque", "kinetic", "strain", "dissipation", "left out"):
            d = parts[level][part] - parts["exact"][part]
            cell = f"{math.sqrt(float(np.mean(d**2))):.1f}"
            if part in ("dissipation", "left out"):
                cell += f" ({np.mean(d):+.2f})"
            cells.append(cell)
        print(f"| {level} | " + " | ".join(cells) + " |")


def main():
    parser = argparse.ArgumentParser(
        description="Cross-check of a ked mechanism description with Exudyn: march to the "
                    "periodic steady state and compare the probes' stresses and the crank torque "
                    "with `ked steady`.")
    parser.add_argument("--mechanism", metavar="FILE.json",
                        help="ked mechanism description (default: resources/fourbar.json, the "
                             "benchmark four-bar)")
    parser.add_argument("--elements-per-link", type=int, default=None,
                        help="ked elements per link and body beam N (3-node; passed to ked); "
                             "Exudyn uses N*factor 2-node elements per beam (default: each link's "
                             "own `elements`)")
    parser.add_argument("--exudyn-factor", type=int, default=2,
                        help="Exudyn 2-node elements per ked 3-node element (default: 2, same nodes)")
    parser.add_argument("--speed-rpm", "--rpm", dest="speed_rpm", type=float, default=None,
                        help="crank speed [rpm] (default: the --speed-rpm of the run command in "
                             "the description's text, else 600)")
    parser.add_argument("--beta", type=float, default=None,
                        help="stiffness-proportional damping beta [s] (default: the description's)")
    parser.add_argument("--steps-per-rev", type=int, default=1080,
                        help="time steps per revolution of both codes, a multiple of 360 "
                             "(default: 1080)")
    parser.add_argument("--ramp", type=float, default=0.2,
                        help="duration of the smooth speed ramp from rest [s], rounded to the "
                             "nearest whole number (at least 1) of revolutions of the ramp's crank "
                             "angle (default: 0.2)")
    parser.add_argument("--tolerance", type=float, default=1e-3,
                        help="steady state when every probe's per-revolution stress curve changes by "
                             "less than this fraction of its peak (default: 1e-3)")
    parser.add_argument("--max-revs", type=int, default=60,
                        help="maximum revolutions after the ramp (default: 60)")
    parser.add_argument("--spectral-radius", type=float, default=0.9,
                        help="generalized-alpha spectral radius at infinity (default: 0.9)")
    parser.add_argument("--newton-tolerance", type=float, default=1e-8,
                        help="relative Newton tolerance of Exudyn (default: 1e-8)")
    parser.add_argument("--verbose", type=int, default=0, help="Exudyn solver verbose mode (default: 0)")
    parser.add_argument("--linear-solver", choices=["dense", "sparse"], default="sparse",
                        help="Exudyn linear solver (default: sparse)")
    parser.add_argument("--newton-abs-tolerance", type=float, default=None,
                        help="absolute Newton tolerance of Exudyn [N] (default: 2e-13 times the largest "
                             "axial stiffness EA, at least 1e-5: the round-off floor of the residual "
                             "grows with the stiff axial terms, about 1e-6 for the four-bar's EA)")
    parser.add_argument("--ked-level", choices=LEVELS, default=None,
                        help="ked's model level, passed as `ked steady --level` (default: linear)")
    parser.add_argument("--ked-geometric-stiffening", action="store_true",
                        help="same as --ked-level stiffened")
    parser.add_argument("--ked-integrator", choices=["newmark", "generalized-alpha"], default=None,
                        help="ked's time integrator (default: ked's, Newmark's average acceleration); "
                             "generalized-alpha runs with --spectral-radius as ked's --rho-inf, "
                             "Exudyn's integrator")
    parser.add_argument("--no-ked", action="store_true", help="do not run ked")
    parser.add_argument("--check-readme", metavar="README",
                        help="fail (exit code 1) when the figures of this configuration differ "
                             "from those the README's cross-check states by more than half a "
                             "unit of their last printed digit (the four-bar's table for the "
                             "default mechanism, the examples' table otherwise)")
    parser.add_argument("--readme-rows", action="store_true",
                        help="print this configuration's rows of the README's examples table")
    parser.add_argument("--self-test", action="store_true",
                        help="run the builder's self-test (welded bodies against beam theory and "
                             "against the links-only model) and exit")
    parser.add_argument("--energy-split", action="store_true",
                        help="no Exudyn run: split the benchmark's crank torque of each ked level "
                             "by energy flow (kinetic, strain, dissipation, left out of the books) "
                             "through the FMU and fmpy, at --elements-per-link (default 16), "
                             "--beta, --speed-rpm and --steps-per-rev, and exit")
    parser.add_argument("--richardson", nargs=3, metavar=("KED.csv", "COARSE.csv", "FINE.csv"),
                        help="no run: ked's benchmark curves (a CSV of this script or of `ked "
                             "steady`) against Exudyn's of two runs of this script (FINE with "
                             "twice COARSE's elements) extrapolated to a converged mesh (error "
                             "~ h^2), and exit")
    parser.add_argument("-o", "--output", default="out/compare_exudyn.csv",
                        help="CSV output (default: out/compare_exudyn.csv)")
    args = parser.parse_args()
    if args.richardson:
        richardson(*args.richardson)
        return
    if args.energy_split:
        ked_bin = os.environ.get("KED_BIN", os.path.join(REPOSITORY, "target", "release", "ked"))
        energy_split(ked_bin, args.elements_per_link or 16, args.beta, args.speed_rpm or 600.0,
                     args.steps_per_rev)
        return
    if args.self_test:
        failures = self_test()
        sys.exit(f"self-test: {failures} failure(s)" if failures else 0)
    if (args.check_readme or args.readme_rows) and args.no_ked:
        parser.error("--check-readme and --readme-rows need the ked run (drop --no-ked)")
    if args.steps_per_rev % 360 != 0:
        parser.error("--steps-per-rev must be a multiple of 360")
    if args.ked_geometric_stiffening and args.ked_level not in (None, "stiffened"):
        parser.error(f"--ked-geometric-stiffening is --ked-level stiffened, not {args.ked_level}")
    level = args.ked_level or ("stiffened" if args.ked_geometric_stiffening else "linear")

    mechanism = args.mechanism or DEFAULT_MECHANISM
    with open(mechanism, encoding="utf-8") as f:
        desc = Description(json.load(f))
    if args.beta is not None:
        desc.beta = args.beta
    rpm = args.speed_rpm or desc.design_speed_rpm() or 600.0
    n_ked = args.elements_per_link
    if n_ked is not None:
        def elements_of(beam):
            return n_ked * args.exudyn_factor
    else:
        def elements_of(beam):
            return beam["elements"] * args.exudyn_factor
    n_exu = n_ked * args.exudyn_factor if n_ked is not None else None

    result = simulate(desc, elements_of, rpm, args)
    stress, torque, probes = result["stress"], result["torque"], result["probes"]
    wall, steps = result["wall"], result["steps"]
    angle = np.arange(360, dtype=float)
    print()
    print(f"Exudyn: {'converged' if result['converged'] else 'NOT converged'} after "
          f"{result['revs']} revolutions after the ramp ({steps} steps), wall time {wall:.3f} s, "
          f"{wall / steps * 1e6:.1f} us/step")
    for p, name in enumerate(probes):
        i_peak = int(np.argmax(np.abs(stress[p])))
        print(f"Exudyn: {name}: peak |sigma| over the last revolution {abs(stress[p][i_peak]) / 1e6:.3f} "
              f"MPa (sigma = {stress[p][i_peak] / 1e6:+.3f} MPa at {angle[i_peak]:.0f} deg)")
    print(f"Exudyn: peak |torque| {np.max(np.abs(torque)):.3f} N m")

    columns = [angle] + list(stress) + [torque]
    header = ",".join(["crank_angle_deg"] + [f"exudyn_{c}_stress_Pa" for c in result["columns"]]
                      + ["exudyn_crank_torque_Nm"])
    if not args.no_ked:
        ked_bin = os.environ.get("KED_BIN", os.path.join(REPOSITORY, "target", "release", "ked"))
        k_angle, k_stress, k_torque, k_wall, k_line = run_ked(
            ked_bin, args.mechanism, n_ked, rpm, args.beta, level, result["columns"],
            args.steps_per_rev, args.ked_integrator, args.spectral_radius)
        if len(k_angle) != 360 or np.any(np.abs(k_angle - angle) > 1e-9):
            sys.exit("unexpected crank angles in the ked output")
        metrics = comparison_metrics(stress, torque, k_stress, k_torque)
        print(f"ked, level {level}, {args.ked_integrator or 'default'} integrator "
              f"({n_ked or 'own'} elements/link): {k_line}")
        for p, name in enumerate(probes):
            m = metrics["probes"][p]
            print(f"{name}: peak |sigma| ked {m['peak_ked']:.3f} MPa, Exudyn {m['peak_exudyn']:.3f} MPa "
                  f"({(m['peak_ked'] - m['peak_exudyn']) / m['peak_exudyn'] * 100:+.2f} %); RMS gap "
                  f"{m['rms']:.4f} MPa ({m['rms_pp']:.2f} % of ked's peak-to-peak), max gap "
                  f"{m['max']:.4f} MPa")
        for p, name in enumerate(probes):
            print(f"{name}: {gap_harmonics(stress[p], k_stress[p])}")
        t = metrics["torque"]
        print(f"crank torque: peak |ked| {t['peak']:.3f} N m, RMS gap {t['rms']:.4f} N m, max gap "
              f"{t['max']:.4f} N m")
        print(f"wall time to the periodic steady state: Exudyn {wall:.3f} s, ked (level {level}) "
              f"{k_wall:.3f} s (ratio {wall / k_wall:.1f})")
        columns += list(k_stress) + [k_torque]
        header += "," + ",".join([f"ked_{c}_stress_Pa" for c in result["columns"]]
                                 + ["ked_crank_torque_Nm"])
        stem = os.path.splitext(os.path.basename(mechanism))[0]
        label = (f"{LEVEL_LABELS[level]}, {n_ked} el./link" if n_ked is not None else
                 f"{LEVEL_LABELS[level]}, as described")
        exu_cell = n_exu if n_exu is not None else "x" + str(args.exudyn_factor)
        if args.readme_rows:
            print("\n".join(example_rows(stem, rpm, label, exu_cell, probes, metrics)))

    out_dir = os.path.dirname(args.output)
    if out_dir:
        os.makedirs(out_dir, exist_ok=True)
    # The ked level as a text column (numeric readers such as np.genfromtxt read it as NaN).
    with open(args.output, "w", encoding="utf-8") as f:
        f.write(header + ("" if args.no_ked else ",ked_level") + "\n")
        for row in np.column_stack(columns):
            cells = [f"{row[0]:.0f}"] + [f"{v:.9e}" for v in row[1:]]
            f.write(",".join(cells + ([] if args.no_ked else [level])) + "\n")
    print(f"wrote {args.output}")
    if args.check_readme:
        with open(args.check_readme, encoding="utf-8") as f:
            readme = f.read()
        if not result["converged"]:
            sys.exit("Exudyn did not reach the steady state: nothing to check")
        if n_ked is None:
            sys.exit("--check-readme needs --elements-per-link")
        if args.mechanism is None:
            if "rocker.midspan" not in probes:
                sys.exit("the benchmark's probe rocker.midspan is missing")
            p = probes.index("rocker.midspan")
            k_peak = metrics["probes"][p]["peak_ked"] * 1e6
            e_peak = metrics["probes"][p]["peak_exudyn"] * 1e6
            measured = {
                "peak rocker stress ked [MPa]": k_peak / 1e6,
                "peak rocker stress Exudyn [MPa]": e_peak / 1e6,
                "peak stress ked vs Exudyn [%]": (k_peak - e_peak) / e_peak * 100,
                "Exudyn steps to the steady state": steps,
                "max |stress difference| [% of ked's peak]":
                    np.max(np.abs(stress[p] - k_stress[p])) / k_peak * 100,
                "RMS stress difference [% of ked's peak]":
                    np.sqrt(np.mean((stress[p] - k_stress[p]) ** 2)) / k_peak * 100,
                "max |torque difference| [N m]": np.max(np.abs(torque - k_torque)),
                "peak |torque| Exudyn [N m]": np.max(np.abs(torque)),
            }
            label, figures = readme_figures(readme, level, n_ked, n_exu)
        else:
            measured = example_measured(probes, metrics)
            figures = example_figures(readme, stem, label, n_exu, probes)
            label = f"`{stem}`, {label}"
        drifts = check_readme(args.check_readme, label, figures, measured)
        if drifts:
            sys.exit(f"{drifts} figure(s) of the README's cross-check drifted")


if __name__ == "__main__":
    main()
