"""`terminalsAndIcons/terminalsAndIcons.xml` of the FMUs of every example description and of
the built-in four-bar, both drives: valid against the FMI 3.0 schema `fmi3TerminalsAndIcons.xsd`
that fmpy ships (FMI 2.0.4 lets an FMI 2.0 FMU carry that file, `fmiVersion="3.0"`), and
consistent with the model description: the crank flange's members phi, w, a, tau are the
crank's angle, speed, acceleration and torque with their units and the drive's causality
(angle drive: kinematics in, torque out; torque drive: the reverse), tau the one flow
(`inflow`); one terminal per load with its force and moment inputs (`inflow`); every input of the FMU is a member of a terminal."""
import json
import os
import zipfile

import pytest
from lxml import etree

import fmpy
from fmpy import read_model_description

from conftest import REPO, run_ked

SCHEMA = os.path.join(os.path.dirname(fmpy.__file__), "schema", "fmi3", "fmi3TerminalsAndIcons.xsd")
DESCRIPTIONS = [None] + sorted(p.name for p in (REPO / "examples").glob("*.json"))
FLANGE = {  # member: (variable suffix, unit, variableKind)
    "phi": ("angle", "rad", "signal"),
    "w": ("speed", "rad/s", "signal"),
    "a": ("acceleration", "rad/s2", "signal"),
    "tau": ("torque", "N.m", "inflow"),
}
LOAD = {"fx": ("force.x", "N"), "fy": ("force.y", "N"), "t": ("moment", "N.m")}


@pytest.fixture(scope="module")
def validator():
    return etree.XMLSchema(etree.parse(SCHEMA))


@pytest.mark.parametrize("drive", ["angle", "torque"])
@pytest.mark.parametrize("description", DESCRIPTIONS, ids=lambda d: d or "built-in")
def test_terminals_are_schema_valid_and_name_the_fmus_variables(description, drive, tmp_path,
                                                                validator):
    fmu = tmp_path / f"{drive}.fmu"
    if description is None:
        mechanism = json.loads(run_ked("mechanism").stdout)
        run_ked("export", "--drive", drive, "-o", fmu)
    else:
        path = REPO / "examples" / description
        mechanism = json.loads(path.read_text())
        run_ked("export", "--mechanism", path, "--drive", drive, "-o", fmu)
    with zipfile.ZipFile(fmu) as z:
        root = etree.fromstring(z.read("terminalsAndIcons/terminalsAndIcons.xml"))
    assert validator.validate(root), validator.error_log
    assert root.get("fmiVersion") == "3.0"
    md = read_model_description(fmu)
    variables = {v.name: v for v in md.modelVariables}
    terminals = root.findall("Terminals/Terminal")
    assert len({t.get("name") for t in terminals}) == len(terminals)
    # Every member of every terminal is a variable the FMU can exchange.
    for t in terminals:
        members = t.findall("TerminalMemberVariable")
        assert len({m.get("memberName") for m in members}) == len(members)
        for m in members:
            v = variables[m.get("variableName")]
            assert v.causality in ("input", "output"), v.name

    # Every input belongs to a terminal: the terminals cover the FMU's whole run-time interface.
    members_of_all = {m.get("variableName") for m in root.iter("TerminalMemberVariable")}
    inputs = {v.name for v in md.modelVariables if v.causality == "input"}
    assert inputs <= members_of_all, inputs - members_of_all

    crank = mechanism["driver"]["link"]
    flange, *loads = terminals
    assert flange.get("name") == crank
    assert flange.get("terminalKind") == "Modelica.Mechanics.Rotational.Interfaces.Flange_a"
    assert flange.get("matchingRule") == "plug"
    members = {m.get("memberName"): m for m in flange.findall("TerminalMemberVariable")}
    assert sorted(members) == sorted(FLANGE)
    for member, (suffix, unit, kind) in FLANGE.items():
        m = members[member]
        v = variables[m.get("variableName")]
        assert v.name == f"{crank}.{suffix}"
        assert v.unit == unit, v.name
        assert m.get("variableKind") == kind, member
        kinematic = member != "tau"
        expected = "input" if (drive == "angle") == kinematic else "output"
        assert v.causality == expected, (drive, v.name)

    assert len(loads) == len(mechanism.get("loads", []))
    for terminal, load in zip(loads, mechanism.get("loads", [])):
        assert terminal.get("name") == load["name"]
        assert terminal.get("matchingRule") == "bus"
        members = {m.get("memberName"): m for m in terminal.findall("TerminalMemberVariable")}
        assert sorted(members) == sorted(LOAD)
        for member, (suffix, unit) in LOAD.items():
            v = variables[members[member].get("variableName")]
            assert v.name == f"{load['name']}.{suffix}"
            assert (v.causality, v.unit) == ("input", unit), v.name
            assert members[member].get("variableKind") == "inflow"
