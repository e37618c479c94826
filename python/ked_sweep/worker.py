"""One case of a design study: the FMU started in its periodic steady state, one revolution.

A case is a dict of FMU variable values (parameters and the crank speed ``crank.speed``
[rad/s]). The angle-driven FMU is instantiated, its parameters and ``init.steady_state =
true`` set in initialization mode together with the case's crank speed, so that
``fmi2ExitInitializationMode`` solves for the periodic steady state; then one revolution is
simulated at one-degree communication steps with the crank inputs at the start of each step
(crank.angle = speed t, crank.speed, crank.acceleration = 0). The outputs at the 360
communication points t_k = k T / 360, k = 0..359 (T = 2 pi / speed), i.e. one steady
revolution, are reduced:

* ``peak`` = max_k |x_k|, ``min`` = min_k x_k, ``max`` = max_k x_k,
* ``rms`` = sqrt(mean_k x_k^2), ``mean`` = mean_k x_k,
* ``peak_angle`` = the crank angle [deg] (k degrees) of the first sample reaching ``peak``.

This module is the only code a Dask worker runs. It keeps, per worker process, a cache keyed
by the FMU's SHA-256 (``_CACHE``): the FMU is extracted once per worker and its FMU2Slave
instances are reused across cases through ``fmi2Reset``. An instance whose call failed is
reset too (FMI 2.0 allows fmi2Reset in the error state); should that fail as well it is freed
and dropped. Nothing is kept in the FMU between cases other than what fmi2Reset leaves.

The FMU's log messages are collected per instance, so that a failed case reports the FMU's
own error message (e.g. "the linkage locks at crank angle ...") and a completed case its
warnings. fmpy's native logger proxy forwards to a single Python logger per process (the last
installed), so this module installs its collector once per process, lazily, and a process
that has one already hands it over with ``set_log``.
"""
from __future__ import annotations

import ctypes
import hashlib
import math
import os
import socket
import tempfile
import threading
import time
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

REDUCTIONS = ("peak", "min", "max", "rms", "mean", "peak_angle")
STEPS_PER_REVOLUTION = 360


def fmu_digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def reduce(values: np.ndarray, reductions) -> dict[str, float]:
    """The reductions of one output's samples over one revolution (sample k at k degrees)."""
    values = np.asarray(values, dtype=float)
    out = {}
    for r in reductions:
        if r == "peak":
            out[r] = float(np.max(np.abs(values)))
        elif r == "min":
            out[r] = float(np.min(values))
        elif r == "max":
            out[r] = float(np.max(values))
        elif r == "rms":
            out[r] = float(np.sqrt(np.mean(values**2)))
        elif r == "mean":
            out[r] = float(np.mean(values))
        elif r == "peak_angle":
            out[r] = float(np.argmax(np.abs(values)) * 360.0 / len(values))
        else:
            raise ValueError(f"unknown reduction {r!r} (known: {', '.join(REDUCTIONS)})")
    return out


class _Log:
    """The FMU's log messages per instance name (one ctypes logger for the whole process:
    fmpy's logger proxy keeps it in a process-wide variable)."""

    def __init__(self):
        from fmpy import calloc, free
        from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                               fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
        from fmpy.logging import addLoggerProxy

        self._lock = threading.Lock()
        self._messages: dict[str, list[tuple[int, str]]] = {}
        self._logger = fmi2CallbackLoggerTYPE(self._log)
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = self._logger
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(ctypes.byref(self.callbacks))

    def _log(self, env, instance_name, status, category, message):
        name = instance_name.decode("utf-8", "replace") if instance_name else ""
        text = message.decode("utf-8", "replace") if message else ""
        with self._lock:
            self._messages.setdefault(name, []).append((int(status), text))

    def take(self, name: str) -> list[tuple[int, str]]:
        with self._lock:
            return self._messages.pop(name, [])


@dataclass
class _Fmu:
    """One extracted FMU of a worker: its model description and idle instances."""

    unzipdir: str
    md: object
    variables: dict
    idle: list = field(default_factory=list)
    created: int = 0
    lock: threading.Lock = field(default_factory=threading.Lock)


# Per worker process: the FMUs it has extracted, by SHA-256, and the log collector.
_CACHE: dict[str, _Fmu] = {}
_CACHE_LOCK = threading.Lock()
_LOG: list[_Log] = []


def _log() -> _Log:
    with _CACHE_LOCK:
        if not _LOG:
            _LOG.append(_Log())
        return _LOG[0]


def set_log(collector) -> None:
    """Use a log collector the process already has instead of installing another one.

    fmpy's native logger proxy forwards to one Python logger per process, the last one
    installed: a process that has its own (e.g. a test session) hands it over here before the
    first case, as an object with ``callbacks`` (an fmi2CallbackFunctions whose logger is
    proxied) and ``take(instance_name) -> [(status, message), ...]`` (and forgets them)."""
    with _CACHE_LOCK:
        if _LOG and _LOG[0] is not collector:
            raise RuntimeError("ked_sweep.worker: a log collector is installed already")
        if not _LOG:
            _LOG.append(collector)


def _fmu(data: bytes, digest: str) -> _Fmu:
    from fmpy.model_description import read_model_description

    with _CACHE_LOCK:
        entry = _CACHE.get(digest)
        if entry is None:
            folder = Path(tempfile.mkdtemp(prefix=f"ked-sweep-{digest[:12]}-"))
            path = folder / "model.fmu"
            path.write_bytes(data)
            unzipdir = folder / "unzipped"
            with zipfile.ZipFile(path) as z:
                z.extractall(unzipdir)
            md = read_model_description(str(path))
            entry = _Fmu(str(unzipdir), md, {v.name: v for v in md.modelVariables})
            _CACHE[digest] = entry
        return entry


def cache_info() -> dict:
    """What this process has cached: FMU digest -> (instances created, idle)."""
    with _CACHE_LOCK:
        return {d: (e.created, len(e.idle)) for d, e in _CACHE.items()}


def _acquire(entry: _Fmu):
    from fmpy.fmi2 import FMU2Slave

    with entry.lock:
        if entry.idle:
            return entry.idle.pop()
        entry.created += 1
        name = f"sweep-{os.getpid()}-{threading.get_ident()}-{entry.created}"
    slave = FMU2Slave(guid=entry.md.guid, modelIdentifier=entry.md.coSimulation.modelIdentifier,
                      unzipDirectory=entry.unzipdir, instanceName=name)
    slave.instantiate(callbacks=_log().callbacks, loggingOn=False)
    return slave


def _release(entry: _Fmu, slave) -> None:
    """fmi2Reset and back to the idle list; freed when the reset fails."""
    try:
        slave.reset()
    except Exception:  # noqa: BLE001  (an instance that cannot be reset is dropped)
        try:
            slave.freeInstance()
        except Exception:  # noqa: BLE001
            pass
        return
    with entry.lock:
        entry.idle.append(slave)


def _set(slave, variables, name, value):
    var = variables.get(name)
    if var is None:
        raise KeyError(f"the FMU has no variable {name!r}")
    if var.type == "Real":
        slave.setReal([var.valueReference], [float(value)])
    elif var.type == "Integer":
        slave.setInteger([var.valueReference], [int(round(float(value)))])
    elif var.type == "Boolean":
        slave.setBoolean([var.valueReference], [bool(value)])
    else:
        raise TypeError(f"{name}: unsupported variable type {var.type}")


def simulate(slave, variables, case: dict, outputs: list[str]) -> np.ndarray:
    """One steady revolution of the case on an instantiated slave: (360, len(outputs))."""
    speed = float(case["crank.speed"])
    if not (math.isfinite(speed) and speed > 0.0):
        raise ValueError(f"crank.speed = {speed} rad/s: a steady revolution needs a positive speed")
    period = 2.0 * math.pi / speed
    h = period / STEPS_PER_REVOLUTION
    vr_in = [variables[n].valueReference for n in ("crank.angle", "crank.speed",
                                                   "crank.acceleration")]
    vr_out = [variables[n].valueReference for n in outputs]
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    _set(slave, variables, "init.steady_state", True)
    for name, value in case.items():
        _set(slave, variables, name, value)
    slave.exitInitializationMode()
    rows = np.empty((STEPS_PER_REVOLUTION, len(outputs)))
    for k in range(STEPS_PER_REVOLUTION):
        t = k * h
        rows[k] = slave.getReal(vr_out)
        slave.setReal(vr_in, [speed * t, speed, 0.0])
        slave.doStep(t, h)
    return rows


def run_case(case: dict, fmu_data: bytes, digest: str, outputs: dict[str, list[str]]) -> dict:
    """Runs one case; returns {"status", "error", "warnings", "seconds" (wall), "cpu_seconds"
    (this process's CPU time: the cost on a dedicated core), "worker", "<out>.<red>": value}.

    Never raises for a failure of the FMU or of the case: the error is in the result."""
    start, cpu = time.perf_counter(), time.process_time()
    result: dict = {"status": "ok", "error": "", "warnings": ""}
    entry = _fmu(fmu_data, digest)
    slave = _acquire(entry)
    names = list(outputs)
    try:
        rows = simulate(slave, entry.variables, case, names)
        for i, name in enumerate(names):
            for r, v in reduce(rows[:, i], outputs[name]).items():
                result[f"{name}.{r}"] = v
        if not np.all(np.isfinite(rows)):
            result["status"] = "error"
            result["error"] = "non-finite outputs"
    except Exception as exc:  # noqa: BLE001  (recorded, the study goes on)
        result["status"] = "error"
        result["error"] = f"{type(exc).__name__}: {exc}"
    messages = _log().take(slave.instanceName)
    errors = [m for s, m in messages if s >= 3]
    warnings = [m for s, m in messages if 1 <= s < 3]
    if result["status"] == "error" and errors:
        result["error"] = " | ".join(errors) + f" ({result['error']})"
    result["warnings"] = " | ".join(warnings)
    _release(entry, slave)
    _log().take(slave.instanceName)
    if result["status"] == "error":
        for name in names:
            for r in outputs[name]:
                result[f"{name}.{r}"] = math.nan
    result["seconds"] = time.perf_counter() - start
    result["cpu_seconds"] = time.process_time() - cpu
    result["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    return result
