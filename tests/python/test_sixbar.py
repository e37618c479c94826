"""`ked export --mechanism` of a described mechanism other than the benchmark: a Watt six-bar
of binary links (the benchmark four-bar plus C->E 0.6 m and F->E 0.9 m with F = (1.6, 0) on
the ground, E near (1.406, 0.879)). Both drives' FMUs take their model name and identifier
from the description, validate clean, declare every probe's and joint's variables (the
outputs for sizing parts included), load in fmpy and simulate. At rest under gravity the
bearing forces of the three ground pivots carry the whole weight (statics)."""
import json

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from conftest import FMU_PATH, REPO, run_ked, seeded

PROBE_OUTPUTS = ["deflection", "stress", "bending_moment", "axial_force", "shear_force",
                 "stress_minus_y", "stress_plus_y", "stress_max_abs"]
JOINTS = ["A", "B", "C", "D", "E", "F"]
SPEED = 300 * 2 * np.pi / 60


def six_bar():
    m = json.loads((REPO / "resources" / "fourbar.json").read_text())
    m["name"] = "Watt six-bar"
    del m["model_identifier"]
    m["description"] = "The Nath & Ghosh four-bar with a second loop C-E-F."
    m["joints"] += [{"name": "E", "guess": [1.406, 0.879]}, {"name": "F", "ground": [1.6, 0.0]}]
    for name, joints, length in [("link_ce", ["C", "E"], 0.6), ("link_fe", ["F", "E"], 0.9)]:
        m["links"].append({"name": name, "joints": joints, "length": length, "section": "square",
                           "material": "aluminium", "elements": 2})
    m["probes"] += [{"name": "ce.midspan", "link": "link_ce", "position": 0.5},
                    {"name": "fe.quarter", "link": "link_fe", "position": 0.25}]
    return m


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    folder = tmp_path_factory.mktemp("sixbar")
    description = folder / "six-bar.json"
    description.write_text(json.dumps(six_bar(), indent=2))
    paths = {}
    for drive in ("angle", "torque"):
        paths[drive] = folder / f"sixbar_{drive}.fmu"
        run_ked("export", "--mechanism", description, "--described-mesh", "--drive", drive,
                "-o", paths[drive])
    return paths


@pytest.mark.parametrize("drive, identifier", [("angle", "Watt_six_bar"),
                                               ("torque", "Watt_six_bar_Torque")])
def test_the_fmu_is_named_and_declared_from_the_description(fmus, drive, identifier):
    path = fmus[drive]
    md = read_model_description(str(path))
    assert md.modelName == "Watt six-bar"
    assert md.coSimulation.modelIdentifier == identifier
    assert validate_fmu(str(path)) == []
    names = {v.name: v for v in md.modelVariables}
    for probe in ["rocker.midspan", "coupler.midspan", "ce.midspan", "fe.quarter"]:
        for output in PROBE_OUTPUTS:
            assert names[f"{probe}.{output}"].causality == "output", (probe, output)
    for joint in JOINTS:
        for suffix in ["x", "y", "reaction.x", "reaction.y"]:
            assert names[f"joint.{joint}.{suffix}"].causality == "output", (joint, suffix)
    for link in ["link_ce", "link_fe"]:
        assert names[f"{link}.length"].causality == "parameter"
    # The benchmark FMU is another model: different GUIDs.
    assert md.guid != read_model_description(str(FMU_PATH)).guid


def test_the_angle_driven_six_bar_simulates(fmus):
    t = np.array([0.0, 0.2])
    signals = np.array(list(zip(t, SPEED * t, [SPEED] * 2, [0.0] * 2)),
                       dtype=[("time", float), ("crank.angle", float), ("crank.speed", float),
                              ("crank.acceleration", float)])
    outputs = ["crank.torque", "ce.midspan.stress_max_abs", "joint.F.reaction.x",
               "joint.F.reaction.y", "joint.E.y", "joint.E.reaction.y"]
    result = simulate_fmu(str(fmus["angle"]), stop_time=0.2, output_interval=1e-3,
                          input=signals, output=outputs, start_values=seeded(mesh=False))
    for name in outputs:
        assert np.all(np.isfinite(result[name])), name
    assert abs(result["joint.E.y"][0] - 0.879) < 1e-2
    # The second loop is loaded: its stresses and its ground pivot's bearing force move.
    assert np.max(result["ce.midspan.stress_max_abs"]) > 1e5
    assert np.max(np.hypot(result["joint.F.reaction.x"], result["joint.F.reaction.y"])) > 10.0
    assert np.ptp(result["crank.torque"]) > 1.0


def test_the_torque_driven_six_bar_simulates(fmus):
    signals = np.array([(0.0, 20.0), (0.1, 20.0)],
                       dtype=[("time", float), ("crank.torque", float)])
    result = simulate_fmu(str(fmus["torque"]), stop_time=0.1, output_interval=1e-3,
                          input=signals, output=["crank.speed", "joint.D.reaction.y",
                                                 "fe.quarter.shear_force"],
                          start_values=seeded({"drive.inertia": 0.05, "crank.speed0": SPEED},
                                              mesh=False))
    assert np.all(np.isfinite(result["crank.speed"]))
    # The torque accelerates the mechanism.
    assert result["crank.speed"][-1] > SPEED
    assert np.max(np.abs(result["fe.quarter.shear_force"])) > 0.1


def test_at_rest_the_ground_pivots_carry_the_weight(fmus):
    """Statics: the bearing forces of A, D and F sum to the weight rho A g times the total
    link length, with no horizontal resultant."""
    m = six_bar()
    section = m["sections"][0]
    area = section["width"] * section["height"]
    mass = m["materials"][0]["density"] * area * sum(link["length"] for link in m["links"])
    gravity = -9.81
    outputs = [f"joint.{j}.reaction.{axis}" for j in ["A", "D", "F"] for axis in "xy"]
    result = simulate_fmu(str(fmus["angle"]), stop_time=0.01, output_interval=1e-3,
                          start_values=seeded({"gravity.y": gravity, "crank.speed": 0.0},
                                              mesh=False),
                          output=outputs)
    x = sum(result[f"joint.{j}.reaction.x"] for j in ["A", "D", "F"])
    y = sum(result[f"joint.{j}.reaction.y"] for j in ["A", "D", "F"])
    weight = mass * gravity
    assert np.max(np.abs(y - weight)) < 1e-6 * abs(weight), (y, weight)
    assert np.max(np.abs(x)) < 1e-6 * abs(weight), x
    # Each pivot carries a share of it.
    assert all(abs(result[f"joint.{j}.reaction.y"][0]) > 0.05 * abs(weight) for j in "ADF")
