"""The drivetrain co-simulation of `scripts/drivetrain.py` (DC motor, elastic shaft, gearbox
driving the four-bar) in quick mode: both couplings of the same physical system, the angle-
driven FMU (coupling A: explicit, iterative with rollback, and one-pass with the FMU's
directional derivative d(crank.torque)/d(crank.acceleration)) and the torque-driven FMU
(coupling B).

FMUs from the environment: ``KED_FMU`` (angle-driven, default ``<repo>/out/FourBarKED.fmu``)
and ``KED_FMU_TORQUE`` (torque-driven, default ``<repo>/out/FourBarKED_Torque.fmu``).

The figures in the assertions were measured with the default parameters of the script
(J_m = 0.1 kg m2, k_s = 5000 N m/rad, c_s = 2 N m s/rad, n = 5), quick mode: 0.2 s, steps
2e-3 .. 1.25e-4 s, reference A iterative at 6.25e-5 s, with FMUs whose energy outputs
balance (the crank torque includes the strain energy's dependence on the crank angle).
Run time about 10 s.
"""
import importlib.util
import os
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import LOG

REPO = Path(__file__).resolve().parents[2]
FMU_ANGLE = Path(os.environ.get("KED_FMU", REPO / "out" / "FourBarKED.fmu"))
FMU_TORQUE = Path(os.environ.get("KED_FMU_TORQUE", REPO / "out" / "FourBarKED_Torque.fmu"))


def load_script():
    spec = importlib.util.spec_from_file_location("drivetrain", REPO / "scripts" / "drivetrain.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["drivetrain"] = module  # dataclasses look the module up by name
    spec.loader.exec_module(module)
    # fmpy's logger proxy keeps one Python logger per process: share the suite's.
    module.use_log(LOG)
    return module


dt = load_script()
RPM = dt.RAD_S_TO_RPM


@pytest.fixture(scope="module")
def fmus():
    for path, var in [(FMU_ANGLE, "KED_FMU"), (FMU_TORQUE, "KED_FMU_TORQUE")]:
        if not path.is_file():
            pytest.fail(f"no FMU at {path} (set {var}, or see scripts/test-all.sh)")
    return str(FMU_ANGLE), str(FMU_TORQUE)


@pytest.fixture(scope="module")
def study(fmus):
    """The quick convergence study (all schemes, steps 2e-3 .. 1.25e-4 s, 0.2 s)."""
    return dt.study(*fmus, steps=dt.QUICK_STEPS, duration=dt.QUICK_DURATION)


@pytest.fixture(scope="module")
def periodic(fmus, study):
    """A iterative at h = 5e-4 s over 1 s; energy account over revolutions 6 to 9 (two
    periods of the response, which repeats every two revolutions once the start transient
    has died out)."""
    return dt.periodic_regime(fmus[0], study.drivetrain, study.start, h=5e-4)


def dev(study, scheme, h, key="crank_speed"):
    return dt.deviation(study.runs[(scheme, h)], study.reference, key)


def test_operating_point(study):
    """V = k n w0 + R i0 for the mean crank load at a constant 600 rpm (11.99 N m, i0 =
    4.0 A), the shaft pre-twisted for the crank torque at angle 0 (-725 N m), every run
    starts at 600 rpm with i0."""
    p, s = study.drivetrain, study.start
    assert s.tau_mean == pytest.approx(11.99, abs=0.1)
    assert s.tau_initial == pytest.approx(-725.0, abs=2.0)
    assert p.V == pytest.approx(p.k * p.n * dt.OMEGA0 + p.R * s.current, rel=1e-12)
    assert s.current == pytest.approx(s.tau_mean / (p.n * p.k), rel=1e-12)
    assert s.motor_angle * p.k_s * p.n == pytest.approx(s.tau_initial, rel=1e-12)
    for run in [study.reference, *study.runs.values()]:
        assert run["crank_speed"][0] == pytest.approx(dt.OMEGA0, rel=1e-9)
        assert run["current"][0] == pytest.approx(s.current, rel=1e-12)


def test_couplings_agree_at_the_smallest_step(study):
    """The torque-driven coupling B at h = 1.25e-4 s against the angle-driven coupling A
    (iterative) at 6.25e-5 s: the crank speed within 8 rpm (measured 5.3 rpm, at the speed
    peak after the first torque minimum, 13 ms) and the rocker stress within 4 MPa (measured
    2.3 MPa, 1 % of the 240 MPa peak). B is first order in h (held torque): extrapolated to
    h = 0 from 2.5e-4 and 1.25e-4 s it lands within 1.5 rpm / 1.5 MPa of A (measured
    0.93 rpm, 0.67 MPa): both couplings converge to the same solution."""
    h = min(study.steps)
    b, a = study.runs[("B explicit", h)], study.runs[("A iterative", h)]
    assert b.ok and a.ok
    assert dev(study, "B explicit", h) * RPM < 8.0
    assert dev(study, "B explicit", h, "stress") < 4e6
    # the same at equal steps
    assert np.max(np.abs(b["crank_speed"] - a["crank_speed"])) * RPM < 8.0
    assert np.max(np.abs(b["stress"] - a["stress"])) < 4e6
    assert dt.richardson_b(study, "crank_speed") * RPM < 1.5
    assert dt.richardson_b(study, "stress") < 1.5e6
    # the comparison is not trivial: the crank speed swings by 100 rpm, the stress by 350 MPa
    m = study.reference["time"] > 0.1
    assert np.ptp(study.reference["crank_speed"][m]) * RPM > 90.0
    assert np.ptp(study.reference["stress"]) > 3.0e8


def test_results_converge_as_the_step_shrinks(study):
    """The deviation from the reference at h/2 is smaller than at h: A iterative by more
    than 2x per halving (measured crank speed 22.6, 2.45, 0.79, 0.19, 0.038 rpm for 2e-3 ..
    1.25e-4 s; stress 7.8, 0.96, 0.24, 0.057, 0.011 MPa), B explicit where stable by more
    than 1.4x (first order: 19.6, 9.7, 5.3 rpm and 7.7, 3.9, 2.3 MPa for 5e-4 .. 1.25e-4 s)."""
    hs = sorted(study.steps, reverse=True)
    for scheme, factor in [("A iterative", 2.0), ("B explicit", 1.4)]:
        stable = [h for h in hs if study.runs[(scheme, h)].ok]
        assert len(stable) >= 3, f"{scheme}: stable only at {stable}"
        for key in ("crank_speed", "stress"):
            d = [dev(study, scheme, h, key) for h in stable]
            for coarse, fine in zip(d, d[1:]):
                assert fine * factor < coarse, f"{scheme} {key}: {d} at {stable}"
    assert dev(study, "A iterative", 1.25e-4) * RPM < 0.1
    assert dev(study, "A iterative", 1.25e-4, "stress") < 0.05e6


def test_iterative_coupling_is_stable_where_the_explicit_one_is_not(study):
    """At h = 2e-3 s the explicit A diverges (the crank acceleration closes an algebraic
    loop through the mechanism's inertia, reflected I/n^2 = 1.4e-3 .. 1.6e-2 kg m2 against
    J_g = 1e-3 kg m2); the iterative A (secant on the crank acceleration, fmi2SetFMUstate
    rollback) stays within 30 rpm / 10 MPa of the reference (measured 22.6 rpm, 7.8 MPa)
    with 3.2 FMU steps per communication step on average (at most 4). Where the explicit A
    is stable it is still far off (measured 20.8 .. 55 rpm over 1e-3 .. 1.25e-4 s): the
    torque it holds over a step lags the mechanism by one step, an error divided by the
    small J_g. B (held torque through the shaft) is stable below about 2 c_s / k_s = 8e-4 s:
    unstable at 1e-3 s, stable at 5e-4 s."""
    h = 2e-3
    explicit, iterative = study.runs[("A explicit", h)], study.runs[("A iterative", h)]
    assert not explicit.ok and explicit.status.startswith("unstable")
    assert iterative.ok
    assert dev(study, "A iterative", h) * RPM < 30.0
    assert dev(study, "A iterative", h, "stress") < 10e6
    assert iterative.not_converged == 0
    assert 2.0 <= iterative.mean_iterations() < 4.0 and max(iterative.iterations) <= 5
    # smaller steps need fewer iterations (the previous step's acceleration and secant slope
    # are better guesses): 2.2 at 1.25e-4 s
    assert study.runs[("A iterative", 1.25e-4)].mean_iterations() < 2.5
    for hh in study.steps:
        r = study.runs[("A explicit", hh)]
        if r.ok:
            assert dev(study, "A explicit", hh) * RPM > 10.0
    assert not study.runs[("B explicit", 1e-3)].ok
    assert study.runs[("B explicit", 5e-4)].ok
    assert "unstable" in dt.table(study)


def test_jacobian_coupling_is_one_pass_and_more_accurate_than_the_explicit_one(study):
    """A Jacobian: at each communication point the master solves the algebraic loop
    J_g n alpha = tau_s - tau(alpha) / n with the FMU's torque answering the motion set there
    and d(crank.torque)/d(crank.acceleration) from fmi2GetDirectionalDerivative, then one FMU
    step: 1 FMU step per communication step, no rollback. That derivative is the mechanism's
    effective inertia with its elastic dofs free, 3.28e-6 kg m2 (the crank's root section:
    an instantaneous crank acceleration does not move the flywheel, the links deform), far
    below J_g n^2 = 0.025 kg m2, so the loop's instantaneous gain is small; what makes the
    explicit A diverge at h >= 2e-3 s is the step's dynamics, the rigid inertia I(theta)
    reached through the links within a step, which no derivative at the communication point
    contains: the Jacobian scheme diverges at 2e-3 s too. Where stable it is more accurate
    than the explicit A (measured 49, 8.0, 3.2, 1.4 rpm against 55, 48, 34, 21 rpm over
    1e-3 .. 1.25e-4 s), first order (about 2.3x per halving) and less accurate than the
    iterative A (second order: 2.4 .. 0.038 rpm at 2.6 .. 2.2 FMU steps)."""
    inertia = []
    for h in study.steps:
        j = study.runs[("A Jacobian", h)]
        if h >= 2e-3:
            assert not j.ok, j.status
            continue
        assert j.ok, j.status
        assert set(j.iterations) == {1}  # one FMU step per communication step
        inertia += j.inertias
        for key in ("crank_speed", "stress"):
            assert dev(study, "A Jacobian", h, key) < dev(study, "A explicit", h, key)
            assert dev(study, "A Jacobian", h, key) > dev(study, "A iterative", h, key)
        if h <= 5e-4:
            assert dev(study, "A Jacobian", h) * 5.0 < dev(study, "A explicit", h)
    fine = [dev(study, "A Jacobian", h) for h in (5e-4, 2.5e-4, 1.25e-4)]
    assert fine[0] > 1.8 * fine[1] > 1.8 ** 2 * fine[2], fine
    assert dev(study, "A Jacobian", 1.25e-4) * RPM < 2.0
    assert 3.2e-6 < min(inertia) and max(inertia) < 3.4e-6
    assert max(inertia) < 1e-3 * study.drivetrain.J_g * study.drivetrain.n ** 2


def test_fmu_errors_are_recorded(fmus, study, monkeypatch):
    """Without the master's divergence check, the explicit A at 4e-3 s runs until the FMU
    fails (the crank angles of any size that the diverging input reaches are accepted, so
    it fails when the input turns NaN: fmi2SetReal refuses it); the run records the FMU's
    error message instead of raising."""
    monkeypatch.setattr(dt, "_check", lambda omega, t: None)
    run = dt.run_angle(fmus[0], study.drivetrain, study.start, 4e-3, 0.1, iterative=False)
    assert run.status.startswith(("unstable: doStep", "unstable: setReal")), run.status
    assert "fmi2DoStep" in run.status or "fmi2SetReal" in run.status, run.status
    assert len(run["time"]) < 25


def test_energy_is_sane(periodic, study):
    """Periodic regime (from the end of revolution 5 to the end of the 1 s run, A iterative
    at 5e-4 s): the crank stays near 600 rpm (measured mean 599.5 rpm, 551.6 .. 658.5 rpm),
    the motor supplies power (measured 830 W = copper loss 29 W + shaft damping 141 W +
    664 W to the mechanism), the master's energy balance closes (residual 1e-5 W), the work
    the master does on the crank equals the FMU's energy.driver_work (within 0.9 W; the
    crank power itself peaks at about 100 kW), and the mechanism, damped and unloaded,
    absorbs what it gets: its damping work matches the driver work (measured 659 of 663 W;
    its energy outputs balance within 4.7 W)."""
    run, e, (r0, r1) = periodic
    assert r0 == 5 and r1 - r0 >= 4
    T = e["duration"]
    q = dt.summary(run, study.drivetrain, dt.revolution_times(run)[r0 - 1])
    assert abs(q["crank_rpm_mean"] - 600.0) < 3.0
    assert 540.0 < q["crank_rpm_min"] and q["crank_rpm_max"] < 680.0
    assert -15.0 < q["current_min"] and q["current_max"] < 25.0
    assert e["electric"] / T > 500.0  # the motor supplies power
    assert e["copper"] > 0 and e["shaft_damping"] > 0
    assert abs(e["master_residual"]) / T < 1e-3
    assert abs(e["to_fmu"] - e["fmu_driver_work"]) / T < 2.0
    assert e["to_fmu"] / T > 400.0  # the mechanism absorbs power
    assert abs(e["stored"]) / T < 20.0 and abs(e["fmu_dE"]) / T < 20.0  # periodic
    assert abs(e["fmu_created"]) < 0.02 * e["fmu_damping_work"]
    peak = np.max(np.abs(run["crank_torque"] * run["crank_speed"]))
    assert peak > 5e4


def test_figures(study, tmp_path):
    dt.plot_history(study, tmp_path / "drivetrain.png")
    dt.plot_convergence(study, tmp_path / "drivetrain_convergence.png")
    for name in ("drivetrain.png", "drivetrain_convergence.png"):
        data = (tmp_path / name).read_bytes()
        assert data.startswith(b"\x89PNG") and len(data) > 20_000


# --------------------------------------------------------------------------------------
# Another mechanism: the slider-crank example at 150 rad/s with the scaled drivetrain
# --------------------------------------------------------------------------------------

SLIDER_CRANK = REPO / "examples" / "slider_crank.json"
SC_OMEGA = 150.0  # [rad/s]
SC_PROBE = "rod.midspan"
SC_MAX_STEP = dt.FMU_MAX_STEP * dt.time_scale(SC_OMEGA)  # 3.125e-5 s
SC_STEPS = [5e-4, 2.5e-4, 1.25e-4]


@pytest.fixture(scope="module")
def sc_fmus(tmp_path_factory):
    """Both FMUs of examples/slider_crank.json, exported the way `--mechanism` does."""
    from conftest import KED_BIN

    if not KED_BIN.is_file():
        pytest.fail(f"no ked executable at {KED_BIN} (set KED_BIN, or `cargo build --release`)")
    return dt.export_fmus(SLIDER_CRANK, tmp_path_factory.mktemp("slider-crank"), KED_BIN)


@pytest.fixture(scope="module")
def sc_steady(tmp_path_factory):
    """`ked steady` of the slider-crank at 150 rad/s: 360 rows, one per crank degree."""
    from conftest import run_ked

    out = tmp_path_factory.mktemp("slider-crank-steady") / "steady.csv"
    # The script's FMUs of a description run its own mesh at level linear
    # (drivetrain.export_fmus, FMU_PARAMETERS): the same here.
    assert dt.FMU_PARAMETERS["model.level"] == 0
    run_ked("steady", "--mechanism", SLIDER_CRANK, "--described-mesh", "--level", "linear",
            "--speed-rpm", SC_OMEGA * RPM, "-o", out)
    table = np.genfromtxt(out, delimiter=",", names=True)
    assert len(table) == 360
    return table


@pytest.fixture(scope="module")
def sc_torque(sc_fmus):
    """The angle-driven FMU's crank torque at a constant 150 rad/s (721 points, 0 .. 2 pi)."""
    return dt.crank_torque_curve(sc_fmus[0], SC_OMEGA, max_step=SC_MAX_STEP)


@pytest.fixture(scope="module")
def sc_study(sc_fmus, sc_torque):
    """A short study: 3 revolutions, steps 5e-4 .. 1.25e-4 s, reference at 6.25e-5 s, with
    the drivetrain made similar to the four-bar's for the slider-crank's energy swing."""
    drivetrain = dt.scaled_drivetrain(dt.energy_swing(sc_torque), SC_OMEGA)
    return dt.study(*sc_fmus, steps=SC_STEPS,
                    duration=dt.revolutions_duration(3, SC_OMEGA, max(SC_STEPS)),
                    drivetrain=drivetrain, omega=SC_OMEGA, probe=SC_PROBE, max_step=SC_MAX_STEP)


@pytest.fixture(scope="module")
def sc_periodic(sc_fmus, sc_study):
    """A iterative at 2.5e-4 s over 10 revolutions; account over revolutions 6 to 10."""
    return dt.periodic_regime(sc_fmus[0], sc_study.drivetrain, sc_study.start, 2.5e-4,
                              dt.revolutions_duration(10, SC_OMEGA, max(SC_STEPS)),
                              probe=SC_PROBE, max_step=SC_MAX_STEP)


def test_slider_crank_probes_come_from_the_fmu(sc_fmus):
    assert dt.probes(sc_fmus[0]) == [SC_PROBE]
    assert dt.probes(FMU_ANGLE) == ["rocker.midspan", "coupler.midspan"]


def test_slider_crank_load_equals_ked_steady(sc_torque, sc_steady, sc_study):
    """The constant-speed crank torque the script takes from the angle-driven FMU (which sets
    the drivetrain's size, its voltage and its start) against `ked steady`, computed by the
    engine directly: pointwise within 0.01 N m of the 30 N m peak (measured 1.0e-3 N m: the
    two time grids differ), the mean, 2.2e-3 N m (the 0.33 W that the damping dissipates at
    150 rad/s, a small difference of large inertial torques), within 3e-5 N m (measured
    6.7e-6), and the energy swing, 23.93 J, within 0.1 %."""
    ked = sc_steady["crank_torque_Nm"]
    assert np.max(np.abs(ked)) == pytest.approx(30.0, abs=0.5)
    assert np.max(np.abs(sc_torque[:-1:2] - ked)) < 0.01
    assert abs(sc_study.start.tau_mean - ked.mean()) < 3e-5
    assert ked.mean() * SC_OMEGA == pytest.approx(0.334, abs=0.01)
    swing = dt.energy_swing(np.append(ked, ked[0]))
    assert swing == pytest.approx(23.93, abs=0.02)
    assert dt.energy_swing(sc_torque) == pytest.approx(swing, rel=1e-3)


def test_slider_crank_drivetrain_is_similar_to_the_four_bars(sc_study):
    """The scaled drivetrain: motor at 3000 rpm (n = 2.094), voltage and current with the
    square root of the power scale; the time constants scale with the crank period, so the
    torque-driven coupling's limit 2 c_s / k_s is the four-bar's 8e-4 s times 62.83 / 150
    (3.35e-4 s): B diverges at 5e-4 s and is stable at 2.5e-4 s, as the four-bar's B at 1e-3
    and 5e-4 s. The explicit A diverges at every step: the slider-crank's reflected inertia
    (7.5e-4 .. 2.9e-3 kg m2 against J_g n^2 = 1.6e-4 kg m2) closes its algebraic loop with a
    larger gain than the four-bar's."""
    p, four_bar = sc_study.drivetrain, dt.Drivetrain()
    assert p.n * SC_OMEGA == pytest.approx(dt.MOTOR_SPEED, rel=1e-12)
    assert 2 * p.c_s / p.k_s == pytest.approx(2 * four_bar.c_s / four_bar.k_s
                                              * dt.OMEGA0 / SC_OMEGA, rel=1e-12)
    assert 40.0 < p.V < 70.0  # measured 55.3 V
    assert not sc_study.runs[("B explicit", 5e-4)].ok
    assert sc_study.runs[("B explicit", 2.5e-4)].ok
    for h in SC_STEPS:
        assert not sc_study.runs[("A explicit", h)].ok
        assert sc_study.runs[("A iterative", h)].ok


def test_slider_crank_couplings_agree(sc_study):
    """B at 1.25e-4 s against A iterative at 6.25e-5 s over 3 revolutions: crank speed within
    6 rpm (measured 4.0 rpm of a 70 rpm ripple), rod stress within 4 MPa (measured 2.2 MPa of
    a 550 MPa swing); B first order (8.06 -> 3.99 rpm from 2.5e-4 to 1.25e-4 s), its
    Richardson extrapolation within 4 rpm / 2 MPa (measured 2.4 rpm, 1.2 MPa); A iterative
    converges as the step shrinks (2.45, 1.22, 0.43 rpm)."""
    h = min(SC_STEPS)
    assert dev(sc_study, "B explicit", h) * RPM < 6.0
    assert dev(sc_study, "B explicit", h, "stress") < 4e6
    assert dev(sc_study, "B explicit", 2 * h) > 1.6 * dev(sc_study, "B explicit", h)
    assert dt.richardson_b(sc_study, "crank_speed") * RPM < 4.0
    assert dt.richardson_b(sc_study, "stress") < 2e6
    d = [dev(sc_study, "A iterative", hh) for hh in SC_STEPS]
    assert d[0] > 1.5 * d[1] > 1.5 * 1.5 * d[2], d
    assert np.ptp(sc_study.reference["stress"]) > 4e8


def test_slider_crank_energy_balances_in_coupling_b(sc_study):
    """Coupling B at 1.25e-4 s from the end of the first revolution on: the torque-driven
    FMU's energy outputs balance, d(kinetic + strain) + damping work = driver work, within
    0.01 W (measured 1e-4 W) of the 0.32 W that the rod's damping dissipates (a power that
    is small against the 4.5 kW the crank exchanges at its peaks), and the dissipation is
    that of the constant-speed state of `ked steady` (0.334 W) within 10 %."""
    b = sc_study.runs[("B explicit", min(SC_STEPS))]
    ends = dt.revolution_times(b)
    e = dt.energy_account(b, sc_study.drivetrain, ends[0], ends[-1])
    T = e["duration"]
    assert abs(e["fmu_created"]) / T < 0.01
    assert e["fmu_damping_work"] / T == pytest.approx(sc_study.start.tau_mean * SC_OMEGA,
                                                      rel=0.1)


def test_slider_crank_periodic_regime_is_physical(sc_periodic, sc_study, sc_torque):
    """Revolutions 6 to 10 at 2.5e-4 s: the crank runs at the operating speed on average
    (measured 1431.7 of 1432.4 rpm), its ripple (measured 1398 .. 1468.5 rpm) below the rigid
    flywheel estimate swing / (J omega) with J the motor's and the gearbox input's inertia
    seen from the crank (95.5 rpm peak to peak; the mechanism's own inertia and the motor's
    speed-torque slope take part of the swing) and above 60 % of it; the master's energy
    balance closes (residual 5e-9 W of 4.7 W drawn); the work the master does on the crank
    equals the FMU's energy.driver_work within 1e-4 of the peak crank power (measured
    0.044 W of 4.5 kW). The motor's 4.7 W go to copper (2.8 W) and shaft damping (1.2 W).
    Not asserted: here, in coupling A, the FMU's energy outputs are off by 0.32 W, about the
    damping work (as much at 1.25e-4 s), and by 0.5 W (0.11 W at 3.1e-5 s) when the same FMU
    is driven along an exact crank trajectory with its inputs restarted at every 2.5e-4 s,
    while in coupling B they balance within 1e-4 W: this points at the restarts of the
    angle-driven FMU's crank path at the communication points, which matter against the
    mechanism's small dissipation."""
    run, e, (r0, r1) = sc_periodic
    p = sc_study.drivetrain
    assert r0 == 5 and r1 >= 9
    T = e["duration"]
    q = dt.summary(run, p, dt.revolution_times(run)[r0 - 1])
    assert q["crank_rpm_mean"] == pytest.approx(SC_OMEGA * RPM, rel=2e-3)
    ripple = q["crank_rpm_max"] - q["crank_rpm_min"]
    estimate = dt.energy_swing(sc_torque) / (p.n ** 2 * (p.J_m + p.J_g) * SC_OMEGA) * RPM
    assert 0.6 * estimate < ripple < estimate
    assert abs(e["master_residual"]) / T < 1e-6
    assert e["electric"] > 0 and e["copper"] > 0 and e["shaft_damping"] > 0
    peak = np.max(np.abs(run["crank_torque"] * run["crank_speed"]))
    assert peak > 3e3
    assert abs(e["to_fmu"] - e["fmu_driver_work"]) / T < 1e-4 * peak
    assert -10.0 < q["current_min"] and q["current_max"] < 10.0
