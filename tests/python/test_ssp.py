"""SSP 1.0 packages (`ked export --ssp`) of both drives: schema-valid against the SSP 1.0
schemas fmpy ships, their connectors and parameter set consistent with the FMU's model
description, and loaded and run by libcosim (libcosimpy) with outputs equal, bit for bit, to
fmpy's run of the same FMU with the same calls; a value changed in the `.ssv` changes the
run as the same value given to fmpy does.

libcosim counts time in integer nanoseconds: its communication points are t_k = k h and its
step sizes t_{k+1} - t_k in doubles, which the fmpy run reproduces to compare bit for bit."""
import math
import os
import shutil
import zipfile

import numpy as np
import pytest
from lxml import etree

import fmpy
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from conftest import run_ked

from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimManipulator import CosimManipulator
from libcosimpy.CosimObserver import CosimObserver

SSP_SCHEMAS = os.path.join(os.path.dirname(fmpy.__file__), "ssp", "schema")
NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
}
IDENTIFIERS = {"angle": "FourBarKED", "torque": "FourBarKED_Torque"}
H_NS = 1_000_000  # communication step [ns] = 1 ms
STEPS = 60
OMEGA = 600.0 * 2.0 * math.pi / 60.0
ANGLE0 = 0.5  # crank angle at t = 0 in the angle-driven runs [rad]
TORQUE = 20.0  # constant input torque of the torque-driven runs [N m]
OUTPUTS = ["crank.torque", "crank.angle", "crank.speed", "crank.acceleration",
           "rocker.midspan.stress", "coupler.midspan.deflection", "energy.kinetic"]


@pytest.fixture(scope="module")
def packages(tmp_path_factory):
    """The SSP package and the FMU of each drive, exported by `ked export`."""
    out = tmp_path_factory.mktemp("ssp")
    paths = {}
    for drive in IDENTIFIERS:
        ssp, fmu = out / f"{drive}.ssp", out / f"{drive}.fmu"
        run_ked("export", "--drive", drive, "--ssp", ssp, "-o", fmu)
        paths[drive] = ssp, fmu
    return paths


def schema(name):
    return etree.XMLSchema(etree.parse(os.path.join(SSP_SCHEMAS, name)))


def with_parameters(ssp, target, values):
    """A copy of the package `ssp` at `target` whose `.ssv` has `values` ({name: value})."""
    with zipfile.ZipFile(ssp) as source, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as z:
        for item in source.infolist():
            data = source.read(item.filename)
            if item.filename.endswith(".ssv"):
                root = etree.fromstring(data)
                for name, value in values.items():
                    (element,) = root.xpath(f"ssv:Parameters/ssv:Parameter[@name='{name}']/ssv:Real",
                                            namespaces=NS)
                    element.set("value", repr(float(value)))
                data = etree.tostring(root, xml_declaration=True, encoding="UTF-8")
            z.writestr(item, data)
    return target


def libcosim_run(ssp, drive):
    """Outputs after each of STEPS steps of libcosim's run of `ssp` [STEPS x len(OUTPUTS)]."""
    log_output_level(CosimLogLevel.ERROR)
    execution = CosimExecution.from_ssp_file(str(ssp), step_size=H_NS)
    assert execution.num_slaves() == 1
    refs = {v.name.decode(): v.reference for v in execution.slave_variables(0)}
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    override = CosimManipulator.create_override()
    execution.add_manipulator(override)
    if drive == "torque":
        execution.real_initial_value(0, refs["crank.torque"], TORQUE)
    else:
        execution.real_initial_value(0, refs["crank.angle"], ANGLE0)
        execution.real_initial_value(0, refs["crank.speed"], OMEGA)
    rows = []
    for k in range(STEPS):
        if drive == "angle" and k > 0:
            override.slave_real_values(0, [refs["crank.angle"]], [ANGLE0 + OMEGA * k * H_NS / 1e9])
        assert execution.step(1)
        rows.append(observer.last_real_values(0, [refs[n] for n in OUTPUTS]))
    return np.array(rows)


def fmpy_run(fmu, drive, tmp_path, parameters=None):
    """The same run as `libcosim_run` through fmpy, with `parameters` set before
    initialization."""
    md = read_model_description(fmu)
    directory = extract(fmu, unzipdir=str(tmp_path / f"unzipped-{drive}"))
    refs = {v.name: v.valueReference for v in md.modelVariables}
    slave = FMU2Slave(guid=md.guid, unzipDirectory=directory,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=drive)
    slave.instantiate()
    try:
        slave.setupExperiment(startTime=0.0)
        for name, value in (parameters or {}).items():
            slave.setReal([refs[name]], [value])
        if drive == "torque":
            slave.setReal([refs["crank.torque"]], [TORQUE])
        else:
            slave.setReal([refs["crank.angle"], refs["crank.speed"]], [ANGLE0, OMEGA])
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        rows = []
        for k in range(STEPS):
            t, t_next = k * H_NS / 1e9, (k + 1) * H_NS / 1e9
            if drive == "angle" and k > 0:
                slave.setReal([refs["crank.angle"]], [ANGLE0 + OMEGA * k * H_NS / 1e9])
            slave.doStep(t, t_next - t)
            rows.append(slave.getReal([refs[n] for n in OUTPUTS]))
        slave.terminate()
    finally:
        slave.freeInstance()
    shutil.rmtree(directory, ignore_errors=True)
    return np.array(rows)


@pytest.mark.parametrize("drive", IDENTIFIERS)
def test_package_is_schema_valid_and_matches_the_fmu(packages, drive, tmp_path):
    ssp, fmu = packages[drive]
    identifier = IDENTIFIERS[drive]
    with zipfile.ZipFile(ssp) as z:
        names = set(z.namelist())
        assert names == {"SystemStructure.ssd", f"resources/{identifier}.fmu",
                         f"resources/{identifier}.ssv"}
        ssd = etree.fromstring(z.read("SystemStructure.ssd"))
        ssv = etree.fromstring(z.read(f"resources/{identifier}.ssv"))
        packed = tmp_path / "packed.fmu"
        packed.write_bytes(z.read(f"resources/{identifier}.fmu"))
    for document, xsd in [(ssd, "SystemStructureDescription.xsd"),
                          (ssv, "SystemStructureParameterValues.xsd")]:
        validator = schema(xsd)
        assert validator.validate(document), validator.error_log
    assert ssd.get("version") == "1.0" and ssv.get("version") == "1.0"
    # The packed FMU is the one `ked export -o` writes (same description and binary).
    with zipfile.ZipFile(packed) as a, zipfile.ZipFile(fmu) as b:
        assert sorted(a.namelist()) == sorted(b.namelist())
        for name in a.namelist():
            assert a.read(name) == b.read(name), name
    md = read_model_description(packed)
    (component,) = ssd.xpath("ssd:System/ssd:Elements/ssd:Component", namespaces=NS)
    assert component.get("source") == f"resources/{identifier}.fmu"
    assert component.get("name") == identifier
    # One connector per input, output and parameter, of its causality, type and unit.
    connectors = {c.get("name"): c for c in component.xpath("ssd:Connectors/ssd:Connector",
                                                            namespaces=NS)}
    interface = [v for v in md.modelVariables
                 if v.causality in ("input", "output", "parameter", "calculatedParameter")]
    assert sorted(connectors) == sorted(v.name for v in interface)
    units = {u.get("name") for u in ssd.xpath("ssd:Units/ssc:Unit", namespaces=NS)}
    for v in interface:
        c = connectors[v.name]
        assert c.get("kind") == v.causality, v.name
        (ty,) = c.xpath("ssc:*", namespaces=NS)
        assert etree.QName(ty).localname == v.type, v.name
        assert ty.get("unit") == v.unit, v.name
        if v.unit:
            assert v.unit in units, v.unit
    # The parameter binding names the .ssv, which holds every parameter at its start value.
    (binding,) = component.xpath("ssd:ParameterBindings/ssd:ParameterBinding", namespaces=NS)
    assert binding.get("source") == f"resources/{identifier}.ssv"
    parameters = {p.get("name"): p for p in ssv.xpath("ssv:Parameters/ssv:Parameter",
                                                      namespaces=NS)}
    declared = [v for v in md.modelVariables if v.causality == "parameter"]
    assert sorted(parameters) == sorted(v.name for v in declared)
    assert len(declared) >= 15
    ssv_units = {u.get("name") for u in ssv.xpath("ssv:Units/ssc:Unit", namespaces=NS)}
    for v in declared:
        (value,) = parameters[v.name].xpath("ssv:*", namespaces=NS)
        assert etree.QName(value).localname == v.type, v.name
        if v.type == "Real":
            assert float(value.get("value")) == float(v.start), v.name
            assert value.get("unit") == v.unit, v.name
            assert v.unit is None or v.unit in ssv_units
        elif v.type == "Integer":
            assert int(value.get("value")) == int(v.start), v.name
        elif v.type == "Boolean":
            assert value.get("value") == str(v.start).lower(), v.name


@pytest.mark.parametrize("drive", IDENTIFIERS)
def test_libcosim_runs_the_package_as_fmpy_runs_the_fmu(packages, drive, tmp_path):
    ssp, fmu = packages[drive]
    cosim = libcosim_run(ssp, drive)
    reference = fmpy_run(fmu, drive, tmp_path)
    assert np.all(np.isfinite(cosim))
    # The mechanism moves: the crank turns, the rocker's stress varies, energy builds up.
    assert np.ptp(cosim[:, OUTPUTS.index("crank.angle")]) > 0.1
    assert np.ptp(cosim[:, OUTPUTS.index("rocker.midspan.stress")]) > 1e4
    assert cosim[-1, OUTPUTS.index("energy.kinetic")] > 0.1
    np.testing.assert_array_equal(cosim, reference)


@pytest.mark.parametrize("drive", IDENTIFIERS)
def test_a_value_changed_in_the_parameter_set_changes_the_run(packages, drive, tmp_path):
    ssp, fmu = packages[drive]
    changed = {"flywheel.inertia": 4 * 0.08065, "damping.beta": 1.4e-3}
    if drive == "torque":
        changed["crank.speed0"] = OMEGA
    edited = with_parameters(ssp, tmp_path / "edited.ssp", changed)
    cosim = libcosim_run(edited, drive)
    # Equal to fmpy's run with the same values, and unlike the run of the unedited set.
    np.testing.assert_array_equal(cosim, fmpy_run(fmu, drive, tmp_path, changed))
    default = libcosim_run(ssp, drive)
    torque_or_speed = OUTPUTS.index("crank.torque" if drive == "angle" else "crank.speed")
    difference = np.max(np.abs(cosim[:, torque_or_speed] - default[:, torque_or_speed]))
    assert difference > 0.1 * np.max(np.abs(default[:, torque_or_speed])), difference
