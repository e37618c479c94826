"""Initialization: the state the FMU starts in, and the values it reports before the
first step (in initialization mode and right after it)."""
import math

import numpy as np
import pytest

from conftest import BETA0, E0, G0, OMEGA, Slave, scaled_material
from rigid import kinetic_energy

JOINTS = ["joint.A.x", "joint.A.y", "joint.B.x", "joint.B.y", "joint.C.x", "joint.C.y",
          "joint.D.x", "joint.D.y"]
# The assembled linkage at crank angle 0 (C on the open branch, above AD).
ASSEMBLED = [0.0, 0.0, 0.3048, 0.0, 0.81915, 0.7560234371367068, 0.9144, 0.0]
OUTPUT_REALS = [
    "crank.torque", "rocker.midspan.deflection", "rocker.midspan.stress",
    "rocker.midspan.bending_moment", "rocker.midspan.axial_force",
    "coupler.midspan.deflection", "coupler.midspan.stress", "coupler.midspan.bending_moment",
    "coupler.midspan.axial_force", *JOINTS, "energy.kinetic", "energy.strain",
    "energy.driver_work", "energy.damping_work",
]


def test_at_rest_after_initialization(unzipdir, md):
    """Inputs at their start values: the linkage rests, assembled, unloaded."""
    with Slave(unzipdir, md) as s:
        s.initialize()
        values = dict(zip(OUTPUT_REALS, s.get(OUTPUT_REALS)))
        assert s.get(["mesh.dofs"]) == [18]
    assert np.allclose([values[j] for j in JOINTS], ASSEMBLED, rtol=0, atol=1e-12)
    for name in OUTPUT_REALS:
        if name not in JOINTS:
            assert values[name] == 0.0, name


@pytest.mark.parametrize("elements, dofs", [(1, 18), (2, 36)])
def test_initial_unknowns_in_initialization_mode(unzipdir, md, elements, dofs):
    """FMI 2.0: in initialization mode fmi2Get* of the InitialUnknowns (every output here)
    returns their values for the parameters and inputs set so far; they must be the
    values reported right after fmi2ExitInitializationMode (the start is at rest and
    deterministic)."""
    with Slave(unzipdir, md) as s:
        s.fmu.setupExperiment(startTime=0.0)
        s.fmu.enterInitializationMode()
        s.set({"mesh.elements_per_link": elements})
        in_init = s.get(OUTPUT_REALS + ["mesh.dofs"])
        s.fmu.exitInitializationMode()
        after = s.get(OUTPUT_REALS + ["mesh.dofs"])
    assert after[-1] == dofs
    assert dict(zip(OUTPUT_REALS + ["mesh.dofs"], in_init)) == dict(
        zip(OUTPUT_REALS + ["mesh.dofs"], after))


def test_quasi_static_start(unzipdir, md, engine):
    """init.steady_state = false with crank.speed = 600 rpm: the kineto-static deflection
    at crank angle 0, with the elastic velocity with which it moves along with the crank
    (omega d(delta_ks)/d(theta)). Its stress does not depend on E (E c psi' with
    psi' ~ 1/E): 54.27 MPa for E x1, x10, x1e3 and x1e5, the undamped rigid-limit steady
    state's 54.32 MPa at 0 degrees. The kinetic energy includes the elastic velocity: 507.59 J
    at E x1, 481.67 J at E x10, going to the rigid linkage's (478.82 J from its kinematics;
    the FMU: 478.96 J at E x1e5) like 1/E (the excess times E / E0: 28.63 J at E x1,
    27.13 J at x10, 26.7 J at x1e3; the rest is the 1/E^2 of the elastic velocity's own
    kinetic energy). The strain energy (21.97 J at E x1) and the strain energy's pull on the
    crank, dU/dtheta (+52.04 N m at E x1; undamped torque -822.40 N m, rigid limit
    -874.44 N m, within 0.07 % of the undamped rigid-limit steady state's -875.05 N m at
    0 degrees), go like 1/E. The objective damping, which sees no spurious rate of
    deformation any more, pulls on the crank with only -6.97 N m at E x1 (a start without
    elastic velocity: +275.9 N m), in proportion to beta (x5: -34.82 N m): -8.13 N m that
    stays in the rigid limit plus +1.16 N m x E0 / E. The driving torque is -829.36 N m at
    E x1, -877.24 N m at E x10, -882.56 N m at E x1e5."""
    names = ["rocker.midspan.stress", "coupler.midspan.stress", "energy.damping_work",
             "energy.driver_work", "energy.kinetic", "crank.torque", "energy.strain"]
    factors = (1.0, 10.0, 1e3, 1e5)

    def starts_at(beta):
        starts = []
        for factor in factors:
            with Slave(unzipdir, md) as s:
                s.initialize({"material.E": factor * E0, "material.G": factor * G0,
                              "damping.beta": beta}, speed=OMEGA)
                starts.append(s.get(names))
        return starts

    starts = starts_at(BETA0)
    for other in starts[1:]:
        assert other[:4] == pytest.approx(starts[0][:4], rel=1e-9)
    stress, coupler, damping, driver, kinetic, torque, strain = starts[0]
    assert stress == pytest.approx(54.27e6, rel=1e-3)
    rigid = engine.steady(engine.mechanism(scaled_material(1000)), beta=0.0)
    assert stress == pytest.approx(rigid["rocker.midspan.stress"][0], rel=5e-3)
    assert coupler == pytest.approx(rigid["coupler.midspan.stress"][0], rel=5e-3)
    assert damping == 0.0 and driver == 0.0
    # kinetic energy: the rigid linkage's plus the elastic velocity's share, ~ 1/E
    kinetics = np.array([start[4] for start in starts])
    rigid_kinetic = kinetic_energy(0.0)  # slender bars and the flywheel at 600 rpm, angle 0
    assert rigid_kinetic == pytest.approx(478.82, abs=0.005)
    assert kinetics[-1] == pytest.approx(rigid_kinetic, abs=0.5)
    assert kinetics[-1] == pytest.approx(478.96, abs=0.01)
    assert kinetic == pytest.approx(507.59, abs=0.02)
    assert kinetics[1] == pytest.approx(481.67, abs=0.02)
    excess = (kinetics[:-1] - kinetics[-1]) * np.array(factors[:-1])
    assert excess == pytest.approx([28.63, 27.13, 26.70], rel=2e-3)
    # 1/E with a small 1/E^2 remainder: the excess times E settles to its limit
    assert excess[0] > excess[1] > excess[2]
    assert excess[0] - excess[1] < 0.06 * excess[0]
    # strain energy and the pulls on the crank: ~ 1/E
    torques = np.array([start[5] for start in starts])
    strains = np.array([start[6] for start in starts])
    assert strain == pytest.approx(21.97, rel=1e-3)
    assert strains == pytest.approx(strain / np.array(factors), rel=1e-9)
    assert torque == pytest.approx(-829.36, abs=0.05)
    assert torques[1] == pytest.approx(-877.24, abs=0.05)
    assert torques[-1] == pytest.approx(-882.56, abs=0.05)
    pull = torque - torques[-1]
    assert pull == pytest.approx(53.20, rel=1e-3)
    assert torques[1] - torques[-1] == pytest.approx(pull / 10, rel=1e-3)

    # undamped: the strain energy's pull alone, and the torque's rigid limit
    undamped = np.array([start[5] for start in starts_at(0.0)])
    assert undamped[0] == pytest.approx(-822.40, abs=0.05)
    assert undamped[-1] == pytest.approx(rigid["crank.torque"][0], rel=1e-3)
    strain_pull = undamped[0] - undamped[-1]
    assert strain_pull == pytest.approx(52.04, rel=1e-3)
    assert undamped[1] - undamped[-1] == pytest.approx(strain_pull / 10, rel=1e-3)
    # the damping's pull: small (no spurious rate of deformation), proportional to beta
    damping_pull = torques - undamped
    assert damping_pull[0] == pytest.approx(-6.97, abs=0.02)
    assert abs(damping_pull[0]) < 0.2 * strain_pull
    assert damping_pull[-1] == pytest.approx(-8.13, abs=0.02)
    assert damping_pull[0] - damping_pull[-1] == pytest.approx(1.16, abs=0.02)
    strongly = np.array([start[5] for start in starts_at(5 * BETA0)])
    assert strongly - undamped == pytest.approx(5 * damping_pull, rel=1e-6)


def test_start_angle(unzipdir, md):
    """crank.angle's start value places the crank: rigid limit, crank angle 1 rad at rest,
    B = crank.length (cos 1, sin 1)."""
    with Slave(unzipdir, md) as s:
        s.fmu.setupExperiment(startTime=0.0)
        s.fmu.enterInitializationMode()
        s.set({"material.E": 1e3 * E0, "material.G": 1e3 * G0, "crank.angle": 1.0})
        s.fmu.exitInitializationMode()
        bx, by = s.get(["joint.B.x", "joint.B.y"])
    assert bx == pytest.approx(0.3048 * math.cos(1.0), abs=1e-9)
    assert by == pytest.approx(0.3048 * math.sin(1.0), abs=1e-9)


def test_steady_state_start_values(unzipdir, md, steady):
    """init.steady_state = true: right after initialization the outputs are the periodic
    steady state at crank angle 0 (ked steady: torque -725.25 N m, stress 49.60 MPa; the
    FMU: -725.33 N m and 49.60 MPa)."""
    with Slave(unzipdir, md) as s:
        s.initialize({"init.steady_state": True}, speed=OMEGA)
        torque, stress = s.get(["crank.torque", "rocker.midspan.stress"])
    assert torque == pytest.approx(steady["crank.torque"][0], abs=0.005 * steady.amplitude())
    assert stress == pytest.approx(steady["rocker.midspan.stress"][0], abs=0.005 * steady.peak())
    assert steady["crank.torque"][0] == pytest.approx(-725.25, abs=0.05)
    assert steady["rocker.midspan.stress"][0] == pytest.approx(49.60e6, rel=1e-3)


def test_start_time_does_not_matter(unzipdir, md):
    """The same crank motion started at t = 0, 1 s or 123.456 s gives identical outputs."""
    runs = []
    for start in (0.0, 1.0, 123.456):
        with Slave(unzipdir, md) as s:
            s.initialize(speed=OMEGA, start_time=start)
            rows = []
            for i in range(300):
                s.step(2.5e-4, OMEGA * 2.5e-4 * i, OMEGA)
                rows.append(s.fmu.getReal(list(range(24))))
            runs.append(np.array(rows))
    assert np.array_equal(runs[0], runs[1])
    assert np.array_equal(runs[0], runs[2])


def test_reset_returns_to_the_start_values(unzipdir, md):
    """fmi2Reset after a run with other parameters: reinitialized with the defaults it
    behaves exactly like a new instance."""
    def run(s):
        rows = []
        for _ in range(200):
            s.step(2.5e-4, OMEGA * s.t, OMEGA)
            rows.append(s.fmu.getReal(list(range(24))))
        return np.array(rows)

    with Slave(unzipdir, md) as used, Slave(unzipdir, md) as new:
        used.initialize({"material.E": 3 * E0, "mesh.elements_per_link": 2,
                         "damping.beta": 1e-3}, speed=OMEGA)
        run(used)
        used.fmu.reset()
        used.initialize(speed=OMEGA)
        new.initialize(speed=OMEGA)
        assert used.get(["material.E", "damping.beta", "mesh.dofs"]) == [E0, 1.4e-4, 18]
        assert np.array_equal(run(used), run(new))
