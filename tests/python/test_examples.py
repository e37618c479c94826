"""Every example description (`examples/*.json`) as an FMU of both drives through fmpy.

The angle-driven FMU, started in its periodic steady state (`init.steady_state`) at the
example's design speed with `ked steady`'s 1080 steps per revolution (`solver.max_step` =
period / 1080), runs one revolution at one-degree communication steps; its crank torque and
probe stresses equal `ked steady`'s of the same description over the revolution (to 1e-7 of
their peak-to-peak: the shooting residual).
The torque-driven FMU, started at the design speed with the mean steady torque held, runs
a quarter revolution with finite outputs and a crank speed that stays near the design
speed."""
import json
import math

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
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


def test_the_torque_driven_fmu_runs_at_the_design_speed(example):
    name, _, fmus, table = example
    speed = SPEEDS[name]
    period = 2 * math.pi / speed
    torque = float(np.mean(table["crank_torque_Nm"]))
    signals = np.array([(0.0, torque), (period, torque)],
                       dtype=[("time", float), ("crank.torque", float)])
    result = simulate_fmu(str(fmus["torque"]), stop_time=period / 4,
                          output_interval=period / 360, input=signals,
                          output=["crank.speed", "crank.angle"],
                          start_values={"crank.speed0": speed, "drive.inertia": 10.0,
                                        **seeded(mesh=False)})
    assert np.all(np.isfinite(result["crank.speed"])), name
    assert np.all(np.isfinite(result["crank.angle"])), name
    # A heavy rotor: the speed moves by a few percent at most over a quarter revolution.
    assert np.max(np.abs(result["crank.speed"] / speed - 1)) < 0.1, name
    assert result["crank.angle"][-1] > 0.2 * math.pi / 2, name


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
