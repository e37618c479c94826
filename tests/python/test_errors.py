"""Bad use: every misuse returns fmi2Error (fmpy raises FMICallException; a failed
fmi2Instantiate returns NULL and fmpy raises "Failed to instantiate model"), logs a message
that names the function and what is wrong (logged whether or not loggingOn is set), and the
process survives: the instance can still be read, reset, reinitialized and freed."""
import ctypes
import json
import math
import shutil

import numpy as np
import pytest

from conftest import LOG, OMEGA, FMICallException, Slave, scaled_material, unique_name

NAN, INF = float("nan"), float("inf")


def assert_error(s, call, function, *fragments, exact=None):
    """`call` fails with fmi2Error and logs exactly one error message naming `function`
    and containing every fragment."""
    before = len(s.error_messages())
    with pytest.raises(FMICallException) as err:
        call()
    assert err.value.function == function
    assert err.value.status == 3  # fmi2Error, not fmi2Fatal: the instance can be reset
    new = s.error_messages()[before:]
    assert len(new) == 1, new
    message = new[0]
    assert message.startswith(function + ": "), message
    for fragment in fragments:
        assert fragment in message, message
    if exact is not None:
        assert message == exact
    errors = [(st, cat) for st, cat, _ in s.messages() if st >= 3]
    assert errors[-1] == (3, "logStatusError")
    return message


def assert_survives(s):
    """After the error: getters still answer, fmi2Reset returns the instance to its start,
    and it initializes and steps again like a new one."""
    assert len(s.fmu.getReal(list(range(24)))) == 24
    s.reset()
    s.initialize(speed=OMEGA)
    for _ in range(10):
        s.step(2.5e-4, OMEGA * s.t, OMEGA)
    assert abs(s.get(["rocker.midspan.stress"])[0]) > 1e6
    assert s.get(["mesh.dofs"]) == [18]


@pytest.fixture
def fresh(unzipdir, md):
    instances = []

    def make(initialized=True):
        s = Slave(unzipdir, md)  # loggingOn = false: errors are logged all the same
        instances.append(s)
        if initialized:
            s.initialize(speed=OMEGA)
        return s

    yield make
    for s in instances:
        s.free()


# --------------------------------------------------------------------------------------
# Call sequence
# --------------------------------------------------------------------------------------


def test_do_step_before_initialization(fresh):
    s = fresh(initialized=False)
    assert_error(s, lambda: s.fmu.doStep(0.0, 1e-3), "fmi2DoStep",
                 exact="fmi2DoStep: Illegal call sequence.")
    assert_survives(s)


def test_do_step_in_initialization_mode(fresh):
    s = fresh(initialized=False)
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    assert_error(s, lambda: s.fmu.doStep(0.0, 1e-3), "fmi2DoStep",
                 exact="fmi2DoStep: Illegal call sequence.")
    assert_survives(s)


def test_get_real_before_initialization(fresh):
    s = fresh(initialized=False)
    assert_error(s, lambda: s.fmu.getReal([s.vr("crank.torque")]), "fmi2GetReal",
                 exact="fmi2GetReal: Illegal call sequence.")
    assert_survives(s)


def test_setup_experiment_after_initialization(fresh):
    s = fresh()
    assert_error(s, lambda: s.fmu.setupExperiment(startTime=0.0), "fmi2SetupExperiment",
                 exact="fmi2SetupExperiment: Illegal call sequence.")
    assert_survives(s)


def test_after_an_error_only_reset_or_a_saved_state_continue(fresh):
    """fmi2Error leaves the instance in the error state: a step is refused until
    fmi2Reset (or fmi2SetFMUstate)."""
    s = fresh()
    assert_error(s, lambda: s.fmu.doStep(0.0, -1.0), "fmi2DoStep")
    assert_error(s, lambda: s.fmu.doStep(0.0, 1e-3), "fmi2DoStep",
                 exact="fmi2DoStep: Illegal call sequence.")
    assert_survives(s)


def test_step_past_the_stop_time(fresh):
    s = fresh(initialized=False)
    s.fmu.setupExperiment(startTime=0.0, stopTime=0.01)
    s.fmu.enterInitializationMode()
    s.fmu.exitInitializationMode()
    for i in range(2):
        s.step(5e-3, 0.0, 0.0)
    assert_error(s, lambda: s.step(5e-3, 0.0, 0.0), "fmi2DoStep",
                 "ends at 0.015, after the stop time 0.01")
    assert_survives(s)


def test_stop_time_before_start_time(fresh):
    s = fresh(initialized=False)
    assert_error(s, lambda: s.fmu.setupExperiment(startTime=1.0, stopTime=0.5),
                 "fmi2SetupExperiment", "stopTime = 0.5", "startTime = 1.0")
    assert_survives(s)


# --------------------------------------------------------------------------------------
# Variables
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("call, function, fragment", [
    (lambda s: s.fmu.getReal([999]), "fmi2GetReal", "unknown value reference 999"),
    (lambda s: s.fmu.setReal([12345], [1.0]), "fmi2SetReal", "unknown value reference 12345"),
    (lambda s: s.fmu.getInteger([0]), "fmi2GetInteger", "unknown value reference 0"),
    (lambda s: s.fmu.getBoolean([3]), "fmi2GetBoolean", "unknown value reference 3"),
    (lambda s: s.fmu.getString([0]), "fmi2GetString", "unknown value reference 0"),
], ids=["getReal", "setReal", "getInteger of a Real", "getBoolean of a Real", "getString"])
def test_unknown_value_reference(fresh, call, function, fragment):
    s = fresh()
    assert_error(s, lambda: call(s), function, fragment)
    assert_survives(s)


@pytest.mark.parametrize("name, value", [
    ("material.E", 1e11),
    ("crank.length", 0.3),
    ("solver.max_step", 1e-5),
    ("mesh.elements_per_link", 2),
    ("init.steady_state", True),
])
def test_setting_a_fixed_parameter_after_initialization(fresh, name, value):
    s = fresh()
    vr = s.vr(name)
    message = assert_error(s, lambda: s.set({name: value}),
                           {"Real": "fmi2SetReal", "Integer": "fmi2SetInteger",
                            "Boolean": "fmi2SetBoolean"}[s.vars[name].type],
                           f"variable {name} (vr {vr})", "variability fixed",
                           "cannot be set in state StepComplete")
    assert "causality parameter" in message
    assert_survives(s)


def test_setting_an_output(fresh):
    s = fresh()
    assert_error(s, lambda: s.set({"crank.torque": 1.0}), "fmi2SetReal",
                 "variable crank.torque (vr 3) with causality output")
    assert_survives(s)


def test_tunable_parameter_can_be_set_after_initialization(fresh):
    s = fresh()
    s.set({"damping.beta": 2e-4, "damping.alpha": 1.0})
    assert s.get(["damping.beta", "damping.alpha"]) == [2e-4, 1.0]
    assert s.error_messages() == []


@pytest.mark.parametrize("value, shown", [(NAN, "NaN"), (INF, "inf"), (-INF, "-inf")])
@pytest.mark.parametrize("name, vr", [("crank.angle", 0), ("crank.speed", 1),
                                      ("crank.acceleration", 2)])
def test_non_finite_input(fresh, name, vr, value, shown):
    s = fresh()
    assert_error(s, lambda: s.set({name: value}), "fmi2SetReal",
                 exact=f"fmi2SetReal: value {shown} for variable {name} (vr {vr}) is not a "
                       "finite number.")
    assert_survives(s)


def test_non_finite_input_derivative(fresh):
    s = fresh()
    with pytest.raises(FMICallException):
        s.fmu.setRealInputDerivatives([0], [1], [NAN])
    assert any("NaN" in m for m in s.error_messages())
    assert_survives(s)


@pytest.mark.parametrize("h, shown", [(0.0, "0.0"), (-1e-3, "-0.001"), (NAN, "NaN"),
                                      (INF, "inf")])
def test_non_positive_or_non_finite_step_size(fresh, h, shown):
    s = fresh()
    assert_error(s, lambda: s.fmu.doStep(0.0, h), "fmi2DoStep",
                 exact=f"fmi2DoStep: communication step size must be finite and > 0 but was "
                       f"{shown}.")
    assert_survives(s)


@pytest.mark.parametrize("point", [0.5, -1e-3, 1e-3])
def test_wrong_communication_point(fresh, point):
    s = fresh()
    assert_error(s, lambda: s.fmu.doStep(point, 1e-3), "fmi2DoStep",
                 exact=f"fmi2DoStep: currentCommunicationPoint = {point} is not the time of "
                       "the instance, 0.0.")
    assert_survives(s)


def test_wrong_communication_point_after_steps(fresh):
    s = fresh()
    for _ in range(4):
        s.step(2.5e-4, OMEGA * s.t, OMEGA)
    assert_error(s, lambda: s.fmu.doStep(0.0, 2.5e-4), "fmi2DoStep",
                 "currentCommunicationPoint = 0.0", f"the instance, {s.t!r}")


# --------------------------------------------------------------------------------------
# Parameter values
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("name, value, shown, rule", [
    ("crank.length", 0.0, "0", "greater than zero"),
    ("coupler.length", -0.3, "-0.3", "greater than zero"),
    ("material.E", NAN, None, "not a finite number"),
    ("material.rho", 0.0, "0", "greater than zero"),
    ("section.height", 0.0, "0", "greater than zero"),
    ("solver.max_step", -1.0, "-1", "greater than zero"),
    ("flywheel.inertia", -1.0, "-1", "zero or greater"),
    ("damping.beta", -1.0, "-1", "zero or greater"),
    ("mesh.elements_per_link", 0, "0", "between 1 and 512"),
])
def test_invalid_parameter_value_in_initialization_mode(fresh, name, value, shown, rule):
    s = fresh(initialized=False)
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    function = "fmi2SetInteger" if s.vars[name].type == "Integer" else "fmi2SetReal"
    fragments = [name, rule] + ([f"{name} = {shown} is invalid"] if shown else [])
    assert_error(s, lambda: s.set({name: value}), function, *fragments)
    assert_survives(s)


@pytest.mark.parametrize("params", [{"coupler.length": 0.1}, {"ground.length": 2.2}],
                         ids=["coupler 0.1 m", "ground 2.2 m"])
def test_linkage_that_cannot_be_assembled(fresh, params):
    """Valid numbers, impossible linkage: exitInitializationMode fails and says so."""
    s = fresh(initialized=False)
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    s.set(params)
    assert_error(s, s.fmu.exitInitializationMode, "fmi2ExitInitializationMode",
                 "the linkage cannot be assembled at crank angle 0 rad",
                 "loop-closure residual")
    assert_survives(s)


def test_linkage_that_locks_during_the_revolution_is_refused_at_initialization(fresh):
    """Ground 1.2 m, crank 0.6 m: assembled at 0 rad, but B moves out of reach of C at
    2.35 rad (|BD| = coupler + rocker): exitInitializationMode fails, naming the crank angle
    of the dead point, instead of a step there."""
    s = fresh(initialized=False)
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    s.set({"ground.length": 1.2, "crank.length": 0.6})
    message = assert_error(s, s.fmu.exitInitializationMode, "fmi2ExitInitializationMode",
                           "the linkage locks at crank angle 2.34", "toggle position",
                           "the crank must be able to turn a whole revolution")
    toggle = math.acos((0.6 ** 2 + 1.2 ** 2 - (0.9144 + 0.762) ** 2) / (2 * 0.6 * 1.2))
    assert float(message.split("crank angle ")[1].split(" ")[0]) == pytest.approx(toggle, abs=0.01)
    assert_survives(s)


# --------------------------------------------------------------------------------------
# Instantiation
# --------------------------------------------------------------------------------------


def instantiation_error(unzipdir, md, **kwargs):
    name = unique_name("bad")
    s = Slave(unzipdir, md, name=name, instantiate=False, **kwargs)
    with pytest.raises(Exception, match="Failed to instantiate model"):
        s.fmu.instantiate(callbacks=LOG.callbacks)
    s.fmu.freeLibrary()
    errors = [m for st, _, m in LOG.messages(name) if st >= 3]
    assert len(errors) == 1
    assert errors[0].startswith("fmi2Instantiate: ")
    return errors[0], [m for st, _, m in LOG.messages(name) if st == 1]


def test_guid_mismatch(unzipdir, md):
    wrong = "{00000000-0000-0000-0000-000000000000}"
    message, _ = instantiation_error(unzipdir, md, guid=wrong)
    assert f"GUID mismatch: the importer passed {wrong}" in message
    assert md.guid in message
    assert str(unzipdir / "resources") in message


def test_guid_mismatch_after_the_mechanism_was_replaced(unzipdir, md, engine, tmp_path):
    """The GUID is derived from the mechanism: an FMU whose resources/mechanism.json was
    swapped (E x2) refuses to instantiate with the GUID of its modelDescription."""
    copy = tmp_path / "tampered"
    shutil.copytree(unzipdir, copy)
    (copy / "resources" / "mechanism.json").write_text(
        json.dumps(engine.mechanism(scaled_material(2))))
    message, _ = instantiation_error(copy, md)
    assert f"GUID mismatch: the importer passed {md.guid}" in message


def test_missing_resources_folder(unzipdir, md, tmp_path):
    """fmpy passes <unzipdir>/resources; an unzip directory without it is refused."""
    bogus = tmp_path / "no-resources"
    shutil.copytree(unzipdir / "binaries", bogus / "binaries")
    message, _ = instantiation_error(bogus, md)
    assert message == (f"fmi2Instantiate: the resource location {bogus / 'resources'} is "
                       "not a folder")


def test_resources_folder_without_the_mechanism(unzipdir, md, tmp_path):
    bogus = tmp_path / "empty-resources"
    shutil.copytree(unzipdir / "binaries", bogus / "binaries")
    (bogus / "resources").mkdir()
    message, _ = instantiation_error(bogus, md)
    assert "cannot read the mechanism description" in message
    assert str(bogus / "resources" / "mechanism.json") in message


def test_invalid_mechanism_json(unzipdir, md, tmp_path):
    bogus = tmp_path / "bad-json"
    shutil.copytree(unzipdir, bogus)
    (bogus / "resources" / "mechanism.json").write_text('{"name": 3')
    message, _ = instantiation_error(bogus, md)
    assert "mechanism.json: mechanism JSON is invalid" in message


@pytest.mark.parametrize("location, warning", [
    (b"http://example.com/resources", "only file URIs"),
    (b"file:relative/resources", "a file URI needs an absolute path"),
    (b"", None),
    (None, None),
], ids=["http", "relative", "empty", "NULL"])
def test_unusable_resource_location(unzipdir, md, location, warning):
    """Calls fmi2Instantiate directly with a bogus fmuResourceLocation: NULL, and the log
    says the resource location is needed (after a warning about the bad URI)."""
    name = unique_name("loc")
    s = Slave(unzipdir, md, name=name, instantiate=False)
    component = s.fmu.fmi2Instantiate(name.encode(), 1, md.guid.encode(), location,
                                      ctypes.byref(LOG.callbacks), 0, 0)
    assert component is None
    s.fmu.freeLibrary()
    messages = LOG.messages(name)
    errors = [m for st, _, m in messages if st == 3]
    assert errors == ["fmi2Instantiate: no resource location was given: the FMU's resources/ "
                      "folder holds the mechanism description"]
    warnings = [m for st, _, m in messages if st == 1]
    if warning:
        assert len(warnings) == 1 and warning in warnings[0]
        assert location.decode() in warnings[0]
    else:
        assert warnings == []


@pytest.mark.parametrize("name, fmu_type, guid, fragment", [
    ("me", 0, None, "Co-Simulation only; fmuType = fmi2ModelExchange is not supported"),
    ("type7", 7, None, "fmuType = 7 is neither"),
    ("", 1, None, "instanceName must not be empty"),
    (None, 1, None, "Invalid argument instanceName = NULL"),
    ("noguid", 1, b"", "GUID mismatch"),
    ("printf %s%n%d", 1, b"{%s%n%x}", "GUID mismatch: the importer passed {%s%n%x}"),
], ids=["model exchange", "fmuType 7", "empty name", "NULL name", "empty GUID",
        "printf directives"])
def test_bad_instantiate_arguments(unzipdir, md, name, fmu_type, guid, fragment):
    """Format directives in names are logged literally (the FMU passes "%s")."""
    s = Slave(unzipdir, md, instantiate=False)
    component = s.fmu.fmi2Instantiate(None if name is None else name.encode(), fmu_type,
                                      md.guid.encode() if guid is None else guid,
                                      (unzipdir / "resources").as_uri().encode(),
                                      ctypes.byref(LOG.callbacks), 0, 0)
    assert component is None
    s.fmu.freeLibrary()
    logged = LOG.messages(name or "")
    assert any(st == 3 and fragment in m for st, _, m in logged), logged


def test_unknown_log_category(fresh):
    s = fresh()
    assert_error(s, lambda: s.fmu.setDebugLogging(True, ["logNothing"]), "fmi2SetDebugLogging",
                 'unknown log category "logNothing"', "logStatusError", "logAll")
    assert_survives(s)


def test_debug_logging_categories(unzipdir, md):
    """loggingOn: logEvents tells what the initial state is, logAll every call."""
    with Slave(unzipdir, md, logging_on=True) as s:
        s.initialize(speed=OMEGA)
        s.step(1e-3, 0.0, OMEGA)
        by_category = {}
        for _, category, message in s.messages():
            by_category.setdefault(category, []).append(message)
    assert any(m.startswith("fmi2DoStep(currentCommunicationPoint = 0.0, "
                            "communicationStepSize = 0.001") for m in by_category["logAll"])
    assert any("model built: 3 links, 18 elastic dofs" in m for m in by_category["logEvents"])
    assert any(m.startswith("initial state: kineto-static deflection") for m in
               by_category["logEvents"])
    with Slave(unzipdir, md) as quiet:
        quiet.initialize(speed=OMEGA)
        quiet.step(1e-3, 0.0, OMEGA)
        assert quiet.messages() == []


# --------------------------------------------------------------------------------------
# States and other capabilities
# --------------------------------------------------------------------------------------


def test_corrupted_state_blob(fresh):
    s = fresh()
    blob = bytearray(s.fmu.serializeFMUstate(s.fmu.getFMUstate()))
    blob[len(blob) // 2] ^= 0xFF
    assert_error(s, lambda: s.fmu.deSerializeFMUstate(bytes(blob)), "fmi2DeSerializeFMUstate",
                 "the serialized FMU state is corrupted: the checksum does not match")
    assert_survives(s)


def test_null_state(fresh):
    s = fresh()
    assert_error(s, lambda: s.fmu.setFMUstate(ctypes.c_void_p(None)), "fmi2SetFMUstate",
                 "Invalid argument FMUstate = NULL")
    assert_survives(s)


@pytest.mark.parametrize("call, function, fragment", [
    (lambda s: s.fmu.getRealOutputDerivatives([3], [1]), "fmi2GetRealOutputDerivatives",
     'maxOutputDerivativeOrder="0"'),
], ids=["output derivatives"])
def test_capabilities_the_fmu_does_not_have(fresh, call, function, fragment):
    s = fresh()
    assert_error(s, lambda: call(s), function, fragment)
    assert_survives(s)


def test_the_process_survives_all_of_it(fresh):
    """After all the failures of this module, a new instance still reproduces the
    benchmark's first steps exactly like an undisturbed one."""
    a, b = fresh(), fresh()
    for s in (a, b):
        for _ in range(40):
            s.step(2.5e-4, OMEGA * s.t, OMEGA)
    assert np.array_equal(a.fmu.getReal(list(range(24))), b.fmu.getReal(list(range(24))))


@pytest.mark.parametrize("call, function, fragment", [
    (lambda s: s.fmu.getStatus(0), "fmi2GetStatus", "fmi2DoStepStatus has no value"),
    (lambda s: s.fmu.getStatus(1), "fmi2GetStatus", "fmi2PendingStatus has no value"),
    (lambda s: s.fmu.getStringStatus(1), "fmi2GetStringStatus", "fmi2PendingStatus has no value"),
    (lambda s: s.fmu.getIntegerStatus(0), "fmi2GetIntegerStatus", "not an Integer status"),
], ids=["DoStepStatus", "PendingStatus", "String PendingStatus", "Integer status"])
def test_status_without_a_value_is_discarded_with_the_reason(fresh, call, function, fragment):
    """fmi2Get*Status of a status this synchronous FMU never has: fmi2Discard, and the
    reason is logged (logStatusWarning, always logged); the instance is not harmed."""
    s = fresh()
    with pytest.raises(FMICallException) as err:
        call(s)
    assert err.value.function == function and err.value.status == 2
    warnings = [(st, cat, m) for st, cat, m in s.messages() if st == 2]
    assert len(warnings) == 1
    assert warnings[0][1] == "logStatusWarning"
    assert warnings[0][2].startswith(function + ": ") and fragment in warnings[0][2]
    s.step(1e-3, 0.0, OMEGA)  # not an error: the instance steps on


def test_status_with_a_value(fresh):
    s = fresh()
    for _ in range(4):
        s.step(2.5e-4, OMEGA * s.t, OMEGA)
    assert s.fmu.getRealStatus(2) == pytest.approx(1e-3)  # fmi2LastSuccessfulTime
    assert s.fmu.getBooleanStatus(3) is False  # fmi2Terminated: the FMU never asks to stop
    assert s.error_messages() == []


def test_cancel_step(fresh):
    """fmi2CancelStep: fmi2DoStep never returns fmi2Pending, so there is nothing to cancel:
    fmi2Error with one message saying so."""
    s = fresh()
    assert_error(s, s.fmu.cancelStep, "fmi2CancelStep", "never a step to cancel")
    assert_survives(s)
