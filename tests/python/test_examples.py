"""Every example description (`examples/*.json`) as an FMU of both drives through fmpy.

The angle-driven FMU, started in its periodic steady state (`init.steady_state`) at the
example's design speed with `ked steady`'s 1080 steps per revolution (`solver.max_step` =
period / 1080), runs one revolution at one-degree communication steps; its crank torque and
probe stresses equal `ked steady`'s of the same description over the revolution (to 1e-9 of
their peak-to-peak: the shooting residual).
The torque-driven FMU, started in the same periodic state and fed the angle-driven FMU's
crank torque step by step, turns at the design speed on the angle-driven run's crank angle
and stresses, at every level."""
import json
import math

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from conftest import REPO, run_ked, seeded

# The crank speed each example is meant for [rad/s].
SPEEDS = {
    "slider_crank.json": 150.0,
    "slider_crank_gas.json": 150.0,
    "four_bar_loaded.json": 600 * math.pi / 30,
    "six_bar.json": 300 * math.pi / 30,
    "six_bar_ternary.json": 300 * math.pi / 30,
}
EXAMPLES = sorted(p.name for p in (REPO / "examples").glob("*.json"))


def test_every_example_has_its_speed():
    assert sorted(SPEEDS) == EXAMPLES


@pytest.fixture(scope="module", params=EXAMPLES)
def example(request, tmp_path_factory):
    name = request.param
    path = REPO / "examples" / name
    folder = tmp_path_factory.mktemp(name.removesuffix(".json"))
    fmus = {}
    for drive in ("angle", "torque"):
        fmus[drive] = folder / f"{drive}.fmu"
        # The description's own mesh, level linear (the seed set's level; the FMU's
        # model.level is set at instantiation).
        run_ked("export", "--mechanism", path, "--described-mesh", "--drive", drive, "-o",
                fmus[drive])
    rpm = SPEEDS[name] * 30 / math.pi
    steady = folder / "steady.csv"
    run_ked("steady", "--mechanism", path, "--described-mesh", "--level", "linear",
            "--speed-rpm", rpm, "-o", steady)
    table = np.genfromtxt(steady, delimiter=",", names=True)
    return name, json.loads(path.read_text()), fmus, table


def test_the_fmus_validate_and_declare_the_probes(example):
    _, description, fmus, _ = example
    for drive, path in fmus.items():
        assert validate_fmu(str(path)) == [], drive
        names = {v.name for v in read_model_description(str(path)).modelVariables}
        for probe in description["probes"]:
            assert f"{probe['name']}.stress" in names, (drive, probe["name"])


def test_the_angle_driven_fmu_in_its_steady_state_matches_ked_steady(example):
    name, description, fmus, table = example
    speed = SPEEDS[name]
    period = 2 * math.pi / speed
    probes = [p["name"] for p in description["probes"]]
    outputs = ["crank.torque"] + [f"{p}.stress" for p in probes]
    t = np.array([0.0, period])
    signals = np.array(list(zip(t, speed * t, [speed] * 2, [0.0] * 2)),
                       dtype=[("time", float), ("crank.angle", float), ("crank.speed", float),
                              ("crank.acceleration", float)])
    result = simulate_fmu(str(fmus["angle"]), stop_time=period, output_interval=period / 360,
                          input=signals, output=outputs,
                          start_values={"init.steady_state": True, "crank.speed": speed,
                                        "solver.max_step": period / 1080,
                                        **seeded(mesh=False)})
    assert len(result) == 361
    columns = ["crank_torque_Nm"] + [f"{p.replace('.', '_')}_stress_Pa" for p in probes]
    for output, column in zip(outputs, columns):
        fmu = result[output][:360]
        assert np.all(np.isfinite(fmu)), (name, output)
        reference = table[column]
        span = np.ptp(reference)
        gap = np.max(np.abs(fmu - reference))
        # The same periodic state of the same discrete model (1080 steps per revolution):
        # equal to the shooting residual (measured at most 2.4e-10 of the span).
        assert gap < 1e-9 * span, (name, output, gap, span)


def slave(path, tmp_path, name):
    """An instantiated FMU2Slave of `path` and its value references by name."""
    md = read_model_description(str(path))
    directory = extract(str(path), unzipdir=str(tmp_path / name))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=directory,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    fmu.instantiate()
    return fmu, {v.name: v.valueReference for v in md.modelVariables}


# Largest gaps over one revolution of the torque-driven FMU fed the angle-driven FMU's torque
# (crank angle [rad], probe stress [of its peak-to-peak]) at each level. Measured at 360 steps
# per revolution: linear and stiffened at most 8.0e-9 rad and 4.5e-9, exact 4.1e-7 rad and
# 1.0e-6 (its Newton iterations stop at 1e-10 of the largest displacement). The stiffened
# slider-crank with its gas table: 4.2e-6 rad and 7.3e-6, where the crank angles hit the
# table's angles: the forces' angle rate takes the tables' slope, which jumps there, and the
# torque drive's iterates lie within 1e-9 rad on either side.
GAPS = {0: (5e-8, 5e-8), 1: (5e-8, 5e-8), 2: (2e-6, 5e-6)}
TABLE_GAPS = (2e-5, 3e-5)


@pytest.mark.parametrize("level", [0, 1, 2])
def test_the_torque_driven_fmu_fed_the_angle_driven_torque_keeps_the_design_speed(
        example, level, tmp_path):
    """Both FMUs from the periodic state at the design speed (`init.steady_state`, 360 steps
    per revolution): the angle-driven one at constant speed records its crank torque after
    every step, the torque-driven one gets that torque as its input for the same step (the
    torque its step's end balances) and must turn at the design speed, its crank angle and
    probe stress on the angle-driven run's. Both integrate with Newmark (the torque FMU's
    default, automatic, takes generalized-alpha for these cranks without a rotor, whose step
    is not the inverse of the angle drive's Newmark step)."""
    name, description, fmus, _ = example
    speed = SPEEDS[name]
    steps = 360
    h = 2 * math.pi / speed / steps
    angle_fmu, ra = slave(fmus["angle"], tmp_path, "angle")
    probe = f"{description['probes'][0]['name']}.stress"
    torques, stresses = [], []
    try:
        angle_fmu.setupExperiment(startTime=0.0)
        angle_fmu.setReal([ra["crank.speed"], ra["solver.max_step"]], [speed, h])
        angle_fmu.setBoolean([ra["init.steady_state"]], [True])
        angle_fmu.setInteger([ra["model.level"]], [level])
        angle_fmu.enterInitializationMode()
        angle_fmu.exitInitializationMode()
        start_torque = angle_fmu.getReal([ra["crank.torque"]])[0]
        for k in range(steps):
            angle_fmu.setReal([ra["crank.angle"], ra["crank.speed"], ra["crank.acceleration"]],
                              [speed * k * h, speed, 0.0])
            angle_fmu.doStep(k * h, h)
            torque, stress = angle_fmu.getReal([ra["crank.torque"], ra[probe]])
            torques.append(torque)
            stresses.append(stress)
        angle_fmu.terminate()
    finally:
        angle_fmu.freeInstance()
    torque_fmu, rt = slave(fmus["torque"], tmp_path, "torque")
    angle_gap = stress_gap = 0.0
    try:
        torque_fmu.setupExperiment(startTime=0.0)
        torque_fmu.setReal([rt["crank.speed0"], rt["solver.max_step"], rt["crank.torque"]],
                           [speed, h, start_torque])
        torque_fmu.setBoolean([rt["init.steady_state"]], [True])
        torque_fmu.setInteger([rt["model.level"], rt["solver.integrator"]], [level, 0])
        torque_fmu.enterInitializationMode()
        torque_fmu.exitInitializationMode()
        for k in range(steps):
            torque_fmu.setReal([rt["crank.torque"]], [torques[k]])
            torque_fmu.doStep(k * h, h)
            angle, stress = torque_fmu.getReal([rt["crank.angle"], rt[probe]])
            assert math.isfinite(angle) and math.isfinite(stress), (name, k)
            angle_gap = max(angle_gap, abs(angle - speed * (k + 1) * h))
            stress_gap = max(stress_gap, abs(stress - stresses[k]))
        torque_fmu.terminate()
    finally:
        torque_fmu.freeInstance()
    # The torque varies over the revolution (a run ignoring its input would drift off).
    assert np.ptp(torques) > 0.5 * np.max(np.abs(torques)), name
    has_table = any(load.get("table") for load in description.get("loads", []))
    bounds = TABLE_GAPS if has_table and level == 1 else GAPS[level]
    assert angle_gap < bounds[0], (name, level, angle_gap)
    assert stress_gap < bounds[1] * np.ptp(stresses), (name, level, stress_gap / np.ptp(stresses))


def test_a_welded_body_point_is_a_parameter_that_moves_the_joint(tmp_path):
    """The ternary plate's corner G is the parameter pair rocker.G.x/y (the plate's frame:
    D at the origin, C on the x axis); at rest G sits where the plate's frame puts it."""
    path = tmp_path / "ternary.fmu"
    run_ked("export", "--mechanism", REPO / "examples" / "six_bar_ternary.json",
            "--described-mesh", "-o", path)
    names = {v.name: v for v in read_model_description(str(path)).modelVariables}
    assert names["rocker.G.y"].causality == "parameter"
    assert names["rocker.G.y"].unit == "m"
    assert float(names["rocker.G.y"].start) == -0.3
    joints = [f"joint.{j}.{axis}" for j in "DCG" for axis in "xy"]
    for y in (-0.3, -0.35):
        result = simulate_fmu(str(path), stop_time=1e-3, output_interval=1e-3,
                              start_values=seeded({"rocker.G.y": y, "crank.speed": 0.0},
                                                  mesh=False),
                              output=joints)
        d, c, g = (np.array([result[f"joint.{j}.x"][0], result[f"joint.{j}.y"][0]])
                   for j in "DCG")
        axis = (c - d) / np.linalg.norm(c - d)
        normal = np.array([-axis[1], axis[0]])
        expected = d + 0.381 * axis + y * normal
        assert np.max(np.abs(g - expected)) < 1e-9, (y, g, expected)
