"""The energy outputs and the driving torque obey the power balance of the model.

With the crank angle prescribed, the driver is the only source and structural damping the
only sink (gravity is off):

    crank.torque * omega = d/dt (energy.kinetic + energy.strain) + d/dt energy.damping_work

so over a revolution of the periodic steady state (kinetic and strain energy periodic) the
driver's work equals the damping work, and is zero without damping. For the KED equations
M q'' + C q' + K(theta) q = P - M R0''(theta) this holds exactly for the torque conjugate to
the crank angle, R0'^T M (R0'' + q'') + q^T K'(theta) q / 2, with E_kin = (R0' + q')^T M
(R0' + q') / 2 and E_strain = q^T K q / 2 (the Lagrangian of the model, the crank angle a
coordinate); the time discretization adds only O(dt^2).
"""
import numpy as np
import pytest

from conftest import E0, G0, OMEGA, Slave, steady_start_run

ENERGY = ["crank.torque", "energy.kinetic", "energy.strain", "energy.driver_work",
          "energy.damping_work"]
STIFF = {"material.E": E0 * 1e3, "material.G": G0 * 1e3}


def one_revolution(unzipdir, md, params):
    t, v = steady_start_run(unzipdir, md, params, outputs=ENERGY)
    return t, dict(zip(ENERGY, v.T))


def test_driver_work_is_the_integral_of_torque_times_speed(unzipdir, md):
    """energy.driver_work = integral of crank.torque * omega dt (trapezoidal rule over
    1-degree steps: measured within 0.44 J over 3 revolutions)."""
    with Slave(unzipdir, md) as s:
        s.initialize(speed=OMEGA)
        t, v = s.run_constant_speed([2 * np.pi / OMEGA / 360] * 1080, outputs=ENERGY)
    torque, work = v[:, 0], v[:, 3]
    trapezoid = np.concatenate([[0.0], np.cumsum(0.5 * (torque[1:] + torque[:-1])
                                                 * np.diff(t) * OMEGA)])
    assert work[0] == 0.0
    assert np.max(np.abs(work - trapezoid)) < 1.0
    assert np.max(np.abs(work)) > 100.0


def test_damping_work_grows_and_vanishes_without_damping(unzipdir, md):
    _, damped = one_revolution(unzipdir, md, {})
    _, undamped = one_revolution(unzipdir, md, {"damping.beta": 0.0})
    assert np.all(np.diff(damped["energy.damping_work"]) >= 0.0)
    assert damped["energy.damping_work"][-1] > 0.0
    assert np.all(undamped["energy.damping_work"] == 0.0)


def test_power_balance_in_the_rigid_limit(unzipdir, md):
    """E, G x1000: torque * omega = d/dt (E_kin + E_strain + W_damping) at every step
    (measured within 0.21 N m of a 1447 N m torque swing)."""
    t, v = one_revolution(unzipdir, md, STIFF)
    balance = balance_torque(t, v)
    torque = 0.5 * (v["crank.torque"][1:] + v["crank.torque"][:-1])
    assert np.max(np.abs(balance - torque)) < 1e-3 * np.ptp(torque)


def balance_torque(t, v):
    """The torque the energy outputs imply on each step: d(E_kin + E_strain + W_damp)/dtheta."""
    energy = v["energy.kinetic"] + v["energy.strain"] + v["energy.damping_work"]
    return np.diff(energy) / (np.diff(t) * OMEGA)


@pytest.mark.parametrize("beta", [0.0, 1.4e-4], ids=["undamped", "default damping"])
def test_power_balance_over_a_steady_revolution(unzipdir, md, beta):
    """Periodic steady state at the nominal stiffness: over one revolution the driver's
    work equals the damping work, and at every step the torque is what the energy outputs
    imply (within 1 % of the torque swing, the same measure the rigid limit meets to
    1.5e-4). Measured with the FMU of 2026-12-12: the driver's work per revolution is
    -31.9 J undamped and -6.2 J with damping, against 0 J and 777.7 J of damping work, and
    the torque misses the balance by up to 256 N m and 1423 N m (swings 3152 N m and
    2855 N m); both independent of the time step (solver.max_step 2.5e-5 s gives the same),
    so the crank torque is not the power-conjugate of the crank angle."""
    t, v = one_revolution(unzipdir, md, {"damping.beta": beta})
    kinetic, strain = v["energy.kinetic"], v["energy.strain"]
    swing = np.ptp(v["crank.torque"])
    # the state is periodic: whatever the driver puts in over a revolution goes to damping
    assert abs(kinetic[-1] - kinetic[0]) < 0.5 and abs(strain[-1] - strain[0]) < 0.5
    driver, damping = v["energy.driver_work"][-1], v["energy.damping_work"][-1]
    assert driver == pytest.approx(damping, abs=0.01 * max(damping, np.ptp(kinetic)))
    torque = 0.5 * (v["crank.torque"][1:] + v["crank.torque"][:-1])
    assert np.max(np.abs(balance_torque(t, v) - torque)) < 0.01 * swing
