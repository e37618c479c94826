"""The torque-driven FMU (FourBarKED_Torque) through fmpy: validation, a run, the rigid
response to a torque step, state rollback, and bad input."""
import math
import os
import pathlib

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

ROOT = pathlib.Path(__file__).resolve().parents[2]
FMU = os.environ.get("KED_FMU_TORQUE", str(ROOT / "out" / "FourBarKED_Torque.fmu"))
OMEGA = 600.0 * 2.0 * math.pi / 60.0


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
                         start_values={"flywheel.inertia": 0.01})
    heavy = simulate_fmu(FMU, stop_time=0.2, output_interval=1e-3, input=signals)
    assert light["crank.angle"][-1] > 0.0 and heavy["crank.angle"][-1] > 0.0
    assert light["crank.speed"][-1] > heavy["crank.speed"][-1] > 0.0


def test_starts_in_the_steady_state_and_rolls_back_bit_exactly(unzipped):
    s, md = slave(unzipped)
    speed0, steady, torque, speed, stress = vrs(
        md, "crank.speed0", "init.steady_state", "crank.torque", "crank.speed", "rocker.midspan.stress")
    s.setReal([speed0], [OMEGA])
    s.setBoolean([steady], [True])
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    assert s.getReal([speed])[0] == pytest.approx(OMEGA)
    t, h = 0.0, 1e-3
    for _ in range(20):
        s.setReal([torque], [0.0])
        s.doStep(t, h)
        t += h
    state = s.getFMUstate()
    first = []
    for _ in range(20):
        s.setReal([torque], [30.0])
        s.doStep(t, h)
        t += h
        first.append(s.getReal([speed, stress]))
    s.setFMUstate(state)
    t -= 20 * h
    second = []
    for _ in range(20):
        s.setReal([torque], [30.0])
        s.doStep(t, h)
        t += h
        second.append(s.getReal([speed, stress]))
    assert first == second
    blob = s.serializeFMUstate(state)
    s.freeFMUstate(state)
    bad = bytearray(blob)
    bad[len(bad) // 2] ^= 0xFF
    with pytest.raises(Exception):
        s.deSerializeFMUstate(bytes(bad))
    # After fmi2Error the standard allows a restart from a stored state: the intact blob.
    restored = s.deSerializeFMUstate(blob)
    s.setFMUstate(restored)
    s.freeFMUstate(restored)
    s.freeInstance()


def test_rejects_a_non_finite_torque(unzipped):
    s, md = slave(unzipped, "nan")
    (torque,) = vrs(md, "crank.torque")
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    with pytest.raises(Exception):
        s.setReal([torque], [float("nan")])
    s.freeInstance()
