"""The torque-driven FMU (FourBarKED_Torque) through fmpy: validation, a run, the rigid
response to a torque step, a start in the steady state driven by the torque the
angle-driven FMU needs, state rollback, a torque release with no drive inertia, and bad input."""
import math
import os
import pathlib

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from conftest import LOG, SEED, FMICallException, Slave, seeded

ROOT = pathlib.Path(__file__).resolve().parents[2]
FMU = os.environ.get("KED_FMU_TORQUE", str(ROOT / "out" / "FourBarKED_Torque.fmu"))
OMEGA = 600.0 * 2.0 * math.pi / 60.0
H = 1e-3  # communication step [s]
DRIVE_INERTIA = 0.025  # kg m2: a 1e-3 kg m2 motor rotor through a gearbox of ratio 5


@pytest.fixture(scope="module")
def unzipped():
    directory = extract(FMU)
    yield directory, read_model_description(FMU)


def vrs(md, *names):
    by_name = {v.name: v.valueReference for v in md.modelVariables}
    return [by_name[n] for n in names]


def slave(unzipped, name="torque"):
    directory, md = unzipped
    s = FMU2Slave(guid=md.guid, unzipDirectory=directory,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    s.instantiate()
    # The seed set (conftest.SEED).
    by_name = {v.name: v.valueReference for v in md.modelVariables}
    s.setInteger([by_name[n] for n in SEED], list(SEED.values()))
    return s, md


def test_validates_clean():
    assert validate_fmu(FMU) == []


def test_variables_of_the_torque_drive(unzipped):
    _, md = unzipped
    causality = {v.name: v.causality for v in md.modelVariables}
    assert causality["crank.torque"] == "input"
    for name in ["crank.angle", "crank.speed", "crank.acceleration", "rocker.midspan.stress"]:
        assert causality[name] == "output", name
    for name in ["crank.angle0", "crank.speed0", "drive.inertia", "flywheel.inertia"]:
        assert causality[name] == "parameter", name


def test_constant_torque_accelerates_and_flywheel_slows_it():
    # A constant torque from rest turns the crank forward; the mean acceleration over the first
    # 0.2 s is lower with a heavier flywheel (larger generalized inertia).
    signals = np.array([(0.0, 50.0), (0.2, 50.0)], dtype=[("time", float), ("crank.torque", float)])
    light = simulate_fmu(FMU, stop_time=0.2, output_interval=1e-3, input=signals,
                         start_values=seeded({"flywheel.inertia": 0.01}))
    heavy = simulate_fmu(FMU, stop_time=0.2, output_interval=1e-3, input=signals,
                         start_values=seeded())
    assert light["crank.angle"][-1] > 0.0 and heavy["crank.angle"][-1] > 0.0
    assert light["crank.speed"][-1] > heavy["crank.speed"][-1] > 0.0


def angle_driven_run(unzipdir, md, steps):
    """crank.torque and rocker-midspan stress of the angle-driven FMU (KED_FMU) started in
    the periodic steady state at 600 rpm, at the communication points 0, H, ..., steps H."""
    with Slave(unzipdir, md) as driven:
        driven.initialize({"init.steady_state": True}, speed=OMEGA)
        _, values = driven.run_constant_speed([H] * steps,
                                              outputs=["crank.torque", "rocker.midspan.stress"])
    return values[:, 0], values[:, 1]


def test_starts_in_the_steady_state_and_rolls_back_bit_exactly(unzipped, unzipdir, md):
    """Started in the periodic steady state at 600 rpm with a drive of realistic inertia
    (drive.inertia = 0.025 kg m2) and given, step by step, the torque the angle-driven FMU
    needs to turn the crank at 600 rpm from the same steady state (its crank.torque at the
    start of each 1 ms step, ramped to its value at the end with
    fmi2SetRealInputDerivatives), the crank speed stays near 600 rpm over the first 20 ms
    (measured 581.0 to 620.5 rpm; the crank 0.16 degrees ahead of 600 rpm at 20 ms; the
    rocker stress within 2.01 % of the 206.5 MPa steady peak of the angle-driven FMU's,
    asserted to 2.1 %).
    Holding each step's start torque instead gives 463 to 654 rpm, holding the start torque
    -725.3 N m for all 20 ms turns the crank backwards (down to -247 rpm). A state taken at
    20 ms replays the next 20 ms bit for bit, and so does its serialized copy after a
    corrupted copy was refused with fmi2Error."""
    needed, stress_needed = angle_driven_run(unzipdir, md, 40)
    assert needed[0] == pytest.approx(-725.33, abs=0.05)
    s, md_torque = slave(unzipped)
    speed0, steady, drive, torque, angle, speed, stress = vrs(
        md_torque, "crank.speed0", "init.steady_state", "drive.inertia", "crank.torque",
        "crank.angle", "crank.speed", "rocker.midspan.stress")
    s.setReal([speed0, drive], [OMEGA, DRIVE_INERTIA])
    s.setBoolean([steady], [True])
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    assert s.getReal([speed])[0] == pytest.approx(OMEGA)
    t = 0.0

    def step(k):
        nonlocal t
        s.setReal([torque], [needed[k]])
        s.setRealInputDerivatives([torque], [1], [(needed[k + 1] - needed[k]) / H])
        s.doStep(t, H)
        t += H
        return s.getReal([speed, angle, stress])

    tracked = np.array([step(k) for k in range(20)])
    rpm = tracked[:, 0] * 60.0 / (2.0 * math.pi)
    assert rpm.min() == pytest.approx(581.0, abs=0.5)
    assert rpm.max() == pytest.approx(620.5, abs=0.5)
    assert np.max(np.abs(rpm - 600.0)) < 25.0
    assert abs(tracked[-1, 1] - OMEGA * 20 * H) < math.radians(0.5)
    stress_gap = np.max(np.abs(tracked[:, 2] - stress_needed[1:21]))
    assert stress_gap < 0.021 * 206.5e6
    state = s.getFMUstate()
    first = [step(k) for k in range(20, 40)]
    s.setFMUstate(state)
    t -= 20 * H
    second = [step(k) for k in range(20, 40)]
    assert first == second
    blob = s.serializeFMUstate(state)
    s.freeFMUstate(state)
    bad = bytearray(blob)
    bad[len(bad) // 2] ^= 0xFF
    with pytest.raises(FMICallException) as err:
        s.deSerializeFMUstate(bytes(bad))
    assert (err.value.function, err.value.status) == ("fmi2DeSerializeFMUstate", 3)
    # After fmi2Error the standard allows a restart from a stored state: the intact blob,
    # which replays the same 20 ms once more, bit for bit.
    restored = s.deSerializeFMUstate(blob)
    s.setFMUstate(restored)
    s.freeFMUstate(restored)
    t -= 20 * H
    third = [step(k) for k in range(20, 40)]
    assert third == first
    s.freeInstance()


def test_a_torque_release_with_no_drive_inertia_runs_and_coasts(unzipped):
    """drive.inertia = 0 (the default): started in the periodic steady state at 600 rpm
    (which needs -725 N m at 0 rad) and given crank.torque = 0, the crank root section alone
    (tiny inertia) takes the imbalance; the steps run (they failed with "did not converge")
    over a revolution of 1 ms communication steps. The coasting linkage has no driver work
    and loses energy to the damping: kinetic plus strain energy falls (measured 686.2 J to
    373.0 J after 0.1 s, never above the start at the communication points; within the first
    sub-steps the released root's stiff transient can lift the time-discrete energy by about
    10 %, tests/torque.rs, bounded here at 15 %), and the crank turns on, slower than 600 rpm
    on average over the last 20 ms (measured 60.42 rad/s). The same release with
    drive.inertia = 0.025 kg m2 speeds the crank up at once (not braked) and loses less
    (735.5 J to 527.8 J)."""
    directory, md_torque = unzipped
    for inertia in (0.0, DRIVE_INERTIA):
        s = Slave(directory, md_torque)
        s.set({**SEED, "crank.speed0": OMEGA, "init.steady_state": True,
               "drive.inertia": inertia})
        s.fmu.setupExperiment(startTime=0.0)
        s.fmu.enterInitializationMode()
        s.fmu.exitInitializationMode()
        s.set({"crank.torque": 0.0})
        names = ["crank.angle", "crank.speed", "energy.kinetic", "energy.strain",
                 "energy.driver_work"]
        start = s.get(names)
        rows = []
        for k in range(100):
            s.fmu.doStep(k * H, H)
            rows.append(s.get(names))
        assert s.error_messages() == []
        angle, speed, kinetic, strain, driver = np.array(rows).T
        energy0 = start[2] + start[3]
        energy = kinetic + strain
        assert np.all(driver == 0.0)
        assert np.all(np.isfinite(speed))
        assert np.max(energy) < 1.15 * energy0
        if inertia == 0.0:
            assert energy[-1] < 0.6 * energy0
            assert 0.3 * OMEGA < np.mean(speed[-20:]) < OMEGA
            assert angle[-1] > 2.0
        else:
            assert rows[0][1] > 1.1 * OMEGA
            assert energy[-1] < energy0
        s.free()


@pytest.mark.parametrize("bad, text", [(float("nan"), "NaN"), (float("inf"), "inf")])
def test_rejects_a_non_finite_torque(unzipped, bad, text):
    """fmi2SetReal of NaN or infinity into crank.torque: fmi2Error naming the variable and
    the value, and the input keeps its last value (fmi2GetReal is allowed in the error
    state); a state stored before restarts the instance (FMI 2.0 after fmi2Error), and the
    step runs with the last valid torque."""
    directory, md = unzipped
    with Slave(directory, md) as s:
        s.set({**SEED, "crank.speed0": OMEGA, "drive.inertia": DRIVE_INERTIA})
        s.fmu.setupExperiment(startTime=0.0)
        s.fmu.enterInitializationMode()
        s.fmu.exitInitializationMode()
        s.set({"crank.torque": 50.0})
        state = s.fmu.getFMUstate()
        with pytest.raises(FMICallException) as err:
            s.set({"crank.torque": bad})
        assert (err.value.function, err.value.status) == ("fmi2SetReal", 3)
        messages = s.error_messages()
        assert len(messages) == 1, messages
        assert messages[0].startswith("fmi2SetReal: ")
        assert "crank.torque" in messages[0] and text in messages[0], messages[0]
        assert s.get(["crank.torque"]) == [50.0]
        s.fmu.setFMUstate(state)
        s.fmu.freeFMUstate(state)
        s.fmu.doStep(0.0, H)
        assert s.error_messages() == messages
        assert s.get(["crank.speed"])[0] > OMEGA


def test_runs_at_the_exact_level_with_closed_energy_books(unzipped):
    """model.level = 2 (exact) in the torque-driven FMU: from the quasi-static start at
    600 rpm with drive.inertia = 0.025 kg m2 under 50 N m for 0.1 s in 1 ms communication
    steps, the driver's work equals the change of kinetic plus strain energy plus the
    damping's work (measured -0.035 J of 390.6 J at level 2, -0.098 J at level 0), and the
    crank turns nearly as at level 0 (7.815 against 7.792 rad: the levels differ in the
    deformation's effect on the crank, 0.3 % here)."""
    directory, md_torque = unzipped
    names = ["crank.angle", "energy.kinetic", "energy.strain", "energy.driver_work",
             "energy.damping_work"]
    angles = {}
    for level in (0, 2):
        s = Slave(directory, md_torque)
        s.set({"crank.speed0": OMEGA, "drive.inertia": DRIVE_INERTIA, "model.level": level,
               "mesh.elements_per_link": 1})
        s.fmu.setupExperiment(startTime=0.0)
        s.fmu.enterInitializationMode()
        s.fmu.exitInitializationMode()
        s.set({"crank.torque": 50.0})
        start = s.get(names)
        for k in range(100):
            s.fmu.doStep(k * H, H)
        angle, kinetic, strain, driver, damping = s.get(names)
        assert s.error_messages() == []
        residual = driver - (kinetic - start[1] + strain - start[2] + damping)
        assert driver == pytest.approx(390.0, rel=0.01)
        assert abs(residual) < 1e-3 * driver, (level, residual)
        angles[level] = angle
        s.free()
    assert angles[2] == pytest.approx(angles[0], rel=0.01)
    assert angles[2] != angles[0]


def test_the_default_integrator_damps_the_root_of_a_crank_without_rotor(unzipped):
    """drive.inertia = 0 (the default), the seed set, a torque of 50 N m from rest, steps of
    1e-4 s: under the default integrator (2, automatic: generalized-alpha for this crank) the
    crank acceleration no longer alternates from step to step after 150 steps (measured
    +-0.23 about 267 rad/s2); under Newmark (solver.integrator = 0) the crank's stiff root
    section keeps it alternating by more than its mean (+-8,155 about 302 rad/s2), as
    `tests/torque.rs` measures on the same model."""
    def alternation(integrator):
        s, md = slave(unzipped, f"integrator {integrator}")
        integ, torque, acc = vrs(md, "solver.integrator", "crank.torque", "crank.acceleration")
        try:
            if integrator is not None:
                s.setInteger([integ], [integrator])
            s.setupExperiment(startTime=0.0)
            s.enterInitializationMode()
            s.exitInitializationMode()
            assert s.getInteger([integ])[0] == (2 if integrator is None else integrator)
            s.setReal([torque], [50.0])
            values, h = [], 1e-4
            for k in range(200):
                s.doStep(k * h, h)
                values.append(s.getReal([acc])[0])
            s.terminate()
        finally:
            s.freeInstance()
        late = np.array(values[150:])
        return np.mean(np.abs(np.diff(late))) / 2.0, abs(np.mean(late))
    default_alternation, mean = alternation(None)
    newmark_alternation, newmark_mean = alternation(0)
    assert default_alternation < 1e-3 * mean, (default_alternation, mean)
    assert newmark_alternation > mean, (newmark_alternation, newmark_mean)
