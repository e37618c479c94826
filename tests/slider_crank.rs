//! The slider-crank example (`examples/slider_crank.json`) in the rigid limit against the
//! closed-form inverse dynamics of the rigid slider-crank, derived here independently of the
//! kinematics module: the driving torque, the slider's position and acceleration and the
//! force on the slider's guide (see `rigid_guide_force`).
//!
//! Rigid slider-crank, crank r about O, rod l from A to B, slider B on the x axis (no offset):
//!
//! ```text
//! A = r (cos theta, sin theta),  sin phi = -(r / l) sin theta,  cos phi = +sqrt(1 - sin^2 phi)
//! x_B = r cos theta + l cos phi
//! dphi/dtheta = -(r / l) cos theta / cos phi
//! dx_B/dtheta = -r sin theta - l sin phi dphi/dtheta
//! G = A + (l / 2) (cos phi, sin phi)
//! I(theta) = J_O + m_rod |dG/dtheta|^2 + J_G (dphi/dtheta)^2 + m_s (dx_B/dtheta)^2
//! tau = I theta'' + I'/2 theta'^2 - F (dx_B/dtheta)
//! ```
//!
//! with J_O = rho A r^3 / 3 + rho I r, J_G = rho A l^3 / 12 + rho I l (the beams' rotary
//! inertia included), F the force on the slider along x. x_B'' at constant speed from
//! central differences of x_B (step 1e-4 rad, error ~1e-9 relative).

use ked_fmu::mechanism::Mechanism;
use ked_fmu::motion::CrankMotion;
use ked_fmu::sim::ModelLevel;
use ked_fmu::sim::{AngleDrivenSimulation, ModelOptions};

const OMEGA: f64 = 150.0;
const R: f64 = 0.15;
const L: f64 = 0.30;

fn example(name: &str) -> Mechanism {
    let path = format!("{}/examples/{name}", env!("CARGO_MANIFEST_DIR"));
    Mechanism::from_json(&std::fs::read_to_string(&path).unwrap()).unwrap()
}

/// The example with both links of steel with E, G x `factor` and beta / sqrt(`factor`).
fn rigid(name: &str, factor: f64) -> Mechanism {
    let mut m = example(name);
    for link in &mut m.links {
        link.material = "steel".into();
    }
    let steel = m.materials.iter_mut().find(|x| x.name == "steel").unwrap();
    steel.youngs_modulus *= factor;
    steel.shear_modulus *= factor;
    // The same modal damping ratios as the example's (beta omega / 2, omega ~ sqrt(E)).
    m.damping.beta /= factor.sqrt();
    m
}

/// (x_B, dx_B/dtheta, I(theta)) of the rigid slider-crank.
fn rigid_slider_crank(theta: f64, m: &Mechanism) -> (f64, f64, f64) {
    let section = m.link_section(1);
    let rho = m.materials[0].density;
    let (rho_a, rho_i) = (rho * section.area, rho * section.second_moment);
    let slider_mass = m.sliders[0].mass;
    let (s, c) = theta.sin_cos();
    let sin_phi = -(R / L) * s;
    let cos_phi = (1.0 - sin_phi * sin_phi).sqrt();
    let x_b = R * c + L * cos_phi;
    let dphi = -(R / L) * c / cos_phi;
    let dx_b = -R * s - L * sin_phi * dphi;
    let dg = [
        -R * s - 0.5 * L * sin_phi * dphi,
        R * c + 0.5 * L * cos_phi * dphi,
    ];
    let j_o = rho_a * R.powi(3) / 3.0 + rho_i * R;
    let m_rod = rho_a * L;
    let j_g = rho_a * L.powi(3) / 12.0 + rho_i * L;
    let inertia = j_o
        + m_rod * (dg[0] * dg[0] + dg[1] * dg[1])
        + j_g * dphi * dphi
        + slider_mass * dx_b * dx_b;
    (x_b, dx_b, inertia)
}

/// The rigid rod's positions at crank angle `theta`: A, B, the centre G and the angle phi of
/// B - A [m, rad].
fn rod_positions(theta: f64) -> ([f64; 2], [f64; 2], [f64; 2], f64) {
    let a = [R * theta.cos(), R * theta.sin()];
    let sin_phi = -(R / L) * theta.sin();
    let phi = sin_phi.asin();
    let b = [a[0] + L * phi.cos(), 0.0];
    let g = [(a[0] + b[0]) / 2.0, a[1] / 2.0];
    (a, b, g, phi)
}

/// The force the mechanism exerts on the slider's guide at constant speed OMEGA under the
/// slider force `force(theta)` along x, across the guide (along y) [N]: with R the rod's
/// force on the block, the block's m_s x_B'' = R_x + F and 0 = R_y + N (N the guide's force
/// on it, -N what the block exerts on the guide); the rod's moments about A,
/// (B - A) x (-R) = J_G phi'' + m_rod (G - A) x a_G, give R_y. Accelerations from central
/// differences in theta (step 1e-4 rad).
fn rigid_guide_force(theta: f64, m: &Mechanism, force: &dyn Fn(f64) -> f64) -> f64 {
    let section = m.link_section(1);
    let rho = m.materials[0].density;
    let (rho_a, rho_i) = (rho * section.area, rho * section.second_moment);
    let (m_rod, j_g) = (rho_a * L, rho_a * L.powi(3) / 12.0 + rho_i * L);
    let h = 1e-4;
    let (a, b, g, phi) = rod_positions(theta);
    let (_, b_ahead, g_ahead, phi_ahead) = rod_positions(theta + h);
    let (_, b_behind, g_behind, phi_behind) = rod_positions(theta - h);
    let second =
        |ahead: f64, at: f64, behind: f64| (ahead - 2.0 * at + behind) / (h * h) * OMEGA * OMEGA;
    let x_b_acceleration = second(b_ahead[0], b[0], b_behind[0]);
    let a_g = [
        second(g_ahead[0], g[0], g_behind[0]),
        second(g_ahead[1], g[1], g_behind[1]),
    ];
    let phi_acceleration = second(phi_ahead, phi, phi_behind);
    let r_x = m.sliders[0].mass * x_b_acceleration - force(theta);
    let d = [b[0] - a[0], b[1] - a[1]];
    let ga = [g[0] - a[0], g[1] - a[1]];
    let moment = j_g * phi_acceleration + m_rod * (ga[0] * a_g[1] - ga[1] * a_g[0]);
    // -(d_x R_y - d_y R_x) = moment.
    (d[1] * r_x - moment) / d[0]
}

/// Rigid driving torque at constant speed OMEGA under the slider force `force(theta)` [N m],
/// slider position [m] and acceleration [m/s^2].
fn rigid_reference(theta: f64, m: &Mechanism, force: &dyn Fn(f64) -> f64) -> [f64; 3] {
    let h = 1e-4;
    let (x, dx, _) = rigid_slider_crank(theta, m);
    let (x_ahead, _, i_ahead) = rigid_slider_crank(theta + h, m);
    let (x_behind, _, i_behind) = rigid_slider_crank(theta - h, m);
    let di = (i_ahead - i_behind) / (2.0 * h);
    let torque = 0.5 * di * OMEGA * OMEGA - force(theta) * dx;
    let acceleration = (x_ahead - 2.0 * x + x_behind) / (h * h) * OMEGA * OMEGA;
    [torque, x, acceleration]
}

/// Largest deviations of the model's torque, slider position and acceleration and the guide's
/// bearing force (`joint.B.reaction`: across the guide; along it, nothing) over one steady
/// revolution from the rigid references, each relative to the reference's peak.
fn rigid_limit_deviation(m: Mechanism, force: &dyn Fn(f64) -> f64) -> [f64; 4] {
    let reference_mechanism = m.clone();
    let guide = m.joint_index("B").unwrap();
    let mut sim = AngleDrivenSimulation::new(m, ModelOptions::default()).unwrap();
    let steps = 1440;
    sim.start_periodic(0.0, OMEGA, steps).unwrap();
    let h = 2.0 * std::f64::consts::PI / OMEGA / steps as f64;
    let mut deviation = [0.0f64; 4];
    let mut peak = [0.0f64; 4];
    for k in 0..steps {
        let theta = sim.crank().angle;
        let [torque, x, acceleration] = rigid_reference(theta, &reference_mechanism, force);
        let reference = [
            torque,
            x,
            acceleration,
            rigid_guide_force(theta, &reference_mechanism, force),
        ];
        let core = sim.core();
        let bearing = core.joint_reaction(guide);
        // Along the guide the block slides freely.
        assert!(
            bearing[0].abs() < 1e-9 * bearing[1].abs().max(1.0),
            "{bearing:?}"
        );
        let model = [
            sim.crank_torque(),
            core.slider_position(0),
            core.slider_acceleration(0),
            bearing[1],
        ];
        for i in 0..4 {
            deviation[i] = deviation[i].max((model[i] - reference[i]).abs());
            peak[i] = peak[i].max(reference[i].abs());
        }
        sim.step(
            h,
            CrankMotion {
                angle: OMEGA * h * (k + 1) as f64,
                speed: OMEGA,
                acceleration: 0.0,
            },
        )
        .unwrap();
    }
    [0, 1, 2, 3].map(|i| deviation[i] / peak[i])
}

/// The rigid-limit gaps at E, G x1000 and x10000 for the slider force `force`: small at
/// x1000, and falling like 1/E (the elastic deflections of the links, 15 um at the crank tip
/// at x1000, are what remains).
fn check_rigid_limit(name: &str, force: &dyn Fn(f64) -> f64) {
    let coarse = rigid_limit_deviation(rigid(name, 1e3), force);
    let fine = rigid_limit_deviation(rigid(name, 1e4), force);
    eprintln!(
        "{name}: rigid-limit gaps (torque, x_B, x_B'', guide force) x1000 {coarse:?}, x10000 {fine:?}"
    );
    for (what, c, f) in [
        ("torque", coarse[0], fine[0]),
        ("slider position", coarse[1], fine[1]),
        ("slider acceleration", coarse[2], fine[2]),
        ("guide force", coarse[3], fine[3]),
    ] {
        assert!(c < 5e-3, "{what} deviates by {c:e} of its peak at x1000");
        let ratio = c / f;
        assert!(
            (7.0..13.0).contains(&ratio),
            "{what}: the gap falls by {ratio} from x1000 to x10000 (1/E: 10)"
        );
    }
}

#[test]
fn rigid_limit_slider_crank_matches_closed_form_inverse_dynamics() {
    check_rigid_limit("slider_crank.json", &|_| 0.0);
}

/// The gas force of `examples/slider_crank_gas.json`: F(theta) = -F0 (1 - cos theta) / 2 along
/// x, F0 = 150 N (its 2-degree table interpolates it to 1e-2 N).
fn gas_force(theta: f64) -> f64 {
    -150.0 * (1.0 - theta.cos()) / 2.0
}

#[test]
fn rigid_limit_slider_crank_with_the_gas_table_matches_closed_form_inverse_dynamics() {
    check_rigid_limit("slider_crank_gas.json", &gas_force);
}

#[test]
fn the_gas_table_is_the_indicator_diagram_between_its_points() {
    let m = example("slider_crank_gas.json");
    let table = m.loads[0].table.as_ref().unwrap();
    for k in 0..=720 {
        let theta = k as f64 * std::f64::consts::PI / 360.0 + 1e5 * std::f64::consts::TAU;
        let (force, moment) = table.value(theta);
        assert!(
            (force[0] - gas_force(theta)).abs() < 0.02,
            "{theta}: {force:?}"
        );
        assert_eq!((force[1], moment), (0.0, 0.0));
    }
}

/// The rod of the slider-crank at top dead centre as a pinned-pinned column (A on the crank
/// tip, the crank E, G x10^4; B on the guide) under a compressive thrust at B from the run-time
/// input of a load: with geometric stiffening its first bending frequency follows
/// f(P) = f(0) sqrt(1 - P/P_E), P_E = pi^2 EI / l^2 (Euler; 1395 N here).
#[test]
fn column_frequency_falls_with_the_axial_load_of_a_load_input() {
    let mut m = example("slider_crank.json");
    m.links[1].elements = 8;
    let stiff = m
        .materials
        .iter_mut()
        .find(|x| x.name == "rigid_steel")
        .unwrap();
    stiff.youngs_modulus *= 10.0;
    stiff.shear_modulus *= 10.0;
    m.loads.push(ked_fmu::mechanism::Load {
        name: "thrust".into(),
        joint: Some("B".into()),
        link: None,
        position: None,
        force: [0.0, 0.0],
        moment: 0.0,
        table: None,
    });
    let steel = &m.materials[0];
    let section = m.link_section(1);
    let euler = std::f64::consts::PI.powi(2) * steel.youngs_modulus * section.second_moment / L / L;
    let options = ModelOptions {
        level: ModelLevel::Stiffened,
        ..Default::default()
    };
    let mut sim = AngleDrivenSimulation::new(m, options).unwrap();
    let frequency = |sim: &mut AngleDrivenSimulation, load: f64| {
        sim.set_load_input(0, [-load, 0.0], 0.0).unwrap();
        sim.freeze_at(0.0).unwrap();
        sim.modes().unwrap()[0].frequency
    };
    let f0 = frequency(&mut sim, 0.0);
    // Pinned-pinned Euler-Bernoulli f(0) = (pi / 2 l^2) sqrt(EI / rho A): 132 Hz.
    assert!((f0 - 132.0).abs() < 2.0, "f(0) = {f0} Hz");
    for ratio in [0.25, 0.5, 0.75, 0.9] {
        let f = frequency(&mut sim, ratio * euler);
        let reference = f0 * (1.0 - ratio).sqrt();
        assert!(
            (f - reference).abs() < 2e-3 * f0,
            "P = {ratio} P_E: {f} Hz against {reference} Hz"
        );
    }
    assert!(sim.set_load_input(0, [f64::NAN, 0.0], 0.0).is_err());
    assert!(sim.set_load_input(1, [0.0, 0.0], 0.0).is_err());
}

#[test]
fn slider_crank_example_runs_with_its_slider_outputs() {
    let m = example("slider_crank.json");
    assert_eq!(m.sliders.len(), 1);
    let mut sim = AngleDrivenSimulation::new(m, ModelOptions::default()).unwrap();
    sim.start_periodic(0.0, OMEGA, 1080).unwrap();
    let core = sim.core();
    // At crank angle 0 the slider is at x_B = r + l (top dead centre), at rest.
    assert!((core.slider_position(0) - (R + L)).abs() < 1e-4);
    assert!(core.slider_speed(0).abs() < 1e-2 * R * OMEGA);
    let deflection = sim.probe_by_name("rod.midspan").unwrap().deflection;
    assert!(deflection.is_finite());
}
