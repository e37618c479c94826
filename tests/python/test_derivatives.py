"""Direct feedthrough and directional derivatives through fmpy (``FMU2Slave.
getDirectionalDerivative``) on both FMUs: fmpy reads the ModelStructure dependencies, every
declared output/input pair of the angle-driven FMU's crank angle, speed and acceleration and of
the torque-driven FMU's torque agrees with central differences of the outputs through
setReal/getReal at the communication point (the crank angle's of fourth order), at the three
model levels for the crank angle, and bad calls are refused with a clear message.

FMUs from the environment: ``KED_FMU`` (angle-driven) and ``KED_FMU_TORQUE`` (torque-driven).
"""
import os
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.fmi2 import FMU2Slave
from fmpy.model_description import read_model_description

from conftest import LOG, OMEGA, unique_name

REPO = Path(__file__).resolve().parents[2]
FMU_ANGLE = Path(os.environ.get("KED_FMU", REPO / "out" / "FourBarKED.fmu"))
FMU_TORQUE = Path(os.environ.get("KED_FMU_TORQUE", REPO / "out" / "FourBarKED_Torque.fmu"))


class Instance:
    def __init__(self, path, tmp):
        if not path.is_file():
            pytest.fail(f"no FMU at {path} (see scripts/test-all.sh)")
        self.md = read_model_description(str(path), validate=True)
        unzipdir = fmpy.extract(str(path), str(tmp))
        self.name = unique_name("derivatives")
        self.fmu = FMU2Slave(guid=self.md.guid,
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             unzipDirectory=unzipdir, instanceName=self.name)
        self.fmu.instantiate(callbacks=LOG.callbacks)
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.t = 0.0

    def vr(self, name):
        return self.vars[name].valueReference

    def initialize(self, values):
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        for name, value in values.items():
            self.fmu.setReal([self.vr(name)], [value])
        self.fmu.exitInitializationMode()

    def step(self, h):
        self.fmu.doStep(self.t, h)
        self.t += h

    def errors(self):
        return [m for status, _, m in LOG.messages(self.name) if status >= 3]


def dependencies(md):
    """{output name: [input names]} from fmpy's reading of ModelStructure/Outputs."""
    return {u.variable.name: [d.name for d in (u.dependencies or [])] for u in md.outputs}


def check_pairs(inst, known_names, h_rel=1e-3, level=1):
    """Every output's column in each of `known_names` against central differences through
    setReal/getReal (fourth order in the crank angle); `level` the instance's model.level.
    The number of dependent pairs checked."""
    relative = 2e-6 if level == 2 else 2e-8
    deps = dependencies(inst.md)
    outputs = [n for n in deps if inst.vars[n].type == "Real"]
    out_vrs = [inst.vr(n) for n in outputs]
    checked = 0
    for known in known_names:
        vr = inst.vr(known)
        value = inst.fmu.getReal([vr])[0]
        values = np.array(inst.fmu.getReal(out_vrs))
        exact = np.array(inst.fmu.getDirectionalDerivative(out_vrs, [vr], [1.0]))
        h = h_rel * max(abs(value), 1.0)

        def at(v):
            inst.fmu.setReal([vr], [v])
            return np.array(inst.fmu.getReal(out_vrs))

        plus, minus = at(value + h), at(value - h)
        angle = known == "crank.angle"
        if angle:
            # Not polynomial in the angle: fourth order, h^4 f^(5) / 30.
            plus2, minus2 = at(value + 2 * h), at(value - 2 * h)
            fd = (minus2 - 8 * minus + 8 * plus - plus2) / (12 * h)
        else:
            fd = (plus - minus) / (2 * h)
        inst.fmu.setReal([vr], [value])
        if angle:
            # |stress| of the larger fibre has kinks where the fibres cross: its derivative
            # is the larger fibre's with its sign.
            for i, name in enumerate(outputs):
                if name.endswith(".stress_max_abs"):
                    probe = name[: -len(".stress_max_abs")]
                    fibres = [outputs.index(f"{probe}.stress_{s}_y") for s in ("minus", "plus")]
                    k = max(fibres, key=lambda j: abs(values[j]))
                    fd[i] = np.sign(values[k]) * fd[k]
        # Each output's own size over the step: the scale of its round-off (an output in
        # metres is held to its own, not to the stresses').
        scale = np.maximum(np.abs(plus), np.abs(minus)) / h
        for i, name in enumerate(outputs):
            if known in deps[name]:
                checked += 1
                if angle:
                    # The extrapolated column against fourth-order differences: within 2e-8
                    # of the output's size per radian (2e-6 at the exact level, whose
                    # internal forces carry more round-off), as tests/fmi_derivatives.rs.
                    size = max(abs(exact[i]), abs(values[i]))
                    bound = relative * size + 1e-13 * scale[i]
                else:
                    bound = 1e-6 * abs(exact[i]) + 1e-10 * scale[i]
                assert abs(exact[i] - fd[i]) <= bound, (
                    f"d {name} / d {known}: {exact[i]} against {fd[i]}")
            else:
                assert exact[i] == 0.0 and abs(fd[i]) <= 1e-12 * scale[i], (name, known)
    return checked


def test_angle_fmu_derivatives_match_differences(tmp_path):
    inst = Instance(FMU_ANGLE, tmp_path)
    try:
        inst.initialize({"crank.speed": OMEGA})
        for _ in range(10):
            inst.step(1e-3)
        speed = inst.fmu.getReal([inst.vr("crank.speed")])[0]
        inst.fmu.setReal([inst.vr("crank.speed"), inst.vr("crank.acceleration")],
                         [1.01 * speed, 80.0])
        deps = dependencies(inst.md)
        assert deps["crank.torque"] == ["crank.angle", "crank.speed", "crank.acceleration"]
        assert deps["rocker.midspan.stress"] == ["crank.angle"]
        assert deps["energy.kinetic"] == ["crank.angle", "crank.speed"]
        # K_G's section forces (level stiffened) follow the speed, not the acceleration.
        assert deps["energy.strain"] == ["crank.angle", "crank.speed"]
        assert deps["energy.driver_work"] == []
        # The torque in both; the 8 reactions of the 4 joints, the kinetic and the strain
        # energy in speed (a sudden crank acceleration moves no translation's acceleration).
        assert deps["joint.A.reaction.x"] == ["crank.angle", "crank.speed"]
        assert check_pairs(inst, ["crank.speed", "crank.acceleration"]) == 2 + 8 + 2
        # The crank angle: every Real output but the works and the dof count.
        angle_dependent = [n for n, d in deps.items() if "crank.angle" in d]
        assert check_pairs(inst, ["crank.angle"]) == len(angle_dependent) > 20
        # d torque / d acceleration: the effective inertia, positive.
        inertia = inst.fmu.getDirectionalDerivative([inst.vr("crank.torque")],
                                                    [inst.vr("crank.acceleration")], [1.0])[0]
        assert inertia > 0.0
    finally:
        inst.fmu.freeInstance()


@pytest.mark.parametrize("level", [0, 1, 2])
def test_angle_column_at_every_level(tmp_path, level):
    inst = Instance(FMU_ANGLE, tmp_path)
    try:
        inst.fmu.setupExperiment(startTime=0.0)
        inst.fmu.enterInitializationMode()
        inst.fmu.setInteger([inst.vr("model.level")], [level])
        inst.fmu.setReal([inst.vr("crank.speed")], [OMEGA])
        inst.fmu.exitInitializationMode()
        for _ in range(5):
            inst.step(1e-3)
        inst.fmu.setReal([inst.vr("crank.acceleration")], [-40.0])
        assert check_pairs(inst, ["crank.angle"], level=level) > 20
        # The seed scales the column: J dv.
        torque = inst.vr("crank.torque")
        d = inst.fmu.getDirectionalDerivative([torque], [inst.vr("crank.angle")], [2.0])[0]
        d1 = inst.fmu.getDirectionalDerivative([torque], [inst.vr("crank.angle")], [1.0])[0]
        assert d == pytest.approx(2.0 * d1, rel=1e-15)
    finally:
        inst.fmu.freeInstance()


def test_bad_calls_are_refused_clearly(tmp_path):
    inst = Instance(FMU_ANGLE, tmp_path)
    try:
        inst.initialize({"crank.speed": OMEGA})
        inst.step(1e-3)
        # Wrong causality: a parameter as the known.
        with pytest.raises(Exception):
            inst.fmu.getDirectionalDerivative([inst.vr("crank.torque")],
                                              [inst.vr("crank.length")], [1.0])
        assert any("causality parameter" in m for m in inst.errors()), inst.errors()
    finally:
        inst.fmu.freeInstance()


def test_torque_fmu_derivatives_match_differences(tmp_path):
    inst = Instance(FMU_TORQUE, tmp_path)
    try:
        inst.initialize({"crank.speed0": OMEGA, "crank.torque": 20.0})
        for _ in range(10):
            inst.step(1e-3)
        inst.fmu.setReal([inst.vr("crank.torque")], [35.0])
        deps = dependencies(inst.md)
        assert deps["crank.acceleration"] == ["crank.torque"]
        assert deps["crank.speed"] == [] and deps["rocker.midspan.stress"] == []
        assert deps["energy.strain"] == []
        # The acceleration and the 8 reactions.
        assert check_pairs(inst, ["crank.torque"]) == 1 + 8
        slope = inst.fmu.getDirectionalDerivative([inst.vr("crank.acceleration")],
                                                  [inst.vr("crank.torque")], [1.0])[0]
        assert slope > 0.0
    finally:
        inst.fmu.freeInstance()
