//! Joint reaction forces (bearing loads) of the KED engine against independent computations:
//!
//! - static equilibrium of the whole mechanism at every step of a run, in both drives: the
//!   forces the ground exerts (the negatives of the bearing forces at the ground pivots) plus
//!   gravity equal the rate of momentum, the sum of m a over all masses, computed here from the
//!   rigid plus elastic nodal accelerations and the mass matrix (1^T M a per direction);
//! - the force on the other link at a pin with a lumped mass: the negative of the output plus
//!   m (g - a) of the pin;
//! - the rigid limit (E, G x 1000, x 100) of the benchmark four-bar: every pin and bearing
//!   force over a periodic revolution at 600 rpm against the rigid-body inverse dynamics, the
//!   Newton-Euler equations of the three links (9 linear equations per instant, solved here)
//!   with the closed-form kinematics; the gap falls like 1/E.

use std::f64::consts::TAU;

use ked_fmu::fem::Mesh;
use ked_fmu::fem::mesh::NodeRef;
use ked_fmu::kinematics::four_bar_closed_form;
use ked_fmu::mechanism::{Damping, Inertia, Mechanism};
use ked_fmu::motion::CrankMotion;
use ked_fmu::sim::{
    AngleDrivenSimulation, Core, DriveInputs, DrivenSimulation, ModelOptions, Start,
    TorqueDrivenSimulation,
};
use nalgebra::{SMatrix, SVector};

/// 600 rpm [rad/s].
const OMEGA: f64 = 600.0 * TAU / 60.0;
const GRAVITY: [f64; 2] = [0.0, -9.81];

/// Rate of momentum of the whole mechanism, sum of m a in global x/y [N]: 1^T M (d2R0 + a)
/// for the unit translations 1 in x and y, over every translation dof once.
fn momentum_rate(core: &Core) -> [f64; 2] {
    let fem = core.fem();
    let free = fem.free_dofs();
    let a = &core.state().acceleration;
    let total: Vec<f64> = fem
        .rigid_accelerations()
        .iter()
        .enumerate()
        .map(|(d, r)| r + if d < free { a[d] } else { 0.0 })
        .collect();
    let mut y = vec![0.0; total.len()];
    fem.mass_times_all(&total, &mut y);
    let mesh = Mesh::from_mechanism(core.mechanism());
    let mut seen = std::collections::HashSet::new();
    let mut sum = [0.0; 2];
    for (beam, b) in mesh.beams.iter().enumerate() {
        for node in 0..b.node_count() {
            let dofs = fem.node_dofs(NodeRef { beam, node });
            if !seen.insert(dofs.translations[0]) {
                continue;
            }
            let (ya, yb) = (y[dofs.translations[0]], y[dofs.translations[1]]);
            let [c, s] = dofs.basis.unwrap_or([1.0, 0.0]);
            sum[0] += c * ya - s * yb;
            sum[1] += s * ya + c * yb;
        }
    }
    sum
}

/// Total mass of the mechanism: the links' rho A L and the lumped masses [kg].
fn total_mass(m: &Mechanism) -> f64 {
    let links: f64 = (0..m.links.len())
        .map(|i| m.link_material(i).density * m.link_section(i).area * m.links[i].length)
        .sum();
    links + m.inertias.iter().map(|i| i.mass).sum::<f64>()
}

/// The largest imbalance |sum of the ground's forces + gravity - sum m a| over the run,
/// relative to the largest bearing force, checked after every step of `step`.
fn equilibrium_over_a_run(sim: &mut dyn DrivenSimulation, steps: usize, step: f64) -> f64 {
    let m = sim.core().mechanism().clone();
    let weight = total_mass(&m);
    let grounds: Vec<usize> = (0..m.joints.len())
        .filter(|&j| m.joints[j].ground.is_some())
        .collect();
    let mut worst: f64 = 0.0;
    let mut largest: f64 = 0.0;
    for k in 0..steps {
        let core = sim.core();
        let inputs = DriveInputs {
            crank: core.crank(),
            torque: 250.0,
            torque_rate: 0.0,
        };
        let rate = momentum_rate(core);
        let mut imbalance = [weight * GRAVITY[0] - rate[0], weight * GRAVITY[1] - rate[1]];
        for &j in &grounds {
            let bearing = core.joint_reaction(j);
            largest = largest.max(bearing[0].hypot(bearing[1]));
            // The ground's force on the mechanism is the negative of the bearing force.
            imbalance[0] -= bearing[0];
            imbalance[1] -= bearing[1];
        }
        worst = worst.max(imbalance[0].hypot(imbalance[1]));
        assert!(
            rate[0].hypot(rate[1]) > 1.0,
            "step {k}: no motion? {rate:?}"
        );
        sim.advance(step, &inputs, step).expect("step");
    }
    assert!(largest > 100.0, "bearing forces {largest} N");
    worst / largest
}

/// The benchmark under gravity with a 1.5 kg mass lumped on the pin B (on the coupler).
fn loaded_benchmark() -> Mechanism {
    let mut m = Mechanism::four_bar_benchmark();
    m.gravity = GRAVITY;
    m.inertias.push(Inertia {
        name: "pin".into(),
        joint: "B".into(),
        link: "coupler".into(),
        inertia: 0.0,
        mass: 1.5,
    });
    m.validate().unwrap();
    m
}

/// The balance holds to the equation of motion's own residual: to round-off without the
/// objective damping's co-rotation term, to the step's correction tolerance with it (each
/// step's x1 within about 4e-9, relative, of the unsplit solve: tests/engine.rs).
#[test]
fn the_ground_forces_and_gravity_equal_the_rate_of_momentum_at_every_step() {
    // Angle drive: spinning up from 600 rpm at 500 rad/s^2, undamped and damped.
    let mut gaps = Vec::new();
    for beta in [0.0, 1.4e-4] {
        let mut m = loaded_benchmark();
        m.damping = Damping { alpha: 0.0, beta };
        let mut angle = AngleDrivenSimulation::new(m, ModelOptions::default()).expect("model");
        let start = DriveInputs {
            crank: CrankMotion {
                angle: 0.4,
                speed: OMEGA,
                acceleration: 500.0,
            },
            ..Default::default()
        };
        angle.start(&start, Start::QuasiStatic).unwrap();
        gaps.push(equilibrium_over_a_run(&mut angle, 400, 1e-4));
    }
    // Torque drive: 250 N m on a crank with a 1 kg m^2 rotor.
    let mut m = ked_fmu::fmu::variant_mechanism(&loaded_benchmark(), ked_fmu::fmu::Drive::Torque);
    m.inertias
        .iter_mut()
        .find(|i| i.name == "drive")
        .unwrap()
        .inertia = 1.0;
    let mut torque = TorqueDrivenSimulation::new(m, ModelOptions::default()).expect("model");
    let start = DriveInputs {
        crank: CrankMotion {
            angle: 0.4,
            speed: OMEGA,
            acceleration: 0.0,
        },
        torque: 250.0,
        torque_rate: 0.0,
    };
    torque.start(&start, Start::QuasiStatic).unwrap();
    let torque_gap = equilibrium_over_a_run(&mut torque, 400, 1e-4);
    eprintln!(
        "largest imbalance / largest bearing force: angle drive undamped {:.2e}, damped {:.2e}; torque drive {torque_gap:.2e}",
        gaps[0], gaps[1]
    );
    assert!(gaps[0] < 1e-11, "angle drive, undamped: {:e}", gaps[0]);
    assert!(gaps[1] < 1e-6, "angle drive, damped: {:e}", gaps[1]);
    assert!(torque_gap < 1e-6, "torque drive: {torque_gap:e}");
}

/// At the pin B with a lumped mass m, the force on the coupler (summed from the coupler's
/// element at B) is -F_B + m (g - a_B) with F_B the output (the force on the crank).
#[test]
fn the_other_side_of_a_massive_pin() {
    let mut sim =
        AngleDrivenSimulation::new(loaded_benchmark(), ModelOptions::default()).expect("model");
    let start = DriveInputs {
        crank: CrankMotion {
            angle: 1.1,
            speed: OMEGA,
            acceleration: 0.0,
        },
        ..Default::default()
    };
    sim.start(&start, Start::QuasiStatic).unwrap();
    sim.advance_with(
        5e-3,
        &DriveInputs {
            crank: sim.crank(),
            ..start
        },
        1e-4,
    )
    .unwrap();
    let core = sim.core();
    let fem = core.fem();
    let s = core.state();
    let b = core.mechanism().joint_index("B").unwrap();
    let on_crank = core.joint_reaction(b);
    // The coupler's first element (one element per link: element 1), its node 0 at B.
    let f = fem.element_force(1, &s.displacement, &s.velocity, &s.acceleration);
    let on_coupler = [f[0], f[1]];
    let dofs = fem.node_dofs(NodeRef { beam: 1, node: 0 });
    let acceleration: Vec<f64> = dofs
        .translations
        .iter()
        .map(|&d| fem.rigid_accelerations()[d] + s.acceleration.get(d).copied().unwrap_or(0.0))
        .collect();
    let mass = 1.5;
    for axis in 0..2 {
        let expected = -on_crank[axis] + mass * (GRAVITY[axis] - acceleration[axis]);
        assert!(
            (on_coupler[axis] - expected).abs() < 1e-7 * on_crank[0].hypot(on_crank[1]),
            "axis {axis}: {} vs {expected} (pin force on the crank {on_crank:?})",
            on_coupler[axis]
        );
    }
    assert!(mass * acceleration[0].hypot(acceleration[1]) > 100.0);
}

/// Rigid Newton-Euler inverse dynamics of the four-bar at crank motion `crank`: the force of
/// the ground on the crank at A, of the pin B on the crank, of the pin C on the coupler and of
/// the ground on the rocker at D, global x/y [N], and the driving torque [N m]. Each link is
/// a uniform bar (mass rho A L at its midpoint, centroidal inertia m (L^2 + h^2)/12 with the
/// rotary inertia rho I); the flywheel turns with the rocker about D.
fn newton_euler(m: &Mechanism, crank: CrankMotion) -> ([[f64; 2]; 4], f64) {
    let l = [m.links[0].length, m.links[1].length, m.links[2].length];
    let ground = m.ground_length().unwrap();
    let angles = four_bar_closed_form(l[0], l[1], l[2], ground, &crank, true).unwrap();
    let motion = [
        [crank.angle, crank.speed, crank.acceleration],
        angles.coupler,
        angles.rocker,
    ];
    let e = |t: f64| [t.cos(), t.sin()];
    let n = |t: f64| [-t.sin(), t.cos()];
    // Position and acceleration of the point at distance s along link i from its origin
    // point (position p0, acceleration a0).
    let point = |i: usize, p0: [f64; 2], a0: [f64; 2], s: f64| {
        let [t, w, al] = motion[i];
        let (et, nt) = (e(t), n(t));
        (
            [p0[0] + s * et[0], p0[1] + s * et[1]],
            [
                a0[0] + s * (al * nt[0] - w * w * et[0]),
                a0[1] + s * (al * nt[1] - w * w * et[1]),
            ],
        )
    };
    let zero = [0.0; 2];
    let a = zero;
    let (b, b_acc) = point(0, a, zero, l[0]);
    let d = [ground, 0.0];
    let (c, _) = point(2, d, zero, l[2]);
    let centres = [
        point(0, a, zero, 0.5 * l[0]),
        point(1, b, b_acc, 0.5 * l[1]),
        point(2, d, zero, 0.5 * l[2]),
    ];
    let cross = |r: [f64; 2], p: [f64; 2]| -> [f64; 2] { [r[0] - p[0], r[1] - p[1]] };
    // Unknowns: F_A (0, 1), F_B (2, 3), F_C (4, 5), F_D (6, 7), tau (8).
    let mut matrix = SMatrix::<f64, 9, 9>::zeros();
    let mut rhs = SVector::<f64, 9>::zeros();
    // (link, unknown pair, sign, point of application) of every force.
    let forces: [(usize, usize, f64, [f64; 2]); 6] = [
        (0, 0, 1.0, a),
        (0, 2, 1.0, b),
        (1, 2, -1.0, b),
        (1, 4, 1.0, c),
        (2, 4, -1.0, c),
        (2, 6, 1.0, d),
    ];
    for link in 0..3 {
        let material = m.link_material(link);
        let section = m.link_section(link);
        let mass = material.density * section.area * l[link];
        let h = 2.0 * section.outer_fibre;
        let inertia = mass * (l[link] * l[link] + h * h) / 12.0;
        let (g_pos, g_acc) = centres[link];
        let row = 3 * link;
        for &(on, unknown, sign, at) in &forces {
            if on != link {
                continue;
            }
            matrix[(row, unknown)] += sign;
            matrix[(row + 1, unknown + 1)] += sign;
            // Moment about the centre of mass: r x F = r_x F_y - r_y F_x.
            let r = cross(at, g_pos);
            matrix[(row + 2, unknown)] -= sign * r[1];
            matrix[(row + 2, unknown + 1)] += sign * r[0];
        }
        rhs[row] = mass * (g_acc[0] - m.gravity[0]);
        rhs[row + 1] = mass * (g_acc[1] - m.gravity[1]);
        rhs[row + 2] = inertia * motion[link][2];
    }
    matrix[(2, 8)] = 1.0;
    // The flywheel on the rocker about the fixed pivot D.
    let flywheel: f64 = m
        .inertias
        .iter()
        .filter(|i| i.link == "rocker")
        .map(|i| i.inertia)
        .sum();
    rhs[8] += flywheel * motion[2][2];
    let x = matrix.lu().solve(&rhs).expect("regular");
    (
        [[x[0], x[1]], [x[2], x[3]], [x[4], x[5]], [x[6], x[7]]],
        x[8],
    )
}

/// With practically rigid links the joint forces approach the rigid inverse dynamics: the
/// bearing forces at A and D are the negatives of the ground's forces on the crank and the
/// rocker, the outputs at B and C the pins' forces on the crank and the coupler. The gap is
/// the elastic inertia and damping forces, O(1/E).
#[test]
fn stiff_links_approach_the_rigid_joint_forces() {
    let steps = 360;
    let h = TAU / OMEGA / steps as f64;
    let base = Mechanism::four_bar_benchmark();
    let mut gaps = Vec::new();
    for factor in [100.0, 1000.0] {
        let mut m = base.clone();
        for material in &mut m.materials {
            material.youngs_modulus *= factor;
            material.shear_modulus *= factor;
        }
        m.damping = Damping {
            alpha: 0.0,
            beta: 1.4e-4 / factor,
        };
        let mut sim = AngleDrivenSimulation::new(m.clone(), ModelOptions::default()).unwrap();
        let report = sim.start_periodic(0.0, OMEGA, steps).unwrap();
        assert!(report.residual <= 1e-8, "{report:?}");
        let (mut gap, mut peak): (f64, f64) = (0.0, 0.0);
        let (mut torque_gap, mut torque_peak): (f64, f64) = (0.0, 0.0);
        for k in 0..steps {
            let crank = sim.crank();
            let (rigid, tau) = newton_euler(&m, crank);
            let expected = [
                [-rigid[0][0], -rigid[0][1]],
                rigid[1],
                rigid[2],
                [-rigid[3][0], -rigid[3][1]],
            ];
            for (j, e) in expected.iter().enumerate() {
                let f = sim.core().joint_reaction(j);
                gap = gap.max((f[0] - e[0]).hypot(f[1] - e[1]));
                peak = peak.max(e[0].hypot(e[1]));
            }
            torque_gap = torque_gap.max((sim.crank_torque() - tau).abs());
            torque_peak = torque_peak.max(tau.abs());
            let t = h * (k + 1) as f64;
            sim.step(
                h,
                CrankMotion {
                    angle: OMEGA * t,
                    speed: OMEGA,
                    acceleration: 0.0,
                },
            )
            .unwrap();
        }
        eprintln!(
            "E, G x {factor:>5}: largest |joint force - rigid| {:.3e} of {peak:.1} N",
            gap / peak
        );
        assert!(peak > 1e3, "{peak}");
        // The reference's own torque agrees with the engine's (a check of the reference).
        assert!(
            torque_gap < 1e-2 * torque_peak,
            "torque gap {torque_gap} of {torque_peak} N m"
        );
        gaps.push(gap / peak);
    }
    assert!(gaps[1] < 2e-3, "{gaps:?}");
    let ratio = gaps[0] / gaps[1];
    assert!((ratio - 10.0).abs() < 1.0, "{gaps:?}");
}
