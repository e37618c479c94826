#!/usr/bin/env python3
"""A DC motor, an elastic shaft and a gearbox driving the KED four-bar: co-simulation of the
same physical system in the two couplings the FMUs allow, by a small fmpy master.

System (SI units; crank angles counter-clockwise from the ground line, as in the FMUs)::

    DC motor (armature):   L di/dt   = V - R i - k w_m
    motor rotor:           J_m dw_m/dt = k i - tau_s
    elastic shaft:         tau_s = k_s (theta_m - theta_g) + c_s (w_m - w_g)
    gearbox input:         J_g dw_g/dt = tau_s - tau_crank / n     (lossless, ratio n)
    four-bar (the FMU):    crank angle = theta_g / n, tau_crank = torque applied to the crank

Parameters (class `Drivetrain`)::

    n   = 5          gear ratio (motor side / crank side)            [-]
    R   = 0.4        armature resistance                             [ohm]
    L   = 2e-3       armature inductance                             [H]
    k   = 0.6        torque / back-EMF constant                      [N m/A = V s/rad]
    J_m = 0.1        motor rotor + motor-side flywheel               [kg m2]
    J_g = 1e-3       gearbox input (pinion side) inertia             [kg m2]
    k_s = 5000       shaft (flexible coupling) torsional stiffness   [N m/rad]
    c_s = 2          shaft torsional damping                         [N m s/rad]
    V   = k n w0 + R i0 = 190.09   supply voltage: no-load operating point at 600 rpm of the
                     crank (3000 rpm motor) with i0 = tau_mean / (n k) = 4.0 A     [V]

(tau_mean = 11.99 N m, the mean crank torque over a revolution at a constant 600 rpm, is
computed from the angle-driven FMU at start-up, so V and i0 follow the FMU; the figures
below were measured with the FMUs of ked-fmu 0.1.0 whose energy outputs balance.)

Why these values: the four-bar's reflected inertia I(theta) / n^2 varies between about
1.4e-3 and 1.6e-2 kg m2 over a revolution (flywheel on the rocker) and its torque at a
constant 600 rpm swings between -1482 and +983 N m at the crank. With J_m = 2e-3 kg m2 the
crank would swing between 417 and 917 rpm and the current between -126 and +112 A; the
motor therefore carries a flywheel (J_m = 0.1 kg m2, 2.5 kg m2 seen from the crank), which
keeps the crank between about 551 and 663 rpm (with a rigid shaft: 580 .. 623 rpm) and the
current within -9 .. +21 A. With k_s = 500 N m/rad the crank would swing between 185 and
796 rpm. At k_s = 5000 N m/rad the shaft is noticeably elastic: its torque swings between
-292 and +195 N m, a twist of -3.3 .. +2.2 degrees, and its torsional mode (gearbox input
and mechanism against the motor) lies between 94 and 234 Hz depending on the crank angle,
with 12 .. 29 % of critical damping, excited by the torque peaks once per revolution.

Energy (printed by the script for the runs at the smallest step and for a 1 s run in the
periodic regime): the master's own balance closes (electrical input = copper loss + shaft
damping + stored energy + work on the FMU, to 1e-5 W), in coupling A the master's work on
the crank equals the FMU's `energy.driver_work` (to 1 W of 660 W), and the FMU's energy
outputs balance within 5 W (d(kinetic + strain) + damping work - driver work). In the
periodic regime the motor draws 830 W: copper 29 W, shaft damping 141 W, and 664 W that the
mechanism's structural damping dissipates.

Couplings:

* A (angle-driven FMU `FourBarKED.fmu`: motion in, torque out): the master integrates motor,
  shaft and gearbox input inertia, sends (theta_g/n, w_g/n, dw_g/dt/n) at the start of each
  step and gets tau_crank at its end.
  - "explicit": dw_g/dt from tau_crank of the previous communication point, tau_crank held
    over the master's sub-steps. The crank acceleration closes an algebraic loop through the
    mechanism's inertia (I/n^2 >> J_g): it diverges at h >= 2e-3 s, and where it is stable
    it is far off (20 .. 100 rpm), since the one-step lag of the torque is divided by the
    small J_g.
  - "iterative": at each step the FMU state is saved; the constant crank acceleration alpha
    over the step is found by secant iteration on r(alpha) = alpha - alpha_master(alpha),
    where alpha_master is the mean crank acceleration of the master over the step
    ((w_g(t+h) - w_g(t)) / (n h)) with tau_crank interpolated linearly between its values at
    the start and the end of the step (the latter from the FMU run with alpha), and the FMU
    rolled back with fmi2SetFMUstate before each retry.
  - "Jacobian": one pass, no rollback. At each communication point the master sets the motion
    (theta_g/n, w_g/n) with the previous alpha, reads the torque tau* that answers it (the
    FMU's outputs follow the inputs set at a communication point) and
    I_eff = d(crank.torque)/d(crank.acceleration) from fmi2GetDirectionalDerivative; the
    torque is affine in the crank acceleration there, tau(a) = tau* + I_eff (a - alpha), so
    the loop J_g n a = tau_s - tau(a) / n is solved exactly, the FMU steps once with a, and
    the master integrates with tau_crank linear from tau(a) to the FMU's value at the end.
    Measured: I_eff = 3.28e-6 kg m2, the mechanism's effective inertia with its elastic dofs
    free (the crank's root section: a sudden crank acceleration does not move the flywheel at
    once, the links deform), far below J_g n^2 = 0.025 kg m2. The loop's instantaneous gain
    is therefore small, and the scheme is as unstable as the explicit one at h >= 2e-3 s:
    that instability comes from the step's dynamics (the rigid inertia I(theta), reached
    through the stiff links within a step), which no derivative at a communication point
    contains. Where stable it is 1.1 .. 14 times (crank speed; stress 2.7 .. 51) as accurate
    as the explicit A (its torque
    answers the motion it is given instead of lagging a step) at one FMU step per
    communication step, first order in h, and less accurate than the iterative A.
* B (torque-driven FMU `FourBarKED_Torque.fmu`: torque in, motion out): `drive.inertia` =
  J_g n^2 (the gearbox input inertia moves into the FMU); the FMU input is
  tau_crank = n tau_s at the start of the step (held); the master integrates the motor
  (i, theta_m, w_m) with the crank angle extrapolated linearly from the FMU's outputs over the
  step (theta_g = n (theta_c + w_c t)). First order in h; holding the shaft torque over a
  step acts like a delay of h/2, negative damping k_s h/2 against c_s: it diverges for h
  above about 2 c_s / k_s = 8e-4 s (unstable at 1e-3 s, stable at 5e-4 s).

The master integrates with RK4 sub-steps (10 per communication step). Both couplings start
from the same running state: the FMUs in the periodic steady state at 600 rpm
(`init.steady_state`) at crank angle 0, motor speed n w0, armature current i0 for the mean
load (k i0 = tau_mean / n), shaft pre-twisted by tau_s0 / k_s to carry the crank's load at
that instant, tau_s0 = tau_0 / n (tau_0 = -725 N m: the crank torque at angle 0 at constant
speed, from the angle-driven FMU; the gearbox input then starts without acceleration, like
the FMUs' constant-speed state; the torque FMU's input starts at tau_0). Both FMUs use
solver.max_step = 6.25e-5 s, which divides every communication step of the study, so that
the FMUs' own time grid is the same in every run and the deviations measure the coupling.

Outputs: `drivetrain.png` (crank speed ripple, armature current, shaft torque, rocker
midspan stress over time, the couplings overlaid), `drivetrain_convergence.png` and a table
(printed) of the largest deviation of the crank speed and of the rocker-midspan stress from
a reference run (coupling A iterative at half the smallest step) for each step and scheme
("unstable": the crank speed left 0 .. 2 w0, or the FMU returned an error, whose message is
recorded), the iteration counts and wall times, the range of A Jacobian's I_eff, the
energy flows, and those of a 1 s run (A iterative) in the periodic regime.

Other mechanisms: `--mechanism my.json` exports the description's two FMUs with `ked export
--mechanism my.json [--drive torque]` (or give them with --fmu-angle / --fmu-torque), at the
operating speed `--speed-rpm`; the stress plotted and compared is that of the FMU's first probe
(`<probe>.stress`, or `--probe NAME`). The study's communication steps and the FMUs' max_step
are scaled by the power of two nearest to (600 rpm / speed) and its durations keep their
numbers of revolutions. The drivetrain (`--drivetrain scaled`, the default for anything but the
benchmark) is the four-bar's made dynamically similar (`Drivetrain.similar`): the torque scale
is the energy swing of the mechanism's constant-speed crank torque over that of the four-bar
(664.4 J), the speed scale the crank speed over 600 rpm, the gear ratio puts the motor at 3000
rpm; seen from the crank, inertias scale with torque / speed^2 (the same relative speed
ripple), the shaft stiffness with the torque and its damping with torque / speed (the shaft's
torsional frequency in proportion to the crank speed, the same damping ratio), the motor's
speed-torque slope k^2 n^2 / R with torque / speed and L / R with 1 / speed, voltage and
current each with the square root of the power (torque x speed). `--set NAME=VALUE` overrides
any parameter after that. For the slider-crank (`examples/slider_crank.json` at 150 rad/s =
1432.39 rpm: crank torque -30 .. +30 N m, energy swing 23.93 J, mean 2.2e-3 N m, that is the
0.33 W its damping dissipates) that gives n = 2.094, R = 0.4 ohm, L = 8.4e-4 H, k = 0.176 N m/A,
J_m = 3.6e-3 kg m2, J_g = 3.6e-5 kg m2, k_s = 1026 N m/rad, c_s = 0.172 N m s/rad, V = 55.3 V;
the crank runs at 1398 .. 1468.5 rpm, the current within -3.6 .. +4.2 A, the shaft torque
within +-13.4 N m; the motor draws 4.7 W, mostly copper loss (2.8 W) and shaft damping (1.2 W).
Coupling B diverges above 2 c_s / k_s = 3.35e-4 s (the four-bar's limit times 62.83 / 150),
coupling A explicit at every step of the study (the slider-crank's reflected inertia, 7.5e-4 ..
2.9e-3 kg m2, against J_g n^2 = 1.6e-4 kg m2, closes the loop with a larger gain), A iterative
converges::

    .venv/bin/python scripts/drivetrain.py --mechanism examples/slider_crank.json \
        --speed-rpm 1432.394488 [--quick] [--out out/]

Usage: drivetrain.py [--quick] [--fmu-angle out/FourBarKED.fmu]
                     [--fmu-torque out/FourBarKED_Torque.fmu] [--out docs/]
                     [--mechanism my.json] [--ked target/release/ked] [--speed-rpm 600]
                     [--probe NAME] [--drivetrain four-bar|scaled] [--set NAME=VALUE ...]
"""
from __future__ import annotations

import argparse
import atexit
import ctypes
import itertools
import math
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
DEFAULT_FMU_ANGLE = REPO / "out" / "FourBarKED.fmu"
DEFAULT_FMU_TORQUE = REPO / "out" / "FourBarKED_Torque.fmu"

RPM0 = 600.0
OMEGA0 = RPM0 * 2.0 * math.pi / 60.0  # crank speed [rad/s]
RAD_S_TO_RPM = 60.0 / (2.0 * math.pi)
FMU_MAX_STEP = 6.25e-5  # solver.max_step of both FMUs [s]: divides every step of the study
DEFAULT_PROBE = "rocker.midspan"  # the benchmark's probe whose stress the runs record
SUBSTEPS = 10  # RK4 sub-steps of the master per communication step

STEPS = [4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4, 1.25e-4]  # communication steps of the study [s]
DURATION = 0.5  # 5 crank revolutions [s]
QUICK_STEPS = [2e-3, 1e-3, 5e-4, 2.5e-4, 1.25e-4]
QUICK_DURATION = 0.2  # 2 revolutions [s]

SCHEMES = ("A explicit", "A iterative", "A Jacobian", "B explicit")

# The run for the energy figures of the periodic regime (A iterative): 1 s, from the end of
# revolution 5 to the end of the last complete one.
LONG_STEP = 2.5e-4
LONG_DURATION = 1.0
LONG_FIRST_REVOLUTION = 5

# The design figures of the four-bar drivetrain (`Drivetrain()`), from which `scaled_drivetrain`
# derives a similar one for another mechanism: the energy swing of the four-bar's crank torque
# at a constant 600 rpm (`energy_swing` of the angle-driven FMU's torque, 720 steps) and its
# motor speed, n w0.
FOUR_BAR_ENERGY_SWING = 664.4  # [J]
MOTOR_SPEED = 5.0 * OMEGA0  # [rad/s] (3000 rpm)


@dataclass(frozen=True)
class Drivetrain:
    """Motor, shaft and gearbox (SI units, see the module docstring)."""

    n: float = 5.0  # gear ratio [-]
    R: float = 0.4  # armature resistance [ohm]
    L: float = 2e-3  # armature inductance [H]
    k: float = 0.6  # motor constant [N m/A]
    J_m: float = 0.1  # motor rotor + flywheel [kg m2]
    J_g: float = 1e-3  # gearbox input inertia [kg m2]
    k_s: float = 5000.0  # shaft stiffness [N m/rad]
    c_s: float = 2.0  # shaft damping [N m s/rad]
    V: float = 188.5  # supply voltage [V] (set by `operating_point`)

    def shaft_torque(self, th_m, w_m, th_g, w_g):
        return self.k_s * (th_m - th_g) + self.c_s * (w_m - w_g)

    def similar(self, torque_ratio, speed_ratio, n):
        """The drivetrain dynamically similar to this one for a mechanism whose torques are
        `torque_ratio` times and whose crank speed is `speed_ratio` times this one's, with
        the gear ratio `n` (see "Other mechanisms" in the module docstring): seen from the
        crank, inertias scale with torque / speed^2, the shaft stiffness with the torque,
        the shaft damping and the motor's speed-torque slope k^2 n^2 / R with torque / speed,
        the electrical time constant L / R with 1 / speed, and the voltage (and the current)
        with the square root of the power, torque x speed. V is set by `operating_point`."""
        T, s = torque_ratio, speed_ratio
        g2 = (self.n / n) ** 2  # motor-side quantities: crank-side ones / n^2
        kn = self.k * self.n * math.sqrt(T * s) / s  # k n ~ voltage / speed
        R = self.R * (kn / (self.k * self.n)) ** 2 * s / T
        return replace(self, n=n, R=R, L=self.L * (R / self.R) / s, k=kn / n,
                       J_m=self.J_m * g2 * T / s ** 2, J_g=self.J_g * g2 * T / s ** 2,
                       k_s=self.k_s * g2 * T, c_s=self.c_s * g2 * T / s)


@dataclass(frozen=True)
class Start:
    """The common initial running state of both couplings."""

    omega: float  # crank speed [rad/s]
    tau_mean: float  # mean crank torque at constant speed [N m]
    tau_initial: float  # crank torque at angle 0 at constant speed [N m]
    current: float  # armature current [A]
    motor_angle: float  # theta_m (theta_g = 0) [rad]
    motor_speed: float  # w_m = w_g [rad/s]
    shaft_torque: float  # tau_s [N m]


# --------------------------------------------------------------------------------------
# FMU access (fmpy FMU2Slave)
# --------------------------------------------------------------------------------------


class FmuLog:
    """Collects FMU log messages per instance name. fmpy's native logger proxy (needed to
    format the FMU's "%s" messages) keeps ONE Python logger per process: a program must
    create one FmuLog only and share it (the pytest suite passes its own, see `use_log`)."""

    def __init__(self):
        from fmpy import calloc, free
        from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                               fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
        from fmpy.logging import addLoggerProxy

        self._messages: dict[str, list[tuple[int, str, str]]] = {}
        self._logger = fmi2CallbackLoggerTYPE(self._log)
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = self._logger
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(ctypes.byref(self.callbacks))

    def _log(self, env, instance_name, status, category, message):
        name = instance_name.decode("utf-8", "replace") if instance_name else ""
        self._messages.setdefault(name, []).append(
            (int(status), category.decode("utf-8", "replace") if category else "",
             message.decode("utf-8", "replace") if message else ""))

    def messages(self, instance_name):
        return list(self._messages.get(instance_name, []))


_LOG = None
_NAMES = itertools.count()
_UNZIPPED: dict[str, tuple] = {}

# Parameters set on every FMU instance before the run's own: the seed's 18-dof model (one
# element per link, level linear), which the README's figures of this script are of and which
# keeps the study fast; {} runs the FMUs' defaults (the converged mesh, level stiffened). The
# FMUs export_fmus packages keep their description's own mesh instead (level linear only).
FMU_PARAMETERS = {"mesh.elements_per_link": 1, "model.level": 0}
_DESCRIBED_MESH: set[str] = set()


def use_log(log):
    """Use an existing log collector (an object with `.callbacks` and `.messages(name)`)."""
    global _LOG
    _LOG = log


def _log():
    global _LOG
    if _LOG is None:
        _LOG = FmuLog()
    return _LOG


class FmuError(RuntimeError):
    """An FMI call failed; the message carries the FMU's error log."""


class Fmu:
    """One FMU2Slave instance with access by variable name."""

    def __init__(self, path, prefix):
        from fmpy import extract
        from fmpy.fmi2 import FMU2Slave
        from fmpy.model_description import read_model_description

        path = str(Path(path).resolve())
        if path not in _UNZIPPED:
            md = read_model_description(path)
            tmp = tempfile.mkdtemp(prefix="drivetrain-fmu-")
            atexit.register(shutil.rmtree, tmp, ignore_errors=True)
            unzipdir = extract(path, tmp)
            _UNZIPPED[path] = (md, unzipdir)
        md, unzipdir = _UNZIPPED[path]
        self.parameters = dict(FMU_PARAMETERS)
        if path in _DESCRIBED_MESH:
            self.parameters.pop("mesh.elements_per_link", None)
        self.md = md
        self.vars = {v.name: v for v in md.modelVariables}
        self.name = f"{prefix}-{next(_NAMES)}"
        self.fmu = FMU2Slave(guid=md.guid, modelIdentifier=md.coSimulation.modelIdentifier,
                             unzipDirectory=unzipdir, instanceName=self.name)
        self.fmu.instantiate(callbacks=_log().callbacks, loggingOn=False)
        self._state = None
        self.t = 0.0

    def vr(self, name):
        return self.vars[name].valueReference

    def errors(self):
        return [m for status, _, m in _log().messages(self.name) if status >= 3]

    def call(self, what, fn, *args):
        try:
            return fn(*args)
        except Exception as exc:  # fmpy raises Exception("fmi2... failed with status 3")
            log = "; ".join(self.errors()) or "(no message)"
            raise FmuError(f"{what}: {exc} -- FMU log: {log}") from exc

    def initialize(self, values):
        """setupExperiment at t = 0, FMU_PARAMETERS and `values` set in initialization mode
        (typed by name)."""
        self.call("setupExperiment", self.fmu.setupExperiment, None, 0.0)
        self.call("enterInitializationMode", self.fmu.enterInitializationMode)
        for name, value in {**self.parameters, **values}.items():
            var = self.vars[name]
            setter, cast = {"Real": (self.fmu.setReal, float),
                            "Boolean": (self.fmu.setBoolean, bool),
                            "Integer": (self.fmu.setInteger, int)}[var.type]
            self.call(f"set {name} = {value}", setter, [var.valueReference], [cast(value)])
        self.call("exitInitializationMode", self.fmu.exitInitializationMode)
        self.t = 0.0

    def set_reals(self, vrs, values):
        self.call("setReal", self.fmu.setReal, vrs, values)

    def get_reals(self, vrs):
        return self.fmu.getReal(vrs)

    def do_step(self, h, rollback_possible=False):
        self.call(f"doStep(t = {self.t:.6g}, h = {h:.3g})", self.fmu.doStep, self.t, h,
                  0 if rollback_possible else 1)
        self.t += h

    def save(self):
        """fmi2GetFMUstate into the instance's one state slot (reused)."""
        from fmpy.fmi2 import fmi2FMUstate

        if self._state is None:
            self._state = fmi2FMUstate()
        self.call("getFMUstate", self.fmu.fmi2GetFMUstate, self.fmu.component,
                  ctypes.byref(self._state))
        self._saved_t = self.t

    def restore(self):
        self.call("setFMUstate", self.fmu.setFMUstate, self._state)
        self.t = self._saved_t

    def free(self):
        if self.fmu is not None:
            if self._state is not None:
                try:
                    self.fmu.freeFMUstate(self._state)
                except Exception:
                    pass
            self.fmu.freeInstance()
            self.fmu = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.free()


# --------------------------------------------------------------------------------------
# Operating point
# --------------------------------------------------------------------------------------


def crank_torque_curve(fmu_angle, omega=OMEGA0, steps=720, max_step=FMU_MAX_STEP):
    """The crank torque [N m] at the crank angles 2 pi j / steps, j = 0 .. steps, at
    constant speed `omega` [rad/s] in the periodic steady state of the angle-driven FMU."""
    period = 2.0 * math.pi / omega
    h = period / steps
    with Fmu(fmu_angle, "load") as f:
        f.initialize({"init.steady_state": True, "crank.speed": omega,
                      "solver.max_step": max_step})
        vr = [f.vr("crank.angle"), f.vr("crank.speed"), f.vr("crank.acceleration")]
        vt = [f.vr("crank.torque")]
        torque = [f.get_reals(vt)[0]]
        for j in range(steps):
            f.set_reals(vr, [omega * j * h, omega, 0.0])
            f.do_step(h)
            torque.append(f.get_reals(vt)[0])
    return np.array(torque)


def crank_load(fmu_angle, omega=OMEGA0, steps=720, max_step=FMU_MAX_STEP):
    """(mean crank torque over one revolution, crank torque at angle 0) [N m] at constant
    speed in the periodic steady state of the angle-driven FMU (trapezoidal mean of the
    torque at the communication points)."""
    torque = crank_torque_curve(fmu_angle, omega, steps, max_step)
    return float((torque[1:] + torque[:-1]).sum() / (2 * steps)), float(torque[0])


def energy_swing(torque):
    """The largest minus the smallest work [J] of the crank torque less its mean over one
    revolution (`torque` at equidistant crank angles from 0 to 2 pi, trapezoidal rule): the
    energy a flywheel must take up and give back to keep the speed constant."""
    torque = np.asarray(torque, dtype=float)
    dtheta = 2.0 * math.pi / (len(torque) - 1)
    work = np.concatenate([[0.0], np.cumsum(0.5 * (torque[1:] + torque[:-1]) * dtheta)])
    work -= np.linspace(0.0, work[-1], len(work))
    return float(work.max() - work.min())


def operating_point(dt: Drivetrain, tau_mean, tau_initial, omega=OMEGA0):
    """The supply voltage for `omega` at the mean load, and the common initial state: motor
    at n omega, armature current for the mean load (k i0 = tau_mean / n), shaft twisted to
    carry the crank's instantaneous load at angle 0 (tau_s0 = tau_initial / n, so that the
    gearbox input starts without acceleration, as the FMUs' constant-speed steady state)."""
    current = tau_mean / (dt.n * dt.k)
    w_m = dt.n * omega
    dt = replace(dt, V=dt.k * w_m + dt.R * current)
    tau_s = tau_initial / dt.n
    return dt, Start(omega=omega, tau_mean=tau_mean, tau_initial=tau_initial, current=current,
                     motor_angle=tau_s / dt.k_s, motor_speed=w_m, shaft_torque=tau_s)


def scaled_drivetrain(swing, omega, base=Drivetrain()):
    """The four-bar drivetrain `base` made similar for a mechanism whose constant-speed crank
    torque has the energy swing `swing` [J] at the crank speed `omega` [rad/s]
    (`Drivetrain.similar`, torque ratio = swing / FOUR_BAR_ENERGY_SWING, speed ratio =
    omega / OMEGA0, gear ratio for the motor speed MOTOR_SPEED)."""
    if not (swing > 0.0 and math.isfinite(swing)):
        raise ValueError(f"energy swing of the crank torque {swing!r} J: must be positive")
    return base.similar(swing / FOUR_BAR_ENERGY_SWING, omega / OMEGA0, MOTOR_SPEED / omega)


def time_scale(omega):
    """The power of two nearest to OMEGA0 / omega: the communication steps and the FMUs'
    max_step of the study scaled by it keep their ratios to the crank period (within a
    factor sqrt 2) and remain exact binary fractions that divide each other."""
    return 2.0 ** round(math.log2(OMEGA0 / omega))


def revolutions_duration(revolutions, omega, step):
    """`revolutions` crank periods at `omega` [rad/s] and a tenth of one more (the crank may
    run slower than `omega` on average), rounded up to a multiple of `step` [s] (so that
    every run of the study ends at a point of the reference)."""
    return math.ceil((revolutions + 0.1) * 2.0 * math.pi / omega / step) * step


def probes(fmu_path):
    """The probes of the FMU's mechanism, in the FMU's order: the names p with the outputs
    `p.stress` and `p.deflection`."""
    from fmpy.model_description import read_model_description

    outputs = [v.name for v in read_model_description(str(fmu_path)).modelVariables
               if v.causality == "output"]
    names = set(outputs)
    return [n[: -len(".stress")] for n in outputs if n.endswith(".stress")
            and n[: -len(".stress")] + ".deflection" in names]


def export_fmus(mechanism, folder, ked=None):
    """Both FMUs of the mechanism description `mechanism` (JSON file), packaged with
    `ked export --mechanism ... --described-mesh [--drive torque]` into `folder`: (angle FMU,
    torque FMU), with the description's own element counts."""
    ked = Path(ked) if ked else REPO / "target" / "release" / "ked"
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    stem = Path(mechanism).stem
    angle, torque = folder / f"{stem}.fmu", folder / f"{stem}_Torque.fmu"
    for path, drive in [(angle, []), (torque, ["--drive", "torque"])]:
        subprocess.run([str(ked), "export", "--mechanism", str(mechanism), "--described-mesh",
                        *drive, "-o", str(path)], check=True, capture_output=True, text=True)
        _DESCRIBED_MESH.add(str(path.resolve()))
    return str(angle), str(torque)


# --------------------------------------------------------------------------------------
# The master's integration
# --------------------------------------------------------------------------------------


def rk4(f, x, h, substeps=SUBSTEPS):
    """`substeps` classical RK4 steps of dx/dt = f(t, x) over [0, h] (t from the start of
    the communication step)."""
    s = h / substeps
    t = 0.0
    for _ in range(substeps):
        k1 = f(t, x)
        k2 = f(t + 0.5 * s, [a + 0.5 * s * b for a, b in zip(x, k1)])
        k3 = f(t + 0.5 * s, [a + 0.5 * s * b for a, b in zip(x, k2)])
        k4 = f(t + s, [a + s * b for a, b in zip(x, k3)])
        x = [a + s / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
             for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4)]
        t += s
    return x


def rhs_a(p: Drivetrain, x, tau_c):
    """Coupling A: x = (i, theta_m, w_m, theta_g, w_g, W_el, W_R, W_c, W_crank), crank
    torque tau_c. The W are works since the start [J]: electrical input V i, copper loss
    R i^2, shaft damping c_s (w_m - w_g)^2, work on the crank tau_c w_g / n."""
    i, th_m, w_m, th_g, w_g = x[:5]
    tau_s = p.k_s * (th_m - th_g) + p.c_s * (w_m - w_g)
    return [(p.V - p.R * i - p.k * w_m) / p.L, w_m, (p.k * i - tau_s) / p.J_m, w_g,
            (tau_s - tau_c / p.n) / p.J_g,
            p.V * i, p.R * i * i, p.c_s * (w_m - w_g) ** 2, tau_c * w_g / p.n]


def step_a(p, x, h, tau0, tau1, substeps=SUBSTEPS):
    """The master of coupling A over one communication step, tau_crank changing linearly
    from tau0 to tau1."""
    slope = (tau1 - tau0) / h
    return rk4(lambda t, y: rhs_a(p, y, tau0 + slope * t), x, h, substeps)


def rhs_b(p: Drivetrain, x, th_g, w_g):
    """Coupling B: x = (i, theta_m, w_m, W_el, W_R, W_c, W_gear), gearbox input angle and
    speed given; W_gear: work of the shaft on the gearbox input, tau_s w_g [J]."""
    i, th_m, w_m = x[:3]
    tau_s = p.k_s * (th_m - th_g) + p.c_s * (w_m - w_g)
    return [(p.V - p.R * i - p.k * w_m) / p.L, w_m, (p.k * i - tau_s) / p.J_m,
            p.V * i, p.R * i * i, p.c_s * (w_m - w_g) ** 2, tau_s * w_g]


def step_b(p, x, h, th_g0, w_g, substeps=SUBSTEPS):
    """The master of coupling B over one communication step, theta_g = th_g0 + w_g t."""
    return rk4(lambda t, y: rhs_b(p, y, th_g0 + w_g * t, w_g), x, h, substeps)


# --------------------------------------------------------------------------------------
# Runs
# --------------------------------------------------------------------------------------

FMU_ENERGY = ("energy.kinetic", "energy.strain", "energy.driver_work", "energy.damping_work")
RECORD = ("time", "crank_angle", "crank_speed", "crank_acceleration", "crank_torque", "stress",
          "current", "motor_speed", "shaft_torque", "W_el", "W_R", "W_c", "W_mech",
          "fmu_kinetic", "fmu_strain", "fmu_driver_work", "fmu_damping_work")
"""Recorded at every communication point. crank_acceleration: the input of the angle FMU
(A), the output of the torque FMU (B); crank_torque: the output (A), the input held over the
next step (B); W_el, W_R, W_c: works of the master since the start (electrical input, copper
loss, shaft damping) [J]; W_mech: work the master delivers to the crank (A, tau_c w_g / n)
or to the gearbox input (B, tau_s w_g) [J]; fmu_*: the FMU's energy outputs [J]."""


@dataclass
class Run:
    """Time history at the communication points (SI units) and the run's status."""

    scheme: str
    h: float
    status: str = "ok"  # "ok" or "unstable: <reason>"
    data: dict = field(default_factory=dict)
    iterations: list = field(default_factory=list)  # FMU steps per communication step (A iterative, A Jacobian)
    inertias: list = field(default_factory=list)  # A Jacobian: d(crank.torque)/d(crank.acceleration) [kg m2]
    not_converged: int = 0  # steps at the iteration limit
    wall: float = 0.0

    @property
    def ok(self):
        return self.status == "ok"

    def __getitem__(self, key):
        return self.data[key]

    def mean_iterations(self):
        return float(np.mean(self.iterations)) if self.iterations else float("nan")


class Diverged(RuntimeError):
    pass


def _check(speed_ratio, t):
    """`speed_ratio`: the crank speed over the operating speed (the runs start at 1)."""
    if not math.isfinite(speed_ratio) or abs(speed_ratio - 1.0) > 1.0:
        raise Diverged(f"crank speed {speed_ratio:.4g} times the operating speed at "
                       f"t = {t:.4g} s (diverged)")


def _finish(run, rows, started, error=None):
    run.wall = time.perf_counter() - started
    if error is not None:
        run.status = f"unstable: {error}"
    arr = np.array(rows, dtype=float) if rows else np.zeros((0, len(RECORD)))
    run.data = {k: arr[:, j] for j, k in enumerate(RECORD)}
    return run


def run_angle(fmu_path, p: Drivetrain, start: Start, h, duration, iterative,
              substeps=SUBSTEPS, tol=1e-8, max_iterations=25, probe=DEFAULT_PROBE,
              max_step=FMU_MAX_STEP, jacobian=False):
    """Coupling A (angle-driven FMU). `tol`: convergence of the iteration, |r| h < tol w0
    (the crank speeds of FMU and master at the end of the step differ by less than
    tol w0). `probe`: the probe whose `<probe>.stress` is recorded as "stress";
    `max_step`: the FMU's solver.max_step [s]. `jacobian` (with `iterative` False): the
    "A Jacobian" scheme, the algebraic loop solved at each communication point with the
    FMU's d(crank.torque)/d(crank.acceleration), one FMU step per communication step."""
    name = "A Jacobian" if jacobian else "A iterative" if iterative else "A explicit"
    run = Run(name, h)
    started = time.perf_counter()
    steps = int(round(duration / h))
    rows = []
    n = p.n
    x = [start.current, start.motor_angle, start.motor_speed, 0.0, start.motor_speed,
         0.0, 0.0, 0.0, 0.0]
    try:
        with Fmu(fmu_path, "drive-A") as f:
            f.initialize({"init.steady_state": True, "crank.angle": 0.0,
                          "crank.speed": start.omega, "crank.acceleration": 0.0,
                          "solver.max_step": max_step})
            v_in = [f.vr("crank.angle"), f.vr("crank.speed"), f.vr("crank.acceleration")]
            v_out = [f.vr(v) for v in ("crank.torque", f"{probe}.stress") + FMU_ENERGY]
            out = f.get_reals(v_out)

            def record(t, x, alpha, out):
                rows.append([t, x[3] / n, x[4] / n, alpha, out[0], out[1], x[0], x[2],
                             p.shaft_torque(x[1], x[2], x[3], x[4])] + x[5:9] + out[2:6])

            alpha = rhs_a(p, x, out[0])[4] / n
            record(0.0, x, alpha, out)
            slope = None  # dr/dalpha from the previous step's secant
            tol_r = tol * start.omega / h
            for j in range(steps):
                t = j * h
                tau = out[0]
                if jacobian:
                    # At the communication point the FMU's torque answers the motion set
                    # there and is affine in the crank acceleration: tau(a) = tau* +
                    # I_eff (a - a*), I_eff = d(crank.torque)/d(crank.acceleration), the
                    # mechanism's effective inertia with its elastic dofs free. The loop
                    # J_g n a = tau_s - tau(a) / n is then solved exactly, in one pass.
                    f.set_reals(v_in, [x[3] / n, x[4] / n, alpha])
                    tau_star = f.get_reals(v_out[:1])[0]
                    inertia = f.call("getDirectionalDerivative", f.fmu.getDirectionalDerivative,
                                     v_out[:1], v_in[2:], [1.0])[0]
                    tau_s = p.shaft_torque(*x[1:5])
                    a_new = (tau_s - (tau_star - inertia * alpha) / n) / (p.J_g * n
                                                                           + inertia / n)
                    f.set_reals(v_in[2:], [a_new])
                    tau0 = f.get_reals(v_out[:1])[0]
                    f.do_step(h)
                    out = f.get_reals(v_out)
                    # The master over the step: the crank torque from its value answering
                    # a_new at the start to the FMU's at the end.
                    x = step_a(p, x, h, tau0, out[0], substeps)
                    alpha = a_new
                    run.iterations.append(1)
                    run.inertias.append(inertia)
                elif not iterative:
                    alpha = rhs_a(p, x, tau)[4] / n
                    f.set_reals(v_in, [x[3] / n, x[4] / n, alpha])
                    f.do_step(h)
                    x = step_a(p, x, h, tau, tau, substeps)
                    out = f.get_reals(v_out)
                else:
                    f.save()
                    w0 = x[4] / n

                    def evaluate(a, first):
                        if not first:
                            f.restore()
                        f.set_reals(v_in, [x[3] / n, w0, a])
                        f.do_step(h, rollback_possible=True)
                        out1 = f.get_reals(v_out)
                        x1 = step_a(p, x, h, tau, out1[0], substeps)
                        return a - (x1[4] / n - w0) / h, (x1, out1)

                    a0 = alpha
                    r0, result = evaluate(a0, True)
                    count = 1
                    while abs(r0) > tol_r and count < max_iterations:
                        if slope is None or not math.isfinite(slope) or slope == 0.0:
                            a1 = a0 - r0  # first step: a fixed-point step
                        else:
                            a1 = a0 - r0 / slope
                        r1, result = evaluate(a1, False)
                        count += 1
                        if a1 != a0 and r1 != r0:
                            slope = (r1 - r0) / (a1 - a0)
                        a0, r0 = a1, r1
                    if abs(r0) > tol_r:
                        run.not_converged += 1
                    run.iterations.append(count)
                    alpha = a0
                    x, out = result
                _check(x[4] / n / start.omega, t + h)
                record((j + 1) * h, x, alpha, out)
    except (FmuError, Diverged, OverflowError, ValueError, ZeroDivisionError) as exc:
        return _finish(run, rows, started, exc)
    return _finish(run, rows, started)


def run_torque(fmu_path, p: Drivetrain, start: Start, h, duration, substeps=SUBSTEPS,
               probe=DEFAULT_PROBE, max_step=FMU_MAX_STEP):
    """Coupling B (torque-driven FMU, gearbox input inertia inside the FMU); `probe`,
    `max_step` as in `run_angle`."""
    run = Run("B explicit", h)
    started = time.perf_counter()
    steps = int(round(duration / h))
    rows = []
    n = p.n
    x = [start.current, start.motor_angle, start.motor_speed, 0.0, 0.0, 0.0, 0.0]
    try:
        with Fmu(fmu_path, "drive-B") as f:
            f.initialize({"init.steady_state": True, "crank.angle0": 0.0,
                          "crank.speed0": start.omega, "drive.inertia": p.J_g * n * n,
                          "crank.torque": n * start.shaft_torque,
                          "solver.max_step": max_step})
            v_in = [f.vr("crank.torque")]
            v_out = [f.vr(v) for v in ("crank.angle", "crank.speed", "crank.acceleration",
                                       f"{probe}.stress") + FMU_ENERGY]
            out = f.get_reals(v_out)
            for j in range(steps + 1):
                th_c, w_c = out[0], out[1]
                tau_s = p.shaft_torque(x[1], x[2], n * th_c, n * w_c)
                rows.append([j * h, th_c, w_c, out[2], n * tau_s, out[3], x[0], x[2], tau_s]
                            + x[3:7] + out[4:8])
                _check(w_c / start.omega, j * h)
                if j == steps:
                    break
                f.set_reals(v_in, [n * tau_s])
                f.do_step(h)
                x = step_b(p, x, h, n * th_c, n * w_c, substeps)
                out = f.get_reals(v_out)
    except (FmuError, Diverged, OverflowError, ValueError, ZeroDivisionError) as exc:
        return _finish(run, rows, started, exc)
    return _finish(run, rows, started)


def run_scheme(scheme, fmu_angle, fmu_torque, p, start, h, duration, **fmu):
    """One run; `fmu`: `probe` and `max_step` (see `run_angle`)."""
    if scheme == "A explicit":
        return run_angle(fmu_angle, p, start, h, duration, iterative=False, **fmu)
    if scheme == "A iterative":
        return run_angle(fmu_angle, p, start, h, duration, iterative=True, **fmu)
    if scheme == "A Jacobian":
        return run_angle(fmu_angle, p, start, h, duration, iterative=False, jacobian=True, **fmu)
    if scheme == "B explicit":
        return run_torque(fmu_torque, p, start, h, duration, **fmu)
    raise ValueError(scheme)


# --------------------------------------------------------------------------------------
# Convergence study
# --------------------------------------------------------------------------------------


def deviation(run: Run, ref: Run, key):
    """Largest |run - ref| of `key` at the run's communication points (which are also points
    of the finer reference). NaN for an unstable run."""
    if not run.ok:
        return float("nan")
    idx = np.rint(run["time"] / ref.h).astype(int)
    off_grid = np.abs(idx * ref.h - run["time"]) > 1e-9
    if np.any(off_grid) or idx[-1] >= len(ref["time"]):
        raise ValueError(f"the points of h = {run.h} are not points of the reference")
    return float(np.max(np.abs(run[key] - ref[key][idx])))


@dataclass
class Study:
    drivetrain: Drivetrain
    start: Start
    steps: list
    duration: float
    reference: Run
    runs: dict  # (scheme, h) -> Run
    probe: str = DEFAULT_PROBE  # the probe whose stress the runs record
    max_step: float = FMU_MAX_STEP  # the FMUs' solver.max_step [s]

    def deviations(self, key):
        return {(s, h): deviation(r, self.reference, key) for (s, h), r in self.runs.items()}


def study(fmu_angle, fmu_torque, steps=STEPS, duration=DURATION, drivetrain=Drivetrain(),
          schemes=SCHEMES, progress=None, omega=OMEGA0, probe=DEFAULT_PROBE,
          max_step=FMU_MAX_STEP):
    """All runs of the convergence study at the crank speed `omega` [rad/s]; the reference
    is A iterative at min(steps)/2. `probe`, `max_step`: see `run_angle` (`max_step` must
    divide min(steps)/2)."""
    tau_mean, tau_initial = crank_load(fmu_angle, omega, max_step=max_step)
    p, start = operating_point(drivetrain, tau_mean, tau_initial, omega)
    fmu = {"probe": probe, "max_step": max_step}
    if progress:
        progress(f"crank torque at {omega * RAD_S_TO_RPM:g} rpm: mean {tau_mean:.4f} N m, at "
                 f"angle 0 {tau_initial:.4f} N m; V = {p.V:.4f} V")
    h_ref = min(steps) / 2.0
    reference = run_scheme("A iterative", fmu_angle, fmu_torque, p, start, h_ref, duration,
                           **fmu)
    if progress:
        progress(f"reference: A iterative h = {h_ref:8.2e} s: {reference.status} "
                 f"({reference.wall:.2f} s)")
    if not reference.ok:
        raise RuntimeError(f"the reference run failed: {reference.status}")
    runs = {}
    for scheme in schemes:
        for h in steps:
            r = run_scheme(scheme, fmu_angle, fmu_torque, p, start, h, duration, **fmu)
            runs[(scheme, h)] = r
            if progress:
                progress(f"{scheme:12s} h = {h:8.2e} s: {r.status} ({r.wall:.2f} s)")
    return Study(p, start, list(steps), duration, reference, runs, probe, max_step)


def table(st: Study):
    """The convergence table as text."""
    dw = st.deviations("crank_speed")
    ds = st.deviations("stress")
    lines = [f"largest deviation from the reference (A iterative, h = {st.reference.h:g} s) "
             f"over {st.duration:g} s: crank speed [rpm] / {st.probe} stress [MPa]",
             f"{'h [s]':>9}" + "".join(f" | {s:>23}" for s in SCHEMES)]
    for h in st.steps:
        cells = []
        for s in SCHEMES:
            r = st.runs.get((s, h))
            if r is None:
                cells.append(f"{'-':>23}")
            elif not r.ok:
                cells.append(f"{'unstable':>23}")
            else:
                cells.append(f"{dw[(s, h)] * RAD_S_TO_RPM:10.3e} / {ds[(s, h)] / 1e6:10.3e}")
        lines.append(f"{h:9.2e}" + "".join(f" | {c}" for c in cells))
    lines.append("")
    lines.append("A iterative: FMU steps per communication step (mean, max), steps at the limit;"
                 " A Jacobian: 1 FMU step and 1 directional derivative per step; wall time [s]")
    for h in st.steps:
        r = st.runs.get(("A iterative", h))
        j = st.runs.get(("A Jacobian", h))
        if r is not None and r.iterations:
            wall = f"; wall {r.wall:.2f} s" + (f" (A Jacobian {j.wall:.2f} s)" if j else "")
            lines.append(f"  h = {h:8.2e} s: {r.mean_iterations():.2f}, {max(r.iterations)}, "
                         f"{r.not_converged}{wall}")
    j = next((r for (s, _), r in st.runs.items() if s == "A Jacobian" and r.inertias), None)
    if j is not None:
        lines.append(f"A Jacobian: d(crank.torque)/d(crank.acceleration) {min(j.inertias):.4g} .. "
                     f"{max(j.inertias):.4g} kg m2 (the mechanism's effective inertia; J_g n^2 = "
                     f"{st.drivetrain.J_g * st.drivetrain.n ** 2:.4g} kg m2)")
    ref = st.reference
    lines.append(f"  reference h = {ref.h:8.2e} s: {ref.mean_iterations():.2f}, "
                 f"{max(ref.iterations)}, {ref.not_converged}")
    unstable = [(s, h, r.status) for (s, h), r in st.runs.items() if not r.ok]
    if unstable:
        lines.append("")
        lines.append("unstable runs:")
        for s, h, status in unstable:
            lines.append(f"  {s} h = {h:g}: {status}")
    return "\n".join(lines)


def summary(run: Run, p: Drivetrain, settle=0.1):
    """Ranges and means of one run at the communication points from t = `settle` on."""
    m = run["time"] >= settle - 1e-12
    rpm = run["crank_speed"][m] * RAD_S_TO_RPM
    return {
        "crank_rpm_mean": float(rpm.mean()),
        "crank_rpm_min": float(rpm.min()),
        "crank_rpm_max": float(rpm.max()),
        "current_mean": float(run["current"][m].mean()),
        "current_min": float(run["current"][m].min()),
        "current_max": float(run["current"][m].max()),
        "shaft_torque_min": float(run["shaft_torque"][m].min()),
        "shaft_torque_max": float(run["shaft_torque"][m].max()),
        "stress_min": float(run["stress"][m].min()),
        "stress_max": float(run["stress"][m].max()),
    }


def energy_account(run: Run, p: Drivetrain, t0, t1=None):
    """Energy flows of a run between the times t0 and t1 (default: the end) [J], every
    quantity interpolated linearly between the communication points. Master: electrical
    input, copper loss, shaft damping, change of the energy stored in the inductance, the
    rotors and the shaft, the work delivered to the FMU, and the residual of the master's
    balance. FMU: its driver work, change of kinetic + strain energy, damping work, and the
    energy the model creates, dE + W_damping - W_driver (0 for a passive mechanism)."""
    t = run["time"]
    t1 = float(t[-1]) if t1 is None else t1

    def d(values):
        return float(np.interp(t1, t, values) - np.interp(t0, t, values))

    w_g = p.n * run["crank_speed"]
    w_m = run["motor_speed"]
    twist = (run["shaft_torque"] - p.c_s * (w_m - w_g)) / p.k_s
    stored = 0.5 * p.L * run["current"] ** 2 + 0.5 * p.J_m * w_m ** 2 + 0.5 * p.k_s * twist ** 2
    if run.scheme.startswith("A"):
        stored = stored + 0.5 * p.J_g * w_g ** 2  # in B the gearbox input is in the FMU
    acc = {"duration": t1 - t0, "electric": d(run["W_el"]), "copper": d(run["W_R"]),
           "shaft_damping": d(run["W_c"]), "stored": d(stored), "to_fmu": d(run["W_mech"]),
           "fmu_driver_work": d(run["fmu_driver_work"]),
           "fmu_dE": d(run["fmu_kinetic"] + run["fmu_strain"]),
           "fmu_damping_work": d(run["fmu_damping_work"])}
    acc["master_residual"] = acc["electric"] - (acc["copper"] + acc["shaft_damping"]
                                                + acc["stored"] + acc["to_fmu"])
    acc["fmu_created"] = acc["fmu_dE"] + acc["fmu_damping_work"] - acc["fmu_driver_work"]
    return acc


def richardson_b(st: Study, key="crank_speed"):
    """Largest |2 B(h) - B(2h) - reference| over the common points for the two smallest
    steps of B: the first-order error of B's held torque removed, what remains is the
    difference between the couplings' limits. NaN if either run is unstable."""
    hs = sorted(st.steps)
    if len(hs) < 2:
        return float("nan")
    fine, coarse = st.runs.get(("B explicit", hs[0])), st.runs.get(("B explicit", hs[1]))
    if fine is None or coarse is None or not (fine.ok and coarse.ok):
        return float("nan")
    ratio = int(round(coarse.h / fine.h))
    idx = np.rint(coarse["time"] / st.reference.h).astype(int)
    extrapolated = (ratio * fine[key][::ratio] - coarse[key]) / (ratio - 1)
    return float(np.max(np.abs(extrapolated - st.reference[key][idx])))


def revolution_times(run: Run):
    """The times at which the crank completes revolution 1, 2, ... (crank angle 2 pi k,
    interpolated linearly between the communication points)."""
    angle, t = run["crank_angle"], run["time"]
    count = int(np.floor(angle[-1] / (2.0 * math.pi)))
    return [float(np.interp(2.0 * math.pi * k, angle, t)) for k in range(1, count + 1)]


def periodic_regime(fmu_angle, p: Drivetrain, start: Start, h=LONG_STEP, duration=LONG_DURATION,
                    first=LONG_FIRST_REVOLUTION, **fmu):
    """A iterative over `duration`, and its energy account from the end of revolution
    `first` (the start transient has died out) to the end of the last complete one.
    `fmu`: `probe` and `max_step` (see `run_angle`)."""
    run = run_angle(fmu_angle, p, start, h, duration, iterative=True, **fmu)
    if not run.ok:
        raise RuntimeError(f"the long run failed: {run.status}")
    ends = revolution_times(run)
    return run, energy_account(run, p, ends[first - 1], ends[-1]), (first, len(ends))


def format_account(e):
    T = e["duration"]
    return (f"mean power [W]: electrical {e['electric'] / T:.4g} = copper {e['copper'] / T:.4g} "
            f"+ shaft damping {e['shaft_damping'] / T:.4g} + stored {e['stored'] / T:.4g} + "
            f"to the FMU {e['to_fmu'] / T:.4g} (residual {e['master_residual'] / T:.1e}); FMU: "
            f"driver work {e['fmu_driver_work'] / T:.4g}, d(kinetic + strain) "
            f"{e['fmu_dE'] / T:.4g}, damping {e['fmu_damping_work'] / T:.4g}, created by the model "
            f"{e['fmu_created'] / T:.4g}")


# --------------------------------------------------------------------------------------
# Figures
# --------------------------------------------------------------------------------------


def plot_history(st: Study, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    h = min(st.steps)
    runs = [(st.reference, f"A iterative, h = {st.reference.h:g} s", "-", 1.4)]
    b = st.runs.get(("B explicit", h))
    if b is not None and b.ok:
        runs.append((b, f"B explicit, h = {h:g} s", "--", 1.1))
    a = st.runs.get(("A explicit", h))
    if a is not None and a.ok:
        runs.append((a, f"A explicit, h = {h:g} s", ":", 1.1))
    a = st.runs.get(("A Jacobian", h))
    if a is not None and a.ok:
        runs.append((a, f"A Jacobian, h = {h:g} s", "-.", 1.1))
    fig, axes = plt.subplots(4, 1, figsize=(9, 10), sharex=True, constrained_layout=True)
    rpm0 = st.start.omega * RAD_S_TO_RPM
    panels = [("crank_speed", lambda v: v * RAD_S_TO_RPM - rpm0, f"crank speed - {rpm0:.6g} [rpm]"),
              ("current", lambda v: v, "armature current [A]"),
              ("shaft_torque", lambda v: v, "shaft torque tau_s [N m]"),
              ("stress", lambda v: v / 1e6, f"{st.probe} stress [MPa]")]
    for ax, (key, f, label) in zip(axes, panels):
        for r, name, style, lw in runs:
            ax.plot(r["time"], f(r[key]), style, lw=lw, label=name)
        ax.set_ylabel(label)
        ax.grid(True)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time [s]")
    p = st.drivetrain
    what = "four-bar" if st.probe == DEFAULT_PROBE else "mechanism"
    axes[0].set_title(f"DC motor + elastic shaft + gearbox (n = {p.n:.4g}) driving the KED {what} "
                      f"at {rpm0:.6g} rpm: both couplings")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_convergence(st: Study, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5), constrained_layout=True)
    for ax, key, scale, label in [(axes[0], "crank_speed", RAD_S_TO_RPM, "crank speed [rpm]"),
                                  (axes[1], "stress", 1e-6, f"{st.probe} stress [MPa]")]:
        dev = st.deviations(key)
        top = np.nanmax([v for v in dev.values()] + [1e-12]) * scale
        for j, (scheme, marker) in enumerate(zip(SCHEMES, "sodx")):
            hs = [h for h in st.steps if (scheme, h) in st.runs]
            vals = [dev[(scheme, h)] * scale for h in hs]
            ok = [math.isfinite(v) for v in vals]
            line, = ax.loglog([h for h, o in zip(hs, ok) if o], [v for v, o in zip(vals, ok) if o],
                              marker=marker, label=scheme)
            bad = [h for h, o in zip(hs, ok) if not o]
            if bad:
                ax.loglog(bad, [top * 3 * 1.8 ** j] * len(bad), linestyle="none", marker="X",
                          ms=10, color=line.get_color(), label=f"{scheme}: unstable")
        hs = np.array(st.steps)
        ax.loglog(hs, top * (hs / hs.max()), "k:", lw=0.8, label="slope 1")
        ax.loglog(hs, top * (hs / hs.max()) ** 2, "k-.", lw=0.8, label="slope 2")
        ax.set_xticks(st.steps)
        ax.set_xticks([], minor=True)
        ax.set_xticklabels([f"{h:g}" for h in st.steps], rotation=30)
        ax.set_xlabel("communication step h [s]")
        ax.set_ylabel(f"max deviation of the {label}")
        ax.grid(True, which="both", lw=0.4)
        ax.legend(fontsize=8)
    fig.suptitle(f"deviation from A iterative at h = {st.reference.h:g} s over {st.duration:g} s")
    fig.savefig(path, dpi=110)
    plt.close(fig)


# --------------------------------------------------------------------------------------


def _setting(text):
    name, sep, value = text.partition("=")
    if not sep or name not in Drivetrain.__dataclass_fields__ or name == "V":
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected NAME=VALUE with NAME one of n, R, L, k, J_m, J_g, k_s, c_s")
    try:
        return name, float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: {value!r} is not a number") from None


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true",
                        help=f"{QUICK_DURATION:g} s and steps {QUICK_STEPS} (for CI; both "
                             "scaled by the time scale at another speed)")
    parser.add_argument("--mechanism", help="a mechanism description (JSON): its two FMUs are "
                        "exported with `ked export` (into a temporary folder) and used "
                        "instead of --fmu-*")
    parser.add_argument("--ked", default=str(REPO / "target" / "release" / "ked"),
                        help="the ked executable for --mechanism")
    parser.add_argument("--fmu-angle", default=str(DEFAULT_FMU_ANGLE))
    parser.add_argument("--fmu-torque", default=str(DEFAULT_FMU_TORQUE))
    parser.add_argument("--speed-rpm", type=float, default=RPM0,
                        help="operating crank speed [rpm] (default %(default)g)")
    parser.add_argument("--probe", help="the probe whose stress is plotted and compared "
                        "(default: the FMU's first probe)")
    parser.add_argument("--drivetrain", choices=("four-bar", "scaled"),
                        help="four-bar: the parameters of `Drivetrain` (the default for the "
                        "default FMUs at 600 rpm); scaled: those made similar for the FMU's "
                        "mechanism and speed (the default otherwise, see the docstring)")
    parser.add_argument("--set", type=_setting, action="append", default=[],
                        metavar="NAME=VALUE", help="override a drivetrain parameter (SI) after "
                        "the choice of --drivetrain, e.g. --set J_m=2e-3; repeatable")
    parser.add_argument("--out", help="folder for the PNGs (default: docs/ for the benchmark, "
                        "out/ otherwise)")
    args = parser.parse_args(argv)

    if args.mechanism:
        if not Path(args.mechanism).is_file():
            parser.error(f"no mechanism description at {args.mechanism} (--mechanism)")
        folder = tempfile.mkdtemp(prefix="drivetrain-export-")
        atexit.register(shutil.rmtree, folder, ignore_errors=True)
        try:
            args.fmu_angle, args.fmu_torque = export_fmus(args.mechanism, folder, args.ked)
        except (OSError, subprocess.CalledProcessError) as exc:
            detail = (getattr(exc, "stderr", "") or str(exc)).strip()
            parser.error(f"ked export --mechanism {args.mechanism} failed: {detail}")
    for path, flag in [(args.fmu_angle, "--fmu-angle"), (args.fmu_torque, "--fmu-torque")]:
        if not Path(path).is_file():
            parser.error(f"no FMU at {path} ({flag}; build it with `ked export`, see the README)")
    if not (args.speed_rpm > 0.0 and math.isfinite(args.speed_rpm)):
        parser.error(f"--speed-rpm {args.speed_rpm}: must be a positive number")
    omega = args.speed_rpm * 2.0 * math.pi / 60.0  # as OMEGA0: equal to it at 600 rpm
    available = probes(args.fmu_angle)
    probe = args.probe or (available[0] if available else None)
    if probe not in available:
        parser.error(f"probe {probe!r} not among the FMU's probes {available} (--probe)")
    benchmark = (not args.mechanism and args.fmu_angle == str(DEFAULT_FMU_ANGLE)
                 and args.speed_rpm == RPM0)
    choice = args.drivetrain or ("four-bar" if benchmark else "scaled")
    scale = 1.0 if omega == OMEGA0 else time_scale(omega)
    max_step = FMU_MAX_STEP * scale
    steps = [h * scale for h in (QUICK_STEPS if args.quick else STEPS)]
    duration = QUICK_DURATION if args.quick else DURATION
    long_duration = LONG_DURATION
    if omega != OMEGA0:  # the same number of revolutions
        duration = revolutions_duration(duration * OMEGA0 / (2 * math.pi), omega, max(steps))
        long_duration = revolutions_duration(LONG_DURATION * OMEGA0 / (2 * math.pi), omega,
                                             max(steps))
    started = time.perf_counter()

    def progress(msg):
        print(f"[{time.perf_counter() - started:6.1f} s] {msg}", file=sys.stderr, flush=True)

    drivetrain = Drivetrain()
    if choice == "scaled":
        torque = crank_torque_curve(args.fmu_angle, omega, max_step=max_step)
        swing = energy_swing(torque)
        drivetrain = scaled_drivetrain(swing, omega)
        progress(f"drivetrain scaled for the crank torque's energy swing {swing:.4g} J at "
                 f"{args.speed_rpm:g} rpm (torque {torque.min():.4g} .. {torque.max():.4g} N m)")
    drivetrain = replace(drivetrain, **dict(args.set))
    progress(f"probe {probe}; steps {', '.join(f'{h:g}' for h in steps)} s over {duration:g} s; "
             f"FMU max_step {max_step:g} s")
    st = study(args.fmu_angle, args.fmu_torque, steps, duration, drivetrain, progress=progress,
               omega=omega, probe=probe, max_step=max_step)
    p, s0 = st.drivetrain, st.start
    print("parameters: " + ", ".join(f"{k} = {getattr(p, k):g}" for k in
                                     ("n", "R", "L", "k", "J_m", "J_g", "k_s", "c_s", "V")))
    print(f"start: crank {s0.omega:.4f} rad/s, mean crank torque {s0.tau_mean:.4f} N m, "
          f"i0 = {s0.current:.4f} A, shaft twist {s0.motor_angle:.3e} rad")
    print()
    print(table(st))
    print()
    h = min(steps)
    shown = [(f"A iterative, h = {st.reference.h:g} s (reference)", st.reference)]
    shown += [(f"{sch}, h = {h:g} s", st.runs.get((sch, h))) for sch in SCHEMES]
    ends = revolution_times(st.reference)
    t0, t1 = ends[0], ends[-1]
    print(f"over revolutions 2 to {len(ends)} (t = {t0:.4f} .. {t1:.4f} s, the start transient):")
    for name, r in shown:
        if r is None or not r.ok:
            continue
        q = summary(r, p, t0)
        print(f"  {name}: crank {q['crank_rpm_min']:.1f} .. {q['crank_rpm_max']:.1f} rpm "
              f"(mean {q['crank_rpm_mean']:.2f}), current {q['current_min']:.1f} .. "
              f"{q['current_max']:.1f} A (mean {q['current_mean']:.2f}), shaft torque "
              f"{q['shaft_torque_min']:.1f} .. {q['shaft_torque_max']:.1f} N m, stress "
              f"{q['stress_min'] / 1e6:.1f} .. {q['stress_max'] / 1e6:.1f} MPa")
        print("    " + format_account(energy_account(r, p, t0, t1)))
    b = st.runs.get(("B explicit", h))
    if b is not None and b.ok:
        print(f"B explicit (h = {h:g} s) against the reference: crank speed "
              f"{deviation(b, st.reference, 'crank_speed') * RAD_S_TO_RPM:.3f} rpm, stress "
              f"{deviation(b, st.reference, 'stress') / 1e6:.3f} MPa; B extrapolated to h = 0 "
              f"(Richardson, h = {h:g} and {sorted(steps)[1]:g} s): "
              f"{richardson_b(st, 'crank_speed') * RAD_S_TO_RPM:.3f} rpm, "
              f"{richardson_b(st, 'stress') / 1e6:.3f} MPa")
    long_h = (2 * LONG_STEP if args.quick else LONG_STEP) * scale
    run, e, (r0, r1) = periodic_regime(args.fmu_angle, p, s0, long_h, long_duration,
                                       probe=probe, max_step=max_step)
    q = summary(run, p, revolution_times(run)[r0 - 1])
    progress(f"periodic regime: A iterative h = {long_h:g} s over {long_duration:g} s "
             f"({run.wall:.2f} s)")
    print(f"periodic regime (A iterative, h = {long_h:g} s, revolutions {r0 + 1} to {r1}): crank "
          f"{q['crank_rpm_min']:.1f} .. {q['crank_rpm_max']:.1f} rpm (mean "
          f"{q['crank_rpm_mean']:.2f}), current {q['current_min']:.1f} .. {q['current_max']:.1f}"
          f" A (mean {q['current_mean']:.2f})")
    print("    " + format_account(e))
    out = Path(args.out or (REPO / ("docs" if benchmark else "out")))
    out.mkdir(parents=True, exist_ok=True)
    plot_history(st, out / "drivetrain.png")
    plot_convergence(st, out / "drivetrain_convergence.png")
    progress(f"wrote {out / 'drivetrain.png'} and {out / 'drivetrain_convergence.png'}")
    progress("done")


if __name__ == "__main__":
    main()
