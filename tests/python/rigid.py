"""Rigid-body dynamics of the benchmark four-bar, independent of the engine and the FMU:
the closed-form position of the open assembly (circle intersection), velocity coefficients by
central differences, and the generalized inertia of slender uniform bars plus the flywheel.
The data are the Nath & Ghosh benchmark's (METHOD.md), typed in here. The same formulas in
Rust are in tests/rigid/mod.rs."""
import math

import numpy as np

from conftest import OMEGA

FLYWHEEL = 0.08065  # kg m2, on the rocker at D
CRANK, COUPLER, ROCKER, GROUND = 0.3048, 0.9144, 0.762, 0.9144
MASS_PER_LENGTH = 2796.0 * 0.0254 ** 2  # kg/m


def rigid_positions(theta):
    """Joints B and C of the rigid linkage (C on the open branch, above AD)."""
    b = np.array([CRANK * math.cos(theta), CRANK * math.sin(theta)])
    d = np.array([GROUND, 0.0])
    v = d - b
    dist = np.linalg.norm(v)
    along = (dist ** 2 + COUPLER ** 2 - ROCKER ** 2) / (2 * dist)
    e = v / dist
    c = b + along * e + math.sqrt(COUPLER ** 2 - along ** 2) * np.array([-e[1], e[0]])
    return b, c


def generalized_inertia(theta, flywheel):
    """J(theta): kinetic energy = J omega^2 / 2 (slender uniform bars, flywheel on D)."""
    eps = 1e-6
    (b0, c0), (b1, c1) = rigid_positions(theta - eps), rigid_positions(theta + eps)
    vb, vc = (b1 - b0) / (2 * eps), (c1 - c0) / (2 * eps)

    def angle(p, q):
        return math.atan2(q[1] - p[1], q[0] - p[0])

    d = np.array([GROUND, 0.0])
    w_coupler = (angle(b1, c1) - angle(b0, c0)) / (2 * eps)
    w_rocker = (angle(d, c1) - angle(d, c0)) / (2 * eps)
    m1, m2, m3 = (MASS_PER_LENGTH * L for L in (CRANK, COUPLER, ROCKER))
    vg = (vb + vc) / 2
    return (m1 * CRANK ** 2 / 3
            + m2 * vg @ vg + m2 * COUPLER ** 2 / 12 * w_coupler ** 2
            + (m3 * ROCKER ** 2 / 3 + flywheel) * w_rocker ** 2)


def rigid_torque_and_energy(flywheel, omega=OMEGA):
    """At constant crank speed: T = omega^2 J'(theta) / 2, E = omega^2 J / 2."""
    theta = np.radians(np.arange(360.0))
    j = np.array([generalized_inertia(t, flywheel) for t in theta])
    dj = (np.roll(j, -1) - np.roll(j, 1)) / (2 * math.radians(1.0))
    return 0.5 * omega ** 2 * dj, 0.5 * omega ** 2 * j


def kinetic_energy(theta, omega=OMEGA, flywheel=FLYWHEEL):
    """Kinetic energy of the rigid linkage [J] at crank angle theta [rad], speed omega."""
    return 0.5 * generalized_inertia(theta, flywheel) * omega ** 2
