"""The 600 rpm benchmark through fmpy: the FMU's time response settles on the periodic
steady state that `ked steady` computes directly, whichever way the FMU is driven.

Criterion (as in the benchmark): the rocker-midspan stress over a revolution agrees with
`ked steady` within 0.5 % of the steady peak stress (206.5 MPa).
"""
import numpy as np
import pytest
from fmpy import simulate_fmu

from conftest import (
    DEGREE_STEP,
    OMEGA,
    OUTPUTS,
    PERIOD,
    Slave,
    deviation,
    revolution_deviations,
    seeded,
    steady_start_run,
)

TOLERANCE = 0.005  # of the steady peak rocker-midspan stress
REVOLUTIONS = 21  # 2.1 s: the transient from the quasi-static start has died out by 2 s


def crank_signals(stop_time, omega=OMEGA):
    """Input arrays for simulate_fmu: angle = omega t (piecewise linear: exact at every
    communication point), speed = omega."""
    signals = np.zeros(2, dtype=[("time", np.float64), ("crank.angle", np.float64),
                                 ("crank.speed", np.float64),
                                 ("crank.acceleration", np.float64)])
    signals["time"] = [0.0, stop_time]
    signals["crank.angle"] = omega * signals["time"]
    signals["crank.speed"] = omega
    return signals


def simulate(fmu_path, revolutions, start_values=None):
    stop = revolutions * PERIOD
    return simulate_fmu(str(fmu_path), start_time=0.0, stop_time=stop,
                        output_interval=DEGREE_STEP, input=crank_signals(stop),
                        output=OUTPUTS, start_values=seeded(start_values))


@pytest.fixture(scope="module")
def benchmark(fmu_path):
    """simulate_fmu of 21 revolutions from the quasi-static start (shared)."""
    return simulate(fmu_path, REVOLUTIONS)


@pytest.fixture(scope="module")
def stepped(unzipdir, md):
    """The same benchmark driven step by step through FMU2Slave, 1-degree steps (shared)."""
    with Slave(unzipdir, md) as s:
        s.initialize(speed=OMEGA)
        return s.run_constant_speed([DEGREE_STEP] * (360 * REVOLUTIONS))


def test_steady_reference_figures(steady, engine, unzipdir, md):
    """`ked steady` of the benchmark (1080 steps per revolution): peak stress 206.45 MPa,
    torque between -1481.79 and +983.36 N m, rocker midspan deflection up to 16.80 mm.

    The driving torque includes the strain energy's pull dU/dtheta and the objective
    damping's pull on the crank, so over a revolution of the periodic steady state the
    driver's work is the damping work: 2 pi times the mean torque is 75.32 J, and the FMU
    started in the steady state does 75.35 J of energy.damping_work over its first
    revolution; undamped (beta = 0) the mean torque gives -0.0016 J per revolution (torque
    swing 2939.5 N m)."""
    assert steady.peak() == pytest.approx(206.45e6, rel=1e-3)
    assert steady["crank.torque"].min() == pytest.approx(-1481.79, rel=1e-3)
    assert steady["crank.torque"].max() == pytest.approx(983.36, rel=1e-3)
    assert steady.peak("rocker.midspan.deflection") == pytest.approx(16.80e-3, rel=1e-3)
    # driver's work per revolution (the 360 samples of a periodic curve: the mean is exact
    # to spectral accuracy)
    work = 2 * np.pi * float(np.mean(steady["crank.torque"]))
    assert work == pytest.approx(75.32, rel=1e-3)
    _, energy = steady_start_run(unzipdir, md, outputs=["energy.damping_work"])
    assert work == pytest.approx(energy[-1, 0], rel=2e-3)
    undamped = engine.steady(beta=0.0)
    assert abs(2 * np.pi * float(np.mean(undamped["crank.torque"]))) < 0.1
    assert undamped.amplitude() == pytest.approx(2939.5, rel=1e-3)


def test_simulate_fmu_settles_on_ked_steady(benchmark, steady):
    t = benchmark["time"]
    assert len(t) == 360 * REVOLUTIONS + 1
    assert t[-1] == pytest.approx(REVOLUTIONS * PERIOD)
    devs = revolution_deviations(t, benchmark["rocker.midspan.stress"], steady)
    # Measured: 45.4 % in the first revolution, 0.56 % in the 6th, 7.5e-5 in the 11th,
    # 1.1e-8 in the 21st: the transient decays by a factor of about 2.4 per revolution.
    assert devs[0] > 0.30
    assert devs[5] < 0.01
    assert all(b < a for a, b in zip(devs[:15], devs[1:16]))
    assert devs[-1] < TOLERANCE
    assert devs[-1] < 1e-6
    # every output, last revolution, aligned by crank angle
    last = t >= t[-1] - PERIOD - 1e-9
    last[-1] = False
    angle = np.degrees(OMEGA * t[last])
    for output in OUTPUTS:
        dev = deviation(benchmark[output][last], angle, steady, output)
        assert dev < 1e-5, output
    assert np.max(np.abs(benchmark["rocker.midspan.stress"][last])) == pytest.approx(
        steady.peak(), rel=TOLERANCE)


def test_simulate_fmu_steady_state_start(fmu_path, steady):
    """init.steady_state=True with crank.speed = omega: the first revolution is already the
    steady state (measured deviation 1.3e-4 of the peak stress, the torque's 1.6e-4 of its
    peak: the FMU's own steady state uses 1000 steps per revolution, `ked steady` 1080)."""
    result = simulate(fmu_path, 1, {"init.steady_state": True, "crank.speed": OMEGA})
    t = result["time"]
    devs = revolution_deviations(t, result["rocker.midspan.stress"], steady)
    assert len(devs) == 1
    assert devs[0] < TOLERANCE
    # Measured 1.28e-4 (stress) and 1.62e-4 (torque): the discretizations' difference.
    assert devs[0] < 3e-4
    angle = np.degrees(OMEGA * t[:-1])
    assert deviation(result["crank.torque"][:-1], angle, steady, "crank.torque") < 4e-4


def test_fmu2slave_stepping_matches_simulate_fmu(stepped, benchmark):
    """FMU2Slave driven step by step gives what simulate_fmu gives (same inputs)."""
    t, values = stepped
    assert len(t) == len(benchmark)
    assert np.allclose(t, benchmark["time"], rtol=0, atol=1e-12)
    for i, output in enumerate(OUTPUTS):
        scale = np.max(np.abs(benchmark[output]))
        assert np.max(np.abs(values[:, i] - benchmark[output])) <= 1e-9 * scale, output


def test_fmu2slave_stepping_settles_on_ked_steady(stepped, steady):
    t, values = stepped
    stress = values[:, OUTPUTS.index("rocker.midspan.stress")]
    devs = revolution_deviations(t, stress, steady)
    assert devs[0] > 0.30
    assert devs[-1] < TOLERANCE
    assert devs[-1] < 1e-6


def test_fmu2slave_steady_state_start(unzipdir, md, steady):
    with Slave(unzipdir, md, logging_on=True) as s:
        s.initialize({"init.steady_state": True}, speed=OMEGA)
        t, values = s.run_constant_speed([DEGREE_STEP] * 360)
        stress = values[:, OUTPUTS.index("rocker.midspan.stress")]
        devs = revolution_deviations(t, stress, steady)
        assert devs[0] < TOLERANCE
        assert devs[0] < 1e-3
        assert any("periodic steady state" in m for _, _, m in s.messages())


@pytest.mark.parametrize(
    "label, steps, measured",
    [
        # 3.7e-4 s: not a multiple of solver.max_step (1e-4), cut into 4 sub-steps of
        # 9.25e-5 s; communication points fall between the crank degrees
        ("constant 3.7e-4 s", [3.7e-4] * 6800, 2.5e-6),
        # sizes drawn from [5e-5, 6e-4] s: 1 to 6 sub-steps of varying length
        ("uniform 5e-5..6e-4 s", list(np.random.default_rng(1).uniform(5e-5, 6e-4, 7000)), 7.7e-5),
        # a mixture of tiny and long steps (1e-6 s up to 7.2 crank degrees)
        ("mixed 1e-6..2e-3 s",
         list(np.random.default_rng(7).choice([1e-6, 3.3e-5, 1.23e-4, 3.7e-4, 2e-3], 4500)),
         1.2e-4),
    ],
)
def test_odd_and_varying_communication_steps(unzipdir, md, steady, label, steps, measured):
    """The response does not depend on how the importer cuts time into communication
    steps: after more than 2 s the last revolution is the steady state again (compared at
    the communication points' crank angles by trigonometric interpolation of `ked steady`).
    `measured` is the deviation measured on the last revolution; asserted within 10x of it
    and within the benchmark's 0.5 %."""
    with Slave(unzipdir, md) as s:
        s.initialize(speed=OMEGA)
        t, values = s.run_constant_speed(steps)
    assert t[-1] > 2.0
    last = t >= t[-1] - PERIOD
    stress = values[last, OUTPUTS.index("rocker.midspan.stress")]
    dev = deviation(stress, np.degrees(OMEGA * t[last]), steady)
    assert dev < TOLERANCE, label
    assert dev < 10 * measured, label
