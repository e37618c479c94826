"""Shared fixtures and helpers of the Python tests of the FourBarKED FMU.

The tests drive the packaged FMU through fmpy (``simulate_fmu`` and ``FMU2Slave``) and
compare it with the engine's command line (``ked steady``), which computes the periodic
steady state directly.

Paths come from the environment (``scripts/test-all.sh`` sets both):

* ``KED_FMU``: the FMU under test (default ``<repo>/out/FourBarKED.fmu``);
* ``KED_BIN``: the ``ked`` executable (default ``<repo>/target/release/ked``).

Helpers that tests import directly (``from conftest import ...``) are plain functions and
classes; everything that costs time (unzipping, ``ked`` runs) is behind session-scoped
fixtures or caches, so that it runs once per test session.
"""
from __future__ import annotations

import copy
import ctypes
import hashlib
import itertools
import json
import math
import os
import subprocess
import threading
from pathlib import Path

import numpy as np
import pytest

import fmpy
from fmpy import calloc, free
from fmpy.fmi1 import FMICallException  # noqa: F401  (re-exported for the tests)
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.model_description import read_model_description

REPO = Path(__file__).resolve().parents[2]
FMU_PATH = Path(os.environ.get("KED_FMU", REPO / "out" / "FourBarKED.fmu"))
KED_BIN = Path(os.environ.get("KED_BIN", REPO / "target" / "release" / "ked"))

# The benchmark: the Nath & Ghosh four-bar driven at 600 rpm.
RPM = 600.0
OMEGA = RPM * 2.0 * math.pi / 60.0  # 62.83 rad/s
PERIOD = 2.0 * math.pi / OMEGA  # 0.1 s per crank revolution
DEGREE_STEP = PERIOD / 360.0  # communication step of one crank degree

# Default material of the built-in mechanism (aluminium).
E0 = 70.3e9
G0 = 27.12e9
BETA0 = 1.4e-4

# The seed's 18-dof model: one element per link, level linear. The FMU's and `ked`'s defaults
# are the converged mesh at level stiffened (test_defaults.py checks them); every other test
# runs the seed set, which its reference figures (206.45 MPa ...) are of and which keeps the
# suite fast: `Slave.initialize`, `steady_start_run` and `Engine.steady` apply it unless a test
# sets the variable (the flag) itself, and the direct fmpy and `ked` calls pass it.
SEED = {"mesh.elements_per_link": 1, "model.level": 0}
SEED_FLAGS = ["--elements-per-link", "1", "--level", "linear"]


def seeded(start_values=None, mesh=True) -> dict:
    """`start_values` over the seed set (for fmpy's simulate_fmu); mesh=False: its level
    only (an FMU exported with the description's own mesh, `ked export --described-mesh`)."""
    seed = SEED if mesh else {"model.level": SEED["model.level"]}
    return {**seed, **(start_values or {})}


# Outputs recorded by most tests.
OUTPUTS = [
    "crank.torque",
    "rocker.midspan.deflection",
    "rocker.midspan.stress",
    "coupler.midspan.deflection",
    "coupler.midspan.stress",
]

# Columns of `ked steady` that correspond to FMU outputs.
STEADY_COLUMNS = {
    "crank.torque": "crank_torque_Nm",
    "rocker.midspan.deflection": "rocker_midspan_deflection_m",
    "rocker.midspan.stress": "rocker_midspan_stress_Pa",
    "coupler.midspan.deflection": "coupler_midspan_deflection_m",
    "coupler.midspan.stress": "coupler_midspan_stress_Pa",
}


# --------------------------------------------------------------------------------------
# Log capture
# --------------------------------------------------------------------------------------


class FmuLog:
    """Collects the messages FMU instances send to the logger callback, per instance name.

    One callbacks struct (and one ctypes logger) lives for the whole process and is shared
    by every instance the tests create. fmpy's native logger proxy formats the printf-style
    message (the FMU calls ``logger(env, name, status, category, "%s", text)``); the proxy
    keeps the Python logger in a process-wide variable, so a single, never-freed logger is
    the only safe way to use it.
    """

    def __init__(self):
        self._lock = threading.Lock()
        self._messages: dict[str, list[tuple[int, str, str]]] = {}
        self._logger = fmi2CallbackLoggerTYPE(self._log)
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = self._logger
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        from fmpy.logging import addLoggerProxy

        addLoggerProxy(ctypes.byref(self.callbacks))

    def _log(self, env, instance_name, status, category, message):
        name = instance_name.decode("utf-8", "replace") if instance_name else ""
        entry = (
            int(status),
            category.decode("utf-8", "replace") if category else "",
            message.decode("utf-8", "replace") if message else "",
        )
        with self._lock:
            self._messages.setdefault(name, []).append(entry)

    def messages(self, instance_name: str) -> list[tuple[int, str, str]]:
        with self._lock:
            return list(self._messages.get(instance_name, []))

    def clear(self, instance_name: str) -> None:
        with self._lock:
            self._messages.pop(instance_name, None)


LOG = FmuLog()
_names = itertools.count()


def unique_name(prefix: str = "ked") -> str:
    """An instance name no other instance of this session has (logs are kept per name)."""
    return f"{prefix}-{next(_names)}"


# --------------------------------------------------------------------------------------
# FMU instances
# --------------------------------------------------------------------------------------


class Slave:
    """An FMU2Slave of the FourBarKED FMU with typed access by variable name.

    The crank is driven the way an importer would: before each ``doStep`` the inputs get
    the crank angle, speed and acceleration at the start of the step.
    """

    def __init__(self, unzipdir, md, name=None, guid=None, logging_on=False,
                 library_dir=None, instantiate=True, seed=True):
        self.md = md
        # The seed set applies at every initialize() (after an fmi2Reset too) to what the test
        # has not set itself (seed=False: the FMU's own defaults).
        self.seed = dict(SEED) if seed else {}
        self.set_by_test = set()
        self.name = name or unique_name()
        self.vars = {v.name: v for v in md.modelVariables}
        self.unzipdir = str(unzipdir)
        kwargs = {}
        if library_dir is not None:
            kwargs["libraryPath"] = str(
                Path(library_dir) / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
            )
        self.fmu = FMU2Slave(
            guid=guid or md.guid,
            modelIdentifier=md.coSimulation.modelIdentifier,
            unzipDirectory=self.unzipdir,
            instanceName=self.name,
            **kwargs,
        )
        self.t = 0.0
        self.freed = False
        if instantiate:
            self.fmu.instantiate(callbacks=LOG.callbacks, loggingOn=logging_on)

    # values by name -------------------------------------------------------------------

    def vr(self, name: str) -> int:
        return self.vars[name].valueReference

    def set(self, values: dict) -> None:
        self.set_by_test.update(values)
        self._set(values)

    def _set(self, values: dict) -> None:
        for name, value in values.items():
            var = self.vars[name]
            if var.type == "Real":
                self.fmu.setReal([var.valueReference], [float(value)])
            elif var.type == "Integer":
                self.fmu.setInteger([var.valueReference], [int(value)])
            elif var.type == "Boolean":
                self.fmu.setBoolean([var.valueReference], [bool(value)])
            else:
                raise ValueError(f"{name}: unsupported type {var.type}")

    def get(self, names) -> list:
        reals = [n for n in names if self.vars[n].type == "Real"]
        values = dict(zip(reals, self.fmu.getReal([self.vr(n) for n in reals]))) if reals else {}
        for n in names:
            var = self.vars[n]
            if var.type == "Integer":
                values[n] = self.fmu.getInteger([var.valueReference])[0]
            elif var.type == "Boolean":
                values[n] = bool(self.fmu.getBoolean([var.valueReference])[0])
        return [values[n] for n in names]

    # life cycle -----------------------------------------------------------------------

    def reset(self):
        """fmi2Reset: every variable back at its start value, nothing the test set holds (the
        next initialize() applies the seed set again)."""
        self.fmu.reset()
        self.set_by_test.clear()

    def initialize(self, params=None, speed=0.0, start_time=0.0):
        """setupExperiment, set the parameters and the initial crank speed in initialization
        mode, exitInitializationMode."""
        self.fmu.setupExperiment(startTime=start_time)
        self.fmu.enterInitializationMode()
        seed = {k: v for k, v in self.seed.items() if k not in self.set_by_test}
        params = {**seed, **(params or {})}
        if params:
            self._set(params)
        if speed:
            self.set({"crank.speed": speed})
        self.fmu.exitInitializationMode()
        self.t = start_time
        return self

    def step(self, h, angle, speed, acceleration=0.0):
        """Sets the crank inputs at the start of the step and does the step."""
        self.fmu.setReal([0, 1, 2], [angle, speed, acceleration])
        self.fmu.doStep(self.t, h)
        self.t += h

    def run_constant_speed(self, steps, omega=OMEGA, outputs=OUTPUTS, record_start=True):
        """Drives the crank at constant speed (angle = omega t) through the given
        communication step sizes; returns (times, outputs array)."""
        vrs = [self.vr(n) for n in outputs]
        times, rows = [], []
        if record_start:
            times.append(self.t)
            rows.append(self.fmu.getReal(vrs))
        for h in steps:
            self.step(h, omega * self.t, omega)
            times.append(self.t)
            rows.append(self.fmu.getReal(vrs))
        return np.array(times), np.array(rows)

    def messages(self):
        return LOG.messages(self.name)

    def error_messages(self):
        return [m for status, _, m in self.messages() if status >= 3]

    def free(self):
        if not self.freed:
            self.freed = True
            self.fmu.freeInstance()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.free()


# --------------------------------------------------------------------------------------
# Periodic references
# --------------------------------------------------------------------------------------


class Steady:
    """The periodic steady state of `ked steady` (360 rows, one per crank degree)."""

    def __init__(self, table):
        self.table = table
        self.angle = table["crank_angle_deg"]
        assert len(self.angle) == 360 and np.array_equal(self.angle, np.arange(360))

    def __getitem__(self, output: str) -> np.ndarray:
        return self.table[STEADY_COLUMNS[output]]

    def peak(self, output="rocker.midspan.stress") -> float:
        return float(np.max(np.abs(self[output])))

    def amplitude(self, output="crank.torque") -> float:
        v = self[output]
        return float(v.max() - v.min())

    def at(self, output: str, angle_deg) -> np.ndarray:
        """The periodic curve at arbitrary crank angles, by trigonometric interpolation of
        the 360 samples (exact at the samples, spectrally accurate in between)."""
        return periodic_interpolate(self[output], angle_deg)


def periodic_interpolate(samples, angle_deg):
    samples = np.asarray(samples, dtype=float)
    n = len(samples)
    coeffs = np.fft.rfft(samples)
    k = np.arange(len(coeffs))
    weights = np.full(len(coeffs), 2.0)
    weights[0] = 1.0
    if n % 2 == 0:
        weights[-1] = 1.0
    theta = np.radians(np.asarray(angle_deg, dtype=float) % 360.0)[:, None]
    return (np.real(coeffs * weights * np.exp(1j * k * theta)).sum(axis=1)) / n


def deviation(values, angle_deg, steady: Steady, output="rocker.midspan.stress"):
    """Largest |FMU - steady| at the given crank angles, relative to the steady peak of the
    rocker-midspan stress (the scale of the benchmark's 0.5 % criterion)."""
    reference = steady.at(output, angle_deg)
    return float(np.max(np.abs(np.asarray(values) - reference)) / steady.peak(output))


def revolution_deviations(times, values, steady: Steady, output="rocker.midspan.stress",
                          omega=OMEGA):
    """Deviation from the steady state of every whole crank revolution of a constant-speed
    run (communication points in revolution k: k*T <= t < (k+1)*T)."""
    period = 2.0 * math.pi / omega
    revolution = np.floor(times / period + 1e-9).astype(int)
    angle = np.degrees(omega * times)
    out = []
    for k in range(int(revolution.max())):
        mask = revolution == k
        out.append(deviation(values[mask], angle[mask], steady, output))
    return out


# --------------------------------------------------------------------------------------
# The engine's command line
# --------------------------------------------------------------------------------------


def readme_table(header: str) -> list[list[str]]:
    """The cells of each row of the README's Markdown table whose header line is `header`."""
    lines = (REPO / "README.md").read_text().splitlines()
    rows = []
    for line in lines[lines.index(header) + 2:]:
        if not line.startswith("|"):
            break
        rows.append([c.strip() for c in line.strip("|").split("|")])
    return rows


def run_ked(*args, check=True, **kwargs):
    return subprocess.run([str(KED_BIN), *map(str, args)], capture_output=True, text=True,
                          check=check, timeout=120, **kwargs)


class Engine:
    """Cached runs of `ked steady` (keyed by mechanism and options)."""

    def __init__(self, workdir: Path):
        self.workdir = workdir
        self.cache: dict[str, Steady] = {}
        self.default_mechanism = json.loads(run_ked("mechanism").stdout)

    def mechanism(self, edit=None) -> dict:
        mech = copy.deepcopy(self.default_mechanism)
        if edit:
            edit(mech)
        return mech

    def write_mechanism(self, mech: dict) -> Path:
        text = json.dumps(mech, indent=2)
        path = self.workdir / f"mechanism-{hashlib.sha1(text.encode()).hexdigest()[:12]}.json"
        if not path.exists():
            path.write_text(text)
        return path

    def steady(self, mechanism: dict | None = None, seed=True, **options) -> Steady:
        """`ked steady` with `options` as flags, over the seed's flags unless seed=False."""
        if seed:
            if "elements_per_link" not in options and "described_mesh" not in options:
                options["elements_per_link"] = 1
            if "level" not in options and "geometric_stiffening" not in options:
                options["level"] = "linear"
        args = []
        if mechanism is not None:
            args += ["--mechanism", self.write_mechanism(mechanism)]
        for key, value in sorted(options.items()):
            flag = "--" + key.replace("_", "-")
            if value is True:
                args.append(flag)
            else:
                args += [flag, value]
        key = json.dumps([str(a) for a in args])
        if key not in self.cache:
            out = self.workdir / f"steady-{hashlib.sha1(key.encode()).hexdigest()[:12]}.csv"
            run_ked("steady", "-o", out, *args)
            self.cache[key] = Steady(np.genfromtxt(out, delimiter=",", names=True))
        return self.cache[key]


def scaled_material(factor):
    """Mechanism edit: Young's and shear moduli times `factor`."""

    def edit(mech):
        for material in mech["materials"]:
            material["youngs_modulus"] *= factor
            material["shear_modulus"] *= factor

    return edit


# --------------------------------------------------------------------------------------
# Fixtures
# --------------------------------------------------------------------------------------


@pytest.fixture(scope="session")
def fmu_path() -> Path:
    if not FMU_PATH.is_file():
        pytest.fail(f"no FMU at {FMU_PATH} (set KED_FMU, or run `ked export -o {FMU_PATH}`)")
    return FMU_PATH


@pytest.fixture(scope="session")
def ked_bin() -> Path:
    if not KED_BIN.is_file():
        pytest.fail(f"no ked executable at {KED_BIN} (set KED_BIN, or `cargo build --release`)")
    return KED_BIN


@pytest.fixture(scope="session")
def unzipdir(fmu_path, tmp_path_factory) -> Path:
    """The FMU extracted once for the whole session (fmpy.extract)."""
    return Path(fmpy.extract(str(fmu_path), str(tmp_path_factory.mktemp("fmu"))))


@pytest.fixture(scope="session")
def md(fmu_path):
    return read_model_description(str(fmu_path), validate=True)


@pytest.fixture(scope="session")
def engine(ked_bin, tmp_path_factory) -> Engine:
    return Engine(tmp_path_factory.mktemp("ked"))


@pytest.fixture(scope="session")
def steady(engine) -> Steady:
    """`ked steady` of the benchmark with the seed set (206.45 MPa)."""
    return engine.steady()


def steady_start_run(unzipdir, md, params=None, omega=OMEGA, revolutions=1, outputs=OUTPUTS,
                     seed=True):
    """One constant-speed run started in the periodic steady state, 1-degree steps (the seed
    set unless seed=False or `params` set its variables)."""
    params = dict(params or {})
    params["init.steady_state"] = True
    period = 2.0 * math.pi / omega
    with Slave(unzipdir, md, seed=seed) as s:
        s.initialize(params, speed=omega)
        return s.run_constant_speed([period / 360.0] * (360 * revolutions), omega, outputs)
