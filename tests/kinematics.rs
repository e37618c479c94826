//! The kinematics' constraint kinds through the public API: slider-cranks (centred, offset, on
//! a tilted guide, both branches) against their closed form, six-bars with a ternary rigid
//! body against an independent construction and finite differences, validation and lock
//! messages, and crank angles of any size.

use std::f64::consts::{PI, TAU};

use ked_fmu::kinematics::{
    BodyJoint, BodySpec, JointSpec, Kinematics, KinematicsError, LinkSpec, Linkage, SliderSpec,
    four_bar_closed_form, slider_crank_closed_form,
};
use ked_fmu::motion::{CrankMotion, LinkMotion};

const DEG: f64 = PI / 180.0;
/// 600 rpm [rad/s].
const OMEGA: f64 = 20.0 * PI;
/// Nath & Ghosh four-bar [m]: crank, coupler, rocker, ground.
const NG: [f64; 4] = [0.3048, 0.9144, 0.762, 0.9144];

fn motion(angle: f64, speed: f64, acceleration: f64) -> CrankMotion {
    CrankMotion {
        angle,
        speed,
        acceleration,
    }
}

fn joint(name: &str, ground: Option<[f64; 2]>, guess: [f64; 2]) -> JointSpec {
    JointSpec {
        name: name.into(),
        ground,
        guess,
    }
}

fn link(name: &str, joints: [usize; 2], length: f64) -> LinkSpec {
    LinkSpec {
        name: name.into(),
        joints,
        length,
    }
}

fn solve(k: &mut Kinematics, m: CrankMotion) -> Vec<LinkMotion> {
    let mut out = vec![LinkMotion::default(); k.body_count()];
    k.solve(&m, &mut out).expect("solves");
    out
}

fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

fn rotate(v: [f64; 2], angle: f64) -> [f64; 2] {
    let (s, c) = angle.sin_cos();
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

/// Slider-crank: ground pivot A at the origin, crank A-B, rod B-C, C on the guide through
/// R(tilt) (0, offset) along R(tilt) (1, 0) (the closed form's frame turned by `tilt`);
/// `right` puts the slider's guess to the right of the crank pin.
fn slider_crank(crank: f64, rod: f64, offset: f64, tilt: f64, right: bool) -> Linkage {
    let x = crank + if right { 0.9 } else { -0.9 } * rod;
    Linkage {
        joints: vec![
            joint("A", Some([0.0, 0.0]), [0.0, 0.0]),
            joint("B", None, rotate([crank, 0.0], tilt)),
            joint("C", None, rotate([x, offset], tilt)),
        ],
        links: vec![link("crank", [0, 1], crank), link("rod", [1, 2], rod)],
        sliders: vec![SliderSpec {
            name: "slider".into(),
            joint: 2,
            point: rotate([0.0, offset], tilt),
            direction: rotate([2.0, 0.0], tilt),
        }],
        driver: 0,
        reference_crank_angle: tilt,
        ..Linkage::default()
    }
}

/// Largest errors over a revolution (1-degree steps, varying speed and acceleration) of the
/// slider's position, velocity and acceleration (relative to r, r omega, r omega^2) and of the
/// rod's angle, angular velocity and acceleration (relative to 1, omega, omega^2) against the
/// closed form; checks that the slider stays on its guide.
fn slider_crank_errors(r: f64, l: f64, e: f64, tilt: f64, right: bool) -> [f64; 6] {
    let mut k = Kinematics::new(slider_crank(r, l, e, tilt, right)).unwrap();
    let mut worst = [0.0_f64; 6];
    for step in 0..=360 {
        let local = step as f64 * DEG;
        let (w, a) = (OMEGA * (1.0 + 0.3 * local.sin()), 2000.0 * local.cos());
        let links = solve(&mut k, motion(local + tilt, w, a));
        let exact = slider_crank_closed_form(r, l, e, &motion(local, w, a), right).unwrap();
        let u = rotate([1.0, 0.0], tilt);
        let c = k.joint_positions()[2];
        let v = k.joint_velocities()[2];
        let acc = k.joint_accelerations()[2];
        let along = |p: [f64; 2]| p[0] * u[0] + p[1] * u[1];
        let across = |p: [f64; 2]| -p[0] * u[1] + p[1] * u[0];
        let errors = [
            (along(c) - exact.slider[0])
                .abs()
                .max((across(c) - e).abs())
                / r,
            (along(v) - exact.slider[1]).abs().max(across(v).abs()) / (r * OMEGA),
            (along(acc) - exact.slider[2]).abs().max(across(acc).abs()) / (r * OMEGA * OMEGA),
            ((links[1].angle - tilt - exact.rod[0] + PI).rem_euclid(TAU) - PI).abs(),
            (links[1].angular_velocity - exact.rod[1]).abs() / OMEGA,
            (links[1].angular_acceleration - exact.rod[2]).abs() / (OMEGA * OMEGA),
        ];
        for (w, e) in worst.iter_mut().zip(errors) {
            *w = w.max(e);
        }
        assert_eq!(links[0].angle, local + tilt);
    }
    worst
}

#[test]
fn centred_and_offset_slider_cranks_match_the_closed_form_over_a_revolution() {
    for (e, tilt, right) in [
        (0.0, 0.0, true),
        (0.12, 0.0, true),
        (-0.08, 0.0, true),
        (0.12, 0.3, true),
        (0.12, -2.0, false),
    ] {
        let worst = slider_crank_errors(0.3, 1.1, e, tilt, right);
        for (i, w) in worst.iter().enumerate() {
            assert!(
                *w < 1e-12,
                "offset {e}, tilt {tilt}: quantity {i} off by {w:e}"
            );
        }
    }
}

#[test]
fn the_slider_guess_selects_the_branch() {
    let (r, l, e) = (0.3, 1.1, 0.12);
    for right in [true, false] {
        let mut k = Kinematics::new(slider_crank(r, l, e, 0.0, right)).unwrap();
        for step in 0..=720 {
            let theta = step as f64 * 2.0 * DEG;
            solve(&mut k, motion(theta, OMEGA, 0.0));
            let (b, c) = (k.joint_positions()[1], k.joint_positions()[2]);
            assert_eq!(c[0] > b[0], right, "at {theta} rad");
            assert_eq!(c[0] > 0.0, right, "at {theta} rad");
            let exact = slider_crank_closed_form(r, l, e, &motion(theta, OMEGA, 0.0), right);
            let x = exact.unwrap().slider[0];
            // Newton stops within 1e-12 of the lengths.
            assert!(
                (c[0] - x).abs() < 1e-12 * (r + l),
                "{right} {theta}: {} vs {x}",
                c[0]
            );
        }
    }
}

#[test]
fn a_slider_crank_whose_rod_cannot_reach_the_guide_locks_at_the_angle_where_it_stands_upright() {
    // Rod 0.35 m < crank 0.3 m + offset 0.12 m: below sin(theta) = (e - l) / r the rod cannot
    // reach the guide; there it stands perpendicular to it (a dead point).
    let (r, l, e): (f64, f64, f64) = (0.3, 0.35, 0.12);
    let limit = PI - ((e - l) / r).asin();
    let below = slider_crank_closed_form(r, l, e, &motion(limit - 1e-9, 0.0, 0.0), true);
    let above = slider_crank_closed_form(r, l, e, &motion(limit + 1e-9, 0.0, 0.0), true);
    assert!(below.is_some() && above.is_none());
    let mut k = Kinematics::new(slider_crank(r, l, e, 0.0, true)).unwrap();
    let mut out = vec![LinkMotion::default(); 2];
    let error = (1..=360)
        .find_map(|step| {
            k.solve(&motion(step as f64 * DEG, OMEGA, 0.0), &mut out)
                .err()
        })
        .expect("the crank cannot turn fully");
    match &error {
        KinematicsError::Locked { crank_angle, .. } => {
            assert!(
                (crank_angle - limit).abs() < 1e-7,
                "{crank_angle} vs {limit}"
            );
        }
        other => panic!("unexpected {other:?}"),
    }
    let message = error.to_string();
    assert!(
        message.starts_with("the linkage locks at crank angle 4.01"),
        "{message}"
    );
    assert!(message.ends_with("a dead or toggle position"), "{message}");
    // A jump of many revolutions is refused at the same dead point: this crank cannot turn.
    let mut fresh = Kinematics::new(slider_crank(r, l, e, 0.0, true)).unwrap();
    match fresh.solve(&motion(1e5, OMEGA, 0.0), &mut out) {
        Err(KinematicsError::Locked { crank_angle, .. }) => {
            assert!(
                (crank_angle - limit).abs() < 1e-7,
                "{crank_angle} vs {limit}"
            );
        }
        other => panic!("unexpected {other:?}"),
    }
    assert_eq!(fresh.crank_angle(), 0.0);
}

#[test]
fn the_mobility_count_includes_sliders_and_rigid_bodies_and_says_what_is_wrong() {
    let mut free = slider_crank(0.3, 1.1, 0.0, 0.0, true);
    free.sliders.clear();
    let error = Kinematics::new(free).unwrap_err();
    assert_eq!(error, KinematicsError::WrongMobility { mobility: 2 });
    let message = error.to_string();
    assert!(
        message.starts_with(
            "the linkage has mobility 2; a linkage driven by one crank needs mobility 1"
        )
    );
    assert!(message.contains("1 per slider"), "{message}");
    assert!(message.ends_with("(add a link or a slider)"), "{message}");
    let mut locked = slider_crank(0.3, 1.1, 0.0, 0.0, true);
    locked.sliders.push(SliderSpec {
        name: "second".into(),
        joint: 2,
        point: [0.0, 0.0],
        direction: [1.0, 1.0],
    });
    let error = Kinematics::new(locked).unwrap_err();
    assert_eq!(error, KinematicsError::WrongMobility { mobility: 0 });
    assert!(error.to_string().ends_with("(remove a link or a slider)"));
    // The Watt II six-bar with its ternary rocker: 4 moving joints, 4 links, one body of 3
    // joints (1 + 2 constraints): mobility 1. Without E on the plate, E-F-G hangs free.
    let mut plate = watt_with_plate();
    assert!(Kinematics::new(plate.clone()).is_ok());
    plate.bodies[0].joints.pop();
    assert_eq!(
        Kinematics::new(plate).unwrap_err(),
        KinematicsError::WrongMobility { mobility: 3 }
    );
}

#[test]
fn invalid_sliders_and_bodies_are_rejected_by_name() {
    let base = slider_crank(0.3, 1.1, 0.0, 0.0, true);
    let error = |edit: &dyn Fn(&mut Linkage)| {
        let mut l = base.clone();
        edit(&mut l);
        Kinematics::new(l).unwrap_err()
    };
    assert_eq!(
        error(&|l| l.sliders[0].joint = 7),
        KinematicsError::UnknownSliderJoint {
            slider: "slider".into(),
            index: 7
        }
    );
    let e = error(&|l| l.sliders[0].joint = 0);
    assert_eq!(
        e,
        KinematicsError::SliderOnGroundPivot {
            slider: "slider".into(),
            joint: "A".into()
        }
    );
    assert_eq!(
        e.to_string(),
        "slider `slider` is on ground pivot `A`; a slider's joint must move"
    );
    for direction in [[0.0, 0.0], [f64::NAN, 1.0]] {
        assert_eq!(
            error(&|l| l.sliders[0].direction = direction),
            KinematicsError::InvalidGuide {
                slider: "slider".into()
            }
        );
    }
    let plate = watt_with_plate();
    let body_error = |edit: &dyn Fn(&mut Linkage)| {
        let mut l = plate.clone();
        edit(&mut l);
        Kinematics::new(l).unwrap_err()
    };
    let e = body_error(&|l| l.bodies[0].joints.truncate(1));
    assert_eq!(
        e,
        KinematicsError::TooFewBodyJoints {
            body: "rocker".into(),
            count: 1
        }
    );
    assert_eq!(
        e.to_string(),
        "rigid body `rocker` has 1 joints; a body needs at least two"
    );
    assert_eq!(
        body_error(&|l| l.bodies[0].joints[2].local = [f64::INFINITY, 0.0]),
        KinematicsError::InvalidLocalPosition {
            body: "rocker".into(),
            joint: "E".into()
        }
    );
    assert_eq!(
        body_error(&|l| l.bodies[0].joints[1].local = l.bodies[0].joints[0].local),
        KinematicsError::InvalidLength {
            link: "rocker".into(),
            length: 0.0
        }
    );
    assert_eq!(
        body_error(&|l| l.bodies[0].joints[2].joint = 0),
        KinematicsError::GroundedLink {
            link: "rocker".into()
        }
    );
    assert_eq!(
        body_error(&|l| l.bodies[0].joints[2].joint = 2),
        KinematicsError::RepeatedJoint {
            link: "rocker".into(),
            joint: 2
        }
    );
    assert_eq!(
        body_error(&|l| l.bodies[0].name = "crank".into()),
        KinematicsError::DuplicateLink {
            name: "crank".into()
        }
    );
    // The plate may drive when its first joint is a ground pivot, not otherwise.
    assert_eq!(
        body_error(&|l| {
            l.bodies[0].joints.swap(0, 1);
            l.driver = 4;
        }),
        KinematicsError::DriverNotGrounded {
            link: "rocker".into()
        }
    );
}

/// The point at distance `rp` from `p` and `rq` from `q`, to the left of p -> q when `left`.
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

/// B and C of the Nath & Ghosh four-bar (open) at crank angle `theta`.
fn nath_ghosh_b_c(theta: f64) -> ([f64; 2], [f64; 2]) {
    let f =
        four_bar_closed_form(NG[0], NG[1], NG[2], NG[3], &motion(theta, 0.0, 0.0), true).unwrap();
    let b = [NG[0] * theta.cos(), NG[0] * theta.sin()];
    let c = [NG[3] + NG[2] * f.rocker[0].cos(), NG[2] * f.rocker[0].sin()];
    (b, c)
}

/// E on the rocker D-C: 0.5 m from D and 0.45 m from C, to the right of D -> C, in the frame
/// with x from D to C.
fn rocker_e_local() -> [f64; 2] {
    let x = (0.5 * 0.5 - 0.45 * 0.45 + NG[2] * NG[2]) / (2.0 * NG[2]);
    [x, -(0.5 * 0.5 - x * x).sqrt()]
}

/// Watt II: the Nath & Ghosh four-bar with its rocker a rigid triangular plate D-C-E (DE 0.5
/// m, CE 0.45 m) driving the dyad E-F-G to the ground pivot G. Guesses at 30 degrees.
fn watt_with_plate() -> Linkage {
    Linkage {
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
            link("EF", [4, 5], 0.7),
            link("GF", [6, 5], 0.6),
        ],
        bodies: vec![BodySpec {
            name: "rocker".into(),
            joints: vec![
                BodyJoint {
                    joint: 3,
                    local: [0.0, 0.0],
                },
                BodyJoint {
                    joint: 2,
                    local: [NG[2], 0.0],
                },
                BodyJoint {
                    joint: 4,
                    local: rocker_e_local(),
                },
            ],
        }],
        driver: 0,
        reference_crank_angle: 30.0 * DEG,
        ..Linkage::default()
    }
}

fn watt_reference(theta: f64) -> Vec<[f64; 2]> {
    let (b, c) = nath_ghosh_b_c(theta);
    let d = [NG[3], 0.0];
    let e = circle_intersection(d, c, 0.5, 0.45, false);
    let g = [1.6, -0.3];
    let f = circle_intersection(e, g, 0.7, 0.6, true);
    vec![[0.0, 0.0], b, c, d, e, f, g]
}

/// Frame of the Stephenson coupler plate: turned by this from B -> C and shifted.
const PLATE_TURN: f64 = 0.4;
const PLATE_SHIFT: [f64; 2] = [0.1, -0.2];

/// Local coordinates of B, C, E on the Stephenson coupler plate (BE 0.5 m, CE 0.6 m, E left
/// of B -> C), in a frame turned by [`PLATE_TURN`] and shifted by [`PLATE_SHIFT`] from the one
/// with x from B to C.
fn stephenson_plate() -> [[f64; 2]; 3] {
    let l = NG[1];
    let x = (0.5 * 0.5 - 0.6 * 0.6 + l * l) / (2.0 * l);
    let e = [x, (0.5 * 0.5 - x * x).sqrt()];
    [[0.0, 0.0], [l, 0.0], e].map(|p| {
        let r = rotate(p, PLATE_TURN);
        [r[0] + PLATE_SHIFT[0], r[1] + PLATE_SHIFT[1]]
    })
}

/// Stephenson III: the Nath & Ghosh four-bar with a rigid triangular coupler plate B-C-E
/// driving the dyad E-F-G to the ground pivot G; the plate's frame is neither at a joint nor
/// along one of its sides.
fn stephenson_with_plate() -> Linkage {
    let local = stephenson_plate();
    Linkage {
        joints: vec![
            joint("A", Some([0.0, 0.0]), [0.0, 0.0]),
            joint("B", None, [0.0, 0.0]),
            joint("C", None, [0.82, 0.76]),
            joint("D", Some([NG[3], 0.0]), [NG[3], 0.0]),
            joint("E", None, [0.28, 0.50]),
            joint("F", None, [0.67, 1.42]),
            joint("G", Some([1.4, 0.9]), [1.4, 0.9]),
        ],
        links: vec![
            link("crank", [0, 1], NG[0]),
            link("rocker", [3, 2], NG[2]),
            link("EF", [4, 5], 1.0),
            link("GF", [6, 5], 0.9),
        ],
        bodies: vec![BodySpec {
            name: "coupler".into(),
            joints: [1, 2, 4]
                .iter()
                .zip(local)
                .map(|(&joint, local)| BodyJoint { joint, local })
                .collect(),
        }],
        driver: 0,
        reference_crank_angle: 0.0,
        ..Linkage::default()
    }
}

fn stephenson_reference(theta: f64) -> Vec<[f64; 2]> {
    let (b, c) = nath_ghosh_b_c(theta);
    let e = circle_intersection(b, c, 0.5, 0.6, true);
    let g = [1.4, 0.9];
    let f = circle_intersection(e, g, 1.0, 0.9, true);
    vec![[0.0, 0.0], b, c, [NG[3], 0.0], e, f, g]
}

/// Largest loop-closure error of the links' lengths and the bodies' joint distances at
/// the joint positions `p`, relative to the lengths.
fn closure_error(linkage: &Linkage, p: &[[f64; 2]]) -> f64 {
    let mut worst = 0.0_f64;
    for l in &linkage.links {
        worst = worst.max((distance(p[l.joints[0]], p[l.joints[1]]) - l.length).abs() / l.length);
    }
    for b in &linkage.bodies {
        for (i, x) in b.joints.iter().enumerate() {
            for y in &b.joints[..i] {
                let length = distance(x.local, y.local);
                worst = worst.max((distance(p[x.joint], p[y.joint]) - length).abs() / length);
            }
        }
    }
    worst
}

fn max_norm(v: &[[f64; 2]]) -> f64 {
    v.iter().fold(0.0_f64, |m, p| m.max(p[0].hypot(p[1])))
}

/// Largest error of the joint velocities and accelerations and the body angular rates
/// against fourth-order central differences of positions, velocities and angles along
/// theta(t) = theta0 + omega0 t + alpha t^2 / 2 at time t [s], relative to the largest
/// magnitude of each kind at that instant.
fn finite_difference_error(k: &mut Kinematics, theta0: f64, alpha: f64, t: f64) -> f64 {
    let h = 1e-5;
    let at = |t: f64| {
        motion(
            theta0 + OMEGA * t + 0.5 * alpha * t * t,
            OMEGA + alpha * t,
            alpha,
        )
    };
    let mut sample = |t: f64| {
        let links = solve(k, at(t));
        (
            k.joint_positions().to_vec(),
            k.joint_velocities().to_vec(),
            k.joint_accelerations().to_vec(),
            links,
        )
    };
    let s: Vec<_> = [-2.0, -1.0, 1.0, 2.0]
        .iter()
        .map(|n| sample(t + n * h))
        .collect();
    let (_, v, a, links) = sample(t);
    let central = |f: &dyn Fn(usize) -> f64| (f(0) - 8.0 * f(1) + 8.0 * f(2) - f(3)) / (12.0 * h);
    let (vscale, ascale) = (max_norm(&v), max_norm(&a));
    let mut worst = 0.0_f64;
    for j in 0..v.len() {
        for c in 0..2 {
            let fd_v = central(&|i| s[i].0[j][c]);
            let fd_a = central(&|i| s[i].1[j][c]);
            worst = worst.max((fd_v - v[j][c]).abs() / vscale);
            worst = worst.max((fd_a - a[j][c]).abs() / ascale);
        }
    }
    let wscale = links
        .iter()
        .fold(0.0_f64, |m, l| m.max(l.angular_velocity.abs()));
    let escale = links
        .iter()
        .fold(0.0_f64, |m, l| m.max(l.angular_acceleration.abs()));
    for (b, link) in links.iter().enumerate() {
        let fd_w = central(&|i| s[i].3[b].angle);
        let fd_e = central(&|i| s[i].3[b].angular_velocity);
        worst = worst.max((fd_w - link.angular_velocity).abs() / wscale);
        worst = worst.max((fd_e - link.angular_acceleration).abs() / escale);
    }
    worst
}

/// Follows a six-bar with a rigid plate over a revolution and more (2-degree steps, then
/// 30-degree jumps) against its independent construction, checks loop closure, the plate
/// frame's motion at each of its joints, and the rates against finite differences.
fn check_plate_six_bar(linkage: Linkage, reference: fn(f64) -> Vec<[f64; 2]>) {
    let mut k = Kinematics::new(linkage.clone()).unwrap();
    let theta0 = linkage.reference_crank_angle;
    let compare = |k: &Kinematics, theta: f64| {
        for (j, (p, e)) in k.joint_positions().iter().zip(reference(theta)).enumerate() {
            assert!(distance(*p, e) < 1e-11, "joint {j} at {theta} rad");
        }
        assert!(closure_error(&linkage, k.joint_positions()) < 1e-12);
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
        worst = worst.max(finite_difference_error(
            &mut k,
            theta0,
            200.0,
            i as f64 * 0.1 / 24.0,
        ));
    }
    assert!(worst < 1e-8, "relative error {worst:e}");
    // Every body's frame carries its joints: positions, velocities and accelerations.
    let links = solve(&mut k, motion(2.0, OMEGA, 500.0));
    let (p, v, a) = (
        k.joint_positions(),
        k.joint_velocities(),
        k.joint_accelerations(),
    );
    let (vscale, ascale) = (max_norm(v), max_norm(a));
    let mut carried = Vec::new();
    for (i, l) in linkage.links.iter().enumerate() {
        carried.push((i, l.joints[0], [0.0, 0.0]));
        carried.push((i, l.joints[1], [l.length, 0.0]));
    }
    for (b, body) in linkage.bodies.iter().enumerate() {
        for bj in &body.joints {
            carried.push((linkage.links.len() + b, bj.joint, bj.local));
        }
    }
    for (i, j, local) in carried {
        let m = &links[i];
        assert!(distance(m.local_point_position(local), p[j]) < 1e-12);
        assert!(distance(m.local_point_velocity(local), v[j]) < 1e-12 * vscale);
        assert!(distance(m.local_point_acceleration(local), a[j]) < 1e-12 * ascale);
    }
}

#[test]
fn a_watt_six_bar_with_a_ternary_rocker_plate_follows_its_construction_and_differences() {
    check_plate_six_bar(watt_with_plate(), watt_reference);
}

#[test]
fn a_stephenson_six_bar_with_a_ternary_coupler_plate_follows_its_construction_and_differences() {
    check_plate_six_bar(stephenson_with_plate(), stephenson_reference);
    // The plate's frame angle is the coupler's direction B -> C less the frame's turn.
    let mut k = Kinematics::new(stephenson_with_plate()).unwrap();
    let coupler = k.body_index("coupler").unwrap();
    assert_eq!(coupler, 4);
    for step in 0..36 {
        let theta = step as f64 * 10.0 * DEG;
        let links = solve(&mut k, motion(theta, OMEGA, 0.0));
        let f = four_bar_closed_form(NG[0], NG[1], NG[2], NG[3], &motion(theta, OMEGA, 0.0), true)
            .unwrap();
        let d = ((links[coupler].angle - (f.coupler[0] - PLATE_TURN) + PI).rem_euclid(TAU)) - PI;
        assert!(d.abs() < 1e-12, "{d:e} at {theta} rad");
        assert!((links[coupler].angular_velocity - f.coupler[1]).abs() < 1e-12 * OMEGA);
    }
}

/// Joint positions, velocities and accelerations, and body motions.
type State = (Vec<[f64; 2]>, Vec<[f64; 2]>, Vec<[f64; 2]>, Vec<LinkMotion>);

/// The [`State`] after one solve.
fn state(k: &mut Kinematics, m: CrankMotion) -> State {
    let links = solve(k, m);
    (
        k.joint_positions().to_vec(),
        k.joint_velocities().to_vec(),
        k.joint_accelerations().to_vec(),
        links,
    )
}

/// Largest difference of joint positions [m], velocities and accelerations (relative to
/// their largest magnitude) between two states.
fn state_difference(a: &State, b: &State) -> f64 {
    let mut worst = 0.0_f64;
    for (x, y, scale) in [
        (&a.0, &b.0, 1.0),
        (&a.1, &b.1, max_norm(&b.1)),
        (&a.2, &b.2, max_norm(&b.2)),
    ] {
        for (p, q) in x.iter().zip(y) {
            worst = worst.max(distance(*p, *q) / scale);
        }
    }
    worst
}

fn nath_ghosh() -> Linkage {
    Linkage {
        joints: vec![
            joint("A", Some([0.0, 0.0]), [0.0, 0.0]),
            joint("B", None, [NG[0], 0.0]),
            joint("C", None, [0.82, 0.75]),
            joint("D", Some([NG[3], 0.0]), [NG[3], 0.0]),
        ],
        links: vec![
            link("crank", [0, 1], NG[0]),
            link("coupler", [1, 2], NG[1]),
            link("rocker", [3, 2], NG[2]),
        ],
        driver: 0,
        reference_crank_angle: 0.0,
        ..Linkage::default()
    }
}

#[test]
fn a_start_at_a_huge_crank_angle_equals_a_start_at_its_phase() {
    for linkage in [
        nath_ghosh(),
        slider_crank(0.3, 1.1, 0.12, 0.0, true),
        stephenson_with_plate(),
    ] {
        for theta in [1e5_f64, -1e5, 1e9, 6.3e10] {
            // The phase from libm's exact argument reduction, independent of the kinematics'.
            let phase = theta.sin().atan2(theta.cos());
            let mut far = Kinematics::new(linkage.clone()).unwrap();
            let mut near = Kinematics::new(linkage.clone()).unwrap();
            let a = state(&mut far, motion(theta, OMEGA, 300.0));
            let b = state(&mut near, motion(phase, OMEGA, 300.0));
            let d = state_difference(&a, &b);
            assert!(d < 1e-14, "{theta} rad: {d:e}");
            assert_eq!(far.crank_angle(), theta);
            assert_eq!(a.3[0].angle, theta);
            // The crank's frame (angle theta unreduced) carries its second joint.
            let crank = &linkage.links[0];
            let end = a.3[0].point_position(crank.length);
            assert!(distance(end, a.0[crank.joints[1]]) < 1e-14, "{theta} rad");
            // Oscillating bodies keep their angle; the others are the phase's up to turns.
            for (x, y) in a.3.iter().zip(&b.3).skip(1) {
                let turns = (x.angle - y.angle) / TAU;
                assert!((turns - turns.round()).abs() < 1e-14 * theta.abs().max(1.0));
                assert!((x.angular_velocity - y.angular_velocity).abs() < 1e-12 * OMEGA);
            }
        }
    }
}

#[test]
fn a_jump_of_any_size_mid_run_lands_where_continuation_would() {
    let mut k = Kinematics::new(stephenson_with_plate()).unwrap();
    for step in 1..=36 {
        solve(&mut k, motion(step as f64 * 10.0 * DEG, OMEGA, 0.0));
    }
    for jump in [1e5, 2.5e9, -7.0e5, 3.0 * TAU + 0.1] {
        let theta = k.crank_angle() + jump;
        let a = state(&mut k, motion(theta, OMEGA, 0.0));
        let mut fresh = Kinematics::new(stephenson_with_plate()).unwrap();
        let b = state(
            &mut fresh,
            motion(theta.sin().atan2(theta.cos()), OMEGA, 0.0),
        );
        assert!(state_difference(&a, &b) < 1e-13, "jump {jump}");
        // And on from there in small steps.
        for step in 1..=10 {
            let next = theta + step as f64 * DEG;
            let c = state(&mut k, motion(next, OMEGA, 0.0));
            let d = state(&mut fresh, motion(next.sin().atan2(next.cos()), OMEGA, 0.0));
            assert!(state_difference(&c, &d) < 1e-12, "after jump {jump}");
        }
    }
}

#[test]
fn a_drag_link_gains_whole_turns_over_a_jump_of_many_revolutions() {
    // Grashof double crank (ground shortest): every link turns once per crank revolution.
    let lengths = [0.8, 0.9, 0.7, 0.3];
    let f = four_bar_closed_form(0.8, 0.9, 0.7, 0.3, &motion(0.0, 0.0, 0.0), true).unwrap();
    let mut linkage = nath_ghosh();
    linkage.joints[1].guess = [0.8, 0.0];
    linkage.joints[2].guess = [0.8 + 0.9 * f.coupler[0].cos(), 0.9 * f.coupler[0].sin()];
    linkage.joints[3].ground = Some([0.3, 0.0]);
    for (l, length) in linkage.links.iter_mut().zip(lengths) {
        l.length = length;
    }
    let mut k = Kinematics::new(linkage).unwrap();
    let start = solve(&mut k, motion(0.0, 10.0, 0.0));
    let turns = 1000.0;
    let far = solve(&mut k, motion(turns * TAU + 0.5, 10.0, 0.0));
    let mut fresh_k = Kinematics::new(k.linkage().clone()).unwrap();
    let near = solve(&mut fresh_k, motion(0.5, 10.0, 0.0));
    for i in 1..3 {
        let gained = (far[i].angle - near[i].angle) / TAU;
        assert!((gained - turns).abs() < 1e-9, "link {i}: {gained} turns");
        assert!((near[i].angle - start[i].angle).abs() < PI);
    }
}

/// Crank torques [N m] of the benchmark simulation started quasi-statically at `start` [rad]
/// and stepped 40 times by 1/1080 revolution at 600 rpm, the input angle jumping by `jump`
/// [rad] before step 20.
fn benchmark_torques(start: f64, jump: f64) -> Vec<f64> {
    use ked_fmu::mechanism::Mechanism;
    use ked_fmu::sim::{AngleDrivenSimulation, ModelOptions};
    let h = TAU / OMEGA / 1080.0;
    let mut sim =
        AngleDrivenSimulation::new(Mechanism::four_bar_benchmark(), ModelOptions::default())
            .expect("benchmark model");
    sim.start_quasi_static(motion(start, OMEGA, 0.0))
        .expect("starts");
    let mut angle = start;
    (0..40)
        .map(|i| {
            angle += OMEGA * h + if i == 20 { jump } else { 0.0 };
            sim.step(h, motion(angle, OMEGA, 0.0)).expect("steps");
            sim.crank_torque()
        })
        .collect()
}

#[test]
fn the_simulation_starts_at_1e5_rad_and_takes_a_jump_to_1e5_rad_mid_run() {
    let phase = |x: f64| x.sin().atan2(x.cos());
    let reference = benchmark_torques(phase(1e5), 0.0);
    let scale = reference.iter().fold(0.0_f64, |m, t| m.max(t.abs()));
    // At 1e5 rad the angles are spaced 1.5e-11 rad: each step's increment is rounded to
    // that spacing (the quasi-static start differences over the representable angles, so its
    // rounding does not enter), and the torques agree to about 1e-9 of the peak.
    let far = benchmark_torques(1e5, 0.0);
    let gap = far
        .iter()
        .zip(&reference)
        .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()));
    // Measured 2.3e-9 of the peak.
    assert!(gap < 1e-8 * scale, "gap {:.3e} of the peak", gap / scale);
    // A jump of the input by 1e5 rad mid-run acts as the jump by its phase.
    let jumped = benchmark_torques(0.2, 1e5);
    let by_phase = benchmark_torques(0.2, phase(1e5));
    for (a, b) in jumped.iter().zip(&by_phase) {
        assert!((a - b).abs() < 1e-9 * scale, "{a} vs {b}");
    }
}
