"""The whole variable table of both FMUs (FourBarKED and FourBarKED_Torque), walked from the
modelDescription.xml inside each .fmu (parsed here with ElementTree, not taken from the
FMU's code):

* every declared variable answers a get of its type and value reference in every state
  FMI 2.0 allows one in (Initialization Mode, Step Complete, Terminated), and none in
  Instantiated, where the standard allows no get;
* a value reference is answered only for the type it is declared with (Real, Integer,
  Boolean; no String variable is declared: a String get is refused);
* the start value in the XML is what the instance reports, before and after initialization
  and after terminate;
* settability follows causality and variability (FMI 2.0, section 4.2.4): inputs and
  parameters in Instantiated and Initialization Mode, inputs and tunable parameters in Step
  Complete, nothing in Terminated; every other set is refused with fmi2Error naming the
  variable.
"""
import os
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest
from fmpy import extract
from fmpy.model_description import read_model_description

from conftest import FMU_PATH, REPO, FMICallException, Slave

TORQUE_FMU = Path(os.environ.get("KED_FMU_TORQUE", REPO / "out" / "FourBarKED_Torque.fmu"))
TYPES = ("Real", "Integer", "Boolean", "String")
H = 1e-3
MODES = ("instantiated", "initialization", "step complete", "terminated")
ERROR = 3


class Variable:
    """One ScalarVariable of the XML: name, type, value reference, causality, variability
    (with the FMI 2.0 defaults) and the start value typed from its text."""

    def __init__(self, element):
        self.name = element.get("name")
        self.vr = int(element.get("valueReference"))
        self.causality = element.get("causality", "local")
        self.variability = element.get("variability", "continuous")
        (typed,) = [child for child in element if child.tag in TYPES]
        self.type = typed.tag
        text = typed.get("start")
        if text is None:
            self.start = None
        elif self.type == "Real":
            self.start = float(text)
        elif self.type == "Integer":
            self.start = int(text)
        elif self.type == "Boolean":
            assert text in ("true", "false"), f"{self.name}: start {text!r}"
            self.start = text == "true"
        else:
            self.start = text

    def __repr__(self):
        return f"{self.name} ({self.type} {self.vr}, {self.causality}, {self.variability})"

    def settable(self, mode):
        """Whether FMI 2.0 Co-Simulation allows fmi2Set of this variable in `mode`."""
        if self.variability == "constant":
            return False
        if mode in ("instantiated", "initialization"):
            return self.causality in ("input", "parameter") and self.start is not None
        if mode == "step complete":
            return self.causality == "input" or (
                self.causality == "parameter" and self.variability == "tunable")
        return False


def xml_variables(fmu):
    with zipfile.ZipFile(fmu) as archive:
        root = ET.fromstring(archive.read("modelDescription.xml"))
    return [Variable(e) for e in root.find("ModelVariables")]


@pytest.fixture(scope="module", params=["angle", "torque"])
def fmu(request):
    """(variables from the XML, unzipped folder, fmpy's model description) of one FMU."""
    path = {"angle": FMU_PATH, "torque": TORQUE_FMU}[request.param]
    assert path.is_file(), f"{path} missing (scripts/test-all.sh builds it)"
    directory = extract(str(path))
    return xml_variables(path), directory, read_model_description(str(path))


def session(fmu, mode):
    """A new instance brought to `mode` (Step Complete: after one step of 1 ms from the start
    values, at rest)."""
    _, directory, md = fmu
    s = Slave(directory, md)
    if mode == "instantiated":
        return s
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    if mode == "initialization":
        return s
    s.fmu.exitInitializationMode()
    s.fmu.doStep(0.0, H)
    if mode == "step complete":
        return s
    s.fmu.terminate()
    return s


def get(s, variable_type, vrs):
    function = {"Real": s.fmu.getReal, "Integer": s.fmu.getInteger,
                "Boolean": s.fmu.getBoolean, "String": s.fmu.getString}[variable_type]
    return list(function(list(vrs)))


def set_value(s, variable, value):
    function = {"Real": s.fmu.setReal, "Integer": s.fmu.setInteger,
                "Boolean": s.fmu.setBoolean}[variable.type]
    function([variable.vr], [value])


def other_value(variable, current):
    """A valid value different from `current` (a small change keeps the linkage valid)."""
    if variable.type == "Real":
        return current * 1.001 + 1e-6
    if variable.type == "Integer":
        if variable.name in ("model.level", "solver.integrator"):
            return (current + 1) % 3  # both take 0, 1 and 2
        return current + 1
    return not current


def test_the_table_covers_every_type_and_causality(fmu):
    variables, _, md = fmu
    assert len(variables) == len(md.modelVariables)
    assert {v.type for v in variables} == {"Real", "Integer", "Boolean"}
    assert {v.causality for v in variables} == {"input", "output", "parameter"}
    assert {v.variability for v in variables} == {"continuous", "discrete", "fixed", "tunable"}
    for variable_type in TYPES:
        vrs = [v.vr for v in variables if v.type == variable_type]
        assert len(vrs) == len(set(vrs)), f"{variable_type} value references not unique"
    for v in variables:
        assert (v.start is None) == (v.causality == "output"), v


@pytest.mark.parametrize("mode", ["initialization", "step complete", "terminated"])
def test_every_variable_answers_a_get(fmu, mode):
    """All of a type in one call and each alone give the same values, of their type."""
    variables, _, _ = fmu
    with session(fmu, mode) as s:
        for variable_type in ("Real", "Integer", "Boolean"):
            declared = [v for v in variables if v.type == variable_type]
            together = get(s, variable_type, [v.vr for v in declared])
            alone = [get(s, variable_type, [v.vr])[0] for v in declared]
            assert together == alone
            for v, value in zip(declared, together):
                if variable_type == "Real":
                    assert isinstance(value, float) and value == value, (v, value)
                    assert abs(value) < float("inf"), (v, value)
                elif variable_type == "Integer":
                    assert isinstance(value, int), (v, value)
                else:
                    assert value in (True, False, 0, 1), (v, value)
        assert get(s, "String", []) == []
        assert s.error_messages() == []


@pytest.mark.parametrize("variable_type", ["Real", "Integer", "Boolean", "String"])
def test_no_get_in_instantiated(fmu, variable_type):
    """FMI 2.0 Co-Simulation allows no fmi2Get* before fmi2EnterInitializationMode."""
    variables, _, _ = fmu
    vrs = [v.vr for v in variables if v.type == variable_type] or [0]
    with session(fmu, "instantiated") as s:
        with pytest.raises(FMICallException) as err:
            get(s, variable_type, vrs[:1])
        assert err.value.status == ERROR
        assert s.error_messages() == [f"fmi2Get{variable_type}: Illegal call sequence."]


def test_a_value_reference_answers_only_for_its_type(fmu):
    """A get of a value reference under a type that has no variable with it is refused
    (String: no variable at all)."""
    variables, _, _ = fmu
    by_type = {t: {v.vr for v in variables if v.type == t} for t in TYPES}
    for v in variables:
        for other in TYPES:
            if v.vr in by_type[other]:
                continue
            with session(fmu, "initialization") as s:
                with pytest.raises(FMICallException) as err:
                    get(s, other, [v.vr])
                assert err.value.status == ERROR
                messages = s.error_messages()
                assert len(messages) == 1 and messages[0].startswith(f"fmi2Get{other}: "), \
                    messages
                assert f"unknown value reference {v.vr}" in messages[0], messages


@pytest.mark.parametrize("mode", ["initialization", "step complete", "terminated"])
def test_start_values_are_reported(fmu, mode):
    """Nothing set: every variable with a start value reports it exactly (the XML's text
    parsed as its type), in Initialization Mode, after a step and after terminate."""
    variables, _, _ = fmu
    with session(fmu, mode) as s:
        for v in variables:
            if v.start is None:
                continue
            (value,) = get(s, v.type, [v.vr])
            if v.type == "Boolean":
                value = bool(value)
            assert value == v.start, f"{v}: reports {value!r}, XML start {v.start!r}"


@pytest.mark.parametrize("mode", MODES)
def test_settability_follows_causality_and_variability(fmu, mode):
    """In each state every variable FMI 2.0 lets be set takes a changed value (read back
    where a get is allowed: in Instantiated, after fmi2EnterInitializationMode) on one
    instance; every other set is refused with fmi2Error naming the variable, each on a new
    instance (fmi2Error ends an instance's run)."""
    variables, _, _ = fmu
    settable = [v for v in variables if v.settable(mode)]
    refused = [v for v in variables if not v.settable(mode)]
    assert refused, "every state refuses some set (the outputs)"
    if mode in ("instantiated", "initialization"):
        assert {v.causality for v in settable} == {"input", "parameter"}
    elif mode == "step complete":
        assert {v.variability for v in settable if v.causality == "parameter"} == {"tunable"}
    else:
        assert settable == []
    if settable:
        with session(fmu, mode) as s:
            wanted = {}
            for v in settable:
                current = v.start if mode == "instantiated" else get(s, v.type, [v.vr])[0]
                if v.type == "Boolean":
                    current = bool(current)
                wanted[v.name] = other_value(v, current)
                set_value(s, v, wanted[v.name])
            assert s.error_messages() == []
            if mode == "instantiated":
                s.fmu.setupExperiment(startTime=0.0)
                s.fmu.enterInitializationMode()
            for v in settable:
                (value,) = get(s, v.type, [v.vr])
                if v.type == "Boolean":
                    value = bool(value)
                assert value == wanted[v.name], f"{v}: set {wanted[v.name]!r}, reads {value!r}"
    for v in refused:
        with session(fmu, mode) as s:
            value = v.start if v.start is not None else (
                0.0 if v.type == "Real" else 0 if v.type == "Integer" else False)
            with pytest.raises(FMICallException) as err:
                set_value(s, v, value)
            assert err.value.status == ERROR, v
            messages = s.error_messages()
            assert len(messages) == 1, (v, messages)
            assert messages[0].startswith(f"fmi2Set{v.type}: "), messages
            if mode == "terminated":
                assert messages[0].endswith("Illegal call sequence."), messages
            else:
                assert f"variable {v.name} (vr {v.vr})" in messages[0], messages
