"""The energy outputs and the driving torque obey the power balance of the model.

With the crank angle prescribed, the driver is the only source and structural damping the
only sink (gravity is off):

    crank.torque * omega = d/dt (energy.kinetic + energy.strain) + d/dt energy.damping_work

so over a revolution of the periodic steady state (kinetic and strain energy periodic) the
driver's work equals the damping work, and is zero without damping. For the KED equations
M q'' + alpha M q' + beta K(theta) (q' - Omega q) + K(theta) q = P - M R0''(theta), the
stiffness-proportional damping objective (on each link's rate of deformation q' - Omega q,
Omega q = omega_link J q link by link), this holds exactly for the torque conjugate to the
crank angle, R0'^T M (R0'' + q'') + q^T K'(theta) q / 2 + dD/d omega (D the dissipation
function of the beta part: its pull on the crank), with E_kin = (R0' + q')^T M (R0' + q') / 2
and E_strain = q^T K q / 2 (the Lagrangian of the model, the crank angle a coordinate); the
time discretization adds only O(dt^2).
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
    """energy.driver_work = integral of crank.torque * omega dt over 3 revolutions from the
    quasi-static start. The FMU integrates the power by the trapezoidal rule over its
    sub-steps (solver.max_step 1e-4 s): with communication steps of one sub-step (1200 per
    revolution) the trapezoidal rule over the outputs gives it to rounding (measured
    5.7e-11 J); over 1-degree steps (3 sub-steps each) within 0.37 J, only 0.0052 J of that
    in the first degree: the quasi-static start has the elastic velocity with which the
    kineto-static deflection moves with the crank, so the torque starts smoothly (-829.36,
    -832.40, -835.64, -839.42 N m over the first sub-steps; with no elastic velocity it
    jumped from -546.5 N m, the objective damping's spurious pull, and the first degree
    alone missed by 0.85 J). The driver's work (340.06 J, 88.68 J undamped) is also the
    change of kinetic plus strain energy plus the damping work (183.24 J of it gone to
    damping): measured within 0.093 J (1-degree steps) and 0.075 J (1200 steps per
    revolution), no longer dominated by a stiff transient at the start (with zero elastic
    velocity 2.88 J and 2.33 J); after the first 10 degrees the account drifts by 0.103 J and
    0.083 J; the miss is the time discretization, O(dt^2): 0.0058 J with solver.max_step
    2.5e-5 s (16x smaller)."""
    for per_revolution, bound, params in [(360, 0.5, {}), (1200, 1e-6, {}),
                                          (360, None, {"solver.max_step": 2.5e-5})]:
        with Slave(unzipdir, md) as s:
            s.initialize(params, speed=OMEGA)
            steps = [2 * np.pi / OMEGA / per_revolution] * (3 * per_revolution)
            t, v = s.run_constant_speed(steps, outputs=ENERGY)
        torque, kinetic, strain, work, damping = v.T
        trapezoid = np.concatenate([[0.0], np.cumsum(0.5 * (torque[1:] + torque[:-1])
                                                     * np.diff(t) * OMEGA)])
        assert work[0] == 0.0
        if bound is not None:
            assert np.max(np.abs(work - trapezoid)) < bound, per_revolution
        # a smooth start: the first degree adds almost nothing to the trapezoidal miss
        assert abs(work[1] - trapezoid[1]) < 0.02, per_revolution
        # damped: the driver keeps putting energy in (undamped 88.68 J after 3 revolutions)
        assert work[-1] == pytest.approx(340.06, abs=0.1), per_revolution
        assert damping[-1] == pytest.approx(183.2, abs=0.3), per_revolution
        miss = work - (kinetic - kinetic[0] + strain - strain[0] + damping)
        if params:
            # 4x smaller sub-steps: the account closes 16x better (O(dt^2))
            assert np.max(np.abs(miss)) < 0.01
        else:
            assert np.max(np.abs(miss)) < 0.15, per_revolution
            ten_degrees = per_revolution // 36
            # no stiff start transient: the first 10 degrees take a tiny part of the miss
            assert abs(miss[ten_degrees]) < 0.02, per_revolution
            assert np.max(np.abs(miss[ten_degrees:] - miss[ten_degrees])) < 0.15, per_revolution


def test_damping_work_grows_and_vanishes_without_damping(unzipdir, md):
    _, damped = one_revolution(unzipdir, md, {})
    _, undamped = one_revolution(unzipdir, md, {"damping.beta": 0.0})
    assert np.all(np.diff(damped["energy.damping_work"]) >= 0.0)
    assert damped["energy.damping_work"][-1] > 0.0
    assert np.all(undamped["energy.damping_work"] == 0.0)


def test_power_balance_in_the_rigid_limit(unzipdir, md):
    """E, G x1000: torque * omega = d/dt (E_kin + E_strain + W_damping) at every step
    (measured within 0.31 N m of a 1447 N m torque swing)."""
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
    2.1e-4). Measured: the driver's work per revolution is -0.20 J undamped and 75.29 J
    with damping, against 0 J and 75.35 J of damping work (kinetic and strain energy back
    within 0.25 J), and the torque misses the balance by up to 6.8 N m and 6.4 N m (0.23 %
    and 0.26 % of swings of 2937 N m and 2465 N m: the trapezoidal rule over 1-degree
    steps; the energy account itself closes to O(dt^2): within 0.091 J and 0.065 J at every
    step, 0.0017 J and 0.038 J of the 75.3 J over the revolution with solver.max_step
    1e-4 s, 0.0023 J with 2.5e-5 s)."""
    t, v = one_revolution(unzipdir, md, {"damping.beta": beta})
    kinetic, strain = v["energy.kinetic"], v["energy.strain"]
    swing = np.ptp(v["crank.torque"])
    # the state is periodic: whatever the driver puts in over a revolution goes to damping
    assert abs(kinetic[-1] - kinetic[0]) < 0.5 and abs(strain[-1] - strain[0]) < 0.5
    driver, damping = v["energy.driver_work"][-1], v["energy.damping_work"][-1]
    assert damping == pytest.approx({0.0: 0.0, 1.4e-4: 75.35}[beta], abs=0.05)
    assert driver == pytest.approx(damping, abs=1e-3 * max(damping, np.ptp(kinetic)))
    # driver = change of kinetic + strain energy + damping work, at every step
    account = kinetic - kinetic[0] + strain - strain[0] + v["energy.damping_work"]
    assert np.max(np.abs(v["energy.driver_work"] - account)) < 0.15
    torque = 0.5 * (v["crank.torque"][1:] + v["crank.torque"][:-1])
    assert np.max(np.abs(balance_torque(t, v) - torque)) < 0.01 * swing
