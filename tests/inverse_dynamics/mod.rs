//! Rigid inverse dynamics of a four-bar description of the crate (the crank torque from the
//! closed-form kinematics and the power balance), shared by `tests/levels.rs` and
//! `tests/levels_torque.rs`: the rigid limit of every model level is checked against it.

use ked_fmu::kinematics::four_bar_closed_form;
use ked_fmu::mechanism::Mechanism;
use ked_fmu::motion::CrankMotion;

/// Rigid-body state of one link: centre-of-mass velocity and acceleration, angular velocity
/// and acceleration, mass and centroidal inertia.
struct Bar {
    velocity: [f64; 2],
    acceleration: [f64; 2],
    omega: f64,
    alpha: f64,
    mass: f64,
    inertia: f64,
}

/// Rigid inverse dynamics of the four-bar of `m` (uniform bars with the Timoshenko rotary
/// inertia, m (L^2 + h^2) / 12 about the centre, the flywheel on the rocker and the motor
/// rotor `drive.inertia` on the crank) from the closed-form kinematics: the torque [N m] from
/// the power balance tau omega = dE_kin/dt (no gravity in the benchmark).
pub fn rigid_torque(m: &Mechanism, crank: CrankMotion) -> f64 {
    let a = [
        m.links[0].length,
        m.links[1].length,
        m.links[2].length,
        m.ground_length().expect("ground link"),
    ];
    let angles = four_bar_closed_form(a[0], a[1], a[2], a[3], &crank, true).expect("assembles");
    let [t3, w3, e3] = angles.coupler;
    let [t4, w4, e4] = angles.rocker;
    let (t2, w2, e2) = (crank.angle, crank.speed, crank.acceleration);
    // Velocity and acceleration of the point at distance l along angle t from a point (v, a)
    // of the same bar.
    let along = |v: [f64; 2], acc: [f64; 2], t: f64, w: f64, al: f64, l: f64| {
        let (e, n) = ([t.cos(), t.sin()], [-t.sin(), t.cos()]);
        (
            [v[0] + l * w * n[0], v[1] + l * w * n[1]],
            [
                acc[0] + l * (al * n[0] - w * w * e[0]),
                acc[1] + l * (al * n[1] - w * w * e[1]),
            ],
        )
    };
    let zero = [0.0; 2];
    let (b_v, b_a) = along(zero, zero, t2, w2, e2, a[0]);
    let states = [
        (along(zero, zero, t2, w2, e2, 0.5 * a[0]), w2, e2),
        (along(b_v, b_a, t3, w3, e3, 0.5 * a[1]), w3, e3),
        (along(zero, zero, t4, w4, e4, 0.5 * a[2]), w4, e4),
    ];
    let inertia_of = |name: &str| {
        m.inertias
            .iter()
            .find(|i| i.name == name)
            .map_or(0.0, |i| i.inertia)
    };
    let mut power =
        inertia_of("flywheel") * w4 * e4 + inertia_of(ked_fmu::fmu::DRIVE_INERTIA) * w2 * e2;
    for (link, ((velocity, acceleration), omega, alpha)) in states.into_iter().enumerate() {
        let section = m.link_section(link);
        let l = m.links[link].length;
        let mass = m.link_material(link).density * section.area * l;
        let h = 2.0 * section.outer_fibre;
        let bar = Bar {
            velocity,
            acceleration,
            omega,
            alpha,
            mass,
            inertia: mass * (l * l + h * h) / 12.0,
        };
        power += bar.mass
            * (bar.velocity[0] * bar.acceleration[0] + bar.velocity[1] * bar.acceleration[1])
            + bar.inertia * bar.omega * bar.alpha;
    }
    power / crank.speed
}
