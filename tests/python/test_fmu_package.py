"""The FMU archive as a tool sees it: fmpy's validation, `fmpy info|validate|simulate`,
and the model description."""
import csv
import json
import math
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
from fmpy.util import read_csv
from fmpy.validation import validate_fmu

from conftest import DEGREE_STEP, OMEGA, PERIOD, deviation


def fmpy_command():
    """The venv's `fmpy` entry point (beside the interpreter), else `python -m fmpy`."""
    entry = Path(sys.executable).with_name("fmpy")
    return [str(entry)] if entry.is_file() else [sys.executable, "-m", "fmpy"]


def run_fmpy(*args, cwd=None):
    return subprocess.run([*fmpy_command(), *map(str, args)], capture_output=True, text=True,
                          timeout=120, cwd=cwd)


def test_validate_fmu_finds_no_problem(fmu_path):
    assert validate_fmu(str(fmu_path)) == []


def test_fmpy_info_cli(fmu_path):
    for command in (fmpy_command(), [sys.executable, "-m", "fmpy"]):
        proc = subprocess.run([*command, "info", str(fmu_path)], capture_output=True, text=True,
                              timeout=60)
        assert proc.returncode == 0, proc.stderr
        out = proc.stdout
        assert "Co-Simulation" in out
        assert re.search(r"FMI Version\s+2\.0", out)
        assert re.search(r"Variables\s+62\b", out)
        for name in ("crank.angle", "crank.speed", "crank.acceleration", "crank.torque",
                     "mesh.dofs"):
            assert name in out


def test_fmpy_validate_cli(fmu_path):
    proc = run_fmpy("validate", fmu_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "No problems found" in proc.stdout


def test_fmpy_simulate_cli_at_rest(fmu_path, tmp_path):
    """Inputs and parameters left at their start values (the defaults): the linkage rests in its
    assembled position."""
    out = tmp_path / "rest.csv"
    proc = run_fmpy("simulate", fmu_path, "--stop-time", "0.05", "--output-file", out)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    table = read_csv(str(out))
    assert len(table) == 51  # default step 1 ms
    assert np.all(table["crank.torque"] == 0.0)
    assert np.all(table["rocker.midspan.stress"] == 0.0)
    # The default mesh, 12 elements per link (the seed's one element per link: 18 dofs).
    assert np.all(table["mesh.dofs"] == 216)
    # The assembled position at crank angle 0: B = (0.3048, 0), C = (0.81915, 0.75602).
    assert np.allclose(table["joint.B.x"], 0.3048, rtol=0, atol=1e-12)
    assert np.allclose(table["joint.C.x"], 0.81915, rtol=0, atol=1e-9)
    assert np.allclose(table["joint.C.y"], 0.7560234371367068, rtol=0, atol=1e-9)


def test_fmpy_simulate_cli_with_input_file(fmu_path, tmp_path, engine):
    """`fmpy simulate --input-file` at 600 rpm for 2.1 s, every parameter at its default (12
    elements per link, level stiffened): the last revolution is the periodic steady state of
    `ked steady` at its defaults, the same model, within 0.5 % of the peak stress."""
    steady = engine.steady(seed=False)
    inputs = tmp_path / "crank.csv"
    stop = 21 * PERIOD
    with open(inputs, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["time", "crank.angle", "crank.speed", "crank.acceleration"])
        writer.writerow([0.0, 0.0, OMEGA, 0.0])
        writer.writerow([repr(stop), repr(OMEGA * stop), OMEGA, 0.0])
    out = tmp_path / "result.csv"
    proc = run_fmpy("simulate", fmu_path, "--stop-time", repr(stop), "--output-interval",
                    repr(DEGREE_STEP), "--input-file", inputs, "--output-variables",
                    "rocker.midspan.stress", "crank.torque", "--output-file", out)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    table = read_csv(str(out))
    t = table["time"]
    last = t >= stop - PERIOD - 1e-9
    assert 360 <= last.sum() <= 361
    dev = deviation(table["rocker.midspan.stress"][last], np.degrees(OMEGA * t[last]), steady)
    assert dev < 0.005


def test_model_description(md, fmu_path, engine):
    assert md.fmiVersion == "2.0"
    assert md.coSimulation.modelIdentifier == "FourBarKED"
    cs = md.coSimulation
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    assert cs.canHandleVariableCommunicationStepSize
    assert not cs.canBeInstantiatedOnlyOncePerProcess
    by_name = {v.name: v for v in md.modelVariables}
    # 43 before the outputs for sizing parts (2 probes x 4, 4 joints x 2), then the stability
    # check and the integrator's two.
    assert len(by_name) == 62
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    assert inputs == ["crank.angle", "crank.speed", "crank.acceleration"]
    assert all(float(by_name[n].start) == 0.0 for n in inputs)
    assert by_name["mesh.dofs"].type == "Integer" and by_name["mesh.dofs"].causality == "output"
    assert by_name["mesh.elements_per_link"].type == "Integer"
    assert by_name["model.level"].type == "Integer" and by_name["model.level"].variability == "fixed"
    # The defaults a user gets (README, "Defaults"): level stiffened, 12 elements per link.
    assert int(by_name["model.level"].start) == 1
    assert int(by_name["mesh.elements_per_link"].start) == 12
    for name in ("init.steady_state", "init.stability_check"):
        assert by_name[name].type == "Boolean" and by_name[name].variability == "fixed"
    for name in ("damping.alpha", "damping.beta"):
        assert by_name[name].variability == "tunable"
    assert float(by_name["damping.beta"].start) == 1.4e-4
    assert float(by_name["material.E"].start) == 70.3e9
    assert float(by_name["solver.max_step"].start) == 1e-4
    assert by_name["init.stability_check"].start == "true"
    assert by_name["solver.integrator"].type == "Integer" and int(by_name["solver.integrator"].start) == 0
    assert float(by_name["solver.rho_inf"].start) == 0.9
    # the documentation names the same GUID, and the FMU carries the built-in mechanism
    with zipfile.ZipFile(fmu_path) as z:
        html = z.read("documentation/index.html").decode()
        mechanism = json.loads(z.read("resources/mechanism.json"))
        names = set(z.namelist())
    assert md.guid in html
    # `ked mechanism`, the built-in description (one element per link), with the default mesh.
    expected = engine.mechanism()
    for link in expected["links"]:
        link["elements"] = 12
    assert mechanism == expected
    assert "binaries/linux64/FourBarKED.so" in names
    assert math.isclose(float(md.defaultExperiment.stepSize), 1e-3)
