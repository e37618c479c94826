//! Tests of the kinematics on four-bars and six-bars of binary links: closed forms, branches,
//! dead points, saved configurations, validation.

use super::solver::inverse_norm_bound;
use super::*;
use nalgebra::DMatrix;

/// ||A^-1||_1 from the inverse computed by nalgebra (independent of the LU here).
fn exact_inverse_norm(a: &DMatrix<f64>) -> f64 {
    let inverse = a.clone().try_inverse().expect("invertible");
    inverse
        .column_iter()
        .map(|c| c.iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

#[test]
fn inverse_norm_bound_bounds_the_exact_norm_and_grows_with_near_singularity() {
    // Pseudo-random matrices (fixed LCG), n = 1..8: the bound is never below the exact
    // ||A^-1||_1 and, for these well-conditioned ones, within a factor 2^n of it.
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let mut uniform = || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for n in 1..=8 {
        for _ in 0..50 {
            let mut a = DMatrix::from_fn(n, n, |_, _| uniform());
            for i in 0..n {
                a[(i, i)] += 2.0 * n as f64 * uniform().signum();
            }
            let exact = exact_inverse_norm(&a);
            let mut lu = a.clone();
            let mut pivots = vec![0; n];
            assert!(lu_factor(&mut lu, &mut pivots));
            let bound = inverse_norm_bound(&lu, &mut DVector::zeros(n));
            assert!(bound >= exact * (1.0 - 1e-12), "n {n}: {bound} < {exact}");
            assert!(
                bound <= exact * 2f64.powi(n as i32),
                "n {n}: {bound} vs {exact}"
            );
        }
    }
    // A matrix 1e-9 from singular: the bound follows the exact norm's growth (~1e9).
    let eps = 1e-9;
    let a = DMatrix::from_row_slice(3, 3, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0 + eps]);
    let exact = exact_inverse_norm(&a);
    let mut lu = a.clone();
    let mut pivots = vec![0; 3];
    assert!(lu_factor(&mut lu, &mut pivots));
    let bound = inverse_norm_bound(&lu, &mut DVector::zeros(3));
    assert!(exact > 1e9 && bound >= exact * (1.0 - 1e-6) && bound < 100.0 * exact);
}

/// Nath & Ghosh four-bar [m]: crank AB, coupler BC, rocker DC, ground AD.
const NG: [f64; 4] = [0.3048, 0.9144, 0.762, 0.9144];
/// 600 rpm [rad/s].
const OMEGA: f64 = 600.0 * TAU / 60.0;
const DEG: f64 = PI / 180.0;

fn joint(name: &str, ground: Option<[f64; 2]>, guess: [f64; 2]) -> JointSpec {
    JointSpec {
        name: name.to_string(),
        ground,
        guess,
    }
}

fn link(name: &str, joints: [usize; 2], length: f64) -> LinkSpec {
    LinkSpec {
        name: name.to_string(),
        joints,
        length,
    }
}

/// Joints A (ground, origin), B, C, D (ground on X); links crank (A, B), coupler (B, C),
/// rocker (D, C). `lengths` = [crank, coupler, rocker, ground].
fn four_bar(lengths: [f64; 4], c_guess: [f64; 2], reference: f64) -> Linkage {
    let [a2, a3, a4, a1] = lengths;
    Linkage {
        joints: vec![
            joint("A", Some([0.0, 0.0]), [0.0, 0.0]),
            joint("B", None, [a2 * reference.cos(), a2 * reference.sin()]),
            joint("C", None, c_guess),
            joint("D", Some([a1, 0.0]), [a1, 0.0]),
        ],
        links: vec![
            link("crank", [0, 1], a2),
            link("coupler", [1, 2], a3),
            link("rocker", [3, 2], a4),
        ],
        driver: 0,
        reference_crank_angle: reference,
        ..Linkage::default()
    }
}

fn nath_ghosh_open() -> Linkage {
    four_bar(NG, [0.82, 0.75], 0.0)
}

fn nath_ghosh_crossed() -> Linkage {
    four_bar(NG, [0.82, -0.75], 0.0)
}

fn closed_form(lengths: [f64; 4], m: &CrankMotion, open: bool) -> FourBarAngles {
    let [a2, a3, a4, a1] = lengths;
    four_bar_closed_form(a2, a3, a4, a1, m, open).expect("four-bar assembles")
}

fn motion(angle: f64, speed: f64, acceleration: f64) -> CrankMotion {
    CrankMotion {
        angle,
        speed,
        acceleration,
    }
}

fn solve(k: &mut Kinematics, m: CrankMotion) -> Vec<LinkMotion> {
    let mut out = vec![LinkMotion::default(); k.linkage().links.len()];
    k.solve(&m, &mut out).expect("solves");
    out
}

/// a - b reduced to (-pi, pi] [rad].
fn angle_difference(a: f64, b: f64) -> f64 {
    (a - b).sin().atan2((a - b).cos())
}

/// Largest loop-closure error relative to the link lengths, from joint positions alone.
fn closure_error(linkage: &Linkage, p: &[[f64; 2]], crank_angle: f64) -> f64 {
    let mut worst = 0.0_f64;
    for (i, l) in linkage.links.iter().enumerate() {
        let [j0, j1] = l.joints;
        let d = [p[j1][0] - p[j0][0], p[j1][1] - p[j0][1]];
        worst = worst.max((d[0].hypot(d[1]) - l.length).abs() / l.length);
        if i == linkage.driver {
            let e = [
                d[0] - l.length * crank_angle.cos(),
                d[1] - l.length * crank_angle.sin(),
            ];
            worst = worst.max(e[0].hypot(e[1]) / l.length);
        }
    }
    for (j, spec) in linkage.joints.iter().enumerate() {
        if let Some(g) = spec.ground {
            assert_eq!(p[j], g, "ground pivot {} moved", spec.name);
        }
    }
    worst
}

/// The point at distance `rp` from `p` and `rq` from `q`, to the left of p -> q when
/// `left`, else to the right.
fn circle_intersection(p: [f64; 2], q: [f64; 2], rp: f64, rq: f64, left: bool) -> [f64; 2] {
    let e = [q[0] - p[0], q[1] - p[1]];
    let s = e[0].hypot(e[1]);
    let along = (rp * rp - rq * rq + s * s) / (2.0 * s);
    let h2 = rp * rp - along * along;
    assert!(h2 > 0.0, "circles do not intersect");
    let h = if left { h2.sqrt() } else { -h2.sqrt() };
    let u = [e[0] / s, e[1] / s];
    [
        p[0] + along * u[0] - h * u[1],
        p[1] + along * u[1] + h * u[0],
    ]
}

fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

fn max_norm(v: &[[f64; 2]]) -> f64 {
    v.iter().fold(0.0_f64, |m, p| m.max(p[0].hypot(p[1])))
}

/// Joint positions and velocities and link motions at one instant.
struct Sample {
    positions: Vec<[f64; 2]>,
    velocities: Vec<[f64; 2]>,
    accelerations: Vec<[f64; 2]>,
    links: Vec<LinkMotion>,
}

fn sample(k: &mut Kinematics, m: CrankMotion) -> Sample {
    let links = solve(k, m);
    Sample {
        positions: k.joint_positions().to_vec(),
        velocities: k.joint_velocities().to_vec(),
        accelerations: k.joint_accelerations().to_vec(),
        links,
    }
}

/// Fourth-order central difference from samples at t - 2h, t - h, t + h, t + 2h.
fn central(f: [f64; 4], h: f64) -> f64 {
    (f[0] - 8.0 * f[1] + 8.0 * f[2] - f[3]) / (12.0 * h)
}

/// Largest error of the joint velocities and accelerations and the link angular rates
/// against central differences of positions, velocities and link angles along
/// theta(t) = theta0 + omega0 t + alpha t^2 / 2 at time t [s], each relative to the largest
/// magnitude of its kind at that instant.
fn finite_difference_error(
    k: &mut Kinematics,
    theta0: f64,
    omega0: f64,
    alpha: f64,
    t: f64,
    h: f64,
) -> f64 {
    let at = |t: f64| {
        motion(
            theta0 + omega0 * t + 0.5 * alpha * t * t,
            omega0 + alpha * t,
            alpha,
        )
    };
    let s = [-2.0, -1.0, 1.0, 2.0].map(|n| sample(k, at(t + n * h)));
    let mid = sample(k, at(t));
    let vscale = max_norm(&mid.velocities);
    let ascale = max_norm(&mid.accelerations);
    let mut worst = 0.0_f64;
    for j in 0..mid.positions.len() {
        for c in 0..2 {
            let fd_v = central(s.each_ref().map(|x| x.positions[j][c]), h);
            let fd_a = central(s.each_ref().map(|x| x.velocities[j][c]), h);
            worst = worst.max((fd_v - mid.velocities[j][c]).abs() / vscale);
            worst = worst.max((fd_a - mid.accelerations[j][c]).abs() / ascale);
        }
    }
    let wscale = mid
        .links
        .iter()
        .fold(0.0_f64, |m, l| m.max(l.angular_velocity.abs()));
    let escale = mid
        .links
        .iter()
        .fold(0.0_f64, |m, l| m.max(l.angular_acceleration.abs()));
    for i in 0..mid.links.len() {
        let fd_w = central(s.each_ref().map(|x| x.links[i].angle), h);
        let fd_e = central(s.each_ref().map(|x| x.links[i].angular_velocity), h);
        worst = worst.max((fd_w - mid.links[i].angular_velocity).abs() / wscale);
        worst = worst.max((fd_e - mid.links[i].angular_acceleration).abs() / escale);
    }
    worst
}

#[test]
fn loop_closure_holds_to_1e_12_over_a_revolution_in_1_degree_steps() {
    let linkage = nath_ghosh_open();
    let mut k = Kinematics::new(linkage.clone()).unwrap();
    let mut worst = 0.0_f64;
    for step in 0..=360 {
        let theta = step as f64 * DEG;
        let links = solve(&mut k, motion(theta, OMEGA, 0.0));
        let p = k.joint_positions();
        worst = worst.max(closure_error(&linkage, p, theta));
        for (l, m) in linkage.links.iter().zip(&links) {
            let end = m.point_position(l.length);
            assert!(distance(end, p[l.joints[1]]) < 1e-12 * l.length);
        }
    }
    assert!(worst < 1e-12, "relative closure error {worst:e}");
}

#[test]
fn link_lengths_are_kept_and_the_crank_follows_the_prescribed_angle() {
    let linkage = nath_ghosh_open();
    let mut k = Kinematics::new(linkage.clone()).unwrap();
    for step in 0..=72 {
        let theta = step as f64 * 5.0 * DEG;
        let links = solve(&mut k, motion(theta, OMEGA, 0.0));
        let p = k.joint_positions();
        for l in &linkage.links {
            let length = distance(p[l.joints[0]], p[l.joints[1]]);
            assert!((length - l.length).abs() < 1e-12 * l.length, "{}", l.name);
        }
        assert_eq!(links[0].angle, theta);
        assert_eq!(links[0].angular_velocity, OMEGA);
        assert_eq!(links[0].origin, [0.0, 0.0]);
        assert_eq!(links[2].origin, [NG[3], 0.0]);
        assert_eq!(links[2].origin_velocity, [0.0, 0.0]);
        assert_eq!(links[1].origin, p[1]);
    }
}

fn compare_with_closed_form(speed: impl Fn(f64) -> (f64, f64)) -> [f64; 3] {
    let mut k = Kinematics::new(nath_ghosh_open()).unwrap();
    let mut worst = [0.0_f64; 3];
    for step in 0..=360 {
        let theta = step as f64 * DEG;
        let (w, a) = speed(theta);
        let m = motion(theta, w, a);
        let links = solve(&mut k, m);
        let exact = closed_form(NG, &m, true);
        for (l, e) in [(&links[1], exact.coupler), (&links[2], exact.rocker)] {
            worst[0] = worst[0].max(angle_difference(l.angle, e[0]).abs());
            worst[1] = worst[1].max((l.angular_velocity - e[1]).abs() / OMEGA);
            worst[2] = worst[2].max((l.angular_acceleration - e[2]).abs() / (OMEGA * OMEGA));
        }
    }
    worst
}

#[test]
fn coupler_and_rocker_match_the_closed_form_at_constant_speed() {
    let worst = compare_with_closed_form(|_| (OMEGA, 0.0));
    assert!(worst[0] < 1e-12, "angle {:e} rad", worst[0]);
    assert!(
        worst[1] < 1e-12,
        "angular velocity {:e} of crank speed",
        worst[1]
    );
    assert!(
        worst[2] < 1e-12,
        "angular acceleration {:e} of omega^2",
        worst[2]
    );
}

#[test]
fn coupler_and_rocker_match_the_closed_form_with_crank_acceleration() {
    // Speed and acceleration vary along the revolution; alpha up to 2000 rad/s^2.
    let worst = compare_with_closed_form(|t| (OMEGA * (1.0 + 0.3 * t.sin()), 2000.0 * t.cos()));
    assert!(worst[0] < 1e-12, "angle {:e} rad", worst[0]);
    assert!(
        worst[1] < 1e-12,
        "angular velocity {:e} of crank speed",
        worst[1]
    );
    assert!(
        worst[2] < 1e-12,
        "angular acceleration {:e} of omega^2",
        worst[2]
    );
    // The acceleration term matters: without it the coupler's acceleration differs.
    let m = motion(1.0, OMEGA, 2000.0);
    let with = closed_form(NG, &m, true);
    let without = closed_form(NG, &motion(1.0, OMEGA, 0.0), true);
    assert!((with.coupler[2] - without.coupler[2]).abs() > 100.0);
}

#[test]
fn closed_form_oracle_closes_the_loop_and_matches_its_own_differences() {
    let [a2, a3, a4, a1] = NG;
    let (theta0, alpha, h) = (0.4, 200.0, 1e-5);
    let at = |t: f64| {
        motion(
            theta0 + OMEGA * t + 0.5 * alpha * t * t,
            OMEGA + alpha * t,
            alpha,
        )
    };
    for i in 0..36 {
        let t = i as f64 * 0.1 / 36.0;
        let m = at(t);
        let f = closed_form(NG, &m, true);
        let b = [a2 * m.angle.cos(), a2 * m.angle.sin()];
        let c_from_b = [
            b[0] + a3 * f.coupler[0].cos(),
            b[1] + a3 * f.coupler[0].sin(),
        ];
        let c_from_d = [a1 + a4 * f.rocker[0].cos(), a4 * f.rocker[0].sin()];
        assert!(distance(c_from_b, c_from_d) < 1e-14);
        assert!(c_from_b[1] > 0.0);
        let (fm, fp) = (
            closed_form(NG, &at(t - h), true),
            closed_form(NG, &at(t + h), true),
        );
        for (lo, hi, mid) in [
            (fm.coupler, fp.coupler, f.coupler),
            (fm.rocker, fp.rocker, f.rocker),
        ] {
            let fd_w = angle_difference(hi[0], lo[0]) / (2.0 * h);
            let fd_e = (hi[1] - lo[1]) / (2.0 * h);
            assert!((fd_w - mid[1]).abs() < 1e-6 * OMEGA);
            assert!((fd_e - mid[2]).abs() < 1e-6 * OMEGA * OMEGA);
        }
    }
    // Past the reach of coupler + rocker there is no assembly.
    assert!(four_bar_closed_form(0.7, 0.6, 0.65, 1.0, &motion(PI, 0.0, 0.0), true).is_none());
    assert!(four_bar_closed_form(0.0, 0.6, 0.65, 1.0, &motion(0.0, 0.0, 0.0), true).is_none());
}

#[test]
fn rates_match_central_differences_at_600_rpm() {
    let mut k = Kinematics::new(nath_ghosh_open()).unwrap();
    let period = 60.0 / 600.0;
    let mut worst = 0.0_f64;
    for alpha in [0.0, 200.0] {
        for i in 0..72 {
            let t = i as f64 * period / 72.0;
            worst = worst.max(finite_difference_error(&mut k, 0.2, OMEGA, alpha, t, 1e-5));
        }
    }
    assert!(worst < 1e-8, "relative error {worst:e}");
}

/// Drives the Nath & Ghosh four-bar through `angles` and checks after every call that C
/// stays above AD on the closed-form open branch and that the coupler and rocker angles
/// are continuous: each equals the closed-form angle unwrapped along the way.
fn check_open_branch(k: &mut Kinematics, angles: impl Iterator<Item = f64>) -> usize {
    let mut previous = solve(k, motion(k.crank_angle(), OMEGA, 0.0));
    let mut calls = 0;
    for theta in angles {
        let links = solve(k, motion(theta, OMEGA, 0.0));
        let c = k.joint_positions()[2];
        assert!(c[1] > 0.0, "C below AD at {theta} rad");
        let exact = closed_form(NG, &motion(theta, OMEGA, 0.0), true);
        let a2 = NG[0];
        let c_exact = [
            a2 * theta.cos() + NG[1] * exact.coupler[0].cos(),
            a2 * theta.sin() + NG[1] * exact.coupler[0].sin(),
        ];
        assert!(
            distance(c, c_exact) < 1e-12,
            "off the open branch at {theta} rad"
        );
        assert_eq!(links[0].angle, theta);
        for (i, e) in [(1, exact.coupler[0]), (2, exact.rocker[0])] {
            let expected = unwrap_angle(e, previous[i].angle);
            assert!(
                (links[i].angle - expected).abs() < 1e-12,
                "link {i} at {theta} rad"
            );
            // Coupler and rocker of a crank-rocker oscillate: no revolution is ever added.
            assert!(
                links[i].angle.abs() < PI,
                "link {i} wound up to {}",
                links[i].angle
            );
        }
        previous = links;
        calls += 1;
    }
    calls
}

#[test]
fn stays_on_the_open_branch_for_several_revolutions_in_1_degree_steps_both_ways() {
    let mut k = Kinematics::new(nath_ghosh_open()).unwrap();
    let forward = check_open_branch(&mut k, (1..=3 * 360).map(|i| i as f64 * DEG));
    let backward = check_open_branch(&mut k, (0..3 * 360).rev().map(|i| i as f64 * DEG - TAU));
    assert_eq!((forward, backward), (1080, 1080));
    assert_eq!(k.crank_angle(), -TAU);
}

#[test]
fn stays_on_the_open_branch_with_60_degree_jumps_and_a_two_revolution_jump() {
    let mut k = Kinematics::new(nath_ghosh_open()).unwrap();
    let calls = check_open_branch(&mut k, (1..=30).map(|i| i as f64 * 60.0 * DEG));
    assert_eq!(calls, 30);
    check_open_branch(&mut k, [10.0 * PI + 5.0 * DEG, -2.0].into_iter());
    let mut fresh = Kinematics::new(nath_ghosh_open()).unwrap();
    check_open_branch(&mut fresh, [725.0 * DEG].into_iter());
    // After whole revolutions the configuration returns to where it started.
    let start = Kinematics::new(nath_ghosh_open())
        .unwrap()
        .joint_positions()[2];
    let mut k = Kinematics::new(nath_ghosh_open()).unwrap();
    solve(&mut k, motion(4.0 * TAU, OMEGA, 0.0));
    assert!(distance(k.joint_positions()[2], start) < 1e-12);
}

#[test]
fn a_crossed_guess_gives_the_crossed_assembly() {
    let mut k = Kinematics::new(nath_ghosh_crossed()).unwrap();
    assert!(k.joint_positions()[2][1] < 0.0);
    for step in (0..=720).step_by(5) {
        let theta = step as f64 * DEG;
        let m = motion(theta, OMEGA, 150.0);
        let links = solve(&mut k, m);
        let crossed = closed_form(NG, &m, false);
        let open = closed_form(NG, &m, true);
        for (i, e, o) in [
            (1, crossed.coupler, open.coupler),
            (2, crossed.rocker, open.rocker),
        ] {
            assert!(angle_difference(links[i].angle, e[0]).abs() < 1e-12);
            assert!((links[i].angular_velocity - e[1]).abs() < 1e-12 * OMEGA);
            assert!((links[i].angular_acceleration - e[2]).abs() < 1e-12 * OMEGA * OMEGA);
            assert!(angle_difference(links[i].angle, o[0]).abs() > 0.1);
        }
    }
}

#[test]
fn a_drag_link_keeps_counting_revolutions_of_every_link() {
    // Grashof double crank: ground shortest; all links turn fully.
    let lengths = [0.8, 0.9, 0.7, 0.3];
    let guess = {
        let f = closed_form(lengths, &motion(0.0, 0.0, 0.0), true);
        [0.8 + 0.9 * f.coupler[0].cos(), 0.9 * f.coupler[0].sin()]
    };
    let mut k = Kinematics::new(four_bar(lengths, guess, 0.0)).unwrap();
    let start = solve(&mut k, motion(0.0, 10.0, 0.0));
    for revolution in 1..=3 {
        // 60-degree jumps: the output turns by up to about 100 degrees in one call.
        let mut links = start.clone();
        for j in 1..=6 {
            links = solve(
                &mut k,
                motion(
                    (revolution - 1) as f64 * TAU + j as f64 * 60.0 * DEG,
                    10.0,
                    0.0,
                ),
            );
        }
        let turns = revolution as f64 * TAU;
        for i in 0..3 {
            assert!(
                (links[i].angle - start[i].angle - turns).abs() < 1e-12,
                "link {i}"
            );
        }
    }
}

#[test]
fn a_single_call_over_whole_revolutions_adds_whole_turns_to_every_drag_link_angle() {
    let lengths = [0.8, 0.9, 0.7, 0.3];
    let f = closed_form(lengths, &motion(0.0, 0.0, 0.0), true);
    let guess = [0.8 + 0.9 * f.coupler[0].cos(), 0.9 * f.coupler[0].sin()];
    let mut k = Kinematics::new(four_bar(lengths, guess, 0.0)).unwrap();
    let start = solve(&mut k, motion(0.0, 10.0, 0.0));
    let one = solve(&mut k, motion(TAU, 10.0, 0.0));
    let four = solve(&mut k, motion(4.0 * TAU, 10.0, 0.0));
    let back = solve(&mut k, motion(-TAU, 10.0, 0.0));
    for i in 0..3 {
        assert!(
            (one[i].angle - start[i].angle - TAU).abs() < 1e-12,
            "link {i}"
        );
        assert!(
            (four[i].angle - start[i].angle - 4.0 * TAU).abs() < 1e-12,
            "link {i}"
        );
        assert!(
            (back[i].angle - start[i].angle + TAU).abs() < 1e-12,
            "link {i}"
        );
    }
}

fn expect_error(linkage: Linkage) -> KinematicsError {
    Kinematics::new(linkage).expect_err("the linkage is invalid")
}

#[test]
fn non_positive_or_non_finite_lengths_are_rejected() {
    for length in [0.0, -0.25] {
        let mut linkage = nath_ghosh_open();
        linkage.links[1].length = length;
        assert_eq!(
            expect_error(linkage),
            KinematicsError::InvalidLength {
                link: "coupler".into(),
                length
            }
        );
    }
    let mut linkage = nath_ghosh_open();
    linkage.links[0].length = f64::NAN;
    match expect_error(linkage) {
        KinematicsError::InvalidLength { link, length } => {
            assert_eq!(link, "crank");
            assert!(length.is_nan());
        }
        other => panic!("unexpected {other:?}"),
    }
    let mut linkage = nath_ghosh_open();
    linkage.links[2].length = f64::INFINITY;
    assert!(matches!(
        expect_error(linkage),
        KinematicsError::InvalidLength { link, length } if link == "rocker" && length == f64::INFINITY
    ));
}

#[test]
fn a_driver_not_starting_at_a_ground_pivot_is_rejected() {
    let mut linkage = nath_ghosh_open();
    linkage.driver = 1;
    assert_eq!(
        expect_error(linkage),
        KinematicsError::DriverNotGrounded {
            link: "coupler".into()
        }
    );
    // The rocker runs from D (ground) to C: it may drive.
    let mut linkage = nath_ghosh_open();
    linkage.driver = 2;
    linkage.reference_crank_angle = 1.7;
    let c = [NG[3] + NG[2] * 1.7_f64.cos(), NG[2] * 1.7_f64.sin()];
    let b = circle_intersection([0.0, 0.0], c, NG[0], NG[1], false);
    linkage.joints[1].guess = [b[0] + 0.01, b[1] - 0.01];
    let mut k = Kinematics::new(linkage).unwrap();
    assert!(distance(k.joint_positions()[1], b) < 1e-12);
    let links = solve(&mut k, motion(1.75, 1.0, 0.0));
    assert_eq!(links[2].angle, 1.75);
    assert!(closure_error(k.linkage(), k.joint_positions(), 1.75) < 1e-12);
    for i in 0..10 {
        let e = finite_difference_error(&mut k, 1.65, 3.0, 40.0, i as f64 * 0.01, 1e-5);
        assert!(e < 1e-8, "relative error {e:e}");
    }
    let mut linkage = nath_ghosh_open();
    linkage.driver = 3;
    assert_eq!(
        expect_error(linkage),
        KinematicsError::UnknownDriver { index: 3, links: 3 }
    );
}

#[test]
fn wrong_mobility_is_rejected_with_its_value() {
    // Five-bar: two degrees of freedom.
    let five_bar = Linkage {
        joints: vec![
            joint("A", Some([0.0, 0.0]), [0.0, 0.0]),
            joint("B", None, [0.3, 0.0]),
            joint("C", None, [0.5, 0.6]),
            joint("D", None, [1.0, 0.5]),
            joint("E", Some([1.2, 0.0]), [1.2, 0.0]),
        ],
        links: vec![
            link("crank", [0, 1], 0.3),
            link("BC", [1, 2], 0.63),
            link("CD", [2, 3], 0.51),
            link("ED", [4, 3], 0.54),
        ],
        driver: 0,
        reference_crank_angle: 0.0,
        ..Linkage::default()
    };
    assert_eq!(
        expect_error(five_bar),
        KinematicsError::WrongMobility { mobility: 2 }
    );
    // A four-bar braced by the diagonal AC is a structure.
    let mut braced = nath_ghosh_open();
    braced.links.push(link("brace", [0, 2], 1.1));
    assert_eq!(
        expect_error(braced),
        KinematicsError::WrongMobility { mobility: 0 }
    );
    // A crank with one dyad to ground: a triangle, no mobility.
    let triangle = Linkage {
        joints: vec![
            joint("A", Some([0.0, 0.0]), [0.0, 0.0]),
            joint("B", None, [0.3, 0.3]),
            joint("D", Some([1.0, 0.0]), [1.0, 0.0]),
        ],
        links: vec![link("crank", [0, 1], 0.4), link("BD", [2, 1], 0.8)],
        driver: 0,
        reference_crank_angle: 0.5,
        ..Linkage::default()
    };
    assert_eq!(
        expect_error(triangle),
        KinematicsError::WrongMobility { mobility: 0 }
    );
}

#[test]
fn malformed_topologies_are_rejected_by_name() {
    let mut linkage = nath_ghosh_open();
    linkage.links[1].joints = [1, 7];
    assert_eq!(
        expect_error(linkage),
        KinematicsError::UnknownJoint {
            link: "coupler".into(),
            index: 7
        }
    );
    let mut linkage = nath_ghosh_open();
    linkage.links[1].joints = [2, 2];
    assert_eq!(
        expect_error(linkage),
        KinematicsError::RepeatedJoint {
            link: "coupler".into(),
            joint: 2
        }
    );
    let mut linkage = nath_ghosh_open();
    linkage.links.push(link("frame", [0, 3], NG[3]));
    assert_eq!(
        expect_error(linkage),
        KinematicsError::GroundedLink {
            link: "frame".into()
        }
    );
    let mut linkage = nath_ghosh_open();
    linkage.joints.push(joint("loose", None, [0.0, 1.0]));
    assert_eq!(
        expect_error(linkage),
        KinematicsError::UnconnectedJoint {
            joint: "loose".into()
        }
    );
    let mut linkage = nath_ghosh_open();
    linkage.joints[2].name = "B".into();
    assert_eq!(
        expect_error(linkage),
        KinematicsError::DuplicateJoint { name: "B".into() }
    );
    let mut linkage = nath_ghosh_open();
    linkage.links[2].name = "crank".into();
    assert_eq!(
        expect_error(linkage),
        KinematicsError::DuplicateLink {
            name: "crank".into()
        }
    );
    let mut linkage = nath_ghosh_open();
    linkage.joints[2].guess = [f64::NAN, 0.5];
    assert_eq!(
        expect_error(linkage),
        KinematicsError::InvalidPosition { joint: "C".into() }
    );
    let mut linkage = nath_ghosh_open();
    linkage.reference_crank_angle = f64::INFINITY;
    assert_eq!(
        expect_error(linkage),
        KinematicsError::InvalidCrankAngle {
            angle: f64::INFINITY
        }
    );
}

#[test]
fn a_coupler_too_short_to_close_cannot_assemble_at_the_reference_angle() {
    // |BD| >= 0.61 m at every crank angle but coupler + rocker reach only 0.1 + 0.2 m.
    let mut linkage = four_bar([0.3048, 0.1, 0.2, 0.9144], [0.5, 0.1], 0.25);
    linkage.joints[2].guess = [0.45, 0.1];
    match expect_error(linkage) {
        KinematicsError::CannotAssemble {
            crank_angle,
            residual,
        } => {
            assert_eq!(crank_angle, 0.25);
            // At least the gap (|BD| - 0.3 m) spread over the two lengths.
            let bd = distance(
                [0.3048 * 0.25_f64.cos(), 0.3048 * 0.25_f64.sin()],
                [0.9144, 0.0],
            );
            assert!(
                residual > 0.2 * (bd - 0.3) && residual.is_finite(),
                "{residual}"
            );
        }
        other => panic!("unexpected {other:?}"),
    }
}

/// Non-Grashof four-bar (shortest + longest > sum of the others): the driven input rocks
/// between +-theta_lim, where coupler and rocker stretch into a line.
fn triple_rocker() -> (Kinematics, f64) {
    let lengths = [0.7, 0.6, 0.65, 1.0];
    let f = closed_form(lengths, &motion(0.0, 0.0, 0.0), true);
    let guess = [0.7 + 0.6 * f.coupler[0].cos(), 0.6 * f.coupler[0].sin()];
    let limit = ((1.0_f64 + 0.49 - 1.25 * 1.25) / (2.0 * 0.7)).acos();
    let below = four_bar_closed_form(0.7, 0.6, 0.65, 1.0, &motion(limit - 1e-9, 0.0, 0.0), true);
    let above = four_bar_closed_form(0.7, 0.6, 0.65, 1.0, &motion(limit + 1e-9, 0.0, 0.0), true);
    assert!(below.is_some() && above.is_none());
    (
        Kinematics::new(four_bar(lengths, guess, 0.0)).unwrap(),
        limit,
    )
}

#[test]
fn a_triple_rocker_driven_past_its_dead_point_locks_there() {
    let (mut k, limit) = triple_rocker();
    let mut out = vec![LinkMotion::default(); 3];
    let mut failed_at = None;
    for step in 1..=120 {
        let theta = step as f64 * DEG;
        if let Err(e) = k.solve(&motion(theta, OMEGA, 0.0), &mut out) {
            failed_at = Some((theta, e));
            break;
        }
    }
    let (theta, error) = failed_at.expect("the input cannot pass its dead point");
    assert_eq!(theta, 93.0 * DEG);
    assert!((92.0 * DEG) < limit && limit < theta);
    match error {
        KinematicsError::Locked {
            crank_angle,
            condition,
        } => {
            assert!(
                (crank_angle - limit).abs() < 1e-8,
                "{crank_angle} vs {limit}"
            );
            assert!(condition > DEAD_POINT_CONDITION);
        }
        other => panic!("unexpected {other:?}"),
    }
    // The failed call left the state at 92 degrees, and the linkage still moves back.
    assert_eq!(k.crank_angle(), 92.0 * DEG);
    let before = k.configuration();
    assert!(k.solve(&motion(PI, OMEGA, 0.0), &mut out).is_err());
    assert_eq!(k.configuration(), before);
    solve(&mut k, motion(-80.0 * DEG, OMEGA, 0.0));
    // One jump past the lower dead point.
    match k.solve(&motion(-2.0, OMEGA, 0.0), &mut out) {
        Err(KinematicsError::Locked { crank_angle, .. }) => {
            assert!(
                (crank_angle + limit).abs() < 1e-8,
                "{crank_angle} vs {}",
                -limit
            );
        }
        other => panic!("unexpected {other:?}"),
    }
    assert_eq!(k.crank_angle(), -80.0 * DEG);
}

#[test]
fn bad_calls_are_rejected_without_changing_the_state() {
    let mut k = Kinematics::new(nath_ghosh_open()).unwrap();
    solve(&mut k, motion(0.3, OMEGA, 0.0));
    let before = k.configuration();
    let mut two = vec![LinkMotion::default(); 2];
    assert_eq!(
        k.solve(&motion(0.4, OMEGA, 0.0), &mut two),
        Err(KinematicsError::MotionCount {
            expected: 3,
            found: 2
        })
    );
    let mut three = vec![LinkMotion::default(); 3];
    let bad = motion(0.4, f64::NAN, 0.0);
    assert!(matches!(
        k.solve(&bad, &mut three),
        Err(KinematicsError::InvalidCrankMotion { motion }) if motion.speed.is_nan() && motion.angle == 0.4
    ));
    assert_eq!(k.configuration(), before);
}

#[test]
fn an_assembly_exactly_at_a_toggle_position_is_locked() {
    // Coupler and rocker stretched along AD: C = (1.25, 0) closes both loops exactly.
    let linkage = four_bar([0.5, 0.75, 0.75, 2.0], [1.25, 0.0], 0.0);
    assert_eq!(
        expect_error(linkage),
        KinematicsError::Locked {
            crank_angle: 0.0,
            condition: f64::INFINITY
        }
    );
}

/// Drives `k` through `steps` calls of a varying crank motion starting at `from`, and
/// returns every call's link motions and joint arrays.
fn record(k: &mut Kinematics, from: usize, steps: usize) -> Vec<(Vec<LinkMotion>, Vec<[f64; 2]>)> {
    (from..from + steps)
        .map(|i| {
            let t = i as f64 * 1.3e-3;
            let m = motion(0.1 + OMEGA * t + 900.0 * t * t, OMEGA + 1800.0 * t, 1800.0);
            let links = solve(k, m);
            let mut joints = k.joint_positions().to_vec();
            joints.extend_from_slice(k.joint_velocities());
            joints.extend_from_slice(k.joint_accelerations());
            (links, joints)
        })
        .collect()
}

fn bits(run: &[(Vec<LinkMotion>, Vec<[f64; 2]>)]) -> Vec<u64> {
    let mut out = Vec::new();
    for (links, joints) in run {
        for l in links {
            let values = [
                l.origin[0],
                l.origin[1],
                l.origin_velocity[0],
                l.origin_velocity[1],
                l.origin_acceleration[0],
                l.origin_acceleration[1],
                l.angle,
                l.angular_velocity,
                l.angular_acceleration,
            ];
            out.extend(values.iter().map(|v| v.to_bits()));
        }
        out.extend(joints.iter().flatten().map(|v| v.to_bits()));
    }
    out
}

#[test]
fn a_restored_configuration_continues_bit_identically() {
    let mut k = Kinematics::new(nath_ghosh_open()).unwrap();
    // Over 25 revolutions in, with steps growing from 5 to 90 degrees.
    record(&mut k, 0, 300);
    let (theta, saved) = k.configuration();
    assert_eq!(saved.len(), 2 * 4 + 3);
    assert!(theta > 25.0 * TAU);
    let continued = bits(&record(&mut k.clone(), 300, 200));
    // The same object, after it went on elsewhere.
    record(&mut k, 300, 77);
    k.set_configuration(theta, &saved).unwrap();
    assert_eq!(k.configuration(), (theta, saved.clone()));
    assert_eq!(bits(&record(&mut k, 300, 200)), continued);
    // A fresh object.
    let mut fresh = Kinematics::new(nath_ghosh_open()).unwrap();
    fresh.set_configuration(theta, &saved).unwrap();
    assert_eq!(bits(&record(&mut fresh, 300, 200)), continued);
    // Positions alone: the oscillating coupler and rocker angles are recovered too.
    let mut fresh = Kinematics::new(nath_ghosh_open()).unwrap();
    fresh.set_configuration(theta, &saved[..8]).unwrap();
    assert_eq!(fresh.configuration(), (theta, saved.clone()));
    assert_eq!(bits(&record(&mut fresh, 300, 200)), continued);
    // Velocities wait for the next solve.
    assert!(k.set_configuration(theta, &saved).is_ok());
    assert!(k.joint_velocities().iter().all(|v| *v == [0.0, 0.0]));
}

#[test]
fn invalid_configurations_are_rejected_and_leave_the_state() {
    let mut k = Kinematics::new(nath_ghosh_open()).unwrap();
    solve(&mut k, motion(1.0, OMEGA, 0.0));
    let (theta, saved) = k.configuration();
    let before = k.configuration();
    assert_eq!(
        k.set_configuration(theta, &saved[..7]),
        Err(KinematicsError::ConfigurationLength {
            expected: 8,
            with_angles: 11,
            found: 7
        })
    );
    let mut bad = saved.clone();
    bad[5] = f64::NAN;
    assert_eq!(
        k.set_configuration(theta, &bad),
        Err(KinematicsError::NonFiniteConfiguration { index: 5 })
    );
    let mut bad = saved.clone();
    bad[6] += 1e-3;
    assert_eq!(
        k.set_configuration(theta, &bad),
        Err(KinematicsError::GroundPivotMoved { joint: "D".into() })
    );
    // Move C by 1 um along the rocker: the rocker's length is off by 1e-6 m.
    let mut bad = saved.clone();
    let rocker = k.joint_positions()[2];
    let dir = [(rocker[0] - NG[3]) / NG[2], rocker[1] / NG[2]];
    bad[4] += 1e-6 * dir[0];
    bad[5] += 1e-6 * dir[1];
    match k.set_configuration(theta, &bad) {
        Err(KinematicsError::ConfigurationNotClosed {
            crank_angle,
            residual,
        }) => {
            assert_eq!(crank_angle, theta);
            assert!((residual - 1e-6 / NG[2]).abs() < 1e-8, "{residual:e}");
        }
        other => panic!("unexpected {other:?}"),
    }
    // The same positions at another crank angle do not close the crank's loop.
    assert!(matches!(
        k.set_configuration(theta + 1e-3, &saved),
        Err(KinematicsError::ConfigurationNotClosed { .. })
    ));
    let mut bad = saved.clone();
    bad[9] += 0.1;
    assert_eq!(
        k.set_configuration(theta, &bad),
        Err(KinematicsError::ConfigurationAngle {
            link: "coupler".into(),
            angle: saved[9] + 0.1
        })
    );
    let mut bad = saved.clone();
    bad[8] += TAU;
    assert_eq!(
        k.set_configuration(theta, &bad),
        Err(KinematicsError::ConfigurationAngle {
            link: "crank".into(),
            angle: saved[8] + TAU
        })
    );
    assert!(matches!(
        k.set_configuration(f64::NAN, &saved),
        Err(KinematicsError::InvalidCrankAngle { angle }) if angle.is_nan()
    ));
    assert_eq!(k.configuration(), before);
    // A whole extra turn of the coupler's angle is consistent and kept.
    let mut turned = saved.clone();
    turned[9] += TAU;
    k.set_configuration(theta, &turned).unwrap();
    let links = solve(&mut k, motion(theta + 0.2, OMEGA, 0.0));
    let exact = closed_form(NG, &motion(theta + 0.2, OMEGA, 0.0), true);
    assert!((links[1].angle - TAU - exact.coupler[0]).abs() < 1e-12);
}

/// A six-bar with independently computed joint positions at a crank angle.
struct SixBar {
    linkage: Linkage,
    /// Joint positions [m] at a crank angle [rad], from the closed-form four-bar and
    /// circle intersections.
    reference: fn(f64) -> Vec<[f64; 2]>,
}

/// B and C of the Nath & Ghosh four-bar (open) at crank angle `theta`.
fn nath_ghosh_b_c(theta: f64) -> ([f64; 2], [f64; 2]) {
    let f = closed_form(NG, &motion(theta, 0.0, 0.0), true);
    let b = [NG[0] * theta.cos(), NG[0] * theta.sin()];
    let c = [NG[3] + NG[2] * f.rocker[0].cos(), NG[2] * f.rocker[0].sin()];
    (b, c)
}

/// Stephenson III: the Nath & Ghosh four-bar with a ternary coupler B-C-E (triangle of
/// binary links) driving a dyad E-F-G to the ground pivot G. Joints and links are listed
/// in a scrambled order and the crank is not the first link. Guesses read off a drawing
/// at a crank angle of 0 (to about 1 cm).
fn stephenson() -> SixBar {
    SixBar {
        linkage: Linkage {
            joints: vec![
                joint("E", None, [0.28, 0.50]),
                joint("A", Some([0.0, 0.0]), [0.0, 0.0]),
                joint("C", None, [0.82, 0.76]),
                joint("G", Some([1.4, 0.9]), [1.4, 0.9]),
                joint("B", None, [0.0, 0.0]),
                joint("F", None, [0.67, 1.42]),
                joint("D", Some([NG[3], 0.0]), [NG[3], 0.0]),
            ],
            links: vec![
                link("BE", [4, 0], 0.5),
                link("coupler", [4, 2], NG[1]),
                link("CE", [2, 0], 0.6),
                link("crank", [1, 4], NG[0]),
                link("rocker", [6, 2], NG[2]),
                link("EF", [0, 5], 1.0),
                link("GF", [3, 5], 0.9),
            ],
            driver: 3,
            reference_crank_angle: 0.0,
            ..Linkage::default()
        },
        reference: |theta| {
            let (b, c) = nath_ghosh_b_c(theta);
            let e = circle_intersection(b, c, 0.5, 0.6, true);
            let g = [1.4, 0.9];
            let f = circle_intersection(e, g, 1.0, 0.9, true);
            vec![e, [0.0, 0.0], c, g, b, f, [NG[3], 0.0]]
        },
    }
}

/// Watt II: the Nath & Ghosh four-bar with a ternary rocker D-C-E driving a second
/// four-bar D-E-F-G. Guesses read off a drawing at a crank angle of 30 degrees.
fn watt() -> SixBar {
    SixBar {
        linkage: Linkage {
            joints: vec![
                joint("A", Some([0.0, 0.0]), [0.0, 0.0]),
                joint("B", None, [0.0, 0.0]),
                joint("C", None, [0.95, 0.77]),
                joint("D", Some([NG[3], 0.0]), [NG[3], 0.0]),
                joint("E", None, [1.21, 0.41]),
                joint("F", None, [1.90, 0.23]),
                joint("G", Some([1.6, -0.3]), [1.6, -0.3]),
            ],
            links: vec![
                link("crank", [0, 1], NG[0]),
                link("coupler", [1, 2], NG[1]),
                link("rocker", [3, 2], NG[2]),
                link("DE", [3, 4], 0.5),
                link("CE", [2, 4], 0.45),
                link("EF", [4, 5], 0.7),
                link("GF", [6, 5], 0.6),
            ],
            driver: 0,
            reference_crank_angle: 30.0 * DEG,
            ..Linkage::default()
        },
        reference: |theta| {
            let (b, c) = nath_ghosh_b_c(theta);
            let d = [NG[3], 0.0];
            let e = circle_intersection(d, c, 0.5, 0.45, false);
            let g = [1.6, -0.3];
            let f = circle_intersection(e, g, 0.7, 0.6, true);
            vec![[0.0, 0.0], b, c, d, e, f, g]
        },
    }
}

fn check_six_bar(six: SixBar) {
    let linkage = six.linkage.clone();
    let mut k = Kinematics::new(six.linkage).unwrap();
    let theta0 = linkage.reference_crank_angle;
    for (p, g) in k.joint_positions().iter().zip(&linkage.joints) {
        if g.ground.is_none() && g.name != "B" {
            assert!(
                distance(*p, g.guess) < 0.03,
                "{} far from its guess",
                g.name
            );
        }
    }
    let compare = |k: &Kinematics, theta: f64| {
        let exact = (six.reference)(theta);
        for (j, (p, e)) in k.joint_positions().iter().zip(&exact).enumerate() {
            assert!(distance(*p, *e) < 1e-11, "joint {j} at {theta} rad");
        }
        assert!(closure_error(&linkage, k.joint_positions(), theta) < 1e-12);
    };
    compare(&k, theta0);
    for step in 1..=180 {
        let theta = theta0 + step as f64 * 2.0 * DEG;
        solve(&mut k, motion(theta, OMEGA, 0.0));
        compare(&k, theta);
    }
    for step in 1..=24 {
        let theta = theta0 + TAU + step as f64 * 30.0 * DEG;
        solve(&mut k, motion(theta, OMEGA, 0.0));
        compare(&k, theta);
    }
    let mut worst = 0.0_f64;
    for i in 0..24 {
        let t = i as f64 * 0.1 / 24.0;
        worst = worst.max(finite_difference_error(
            &mut k, theta0, OMEGA, 200.0, t, 1e-5,
        ));
    }
    assert!(worst < 1e-8, "relative error {worst:e}");
    // Each link frame carries its second joint: the frame rates are consistent.
    let links = solve(&mut k, motion(2.0, OMEGA, 500.0));
    let (p, v, a) = (
        k.joint_positions(),
        k.joint_velocities(),
        k.joint_accelerations(),
    );
    let (vscale, ascale) = (max_norm(v), max_norm(a));
    for (l, m) in linkage.links.iter().zip(&links) {
        let j = l.joints[1];
        assert!(distance(m.point_position(l.length), p[j]) < 1e-12);
        assert!(distance(m.point_velocity(l.length), v[j]) < 1e-12 * vscale);
        assert!(distance(m.point_acceleration(l.length), a[j]) < 1e-12 * ascale);
    }
}

#[test]
fn a_stephenson_six_bar_follows_its_independent_solution_and_differences() {
    check_six_bar(stephenson());
}

#[test]
fn a_watt_six_bar_follows_its_independent_solution_and_differences() {
    check_six_bar(watt());
}

#[test]
fn a_full_revolution_check_passes_a_crank_rocker_and_names_the_dead_point_otherwise() {
    let mut k = Kinematics::new(nath_ghosh_open()).unwrap();
    let mut motions = vec![LinkMotion::default(); k.body_count()];
    k.solve(&motion(0.3, 0.0, 0.0), &mut motions).unwrap();
    let before = k.configuration();
    k.check_full_revolution().unwrap();
    // The configuration is put back exactly.
    assert_eq!(k.configuration(), before);
    // Ground 1.2 m, crank 0.6 m: B leaves C's reach where |BD| = coupler + rocker.
    let mut k = Kinematics::new(four_bar([0.6, 0.9144, 0.762, 1.2], [0.7, 0.7], 0.0)).unwrap();
    let before = k.configuration();
    let toggle = ((0.6f64.powi(2) + 1.2f64.powi(2) - (0.9144f64 + 0.762).powi(2))
        / (2.0 * 0.6 * 1.2))
        .acos();
    match k.check_full_revolution() {
        Err(KinematicsError::Locked { crank_angle, .. }) => {
            assert!(
                (crank_angle - toggle).abs() < 0.01,
                "{crank_angle} vs {toggle}"
            )
        }
        other => panic!("expected a dead point, got {other:?}"),
    }
    assert_eq!(k.configuration(), before);
}
