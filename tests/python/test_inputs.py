"""The crank inputs: over a communication step the crank follows
angle + speed t + acceleration t^2/2 from the values at the step's start."""
import math

import numpy as np
import pytest

from conftest import E0, G0, OMEGA, Slave

ALL_REALS = list(range(24))  # value references of every Real output


def outputs(s):
    return np.array(s.fmu.getReal(ALL_REALS))


@pytest.mark.parametrize("h", [2e-4, 3.7e-4, 1e-3])
def test_one_step_equals_two_half_steps_of_the_same_parabola(unzipdir, md, h):
    """One step of h with (angle, speed, acceleration) = (0.3 rad, 20 rad/s, 3000 rad/s2)
    ends where two steps of h/2 end when the second starts from the parabola's state at h/2
    (measured: identical for 3.7e-4 s, whose sub-steps coincide; 2e-13 relative otherwise)."""
    angle, speed, accel = 0.3, 20.0, 3000.0
    with Slave(unzipdir, md) as one, Slave(unzipdir, md) as two:
        one.initialize()
        one.step(h, angle, speed, accel)
        two.initialize()
        two.step(h / 2, angle, speed, accel)
        two.step(h / 2, angle + speed * h / 2 + accel * h * h / 8, speed + accel * h / 2, accel)
        a, b = outputs(one), outputs(two)
    assert one.t == two.t
    scale = np.maximum(np.abs(a), 1e-6)
    assert np.max(np.abs(a - b) / scale) < 1e-10


def test_spin_up_with_acceleration_input_follows_the_parabola(unzipdir, md):
    """Rigid limit (E, G x1000): spinning up from rest at 2000 rad/s2 in 1 ms steps,
    joint B sits at crank.length (cos, sin) of the parabola's angle (2.5 rad after
    50 ms)."""
    with Slave(unzipdir, md) as s:
        s.initialize({"material.E": E0 * 1e3, "material.G": G0 * 1e3})
        angle, speed, accel, h = 0.0, 0.0, 2000.0, 1e-3
        miss = 0.0
        for _ in range(50):
            s.step(h, angle, speed, accel)
            angle, speed = angle + speed * h + accel * h * h / 2, speed + accel * h
            bx, by = s.get(["joint.B.x", "joint.B.y"])
            miss = max(miss, math.hypot(bx - 0.3048 * math.cos(angle), by - 0.3048 * math.sin(angle)))
    # elastic deflection of the stiff crank: 9.9 um measured; ignoring the acceleration
    # over a step would put B 0.3 mm (alpha h^2/2 = 1 mrad) off
    assert miss < 3e-5
    assert angle == pytest.approx(2.5)


def test_input_derivatives_are_the_crank_speed_and_acceleration(unzipdir, md):
    """canInterpolateInputs="true": fmi2SetRealInputDerivatives of crank.angle (order 1:
    speed, order 2: acceleration) drive the crank exactly like the speed and acceleration
    inputs."""
    h, accel = 2.5e-4, 500.0
    with Slave(unzipdir, md) as by_inputs, Slave(unzipdir, md) as by_derivatives:
        by_inputs.initialize()
        by_derivatives.initialize()
        t = 0.0
        for _ in range(200):
            angle = OMEGA * t + accel * t * t / 2
            speed = OMEGA + accel * t
            by_inputs.step(h, angle, speed, accel)
            by_derivatives.fmu.setReal([by_derivatives.vr("crank.angle")], [angle])
            by_derivatives.fmu.setRealInputDerivatives([by_derivatives.vr("crank.angle")] * 2,
                                                       [1, 2], [speed, accel])
            by_derivatives.fmu.doStep(by_derivatives.t, h)
            by_derivatives.t += h
            t += h
        a, b = outputs(by_inputs), outputs(by_derivatives)
    assert np.array_equal(a, b)
    assert abs(a[5]) > 1e6  # the rocker is stressed: the crank did move
