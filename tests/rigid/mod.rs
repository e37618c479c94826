//! Rigid-body reference values of the benchmark four-bar, independent of the crate: the
//! closed-form position of the open assembly (circle intersection), velocity coefficients by
//! central differences of it, the generalized inertia of slender uniform bars plus the
//! flywheel, and the kineto-static bending moment at the rocker midspan. The data are those of
//! the Nath & Ghosh benchmark (`../shared/docs/METHOD.md` beside the project, the table "Benchmark"), typed in
//! here, not read from the crate's mechanism.
//!
//! Used by `tests/fmi_abi.rs` and `tests/fmi_abi_torque.rs` to replace order-of-magnitude
//! bounds by bounds with a physical reference.
#![allow(dead_code)] // Each including crate uses a different part.

/// Crank AB, coupler BC, rocker DC, ground AD [m].
pub const CRANK: f64 = 0.3048;
pub const COUPLER: f64 = 0.9144;
pub const ROCKER: f64 = 0.762;
pub const GROUND: f64 = 0.9144;
/// Density [kg/m3], Young's modulus [Pa] of the aluminium alloy.
pub const DENSITY: f64 = 2.796e3;
pub const YOUNGS_MODULUS: f64 = 7.03e10;
/// Side of the square cross-section of all links [m].
pub const SIDE: f64 = 0.0254;
/// Flywheel on the rocker at D [kg m2].
pub const FLYWHEEL: f64 = 8.065e-2;

/// Mass per length of every link [kg/m].
pub fn mass_per_length() -> f64 {
    DENSITY * SIDE * SIDE
}

/// Joints B and C of the rigid linkage at crank angle `theta` [rad] (C on the open branch,
/// above AD), as [x, y] [m].
pub fn positions(theta: f64) -> ([f64; 2], [f64; 2]) {
    let b = [CRANK * theta.cos(), CRANK * theta.sin()];
    let v = [GROUND - b[0], -b[1]];
    let dist = v[0].hypot(v[1]);
    let along = (dist * dist + COUPLER * COUPLER - ROCKER * ROCKER) / (2.0 * dist);
    let height = (COUPLER * COUPLER - along * along).sqrt();
    let e = [v[0] / dist, v[1] / dist];
    let c = [
        b[0] + along * e[0] - height * e[1],
        b[1] + along * e[1] + height * e[0],
    ];
    (b, c)
}

/// Angle of the coupler B->C and of the rocker D->C [rad].
fn link_angles(theta: f64) -> (f64, f64) {
    let (b, c) = positions(theta);
    ((c[1] - b[1]).atan2(c[0] - b[0]), c[1].atan2(c[0] - GROUND))
}

/// Step of the central differences [rad].
const EPS: f64 = 1e-5;

/// d(coupler angle)/d(theta), d(rocker angle)/d(theta) and the velocity coefficient of the
/// coupler's centre, d(G)/d(theta) [m/rad].
fn velocity_coefficients(theta: f64) -> (f64, f64, [f64; 2]) {
    let (c0, r0) = link_angles(theta - EPS);
    let (c1, r1) = link_angles(theta + EPS);
    let (b0, cc0) = positions(theta - EPS);
    let (b1, cc1) = positions(theta + EPS);
    let g = |k: usize| ((b1[k] + cc1[k]) - (b0[k] + cc0[k])) / 2.0 / (2.0 * EPS);
    (
        (c1 - c0) / (2.0 * EPS),
        (r1 - r0) / (2.0 * EPS),
        [g(0), g(1)],
    )
}

/// Generalized inertia J(theta) [kg m2]: the kinetic energy is J omega^2 / 2 (slender uniform
/// bars, the crank about A, the rocker and the flywheel about D).
pub fn generalized_inertia(theta: f64) -> f64 {
    let m = mass_per_length();
    let (w_coupler, w_rocker, vg) = velocity_coefficients(theta);
    let (m1, m2, m3) = (m * CRANK, m * COUPLER, m * ROCKER);
    m1 * CRANK * CRANK / 3.0
        + m2 * (vg[0] * vg[0] + vg[1] * vg[1])
        + m2 * COUPLER * COUPLER / 12.0 * w_coupler * w_coupler
        + (m3 * ROCKER * ROCKER / 3.0 + FLYWHEEL) * w_rocker * w_rocker
}

/// Rigid inverse-dynamics torque on the crank [N m] at angle `theta` [rad], speed `omega`
/// [rad/s] and acceleration `alpha` [rad/s2]: J alpha + J'(theta) omega^2 / 2.
pub fn torque(theta: f64, omega: f64, alpha: f64) -> f64 {
    let h = 1e-4;
    let dj = (generalized_inertia(theta + h) - generalized_inertia(theta - h)) / (2.0 * h);
    generalized_inertia(theta) * alpha + 0.5 * dj * omega * omega
}

/// Angular acceleration of the rocker [rad/s2] at crank angle `theta` and constant crank speed
/// `omega`: omega^2 d2(rocker angle)/d(theta)^2.
pub fn rocker_acceleration(theta: f64, omega: f64) -> f64 {
    let h = 1e-4;
    let (_, w0, _) = velocity_coefficients(theta - h);
    let (_, w1, _) = velocity_coefficients(theta + h);
    omega * omega * (w1 - w0) / (2.0 * h)
}

/// |Kineto-static outer-fibre bending stress| at the rocker midspan [Pa] at rocker angular
/// acceleration `alpha3` [rad/s2]. The rocker D->C turns about D: its transverse inertia load is
/// rho A alpha3 x (x from D; the centripetal part is axial), the flywheel at D adds the end
/// moment J alpha3, and the pin at C carries no moment. Moment balance about D gives the
/// transverse pin force at C, F L = rho A alpha3 L^3 / 3 + J alpha3, and the moment at L/2
/// from the C side is F L/2 - rho A alpha3 (5 L^3 / 48) = alpha3 (rho A L^3 / 16 + J / 2).
/// Stress = M c / I with c = side / 2, I = side^4 / 12.
pub fn rocker_midspan_stress(alpha3: f64) -> f64 {
    let moment = alpha3.abs() * (mass_per_length() * ROCKER.powi(3) / 16.0 + FLYWHEEL / 2.0);
    moment * (SIDE / 2.0) / (SIDE.powi(4) / 12.0)
}

/// Peak over a revolution (1-degree samples) of [`rocker_midspan_stress`] at constant crank
/// speed `omega` [Pa] (106.5 MPa at 600 rpm).
pub fn peak_rocker_midspan_stress(omega: f64) -> f64 {
    (0..360)
        .map(|d| rocker_midspan_stress(rocker_acceleration(f64::from(d).to_radians(), omega)))
        .fold(0.0, f64::max)
}

/// Peak |rigid torque| over a revolution (1-degree samples) at constant crank speed `omega`
/// [N m] (909 N m at 600 rpm).
pub fn peak_torque(omega: f64) -> f64 {
    (0..360)
        .map(|d| torque(f64::from(d).to_radians(), omega, 0.0).abs())
        .fold(0.0, f64::max)
}

#[test]
fn rigid_reference_values() {
    // Cross-checks of the reference with the figures quoted in the tests: the rigid torque at
    // 0 degrees and 600 rpm (-874.38 N m here; the FMU's rigid limit, E x1e5, is -874.44 N m
    // with the sections' rotary inertia that slender bars leave out), the kinetic energy
    // (478.82 J), the peaks over the revolution. The same formulas in Python
    // (tests/python/rigid.py) give the same figures.
    let omega = 600.0 * std::f64::consts::PI / 30.0;
    assert!((torque(0.0, omega, 0.0) + 874.38).abs() < 0.01);
    assert!((0.5 * generalized_inertia(0.0) * omega * omega - 478.82).abs() < 0.01);
    assert!((peak_rocker_midspan_stress(omega) / 1e6 - 106.5).abs() < 0.1);
    assert!((peak_torque(omega) - 909.83).abs() < 0.01);
}
