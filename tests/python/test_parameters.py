"""Parameters change the results the way physics says, and each one does what the same
change does in the engine (`ked steady` with the same option or mechanism file)."""
import json
import math
import zipfile

import numpy as np
import pytest
from fmpy.model_description import read_model_description

from conftest import (
    BETA0,
    DEGREE_STEP,
    E0,
    G0,
    OMEGA,
    OUTPUTS,
    Slave,
    deviation,
    revolution_deviations,
    run_ked,
    scaled_material,
    steady_start_run,
)
from rigid import rigid_positions, rigid_torque_and_energy

TOLERANCE = 0.005
STRESS = OUTPUTS.index("rocker.midspan.stress")
TORQUE = OUTPUTS.index("crank.torque")
DEFLECTION = OUTPUTS.index("rocker.midspan.deflection")
STIFF = {"material.E": E0 * 1e3, "material.G": G0 * 1e3}  # kineto-static (rigid) limit


def set_gravity(mech):
    mech["gravity"] = [0.0, -9.81]


def short_crank(mech):
    next(link for link in mech["links"] if link["name"] == "crank")["length"] = 0.25


def no_flywheel(mech):
    mech["inertias"][0]["inertia"] = 0.0


def setter(path, value):
    """An edit that sets mech[path[0]][path[1]]... = value (a name picks a list entry)."""
    def edit(mech):
        node = mech
        for key in path[:-1]:
            if isinstance(key, str) and isinstance(node, list):
                node = next(item for item in node if item["name"] == key)
            else:
                node = node[key]
        node[path[-1]] = value
    return edit


# (id, FMU parameters, crank speed [rpm], `ked steady` mechanism edit and options,
#  peak |rocker midspan stress| of `ked steady` [MPa] as measured)
CASES = [
    ("default", {}, 600, None, {}, 206.45),
    ("beta x5", {"damping.beta": 5 * BETA0}, 600, None, {"beta": 5 * BETA0}, 211.01),
    ("alpha 5", {"damping.alpha": 5.0}, 600, None, {"alpha": 5.0}, 212.23),
    ("level stiffened", {"model.level": 1}, 600, None, {"level": "stiffened"}, 211.37),
    ("level exact", {"model.level": 2}, 600, None, {"level": "exact"}, 207.96),
    # rho_inf 0: the most numerical damping, its peak 1.4e-3 above Newmark's (beyond the 1e-3
    # the case allows, so an integrator the FMU ignored would fail it).
    ("generalized-alpha", {"solver.integrator": 1, "solver.rho_inf": 0.0}, 600, None,
     {"integrator": "generalized-alpha", "rho_inf": 0.0}, 206.74),
    ("2 elements per link", {"mesh.elements_per_link": 2}, 600, None,
     {"elements_per_link": 2}, 314.37),
    ("no flywheel", {"flywheel.inertia": 0.0}, 600, no_flywheel, {}, 119.18),
    ("E, G x10", {"material.E": 10 * E0, "material.G": 10 * G0}, 600, scaled_material(10), {},
     88.066),
    ("E, G x1000", STIFF, 600, scaled_material(1000), {}, 86.871),
    ("gravity", {"gravity.y": -9.81}, 600, set_gravity, {}, 206.60),
    ("crank 0.25 m", {"crank.length": 0.25}, 600, short_crank, {}, 119.46),
    ("300 rpm", {}, 300, None, {"speed_rpm": 300}, 30.415),
    ("section width 30 mm", {"section.width": 0.03}, 600,
     setter(["sections", 0, "width"], 0.03), {}, 198.47),
    ("section height 30 mm", {"section.height": 0.03}, 600,
     setter(["sections", 0, "height"], 0.03), {}, 153.24),
    ("density 2000", {"material.rho": 2000.0}, 600,
     setter(["materials", 0, "density"], 2000.0), {}, 194.53),
    ("rocker 0.8 m", {"rocker.length": 0.8}, 600, setter(["links", "rocker", "length"], 0.8),
     {}, 221.43),
    ("coupler 0.95 m", {"coupler.length": 0.95}, 600,
     setter(["links", "coupler", "length"], 0.95), {}, 267.93),
    ("ground 0.95 m", {"ground.length": 0.95}, 600, setter(["joints", "D", "ground"], [0.95, 0.0]),
     {}, 182.17),
    ("gravity x", {"gravity.x": 9.81}, 600, setter(["gravity"], [9.81, 0.0]), {}, 206.66),
]


@pytest.mark.parametrize("label, params, rpm, edit, options, peak_mpa", CASES,
                         ids=[c[0] for c in CASES])
def test_parameter_matches_engine(unzipdir, md, engine, label, params, rpm, edit, options,
                                  peak_mpa):
    """Started in the periodic steady state, the first revolution is `ked steady` of the
    same change within 0.5 % of the peak stress (measured: at most 2.0e-3, at 300 rpm where
    the FMU's sub-step is half the engine's; 2.0e-4 or less at 600 rpm, but 6.6e-4 with
    generalized-alpha at rho_inf 0, whose algorithmic acceleration of the FMU's periodic start
    at 1000 steps per revolution is not that of the run's 1080: a start transient, 2.5e-4 in
    the second revolution)."""
    ref = engine.steady(None if edit is None else engine.mechanism(edit), **options)
    assert ref.peak() / 1e6 == pytest.approx(peak_mpa, rel=1e-3)
    omega = rpm * 2 * math.pi / 60
    t, values = steady_start_run(unzipdir, md, params, omega=omega)
    angle = np.degrees(omega * t[:-1])
    dev = deviation(values[:-1, STRESS], angle, ref)
    assert dev < TOLERANCE
    assert dev < (2.5e-3 if rpm == 300 else 1e-3 if "solver.integrator" in params else 3e-4)
    torque_dev = np.max(np.abs(values[:-1, TORQUE] - ref.at("crank.torque", angle)))
    assert torque_dev < TOLERANCE * ref.amplitude("crank.torque")
    coupler = OUTPUTS.index("coupler.midspan.stress")
    assert deviation(values[:-1, coupler], angle, ref, "coupler.midspan.stress") < TOLERANCE


@pytest.fixture(scope="module")
def kineto_static(engine):
    """The kineto-static reference: `ked steady --mechanism` with E, G x1000."""
    return engine.steady(engine.mechanism(scaled_material(1000)))


def test_stiffer_links_deflect_less_and_approach_kineto_static(unzipdir, md, kineto_static):
    """E and G x10: the rocker midspan deflection drops from 16.80 mm to 0.717 mm (x0.043:
    less than the static 1/10, since the dynamic amplification drops too), and the stress
    approaches the kineto-static one (peak 86.87 MPa): the largest gap over a revolution
    shrinks from 146 % to 9.0 % of the kineto-static peak."""
    def gap_and_deflection(params):
        t, values = steady_start_run(unzipdir, md, params)
        angle = np.degrees(OMEGA * t[:-1])
        gap = deviation(values[:-1, STRESS], angle, kineto_static)
        return gap, np.max(np.abs(values[:-1, DEFLECTION]))

    assert kineto_static.peak() == pytest.approx(86.87e6, rel=1e-3)
    gap1, deflection1 = gap_and_deflection({})
    gap10, deflection10 = gap_and_deflection({"material.E": 10 * E0, "material.G": 10 * G0})
    assert deflection1 == pytest.approx(16.80e-3, rel=5e-3)
    assert deflection10 == pytest.approx(0.7170e-3, rel=5e-3)
    assert deflection10 < deflection1 / 10
    assert gap1 == pytest.approx(1.465, rel=0.01)
    assert gap10 == pytest.approx(0.0897, rel=0.02)
    assert gap10 < gap1 / 10
    # the rigid limit itself: E x1000 in the FMU is the kineto-static reference
    gap1000, deflection1000 = gap_and_deflection(STIFF)
    assert gap1000 < 1e-5
    assert deflection1000 == pytest.approx(7.07e-6, rel=0.01)


def test_the_rigid_limit_stress_scales_as_the_section_and_the_density_say(unzipdir, md):
    """Kineto-static (E, G x1000 and x10000) without the flywheel, every load is a link's
    inertia, proportional to its mass rho w h: the bending moments scale with rho w h and the
    section modulus is w h^2 / 6, so the peak rocker stress is independent of the width, goes
    as 1/h and as rho (the flywheel's moment at D, which does not scale with the section, would
    add a 1/(w h^2) part). The width's ratio holds to round-off (the natural frequencies do not
    move with w); h and rho move them, and the remaining dynamic amplification goes as 1/E:
    measured 4.5e-5 (h x1.25) and -1.24e-4 (rho x2) at x1000, ten times smaller at x10000."""
    def ratios(factor):
        stiff = {"material.E": E0 * factor, "material.G": G0 * factor, "flywheel.inertia": 0.0}

        def peak(params):
            _, values = steady_start_run(unzipdir, md, {**stiff, **params})
            return np.max(np.abs(values[:, STRESS]))

        base = peak({})
        return np.array([peak({"section.width": 1.25 * 0.0254}) / base - 1,
                         1.25 * peak({"section.height": 1.25 * 0.0254}) / base - 1,
                         peak({"material.rho": 2 * 2796.0}) / (2 * base) - 1])

    at_1e3, at_1e4 = ratios(1e3), ratios(1e4)
    assert abs(at_1e3[0]) < 1e-10 and abs(at_1e4[0]) < 1e-10
    assert np.all(np.abs(at_1e3[1:]) < 3e-4)
    assert np.all(np.abs(at_1e4[1:]) < 3e-5)
    # First order in 1/E: ten times smaller at ten times the stiffness.
    assert np.all((at_1e3[1:] / at_1e4[1:] > 8) & (at_1e3[1:] / at_1e4[1:] < 12))


def test_more_damping_decays_the_transient_faster(unzipdir, md, engine):
    """From the quasi-static start (the kineto-static deflection with the elastic velocity
    with which it moves along with the crank), the deviation from each one's own steady
    state over the 3rd revolution is 6.0 % with beta = 1.4e-4 s and 0.018 % with beta x5;
    per revolution the transient decays by a factor of 2.39 with beta = 1.4e-4 s and 47 with
    beta x5 (from the 2nd to the 3rd). The start's elastic velocity makes the start-up
    smaller: over the 1st revolution 33.1 % and 39.7 % (45.4 % and 48.3 % when the start
    had no elastic velocity), 14.3 % and 0.86 % over the 2nd (19.3 % and 1.05 %)."""
    def third_revolution_deviation(beta):
        ref = engine.steady(beta=beta)
        with Slave(unzipdir, md) as s:
            s.initialize({"damping.beta": beta}, speed=OMEGA)
            t, values = s.run_constant_speed([DEGREE_STEP] * (3 * 360))
        return revolution_deviations(t, values[:, STRESS], ref)

    base = third_revolution_deviation(BETA0)
    damped = third_revolution_deviation(5 * BETA0)
    assert base[2] == pytest.approx(0.0601, rel=0.02)
    assert damped[2] == pytest.approx(1.82e-4, rel=0.05)
    assert damped[2] < base[2] / 100
    # the decay per revolution: faster with more damping
    assert base[1] / base[2] == pytest.approx(2.39, rel=0.05)
    assert damped[1] / damped[2] == pytest.approx(47.1, rel=0.05)
    # the first revolution (the start-up itself): smaller than from a start without elastic
    # velocity (0.454 and 0.483), about as far off in both
    assert base[0] == pytest.approx(0.331, rel=0.02)
    assert damped[0] == pytest.approx(0.397, rel=0.02)
    assert max(base[0], damped[0]) < 0.42
    assert damped[0] == pytest.approx(base[0], rel=0.25)
    assert damped[1] < base[1] / 10


@pytest.mark.parametrize("elements, dofs", [(1, 18), (2, 36), (4, 72)])
def test_mesh_dofs(unzipdir, md, elements, dofs):
    """3 links of `elements` 3-node elements: 3 (2 elements + 1) nodes x 3 dofs, less the
    shared u, v at B and C, the fixed u, v at A and D and the driven psi at A."""
    with Slave(unzipdir, md) as s:
        s.initialize({"mesh.elements_per_link": elements})
        assert s.get(["mesh.dofs"]) == [dofs]
        assert s.get(["mesh.elements_per_link"]) == [elements]
        assert 3 * 3 * (2 * elements + 1) - 4 - 4 - 1 == dofs


def test_kineto_static_limit_is_rigid_body_dynamics(unzipdir, md):
    """E, G x1000: torque, kinetic energy and joint positions are those of the rigid
    four-bar computed here from its kinematics (measured: torque within 1.3 N m of a
    1445 N m swing, kinetic energy within 0.31 J of 130..668 J, joints within 14 um)."""
    names = OUTPUTS + ["energy.kinetic", "joint.B.x", "joint.B.y", "joint.C.x", "joint.C.y"]
    t, values = steady_start_run(unzipdir, md, STIFF, outputs=names)
    values = values[:-1]
    torque, kinetic = rigid_torque_and_energy(0.08065)
    assert torque.max() - torque.min() == pytest.approx(1445.4, rel=1e-3)
    assert np.max(np.abs(values[:, names.index("crank.torque")] - torque)) < 3.0
    assert np.max(np.abs(values[:, names.index("energy.kinetic")] - kinetic)) < 1.0
    joints = np.array([np.concatenate(rigid_positions(th)) for th in np.radians(np.arange(360.0))])
    assert np.max(np.abs(values[:, -4:] - joints)) < 5e-5


def test_flywheel_inertia_and_the_driving_torque(unzipdir, md, engine, steady):
    """Rigid limit: the flywheel's inertia torque adds to the linkage's, so without it the
    torque swing is smaller (rigid-body dynamics: 1445.4 -> 1301.0 N m; FMU: 1447.0 ->
    1302.3 N m; the strain energy's pull on the crank vanishes like 1/E there). At the
    nominal stiffness the elastic response dominates instead: the FMU, like `ked steady`,
    gives 2465.2 N m with the flywheel and 2857.3 N m without (and peak stress 206.5 ->
    119.2 MPa): without the flywheel the first natural frequency rises from 42-49 Hz to
    51-61 Hz, closer to the 5th and 6th crank harmonics."""
    def swing(params):
        t, values = steady_start_run(unzipdir, md, params)
        torque = values[:-1, TORQUE]
        return torque.max() - torque.min()

    rigid_with, _ = rigid_torque_and_energy(0.08065)
    rigid_without, _ = rigid_torque_and_energy(0.0)
    stiff_with = swing(STIFF)
    stiff_without = swing(dict(STIFF, **{"flywheel.inertia": 0.0}))
    assert stiff_with == pytest.approx(rigid_with.max() - rigid_with.min(), rel=5e-3)
    assert stiff_without == pytest.approx(rigid_without.max() - rigid_without.min(), rel=5e-3)
    assert stiff_without < stiff_with - 100.0

    nominal_with = swing({})
    nominal_without = swing({"flywheel.inertia": 0.0})
    ref_without = engine.steady(engine.mechanism(no_flywheel))
    assert nominal_with == pytest.approx(steady.amplitude(), rel=TOLERANCE)
    assert nominal_without == pytest.approx(ref_without.amplitude(), rel=TOLERANCE)
    assert nominal_with == pytest.approx(2465.2, rel=5e-3)
    assert nominal_without == pytest.approx(2857.3, rel=5e-3)
    assert nominal_without > nominal_with


def test_tunable_damping(unzipdir, md):
    """damping.beta is tunable: set after initialization it acts as if set before (the
    quasi-static start does not depend on it), and changed mid-run it changes the response
    from then on only."""
    h, n, change = 2.5e-4, 1200, 400
    with Slave(unzipdir, md) as in_init, Slave(unzipdir, md) as after_init, \
            Slave(unzipdir, md) as mid_run, Slave(unzipdir, md) as unchanged:
        in_init.initialize({"damping.beta": 5 * BETA0})
        after_init.initialize()
        after_init.set({"damping.beta": 5 * BETA0})
        mid_run.initialize()
        unchanged.initialize()
        runs = {}
        for name, s in [("in_init", in_init), ("after_init", after_init), ("mid_run", mid_run),
                        ("unchanged", unchanged)]:
            rows = []
            for i in range(n):
                if s is mid_run and i == change:
                    s.set({"damping.beta": 5 * BETA0})
                s.step(h, OMEGA * s.t, OMEGA)
                rows.append(s.fmu.getReal(list(range(24))))
            runs[name] = np.array(rows)
        assert mid_run.get(["damping.beta"]) == [5 * BETA0]
    assert np.array_equal(runs["in_init"], runs["after_init"])
    assert np.array_equal(runs["mid_run"][:change], runs["unchanged"][:change])
    assert np.max(np.abs(runs["mid_run"][change + 40:, 5] - runs["unchanged"][change + 40:, 5])) > 1e7


def test_exported_fmu_of_a_modified_mechanism(unzipdir, md, engine, tmp_path):
    """`ked export --mechanism` (E, G x2) with this FMU's library: another GUID, the
    mechanism's values as start values, and the same results as this FMU with material.E
    and material.G x2 set as parameters (bit for bit)."""
    mechanism = engine.write_mechanism(engine.mechanism(scaled_material(2)))
    library = unzipdir / "binaries" / "linux64" / "FourBarKED.so"
    exported = tmp_path / "FourBarKED-E2.fmu"
    run_ked("export", "--mechanism", mechanism, "--library", library, "-o", exported)
    md2 = read_model_description(str(exported))
    assert md2.guid != md.guid
    by_name = {v.name: v for v in md2.modelVariables}
    assert float(by_name["material.E"].start) == 2 * E0
    assert float(by_name["material.G"].start) == 2 * G0
    with zipfile.ZipFile(exported) as z:
        assert json.loads(z.read("resources/mechanism.json"))["materials"][0][
            "youngs_modulus"] == 2 * E0
    unzip2 = tmp_path / "e2"
    zipfile.ZipFile(exported).extractall(unzip2)
    steps = [2.5e-4] * 1200
    with Slave(unzip2, md2) as other, Slave(unzipdir, md) as this:
        other.initialize(speed=OMEGA)
        this.initialize({"material.E": 2 * E0, "material.G": 2 * G0}, speed=OMEGA)
        _, a = other.run_constant_speed(steps)
        _, b = this.run_constant_speed(steps)
    assert np.array_equal(a, b)
