"""A third importer: rust-fmi (the `fmi` crate) loads both packaged FMUs and replays the same
FMI calls as fmpy, and the FMUs answer both the same, bit for bit.

The driver (`tests/importers/rust-fmi`, built by `scripts/rust-fmi-driver.sh`, which
`scripts/test-all.sh` runs and whose path it passes as ``KED_RUST_FMI``) unpacks the .fmu
with rust-fmi's own import, reads the model description with its schema (fmi-schema, strict
about unknown attributes and elements), instantiates, sets the parameters and start inputs,
initializes, steps with variable communication steps and inputs set at every point, reads
outputs, and asks for directional derivatives. The scenario is written here as JSON and run
through fmpy's `FMU2Slave` with the same calls in the same order; the answers must be equal
to the last bit (same binary, same calls: the FMU is deterministic). The runs also check that
the mechanism moves (a run that answered zeros would be equal too).
"""
from __future__ import annotations

import json
import math
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

from fmpy import extract
from fmpy.fmi2 import FMU2Slave
from fmpy.model_description import read_model_description

REPO = Path(__file__).resolve().parents[2]
FMU_ANGLE = Path(os.environ.get("KED_FMU", REPO / "out" / "FourBarKED.fmu"))
FMU_TORQUE = Path(os.environ.get("KED_FMU_TORQUE", REPO / "out" / "FourBarKED_Torque.fmu"))
DRIVER = Path(os.environ.get(
    "KED_RUST_FMI", REPO / "target" / "rust-fmi" / "release" / "ked-rust-fmi-driver"))

STEPS = 200
ALPHA = 300.0  # crank acceleration of the angle-driven runs [rad/s^2]


def step_sizes():
    """Communication steps [s]: 1 ms and 0.5 ms alternating in blocks (variable steps)."""
    return [1e-3 if (k // 7) % 2 == 0 else 5e-4 for k in range(STEPS)]


def angle_steps():
    """The crank accelerating from rest at ALPHA from angle 0.5 rad: (t, h, [angle, speed,
    acceleration] at t) at every communication point."""
    rows, t = [], 0.0
    for h in step_sizes():
        rows.append((t, h, [0.5 + 0.5 * ALPHA * t * t, ALPHA * t, ALPHA]))
        t += h
    return rows


def torque_steps():
    """A torque of 20 N m with a 5 N m ripple at 50 Hz."""
    rows, t = [], 0.0
    for h in step_sizes():
        rows.append((t, h, [20.0 + 5.0 * math.sin(2 * math.pi * 50 * t)]))
        t += h
    return rows


ELASTIC = ["rocker.midspan.stress", "rocker.midspan.deflection", "coupler.midspan.stress",
           "coupler.midspan.axial_force", "energy.kinetic", "energy.strain"]

CASES = {
    # The defaults (12 elements per link, level stiffened).
    "angle-defaults": dict(
        fmu=FMU_ANGLE, parameters=[("damping.beta", 2e-4)], integer_parameters=[],
        start_inputs=[("crank.angle", 0.5)],
        inputs=["crank.angle", "crank.speed", "crank.acceleration"],
        outputs=["crank.torque", *ELASTIC], steps=angle_steps(),
        unknowns=["crank.torque", "rocker.midspan.stress"],
        knowns=["crank.angle", "crank.speed", "crank.acceleration"]),
    # Level exact on 4 elements per link (integer parameters).
    "angle-exact": dict(
        fmu=FMU_ANGLE, parameters=[], integer_parameters=[("model.level", 2),
                                                          ("mesh.elements_per_link", 4)],
        start_inputs=[("crank.angle", 0.5)],
        inputs=["crank.angle", "crank.speed", "crank.acceleration"],
        outputs=["crank.torque", *ELASTIC], steps=angle_steps(),
        unknowns=["crank.torque", "coupler.midspan.stress"],
        knowns=["crank.acceleration"]),
    # The torque drive with a rotor, the defaults otherwise.
    "torque": dict(
        fmu=FMU_TORQUE, parameters=[("drive.inertia", 0.05)], integer_parameters=[],
        start_inputs=[("crank.torque", 20.0)], inputs=["crank.torque"],
        outputs=["crank.angle", "crank.speed", "crank.acceleration", *ELASTIC],
        steps=torque_steps(), unknowns=["crank.acceleration", "rocker.midspan.stress"],
        knowns=["crank.torque"]),
}


@pytest.fixture(scope="module")
def driver() -> Path:
    if not DRIVER.is_file():
        pytest.skip(f"no rust-fmi driver at {DRIVER}: build it with scripts/rust-fmi-driver.sh "
                    "(scripts/test-all.sh does, and fails if it cannot)")
    return DRIVER


def rust_fmi_run(driver: Path, case: dict, tmp_path: Path) -> dict:
    scenario = {k: v for k, v in case.items() if k != "fmu"}
    path = tmp_path / "scenario.json"
    path.write_text(json.dumps(scenario))
    done = subprocess.run([str(driver), str(case["fmu"]), str(path)], capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, f"rust-fmi driver failed: {done.stderr}"
    return json.loads(done.stdout)


def fmpy_run(case: dict, tmp_path: Path) -> dict:
    """The driver's calls, in its order, through fmpy."""
    md = read_model_description(str(case["fmu"]))
    refs = {v.name: v.valueReference for v in md.modelVariables}
    directory = extract(str(case["fmu"]), unzipdir=str(tmp_path / "unzipped"))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=directory,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="fmpy")
    slave.instantiate(loggingOn=False)
    try:
        steps = case["steps"]
        slave.setupExperiment(startTime=steps[0][0])
        reals = case["parameters"] + case["start_inputs"]
        slave.setReal([refs[n] for n, _ in reals], [v for _, v in reals])
        ints = case["integer_parameters"]
        slave.setInteger([refs[n] for n, _ in ints], [v for _, v in ints])
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        inputs = [refs[n] for n in case["inputs"]]
        outputs = [refs[n] for n in case["outputs"]]
        rows = []
        for t, h, values in steps:
            slave.setReal(inputs, values)
            slave.doStep(t, h)
            rows.append(slave.getReal(outputs))
        unknowns = [refs[n] for n in case["unknowns"]]
        derivatives = [slave.getDirectionalDerivative(unknowns, [refs[k]], [1.0])
                       for k in case["knowns"]]
        slave.terminate()
    finally:
        slave.freeInstance()
    return dict(model_identifier=md.coSimulation.modelIdentifier, guid=md.guid, rows=rows,
                derivatives=derivatives)


@pytest.mark.parametrize("name", CASES)
def test_rust_fmi_runs_the_fmu_as_fmpy_does(driver, name, tmp_path):
    case = CASES[name]
    rust = rust_fmi_run(driver, case, tmp_path)
    reference = fmpy_run(case, tmp_path)
    assert rust["model_identifier"] == reference["model_identifier"]
    assert rust["guid"] == reference["guid"]
    rows = np.array(rust["rows"])
    assert rows.shape == (STEPS, len(case["outputs"]))
    assert np.all(np.isfinite(rows))
    np.testing.assert_array_equal(rows, np.array(reference["rows"]))
    np.testing.assert_array_equal(np.array(rust["derivatives"]),
                                  np.array(reference["derivatives"]))
    # The mechanism moves and strains: the rocker's stress swings by more than 1 MPa, and
    # energy builds up (not a run of zeros answered alike).
    column = case["outputs"].index
    assert np.ptp(rows[:, column("rocker.midspan.stress")]) > 1e6
    assert rows[-1, column("energy.kinetic")] > 1.0
    assert np.all(np.isfinite(rust["derivatives"]))
    if name == "torque":
        # d crank.acceleration / d crank.torque: the inverse of an inertia of at least the
        # rotor's (the flywheel and links add to it).
        d = rust["derivatives"][0][0]
        assert 0.0 < d < 1.0 / 0.05
