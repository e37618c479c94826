//! The model levels (linear, stiffened, exact) against analytic values and independent
//! computations: a cantilever under a large tip load against the elastica, the buckling load
//! of a column against Euler and Engesser, the rigid limit against rigid inverse dynamics, the
//! periodic steady state against marching, the small-deformation limit of the exact level, and
//! the energy balance over a periodic revolution.
//!
//! The static tests build a single clamped beam as a `fem::Mesh` with an `ElasticLinkage`
//! (the static solve of every level, loads changed at will, the exact tangent at hand) and,
//! once, as the lone crank of a mechanism description clamped at its driven pivot and started
//! at rest (the same static solve through `AngleDrivenSimulation`); the dynamic tests run the
//! benchmark four-bar through `AngleDrivenSimulation`.

mod inverse_dynamics;
use inverse_dynamics::rigid_torque;

use std::f64::consts::{PI, TAU};

use ked_fmu::fem::assembly::{ElasticLinkage, FemOptions};
use ked_fmu::fem::element::BeamProperties;
use ked_fmu::fem::mesh::{Beam, JointKind, Mesh, NodeRef, PointLoad};
use ked_fmu::mechanism::{Damping, Mechanism};
use ked_fmu::motion::{CrankMotion, LinkMotion};
use ked_fmu::sim::{AngleDrivenSimulation, ModelLevel, ModelOptions, RevolutionSample};

// ---------------------------------------------------------------------------------------------
// Statics of a clamped beam (mesh level)
// ---------------------------------------------------------------------------------------------

/// Steel [Pa, Pa, kg/m^3].
const E: f64 = 2.1e11;
const G: f64 = E / 2.6;
const RHO: f64 = 7850.0;

/// Properties of a rectangular steel section `b` x `h` [m] (shear correction 5/6).
fn steel(b: f64, h: f64) -> BeamProperties {
    let (area, second_moment) = (b * h, b * h.powi(3) / 12.0);
    BeamProperties {
        axial_stiffness: E * area,
        bending_stiffness: E * second_moment,
        shear_stiffness: 5.0 / 6.0 * G * area,
        mass_per_length: RHO * area,
        rotary_inertia_per_length: RHO * second_moment,
    }
}

/// A cantilever of length `length` along the global x, clamped at x = 0 (translations and
/// rotation held), `elements` elements, with a point load (global frame, fixed direction: a
/// dead load) at its tip, at rest; returns the model at the rigid configuration and the tip
/// node.
fn cantilever(
    properties: BeamProperties,
    length: f64,
    elements: usize,
    level: ModelLevel,
    force: [f64; 2],
) -> (ElasticLinkage, NodeRef) {
    let mut mesh = Mesh::default();
    let body = mesh.add_body("bar");
    let beam = mesh.add_beam(Beam {
        name: "bar".into(),
        body,
        start: [0.0, 0.0],
        direction: [1.0, 0.0],
        length,
        elements,
        properties,
        outer_fibre: 0.0,
        youngs_modulus: E,
    });
    let root = mesh.start(beam);
    mesh.add_joint("clamp", JointKind::GroundPivot, &[root]);
    mesh.prescribe_rotation("clamp", root);
    mesh.loads.push(PointLoad {
        name: "tip".into(),
        beam,
        position: 1.0,
        force,
        moment: 0.0,
    });
    let tip = mesh.end(beam);
    let mut fem = ElasticLinkage::new(
        &mesh,
        FemOptions {
            level,
            ..Default::default()
        },
    )
    .unwrap();
    fem.set_configuration(&[LinkMotion::default()]).unwrap();
    (fem, tip)
}

/// The inextensible, shear-rigid elastica of a cantilever of length `length` [m] and bending
/// stiffness `ei` [N m^2] under a dead tip load `p` [N] across its undeformed axis: tip
/// displacement (along, across) [m]. With theta the tangent's angle and s the arc length,
/// EI theta'' = -P cos(theta), theta(0) = 0, theta'(L) = 0, x' = cos(theta), y' = sin(theta):
/// shooting on theta'(0) by bisection (theta'(L) grows with theta'(0) on the primary branch;
/// theta'(0) = 0 gives theta'(L) < 0, theta'(0) = P L/EI gives theta'(L) >= 0), RK4 with 4000
/// steps (global error ~1e-14 at these loads).
fn elastica_tip(p: f64, ei: f64, length: f64) -> [f64; 2] {
    let q = p / ei;
    let steps = 4000;
    let h = length / steps as f64;
    // State (theta, theta', x, y).
    let rhs = |s: [f64; 4]| [s[1], -q * s[0].cos(), s[0].cos(), s[0].sin()];
    let shoot = |k: f64| {
        let mut y = [0.0, k, 0.0, 0.0];
        let add = |a: [f64; 4], b: [f64; 4], f: f64| [0, 1, 2, 3].map(|i| a[i] + f * b[i]);
        for _ in 0..steps {
            let k1 = rhs(y);
            let k2 = rhs(add(y, k1, 0.5 * h));
            let k3 = rhs(add(y, k2, 0.5 * h));
            let k4 = rhs(add(y, k3, h));
            y = [0, 1, 2, 3].map(|i| y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
        }
        y
    };
    let (mut low, mut high) = (0.0, q * length);
    assert!(shoot(low)[1] < 0.0 && shoot(high)[1] >= 0.0);
    for _ in 0..80 {
        let mid = 0.5 * (low + high);
        if shoot(mid)[1] < 0.0 {
            low = mid;
        } else {
            high = mid;
        }
    }
    let y = shoot(0.5 * (low + high));
    [y[2] - length, y[3]]
}

/// The tip displacement [m] of the static solution of `fem` (its level's static response).
fn static_tip(fem: &mut ElasticLinkage, tip: NodeRef) -> [f64; 2] {
    let mut x = vec![0.0; fem.free_dofs()];
    fem.static_response(&mut x).unwrap();
    fem.node_dofs(tip).global_translation(&x)
}

#[test]
fn the_exact_cantilever_under_a_large_tip_load_follows_the_elastica() {
    // 1 m, 10 mm x 10 mm: EI = 175 N m^2. The elastica is inextensible and shear-rigid; the
    // exact beam's axial and shear strains P/EA <= 1.7e-5 and P/kGA <= 5.2e-5 (at the largest
    // load) shift the tip by that order relative, two orders below the 0.5 % asked for.
    let (l, h) = (1.0, 0.01);
    let properties = steel(h, h);
    let ei = properties.bending_stiffness;
    for load_parameter in [1.0, 3.0] {
        let p = load_parameter * ei / (l * l);
        let reference = elastica_tip(p, ei, l);
        let size = reference[0].hypot(reference[1]);
        let mut errors = Vec::new();
        for elements in [2, 4, 8] {
            let (mut fem, tip) = cantilever(properties, l, elements, ModelLevel::Exact, [0.0, p]);
            let d = static_tip(&mut fem, tip);
            let error = (d[0] - reference[0]).hypot(d[1] - reference[1]) / size;
            eprintln!(
                "P L^2/EI = {load_parameter}: {elements} elements, tip ({:.6}, {:.6}) m, elastica ({:.6}, {:.6}) m, error {error:.2e} of |d|",
                d[0], d[1], reference[0], reference[1]
            );
            errors.push(error);
        }
        // The 3-node element's error falls with the mesh (1.0e-3 at 2 elements, 2e-5 at 4 for
        // P L^2/EI = 3) down to the extensibility and shear of the exact beam (7e-5 at 8
        // elements): well inside 0.5 % of the tip displacement, and inside the 3e-4 that
        // P/EA + P/kGA allow.
        assert!(errors[2] < 5e-3, "{errors:?}");
        assert!(errors[2] < 3e-4, "{errors:?}");
        assert!(errors[2] < errors[0], "{errors:?}");
    }
    // The tip turns by tens of degrees there: at P L^2/EI = 3 the tip has moved back by more
    // than a fifth of the length.
    let reference = elastica_tip(3.0 * ei / (l * l), ei, l);
    assert!(reference[0] < -0.2 * l, "{reference:?}");
}

/// A lone crank of length `length` [m], square steel section of side `side` [m], `elements`
/// elements, clamped at its driven pivot A, with the constant load `force` [N] at its tip B,
/// at rest at crank angle 0 (the start of `AngleDrivenSimulation::new`: the static solution of
/// the level).
fn loaded_crank(
    length: f64,
    side: f64,
    elements: usize,
    level: ModelLevel,
    force: [f64; 2],
) -> AngleDrivenSimulation {
    let json = serde_json::json!({
        "name": "clamped beam",
        "materials": [{"name": "steel", "youngs_modulus": E, "shear_modulus": G,
                       "density": RHO}],
        "sections": [{"name": "bar", "shape": "rectangle", "width": side, "height": side}],
        "joints": [{"name": "A", "ground": [0.0, 0.0]}, {"name": "B"}],
        "links": [{"name": "beam", "joints": ["A", "B"], "length": length, "section": "bar",
                   "material": "steel", "elements": elements}],
        "driver": {"link": "beam"},
        "loads": [{"name": "tip", "joint": "B", "force": force}]
    });
    simulation(Mechanism::from_json(&json.to_string()).unwrap(), level)
}

#[test]
fn the_exact_crank_of_a_mechanism_under_a_large_tip_load_follows_the_elastica() {
    // The same cantilever as above through the mechanism description and the simulation's
    // start at rest: the tip joint's position against the elastica at P L^2/EI = 3, within
    // 0.5 % (and the 3e-4 of the exact beam's stretch and shear, as above).
    let (l, h) = (1.0, 0.01);
    let ei = steel(h, h).bending_stiffness;
    let p = 3.0 * ei / (l * l);
    let reference = elastica_tip(p, ei, l);
    let sim = loaded_crank(l, h, 8, ModelLevel::Exact, [0.0, p]);
    let tip = sim.mechanism().joint_index("B").unwrap();
    let position = sim.joint_position(tip);
    let d = [position[0] - l, position[1]];
    let error = (d[0] - reference[0]).hypot(d[1] - reference[1]) / reference[0].hypot(reference[1]);
    eprintln!(
        "mechanism: tip displacement ({:.6}, {:.6}) m, elastica ({:.6}, {:.6}) m, error {error:.2e}",
        d[0], d[1], reference[0], reference[1]
    );
    assert!(error < 3e-4, "{error}");
    // The linear level of the same description: P L^3 / 3EI + P L / kGA (the section's own
    // shear correction) to round-off, here that of a slender beam's stiffness (condition
    // number about 1e7; 2.5e-10 relative measured).
    let small = 1.0;
    let sim = loaded_crank(l, h, 8, ModelLevel::Linear, [0.0, small]);
    let section = sim.mechanism().link_section(0);
    let expected =
        small * l.powi(3) / (3.0 * ei) + small * l / (section.shear_correction * G * section.area);
    let position = sim.joint_position(tip);
    assert!(
        (position[1] - expected).abs() < 2e-9 * expected,
        "{position:?} vs {expected}"
    );
}

#[test]
fn the_linear_cantilever_deflects_by_beam_theory_to_round_off() {
    // A stocky bar (20 mm x 50 mm, 1 m) so that the shear term P L / kGA is 0.4 % of the
    // bending term: the 3-node element with reduced shear integration is exact for the linear
    // moment and constant shear force of a tip load, in any mesh. Round-off: the solve's
    // condition number EA / (EI / L^2) ~ 5e3 per element times 1e-16, about 1e-11 measured.
    let (l, b, h): (f64, f64, f64) = (1.0, 0.02, 0.05);
    let properties = steel(b, h);
    let p = 1.0e3;
    let expected =
        p * l.powi(3) / (3.0 * properties.bending_stiffness) + p * l / properties.shear_stiffness;
    for elements in [1, 3, 8] {
        let (mut fem, tip) = cantilever(properties, l, elements, ModelLevel::Linear, [0.0, p]);
        let d = static_tip(&mut fem, tip);
        assert!(
            (d[1] - expected).abs() < 1e-10 * expected,
            "{d:?} vs {expected}"
        );
        assert!(d[0].abs() < 1e-10 * expected, "{d:?}");
    }
}

/// Whether the column of `fem` (its tip load set) is stable at its level's static solution:
/// the static solve converges and the stiffness there is positive definite (stiffened:
/// K + K_G of the kineto-static axial force; exact: the tangent at the solution).
fn stable(fem: &mut ElasticLinkage) -> bool {
    let mut x = vec![0.0; fem.free_dofs()];
    if fem.static_response(&mut x).is_err() {
        return false;
    }
    if fem.options().level != ModelLevel::Exact {
        return true;
    }
    let mut tangent = fem.mass().clone();
    fem.assemble_exact_tangent(0.0, 1.0, &x, &mut tangent);
    tangent.factor().is_ok()
}

/// The buckling load [N] of the cantilever column of `properties`, `length` [m] and
/// `elements` elements at level `level`: bisection on the axial tip load between stable and
/// unstable to 1e-7 relative.
fn buckling_load(
    properties: BeamProperties,
    length: f64,
    elements: usize,
    level: ModelLevel,
) -> f64 {
    let euler = PI * PI * properties.bending_stiffness / (4.0 * length * length);
    let (mut fem, _) = cantilever(properties, length, elements, level, [0.0, 0.0]);
    let mut at = |p: f64| {
        fem.set_point_load(0, [-p, 0.0], 0.0);
        // The stiffened level's K_G follows the load at the next configuration.
        fem.set_configuration(&[LinkMotion::default()]).unwrap();
        stable(&mut fem)
    };
    let (mut low, mut high) = (0.5 * euler, 1.5 * euler);
    assert!(
        at(low) && !at(high),
        "{level}: no buckling between 0.5 and 1.5 P_euler"
    );
    while high - low > 1e-7 * euler {
        let mid = 0.5 * (low + high);
        if at(mid) {
            low = mid;
        } else {
            high = mid;
        }
    }
    0.5 * (low + high)
}

#[test]
fn a_slender_column_buckles_at_eulers_load_with_the_stiffened_and_exact_levels() {
    // 1 m, 10 mm x 10 mm cantilever column: P_e = pi^2 EI / (4 L^2) = 431.8 N. Shear
    // (P_e / kGA = 6.4e-5) and the axial shortening (P_e / EA = 2.1e-5) move the buckling
    // load by less than 1e-4 relative; the rest is the mesh's error, which falls quickly.
    let (l, h) = (1.0, 0.01);
    let properties = steel(h, h);
    let euler = PI * PI * properties.bending_stiffness / (4.0 * l * l);
    for level in [ModelLevel::Stiffened, ModelLevel::Exact] {
        let errors: Vec<f64> = [1, 2, 4]
            .iter()
            .map(|&n| buckling_load(properties, l, n, level) / euler - 1.0)
            .collect();
        eprintln!("{level}: buckling load / Euler - 1 with 1, 2, 4 elements: {errors:?}");
        // 1.5e-2, 9.6e-4, 1.3e-6 (stiffened) and 2.2e-5 (exact: its axial shortening).
        assert!(errors[2].abs() < 2e-4, "{level}: {errors:?}");
        assert!(
            errors[1].abs() < 0.1 * errors[0].abs(),
            "{level}: {errors:?}"
        );
    }
}

#[test]
fn a_stocky_column_buckles_at_engessers_load() {
    // 1 m, 50 mm x 50 mm: P_e / kGA = 1.6e-3. The stiffened level's consistent K_G has the
    // energy N (v'^2 - gamma^2) / 2 (gamma = v' - psi), the exact strains' second variation:
    // with Timoshenko shear, P = P_e / (1 + P_e / (kGA - N)), Engesser's load
    // P_e / (1 + P_e / kGA) to (P_e / kGA)^2 = 2.6e-6 (6.7e-6 measured at 8 elements). The
    // exact beam adds its axial shortening, P_e / EA = 5.1e-4: within that of Engesser.
    let (l, h): (f64, f64) = (1.0, 0.05);
    let properties = steel(h, h);
    let euler = PI * PI * properties.bending_stiffness / (4.0 * l * l);
    let engesser = euler / (1.0 + euler / properties.shear_stiffness);
    let shortening = euler / properties.axial_stiffness;
    let stiffened = buckling_load(properties, l, 8, ModelLevel::Stiffened) / engesser - 1.0;
    let exact = buckling_load(properties, l, 8, ModelLevel::Exact) / engesser - 1.0;
    eprintln!(
        "stocky column: P_e / kGA = {:.3e}, P_e / EA = {shortening:.3e}; buckling load / Engesser - 1: stiffened {stiffened:.3e}, exact {exact:.3e} (Euler / Engesser - 1 = {:.3e})",
        euler / properties.shear_stiffness,
        euler / engesser - 1.0
    );
    assert!(stiffened.abs() < 1e-5, "{stiffened}");
    assert!(exact.abs() < 1.5 * shortening, "{exact}");
}

// ---------------------------------------------------------------------------------------------
// The benchmark four-bar (angle drive)
// ---------------------------------------------------------------------------------------------

/// 600 rpm [rad/s].
const OMEGA: f64 = 600.0 * TAU / 60.0;
/// Stiffness-proportional damping of the benchmark [s].
const BETA: f64 = 1.4e-4;

/// The benchmark with `elements` elements per link and stiffness-proportional damping `beta`
/// [s].
fn benchmark(elements: usize, beta: f64) -> Mechanism {
    let mut m = Mechanism::four_bar_benchmark();
    m.damping = Damping { alpha: 0.0, beta };
    m.set_elements_per_link(elements);
    m
}

fn simulation(m: Mechanism, level: ModelLevel) -> AngleDrivenSimulation {
    AngleDrivenSimulation::new(
        m,
        ModelOptions {
            level,
            ..Default::default()
        },
    )
    .expect("valid model")
}

fn steady(speed: f64, angle: f64) -> CrankMotion {
    CrankMotion {
        angle,
        speed,
        acceleration: 0.0,
    }
}

fn peak(values: impl Iterator<Item = f64>) -> f64 {
    values.fold(0.0, |m, v| m.max(v.abs()))
}

/// One revolution of the periodic steady state at `speed` from crank angle 0, sampled at
/// every one of `steps` steps.
fn periodic_revolution(
    sim: &mut AngleDrivenSimulation,
    speed: f64,
    steps: usize,
) -> Vec<RevolutionSample> {
    let report = sim
        .start_periodic(0.0, speed, steps)
        .expect("periodic state");
    assert!(report.residual <= 1e-8, "{report:?}");
    sim.revolution(speed, steps, 1).expect("revolution")
}

fn exponents(values: &[f64]) -> String {
    let text: Vec<String> = values.iter().map(|v| format!("{v:.3e}")).collect();
    text.join(" ")
}

fn probe_index(m: &Mechanism, name: &str) -> usize {
    m.probes
        .iter()
        .position(|p| p.name == name)
        .expect("probe exists")
}

/// The crank torque over a periodic revolution of `steps` steps of each level (in
/// [`ModelLevel::ALL`] order) of the benchmark with E and G times `factor`.
fn stiff_torques(factor: f64, steps: usize) -> (Mechanism, Vec<Vec<f64>>) {
    let mut m = benchmark(1, BETA);
    for material in &mut m.materials {
        material.youngs_modulus *= factor;
        material.shear_modulus *= factor;
    }
    // beta / factor keeps every mode's decay per revolution (beta omega_i^2) as in the
    // benchmark.
    m.damping.beta = BETA / factor;
    let torques = ModelLevel::ALL
        .iter()
        .map(|&level| {
            let mut sim = simulation(m.clone(), level);
            periodic_revolution(&mut sim, OMEGA, steps)
                .iter()
                .map(|s| s.crank_torque)
                .collect()
        })
        .collect();
    (m, torques)
}

#[test]
fn in_the_rigid_limit_every_level_has_the_rigid_crank_torque() {
    let steps = 360;
    let mut gaps = Vec::new();
    let mut differences = Vec::new();
    for factor in [1e2, 1e3] {
        let (m, torques) = stiff_torques(factor, steps);
        let rigid: Vec<f64> = (0..steps)
            .map(|k| rigid_torque(&m, steady(OMEGA, TAU * k as f64 / steps as f64)))
            .collect();
        let rigid_peak = peak(rigid.iter().copied());
        let gap: Vec<f64> = torques
            .iter()
            .map(|t| peak(t.iter().zip(&rigid).map(|(t, r)| t - r)) / rigid_peak)
            .collect();
        let difference: Vec<f64> = torques
            .iter()
            .map(|t| peak(t.iter().zip(&torques[0]).map(|(t, l)| t - l)) / rigid_peak)
            .collect();
        eprintln!(
            "E x {factor}: |torque - rigid| / rigid peak {rigid_peak:.2} N m (linear, stiffened, exact): {}; |level - linear|: {}",
            exponents(&gap),
            exponents(&difference)
        );
        gaps.push(gap);
        differences.push(difference);
    }
    // E x 100, x 1000: gaps 7.24e-3, 7.08e-4 (linear), 6.79e-3, 6.64e-4 (stiffened), 7.23e-3,
    // 7.08e-4 (exact) of the rigid peak: the elastic inertia and damping forces, O(1/E).
    for level in 0..3 {
        let ratio = gaps[0][level] / gaps[1][level];
        assert!((ratio - 10.0).abs() < 0.5, "{gaps:?}");
        assert!(gaps[1][level] < 1e-3, "{gaps:?}");
    }
    // The exact level's torque is the linear one's to O(1/E^2) (1.0e-5, 1.2e-7: the
    // deformation's effect on itself). The stiffened level's differs at O(1/E) (8.71e-4,
    // 8.66e-5: an eighth of the compliance's gap, asserted below a fifth of it), as its K_G
    // delta, unlike K delta, has power on the rigid-body velocity (see the energy test).
    let ratio = differences[0][2] / differences[1][2];
    assert!(ratio > 50.0, "{differences:?}");
    assert!(differences[1][2] < 1e-6, "{differences:?}");
    for (d, g) in differences.iter().zip(&gaps) {
        assert!(d[1] < 0.2 * g[0], "{differences:?}");
    }
}

#[test]
fn marching_from_the_quasi_static_start_reaches_each_levels_periodic_state() {
    let steps = 360;
    let m = benchmark(2, BETA);
    let rocker = probe_index(&m, "rocker.midspan");
    for level in ModelLevel::ALL {
        let mut sim = simulation(m.clone(), level);
        let periodic: Vec<f64> = periodic_revolution(&mut sim, OMEGA, steps)
            .iter()
            .map(|s| s.probes[rocker].stress)
            .collect();
        let (high, low) = periodic
            .iter()
            .fold((f64::MIN, f64::MAX), |(h, l), &s| (h.max(s), l.min(s)));
        let range = high - low;
        let mut sim = simulation(m.clone(), level);
        sim.start_quasi_static(steady(OMEGA, 0.0)).unwrap();
        let mut differences = Vec::new();
        for _ in 0..16 {
            let samples = sim.revolution(OMEGA, steps, 1).unwrap();
            let d = peak(
                samples
                    .iter()
                    .zip(&periodic)
                    .map(|(s, p)| s.probes[rocker].stress - p),
            );
            differences.push(d / range);
        }
        eprintln!(
            "{level}: marched revolution - periodic state, of the peak-to-peak {:.2} MPa: {}",
            range / 1e6,
            differences
                .iter()
                .map(|d| format!("{d:.1e}"))
                .collect::<Vec<_>>()
                .join(" ")
        );
        // The transient decays like the first mode's Floquet multiplier (about 0.3 per
        // revolution at every level): 0.3 of the peak-to-peak after one revolution, 4e-9 to
        // 1.2e-8 after 16.
        assert!(differences[0] > 0.1, "{level}: {differences:?}");
        assert!(differences[15] < 1e-7, "{level}: {differences:?}");
        for w in differences.windows(4) {
            assert!(w[3] < 0.1 * w[0], "{level}: {differences:?}");
        }
    }
}

#[test]
fn at_low_speed_the_exact_stresses_tend_to_the_linear_ones_at_second_order() {
    // 600 rpm / 8, / 16, / 32 (the shooting's 360 steps per revolution at every speed).
    let steps = 360;
    let m = benchmark(1, BETA);
    let rocker = probe_index(&m, "rocker.midspan");
    let mut gaps = Vec::new();
    for speed in [OMEGA / 8.0, OMEGA / 16.0, OMEGA / 32.0] {
        let stress = |level| -> Vec<f64> {
            let mut sim = simulation(m.clone(), level);
            periodic_revolution(&mut sim, speed, steps)
                .iter()
                .map(|s| s.probes[rocker].stress)
                .collect()
        };
        let linear = stress(ModelLevel::Linear);
        let exact = stress(ModelLevel::Exact);
        let stiffened = stress(ModelLevel::Stiffened);
        let top = peak(linear.iter().copied());
        let gap = peak(exact.iter().zip(&linear).map(|(e, l)| e - l)) / top;
        let gap_stiffened = peak(exact.iter().zip(&stiffened).map(|(e, l)| e - l)) / top;
        eprintln!(
            "{speed:.2} rad/s: peak stress {:.3} MPa, |exact - linear| {gap:.3e}, |exact - stiffened| {gap_stiffened:.3e} of it",
            top / 1e6
        );
        gaps.push([gap, gap_stiffened]);
    }
    // At these speeds the deformation is kineto-static, the peak stress falls like the
    // speed squared (1.357, 0.339, 0.085 MPa), and the exact level's relative difference from
    // the linear one falls with it: 9.29e-4, 2.30e-4, 5.75e-5, ratios 4.04 and 4.01. Its
    // difference from the stiffened level, whose K_G is the exact level's first correction,
    // falls faster (4.7e-6, 3.6e-7, then 5e-8 to 8e-8, the solver's tolerance) and is a small part of it.
    // At the lowest speed the exact - stiffened difference (8e-8 of a 0.085 MPa peak) is at
    // the shooting's tolerance (1e-8 of the state), so its faster fall is checked on the
    // first pair only.
    for w in gaps.windows(2) {
        let ratio = w[0][0] / w[1][0];
        assert!((ratio - 4.0).abs() < 0.15, "{gaps:?}");
    }
    assert!(gaps[0][1] / gaps[1][1] > 6.0, "{gaps:?}");
    for g in &gaps {
        assert!(g[1] < 1e-2 * g[0], "{gaps:?}");
    }
}

/// Works of a run from the ledger and the changes of kinetic and strain energy [J].
#[derive(Debug)]
struct EnergyRun {
    driver: f64,
    external: f64,
    damping: f64,
    elastic: f64,
    kinetic_change: f64,
    strain_change: f64,
}

impl EnergyRun {
    /// driver + external - (Delta E_kin + Delta U + damping) [J].
    fn residual(&self) -> f64 {
        self.driver + self.external - (self.kinetic_change + self.strain_change + self.damping)
    }

    /// The ledger's own balance, driver + external - (Delta E_kin + damping + elastic work)
    /// [J].
    fn ledger_residual(&self) -> f64 {
        self.driver + self.external - (self.kinetic_change + self.elastic + self.damping)
    }
}

/// One revolution of `steps` steps of the level's periodic steady state (`periodic`) or from
/// the quasi-static start.
fn energy_run(level: ModelLevel, steps: usize, periodic: bool) -> EnergyRun {
    let mut sim = simulation(benchmark(1, BETA), level);
    if periodic {
        sim.start_periodic(0.0, OMEGA, steps).unwrap();
    } else {
        sim.start_quasi_static(steady(OMEGA, 0.0)).unwrap();
    }
    let (kinetic, strain) = (sim.kinetic_energy(), sim.strain_energy());
    let h = TAU / OMEGA / steps as f64;
    for k in 1..=steps {
        sim.step(h, steady(OMEGA, OMEGA * h * k as f64)).unwrap();
    }
    let e = sim.energy();
    EnergyRun {
        driver: e.driver_work,
        external: e.external_work,
        damping: e.damping_work,
        elastic: e.elastic_work,
        kinetic_change: sim.kinetic_energy() - kinetic,
        strain_change: sim.strain_energy() - strain,
    }
}

#[test]
fn linear_and_exact_energy_books_close_at_second_order_in_the_step() {
    // The stiffened level: `the_stiffened_energy_books_close_at_second_order_in_the_step`.
    for level in [ModelLevel::Linear, ModelLevel::Exact] {
        for periodic in [true, false] {
            let runs: Vec<EnergyRun> = [360, 720]
                .iter()
                .map(|&n| energy_run(level, n, periodic))
                .collect();
            for (r, n) in runs.iter().zip([360, 720]) {
                eprintln!(
                    "{level}, {} revolution, {n} steps: driver {:.4} J, damping {:.4} J, dE_kin {:.4e} J, dU {:.4e} J, residual {:.4e} J (ledger: elastic work {:.4e} J, residual {:.4e} J)",
                    if periodic { "periodic" } else { "first" },
                    r.driver,
                    r.damping,
                    r.kinetic_change,
                    r.strain_change,
                    r.residual(),
                    r.elastic,
                    r.ledger_residual()
                );
                assert_eq!(r.external, 0.0);
                // The ledger's elastic work is the change of strain energy up to the same
                // O(h^2): its own balance closes to 3e-3 J (360 steps) and 9e-4 J (720) over
                // the periodic revolution, to 1.5e-2 J of the driver's 213 J (exact, first
                // revolution, 360 steps) at worst.
                assert!(
                    r.ledger_residual().abs() < 2e-4 * r.driver,
                    "{level}: {}",
                    r.ledger_residual()
                );
            }
            let ratio = runs[0].residual() / runs[1].residual();
            if periodic {
                // Periodic: dE_kin, dU vanish to the shooting's periodicity residual (1e-8
                // relative of a state with 200 J of kinetic energy; 3e-7 J measured), the
                // driver supplies what the damping dissipates: residual -0.357, -0.086 J
                // (linear), -0.233, -0.056 J (exact) of a damping work of 75 J and 49 J;
                // ratio 4.16 both.
                for r in &runs {
                    assert!(r.kinetic_change.abs() < 1e-5 && r.strain_change.abs() < 1e-5);
                }
                assert!(
                    runs[1].residual().abs() < 2e-3 * runs[1].damping,
                    "{level}: {runs:?}"
                );
                assert!(
                    (ratio - 4.0).abs() < 0.4,
                    "{level}: ratio {ratio}, {runs:?}"
                );
            } else {
                // The first revolution from the quasi-static start: the driver's 220 J (linear),
                // 212 J (exact) go mostly into kinetic energy; residual -2.1e-2, -4.4e-3 J
                // (ratio 4.8) and 3.3e-2, 8.5e-3 J (ratio 3.8).
                assert!(
                    runs[1].residual().abs() < 1e-4 * runs[1].driver,
                    "{level}: {runs:?}"
                );
                assert!(
                    (3.3..5.5).contains(&ratio),
                    "{level}: ratio {ratio}, {runs:?}"
                );
            }
        }
    }
}

#[test]
fn the_stiffened_energy_books_close_at_second_order_in_the_step() {
    // Level stiffened: the strain energy 1/2 x^T (K + K_G) x, the pulls along the rigid-body
    // mode with K_G's turn of the kineto-static forces (J x + rho) and the change of those
    // forces with the crank angle (`stiffening_rate`: the link jerks). The ledger (driver =
    // kinetic + elastic work + damping) closes at O(h^2), and so do the books against the
    // strain energy itself: without the forces' rate they converged to -1.44 J (the work of
    // K_G's own rate, which no force of the model supplied).
    let steps = [360, 720, 1440];
    for periodic in [true, false] {
        let runs: Vec<EnergyRun> = steps
            .iter()
            .map(|&n| energy_run(ModelLevel::Stiffened, n, periodic))
            .collect();
        for (r, n) in runs.iter().zip(steps) {
            eprintln!(
                "stiffened, {} revolution, {n} steps: driver {:.4} J, damping {:.4} J, dE_kin {:.4e} J, dU {:.4e} J, residual {:.4e} J (ledger: elastic work {:.4e} J, residual {:.4e} J)",
                if periodic { "periodic" } else { "first" },
                r.driver,
                r.damping,
                r.kinetic_change,
                r.strain_change,
                r.residual(),
                r.elastic,
                r.ledger_residual()
            );
        }
        let ledger: Vec<f64> = runs.iter().map(EnergyRun::ledger_residual).collect();
        for pair in ledger.windows(2) {
            let ratio = pair[0] / pair[1];
            assert!(
                (3.3..5.5).contains(&ratio),
                "ledger ratio {ratio}: {ledger:?}"
            );
        }
        assert!(
            ledger[2].abs() < 1e-4 * runs[2].driver.abs().max(runs[2].damping),
            "{ledger:?}"
        );
        // Against the strain energy: -0.293, -0.0705, -0.0175 J of the 60.7 J dissipated over
        // the periodic revolution at 360, 720, 1440 steps (ratios 4.15, 4.04; it was -1.698,
        // -1.492, -1.444 J without the forces' rate); over the first revolution from the
        // quasi-static start 8.2e-3, 2.6e-3, 6.9e-4 J of a driver work of 215 J (3.1, 3.8).
        let true_residual: Vec<f64> = runs.iter().map(EnergyRun::residual).collect();
        let ratios: Vec<f64> = true_residual.windows(2).map(|p| p[0] / p[1]).collect();
        // Second order: 4 per halving, reached from below from the quasi-static start.
        let (first, last) = if periodic {
            (3.7..4.5, 3.7..4.5)
        } else {
            (2.8..4.5, 3.5..4.5)
        };
        assert!(
            first.contains(&ratios[0]) && last.contains(&ratios[1]),
            "{ratios:?}: {true_residual:?}"
        );
        let bound = if periodic {
            5e-4 * runs[2].damping
        } else {
            1e-5 * runs[2].driver
        };
        assert!(true_residual[2].abs() < bound, "{true_residual:?}");
    }
}

/// Why the stiffened level's books leave out the work of K_G's dependence on the speed where
/// the speed changes, 1/2 x^T dK_G/domega x alpha (README, Model levels: known gaps): the crank
/// torque that would close them, alpha x^T G x with G = dK_G/d(omega^2), would add x^T G x to
/// d torque / d alpha. On the benchmark at the default mesh (K_G of inertia loads alone: no
/// gravity, no point loads) over a periodic revolution at 600 rpm that is up to about 10^4
/// times the crank's effective inertia with the elastic dofs free, the whole of that
/// derivative at the linear and exact levels (the coupling's interface inertia).
#[test]
fn closing_the_stiffened_books_at_a_changing_speed_would_swamp_the_effective_inertia() {
    let mut m = Mechanism::four_bar_benchmark();
    m.set_elements_per_link(12);
    assert!(m.gravity == [0.0, 0.0] && m.loads.is_empty());
    let mut sim = simulation(m, ModelLevel::Stiffened);
    let steps = 1080;
    sim.start_periodic(0.0, OMEGA, steps)
        .expect("periodic state");
    let h = TAU / OMEGA / steps as f64;
    let mut largest: f64 = 0.0;
    for k in 0..steps {
        if k % 10 == 0 {
            // x^T K_G x = 2 (U - U_linear) at the same configuration, K_G = omega^2 G.
            let x = sim.state().displacement.clone();
            let mut linear = sim.fem().clone();
            linear.set_level(ModelLevel::Linear);
            linear
                .set_configuration(sim.fem().body_motions())
                .expect("configuration");
            let kg = 2.0 * (sim.fem().strain_energy(&x) - linear.strain_energy(&x));
            largest = largest.max((kg / (OMEGA * OMEGA)).abs());
        }
        sim.step(h, steady(OMEGA, OMEGA * h * (k + 1) as f64))
            .expect("step");
    }
    let inertia = ked_fmu::sim::sensitivity::effective_inertia(&sim).expect("inertia");
    assert!(
        largest > 1000.0 * inertia && (2e-3..4e-3).contains(&largest),
        "largest x^T G x {largest:e} kg m^2, effective inertia {inertia:e} kg m^2"
    );
}

#[test]
fn the_stiffened_torque_drive_books_close_at_second_order_in_the_step() {
    // The torque drive (benchmark with a 1 kg m2 rotor, damped, no input torque, 0.1 s from
    // the quasi-static start at 600 rpm): its crank equation carries K_G's turn with the
    // elements (rho) in the elastic and the damping pulls (`corotation_mode_force`) and the
    // kineto-static forces' angle rate (2 N m here). The linear level's ledger closes at
    // O(h^2) (-7.97, -2.00, -0.50 J at h = 2e-4, 1e-4, 5e-5 s); so does the stiffened
    // level's: -7.754, -1.941, -0.4853 J (ratios 3.99, 4.00), extrapolated -3.4e-5 J of the
    // 11.3 J dissipated. Its K_G is that of the crank angle, speed and loads, without the
    // crank acceleration's share, at every configuration (Newton's iterates and the step's
    // end alike); with that share at the step's end the limit was +0.51 J.
    let ledger = |h: f64, level: ModelLevel| {
        let mut m =
            ked_fmu::fmu::variant_mechanism(&benchmark(1, BETA), ked_fmu::fmu::Drive::Torque);
        m.inertias
            .iter_mut()
            .find(|i| i.name == ked_fmu::fmu::DRIVE_INERTIA)
            .expect("the torque variant has a drive inertia")
            .inertia = 1.0;
        let mut sim = ked_fmu::sim::TorqueDrivenSimulation::new(
            m,
            ModelOptions {
                level,
                ..Default::default()
            },
        )
        .unwrap();
        sim.start_quasi_static(0.0, OMEGA, 0.0).unwrap();
        let kinetic = sim.kinetic_energy();
        sim.advance(0.1, 0.0, 0.0, h).unwrap();
        let e = sim.energy();
        let residual = e.driver_work + e.external_work
            - (sim.kinetic_energy() - kinetic + e.elastic_work + e.damping_work);
        (residual, e.damping_work)
    };
    let linear: Vec<(f64, f64)> = [2e-4, 1e-4, 5e-5]
        .iter()
        .map(|&h| ledger(h, ModelLevel::Linear))
        .collect();
    eprintln!("linear torque drive: {linear:?}");
    let runs: Vec<(f64, f64)> = [2e-4, 1e-4, 5e-5]
        .iter()
        .map(|&h| ledger(h, ModelLevel::Stiffened))
        .collect();
    eprintln!(
        "stiffened torque drive, ledger residual and damping work at h = 2e-4, 1e-4, 5e-5 s: {runs:?} J"
    );
    for pair in linear.windows(2) {
        let ratio = pair[0].0 / pair[1].0;
        assert!(
            (3.8..4.2).contains(&ratio),
            "linear ratio {ratio}: {linear:?}"
        );
    }
    let ratio = (runs[0].0 - runs[1].0) / (runs[1].0 - runs[2].0);
    assert!((3.5..4.5).contains(&ratio), "ratio {ratio}: {runs:?}");
    let limit = runs[2].0 - (runs[1].0 - runs[2].0) / 3.0;
    assert!(limit.abs() < 1e-3 * runs[2].1, "limit {limit} J: {runs:?}");
}

/// The largest gap between `level`'s crank torque and the linear level's over 0.2 s from the
/// quasi-static rest under the crank acceleration `acceleration` [rad/s^2], with steps `h`
/// [s], and the linear torque's largest magnitude [N m].
fn start_from_rest_gap(m: &Mechanism, level: ModelLevel, acceleration: f64, h: f64) -> (f64, f64) {
    let torques = |level| {
        let mut sim = simulation(m.clone(), level);
        sim.start_quasi_static(CrankMotion::default())
            .expect("at rest");
        let steps = (0.2 / h).round() as usize;
        (1..=steps)
            .map(|k| {
                let t = h * k as f64;
                sim.step(
                    h,
                    CrankMotion {
                        angle: 0.5 * acceleration * t * t,
                        speed: acceleration * t,
                        acceleration,
                    },
                )
                .expect("from rest");
                sim.crank_torque()
            })
            .collect::<Vec<_>>()
    };
    let (linear, other) = (torques(ModelLevel::Linear), torques(level));
    let gap = linear
        .iter()
        .zip(&other)
        .fold(0.0_f64, |g, (a, b)| g.max((a - b).abs()));
    (gap, peak(linear.into_iter()))
}

/// The exact level starts from rest and at crawling speeds (deflections of a few micrometres,
/// where a Newton correction stalls at round-off); started from rest under a crank
/// acceleration, its torque differs from the linear level's at second order in the
/// deformation: the gap grows with the square of the acceleration (the deformation's size)
/// and does not depend on the step; the stiffened level's (K_G of the speed, zero at rest)
/// grows with about its cube.
#[test]
fn the_exact_level_starts_from_rest_and_crawls() {
    let m = benchmark(1, BETA);
    for level in [ModelLevel::Linear, ModelLevel::Exact] {
        let mut crawl = simulation(m.clone(), level);
        crawl
            .start_quasi_static(CrankMotion {
                angle: 0.3,
                speed: 0.1,
                acceleration: 0.0,
            })
            .expect("quasi-static start at 0.1 rad/s");
        crawl
            .advance(
                0.1,
                CrankMotion {
                    angle: 0.3,
                    speed: 0.1,
                    acceleration: 0.0,
                },
                1e-3,
            )
            .expect("crawls at 0.1 rad/s");
    }
    for level in [ModelLevel::Stiffened, ModelLevel::Exact] {
        let (small, _) = start_from_rest_gap(&m, level, 1.0, 1e-3);
        let (large, torque) = start_from_rest_gap(&m, level, 10.0, 1e-3);
        let (finer, _) = start_from_rest_gap(&m, level, 10.0, 5e-4);
        eprintln!("{level}: {small:e} {large:e} {finer:e} of {torque:e}");
        // Measured (exact): 2.14e-5 and 2.04e-3 N m (ratio 95), 2.08e-3 at half the step, of
        // a torque of 4.13 N m. The stiffened level's K_G is that of the speed and the loads
        // (no crank acceleration's share: zero at rest), about omega^2 = (alpha t)^2, so its
        // gap is of third order: 1.08e-7, 8.02e-5 (ratio 743; 6.03e-2 at 100 rad/s^2, ratio
        // 752 again), 8.38e-5 N m at half the step.
        let ratio = large / small;
        let order = if level == ModelLevel::Exact {
            70.0..130.0
        } else {
            500.0..1100.0
        };
        assert!(order.contains(&ratio), "{level}: {small:e} {large:e}");
        assert!(
            ((finer - large) / large).abs() < 0.1,
            "{level}: {large:e} {finer:e}"
        );
        assert!(large / torque < 1e-3, "{level}: {large:e} of {torque:e}");
    }
}
