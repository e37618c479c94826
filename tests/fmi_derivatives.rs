//! Direct feedthrough and `fmi2GetDirectionalDerivative` through the C ABI of the built
//! library, for both drives, on the benchmark four-bar and on general mechanisms (the
//! slider-crank with its gas-force load input, the six-bar):
//!
//! - outputs read after setting an input at a communication point answer it (the driving
//!   torque follows a new crank acceleration at once), and setting it back gives the step's
//!   outputs bit for bit; the step itself is the same whether outputs were read or not, and a
//!   saved state carries the answered outputs;
//! - every dependent output/input pair of `ModelStructure/Outputs` against central finite
//!   differences of the outputs through fmi2SetReal/fmi2GetReal (the crank angle's of fourth
//!   order, at the three model levels), and every output declared independent of an input
//!   does not move with it; a seed over several inputs is J dv;
//! - bad input: unknown value references, wrong causality, zero counts with null arrays,
//!   null arrays, non-finite seeds, initialization mode and before it; each a clear
//!   fmi2Error, the instance usable where the standard says so.
#![cfg(not(all(target_vendor = "apple", target_arch = "aarch64")))]
#![allow(unsafe_code)]

mod common;

use std::ptr::{null, null_mut};

use common::{ERROR, OK, Session, assert_error, fmi};
use ked_fmu::fmi2::slave::{Causality, ModelDescription, VariableType};
use ked_fmu::fmu::{Drive, export};
use ked_fmu::mechanism::Mechanism;

/// Crank speed [rad/s] (600 rpm).
const SPEED: f64 = 600.0 * 2.0 * std::f64::consts::PI / 60.0;
/// Communication step [s].
const H: f64 = 1e-3;

struct Case {
    name: &'static str,
    text: String,
    md: ModelDescription,
    drive: Drive,
    /// `model.level` (0 linear, 1 stiffened, 2 exact).
    level: i32,
    /// The load tables' angles [rad] (the loads' kinks in the crank angle).
    table_angles: Vec<f64>,
}

fn case(name: &'static str, file: Option<&str>, drive: Drive) -> Case {
    let text = match file {
        None => Mechanism::four_bar_benchmark().to_json(),
        Some(file) => {
            std::fs::read_to_string(format!("{}/examples/{file}", env!("CARGO_MANIFEST_DIR")))
                .expect("the example")
        }
    };
    case_of(name, text, drive)
}

/// The case of the mechanism description `text`.
fn case_of(name: &'static str, text: String, drive: Drive) -> Case {
    let mechanism = Mechanism::from_json(&text).expect("valid");
    let md = export::description(&mechanism, drive, "Derivatives");
    let table_angles = mechanism
        .loads
        .iter()
        .filter_map(|l| l.table.as_ref())
        .flat_map(|t| t.crank_angle_deg.iter().map(|a| a.to_radians()))
        .collect();
    Case {
        name,
        text,
        md,
        drive,
        level: 0,
        table_angles,
    }
}

fn at_level(level: i32, case: Case) -> Case {
    Case { level, ..case }
}

fn cases() -> Vec<Case> {
    vec![
        case("benchmark angle", None, Drive::Angle),
        case("benchmark torque", None, Drive::Torque),
        case(
            "slider-crank gas angle",
            Some("slider_crank_gas.json"),
            Drive::Angle,
        ),
        case(
            "slider-crank gas torque",
            Some("slider_crank_gas.json"),
            Drive::Torque,
        ),
        case("six-bar angle", Some("six_bar.json"), Drive::Angle),
        case("six-bar torque", Some("six_bar.json"), Drive::Torque),
        at_level(1, case("benchmark angle stiffened", None, Drive::Angle)),
        at_level(2, case("benchmark angle exact", None, Drive::Angle)),
        at_level(
            1,
            case(
                "slider-crank gas angle stiffened",
                Some("slider_crank_gas.json"),
                Drive::Angle,
            ),
        ),
        at_level(
            2,
            case(
                "slider-crank gas angle exact",
                Some("slider_crank_gas.json"),
                Drive::Angle,
            ),
        ),
    ]
}

impl Case {
    fn vr(&self, name: &str) -> u32 {
        common::vr_in(&self.md, name, VariableType::Real)
    }

    fn name_of(&self, vr: u32) -> &str {
        let v = self.md.variables.iter().find(|v| v.value_reference == vr);
        v.map_or("?", |v| v.name.as_str())
    }

    fn inputs(&self) -> Vec<u32> {
        self.md
            .variables
            .iter()
            .filter(|v| v.causality == Causality::Input)
            .map(|v| v.value_reference)
            .collect()
    }

    fn outputs(&self) -> Vec<u32> {
        common::real_outputs(&self.md)
    }

    /// Initialized at 600 rpm (torque drive: 20 N m input torque), ten steps run, then new
    /// inputs set at t = 10 ms: a crank acceleration of 80 rad/s^2 and a speed 1 % higher
    /// (angle drive) or a torque of 35 N m (torque drive), and the load inputs changed.
    fn session(&self) -> Session {
        let mut reals = Vec::new();
        match self.drive {
            Drive::Angle => reals.push((self.vr("crank.speed"), SPEED)),
            Drive::Torque => {
                reals.push((self.vr("crank.speed0"), SPEED));
                reals.push((self.vr("crank.torque"), 20.0));
            }
        }
        let (session, status) = self.initialized(&reals);
        assert_eq!(status, OK, "{}: {:?}", self.name, session.recorder.errors());
        for k in 0..10 {
            if self.drive == Drive::Angle {
                assert_eq!(
                    session.set_reals(&[self.vr("crank.acceleration")], &[-30.0]),
                    OK
                );
            }
            assert_eq!(
                session.step(k as f64 * H, H),
                OK,
                "{:?}",
                session.recorder.errors()
            );
        }
        match self.drive {
            Drive::Angle => {
                let speed = session.reals(&[self.vr("crank.speed")])[0];
                let vrs = [self.vr("crank.speed"), self.vr("crank.acceleration")];
                assert_eq!(session.set_reals(&vrs, &[1.01 * speed, 80.0]), OK);
            }
            Drive::Torque => assert_eq!(session.set_reals(&[self.vr("crank.torque")], &[35.0]), OK),
        }
        for vr in self.inputs() {
            if self.name_of(vr).contains(".force.") {
                assert_eq!(session.set_reals(&[vr], &[-25.0]), OK);
            }
        }
        session.recorder.take();
        session
    }
}

impl Case {
    /// [`Session::of_description`] with `model.level` set to the case's level (also 0: the
    /// description's start value is 1).
    fn initialized(&self, reals: &[(u32, f64)]) -> (Session, i32) {
        let (_dir, uri) = common::resources_with("derivatives level", &self.text);
        let (session, messages) = Session::try_new(
            c"derivatives",
            common::CO_SIMULATION,
            &self.md.guid,
            Some(&uri),
        );
        let session = session.unwrap_or_else(|| panic!("{messages:?}"));
        let level = common::vr_in(&self.md, "model.level", VariableType::Integer);
        let (vrs, values): (Vec<u32>, Vec<f64>) = reals.iter().copied().unzip();
        // SAFETY: a live component.
        let status = unsafe {
            assert_eq!(
                (fmi().setup_experiment)(session.c, 1, 1e-6, 0.0, 1, common::STOP),
                OK
            );
            assert_eq!((fmi().enter_initialization_mode)(session.c), OK);
            assert_eq!(session.set_integer(level, self.level), OK);
            assert_eq!(session.set_reals(&vrs, &values), OK);
            (fmi().exit_initialization_mode)(session.c)
        };
        (session, status)
    }

    /// The distance of `angle` [rad] from the nearest load table angle (infinite without
    /// tables) [rad].
    fn distance_to_table_angle(&self, angle: f64) -> f64 {
        self.table_angles
            .iter()
            .map(|a| {
                let d = (angle - a).rem_euclid(std::f64::consts::TAU);
                d.min(std::f64::consts::TAU - d)
            })
            .fold(f64::INFINITY, f64::min)
    }
}

/// dvUnknown of fmi2GetDirectionalDerivative, or the status and the first error (the array
/// then untouched).
fn derivative(
    session: &Session,
    unknowns: &[u32],
    knowns: &[u32],
    seed: &[f64],
) -> Result<Vec<f64>, (i32, String)> {
    let mut out = vec![f64::NAN; unknowns.len()];
    // SAFETY: a live component; arrays of the lengths passed.
    let status = unsafe {
        (fmi().get_directional_derivative)(
            session.c,
            unknowns.as_ptr(),
            unknowns.len(),
            knowns.as_ptr(),
            knowns.len(),
            seed.as_ptr(),
            out.as_mut_ptr(),
        )
    };
    if status == OK {
        Ok(out)
    } else {
        // A refused call leaves dvUnknown as it was.
        assert!(
            out.iter().all(|v| v.is_nan()),
            "a refused call wrote {out:?}"
        );
        let errors = session.recorder.errors();
        Err((status, errors.first().cloned().unwrap_or_default()))
    }
}

/// `outputs` with the input `vr` set to `v` (fmi2SetReal, then fmi2GetReal).
fn outputs_at(session: &Session, outputs: &[u32], vr: u32, v: f64) -> Vec<f64> {
    assert_eq!(
        session.set_reals(&[vr], &[v]),
        OK,
        "{:?}",
        session.recorder.errors()
    );
    session.reals(outputs)
}

/// Central differences of `outputs` in the input `vr` (value `value`, step `h`) through
/// fmi2SetReal / fmi2GetReal at the communication point, and each output's size over h
/// (max(|f(value + h)|, |f(value - h)|) / h: the scale of its round-off over the step); the
/// input is set back.
fn differences(
    session: &Session,
    outputs: &[u32],
    vr: u32,
    value: f64,
    h: f64,
) -> (Vec<f64>, Vec<f64>) {
    let at = |v: f64| outputs_at(session, outputs, vr, v);
    let (plus, minus) = (at(value + h), at(value - h));
    assert_eq!(session.set_reals(&[vr], &[value]), OK);
    let scale = plus
        .iter()
        .zip(&minus)
        .map(|(p, m)| p.abs().max(m.abs()) / h)
        .collect();
    let d = plus
        .iter()
        .zip(&minus)
        .map(|(p, m)| (p - m) / (2.0 * h))
        .collect();
    (d, scale)
}

/// Fourth-order central differences of `outputs` in the crank angle `vr` (value `value`,
/// step `h`), the input set back: (m2 - 8 m1 + 8 p1 - p2) / (12 h), truncation error
/// h^4 f^(5) / 30; and each output's size at the outer points, max(|f(value +- 2 h)|).
fn angle_differences(
    session: &Session,
    outputs: &[u32],
    vr: u32,
    value: f64,
    h: f64,
) -> (Vec<f64>, Vec<f64>) {
    let at = |v: f64| outputs_at(session, outputs, vr, v);
    let (p1, m1, p2, m2) = (
        at(value + h),
        at(value - h),
        at(value + 2.0 * h),
        at(value - 2.0 * h),
    );
    assert_eq!(session.set_reals(&[vr], &[value]), OK);
    let scale = p2
        .iter()
        .zip(&m2)
        .map(|(p, m)| p.abs().max(m.abs()))
        .collect();
    let d = (0..p1.len())
        .map(|i| (m2[i] - 8.0 * m1[i] + 8.0 * p1[i] - p2[i]) / (12.0 * h))
        .collect();
    (d, scale)
}

/// Every dependent output/input pair against central differences, every independent pair
/// unmoved, and a two-input seed equal to J dv.
#[test]
fn directional_derivatives_match_central_differences_for_every_dependent_pair() {
    let mut pairs = 0;
    // The largest (|exact - differences| - 1e-6 |exact|) / (output size / h) of the
    // polynomial inputs' columns, and its pair.
    let mut worst = (0.0f64, String::new());
    for case in cases() {
        let session = case.session();
        let outputs = case.outputs();
        let values = session.reals(&outputs);
        let mut columns = Vec::new();
        for known in case.inputs() {
            let name = case.name_of(known);
            let depends: Vec<bool> = outputs
                .iter()
                .map(|&o| case.md.output_dependencies[case.name_of(o)].contains(&known))
                .collect();
            let value = session.reals(&[known])[0];
            if name.ends_with(".angle") {
                pairs += check_angle_column(&case, &session, &outputs, known, &depends);
                continue;
            }
            let exact = derivative(&session, &outputs, &[known], &[1.0])
                .unwrap_or_else(|e| panic!("{}: {name}: {e:?}", case.name));
            // The outputs are polynomials of degree <= 3 of the crank speed at fixed state:
            // central differences have a truncation error of h^2 f'''/6, at h = 1e-3 of the
            // speed below the round-off. They are affine in the other inputs (crank
            // acceleration, torque, loads), where central differences are exact but for the
            // outputs' round-off over h: h is then at least 1 in SI units (the torque drive
            // without a rotor has a crank acceleration of 1.9e9 rad/s^2 in these states,
            // whose round-off over 0.025 N was 1e-4 of d crank.acceleration / d gas.force.x).
            let h = if name.ends_with("crank.speed") {
                1e-3 * value.abs().max(1.0)
            } else {
                (1e-3 * value.abs()).max(1.0)
            };
            let (fd, scale) = differences(&session, &outputs, known, value, h);
            for (i, &o) in outputs.iter().enumerate() {
                let what = format!("{}: d {} / d {name}", case.name, case.name_of(o));
                if depends[i] {
                    pairs += 1;
                    // Each output against its own size over h: an output in metres is held
                    // to its own round-off, not to the stresses' (measured at most 6.0e-11:
                    // a reaction of the torque drive whose terms, the gas force and the
                    // crank's inertia loads, exceed it, where the derivative is nearly 0).
                    let error = (exact[i] - fd[i]).abs();
                    let excess = (error - 1e-6 * exact[i].abs()) / scale[i];
                    if excess > worst.0 {
                        worst = (excess, what.clone());
                    }
                    assert!(
                        error <= 1e-6 * exact[i].abs() + 1e-10 * scale[i],
                        "{what}: {} against differences {}",
                        exact[i],
                        fd[i]
                    );
                } else {
                    assert_eq!(exact[i], 0.0, "{what}");
                    assert!(
                        fd[i].abs() <= 1e-12 * scale[i],
                        "{what}: declared independent but moves: {}",
                        fd[i]
                    );
                }
            }
            // Setting the input back gives the same outputs, bit for bit.
            assert_eq!(
                bits(&session.reals(&outputs)),
                bits(&values),
                "{}",
                case.name
            );
            columns.push((known, exact));
        }
        assert!(!columns.is_empty(), "{}", case.name);
        // J dv over two inputs at once is the sum of the columns.
        if columns.len() >= 2 {
            let (a, b) = (&columns[0], &columns[columns.len() - 1]);
            let both = derivative(&session, &outputs, &[a.0, b.0], &[2.0, -0.5]).unwrap();
            for ((value, x), y) in both.iter().zip(&a.1).zip(&b.1) {
                let sum = 2.0 * x - 0.5 * y;
                assert!(
                    (value - sum).abs() <= 1e-12 * (x.abs() + y.abs()),
                    "{}: {value} against {sum}",
                    case.name
                );
            }
        }
    }
    // Benchmark: torque + 8 reactions + kinetic and strain energy in speed, the torque in the
    // acceleration (the reactions are declared independent of it and checked not to move),
    // every output but the works and the dof count in the angle, the torque drive's
    // acceleration and reactions in the torque; the examples' sliders and loads on top; the
    // angle again at the stiffened and exact levels (468 pairs).
    assert!(pairs > 460, "{pairs} pairs checked");
    eprintln!(
        "{pairs} dependent output/input pairs checked; speed, acceleration, torque and loads: \
         largest excess {:.1e} of the output's size over the step ({})",
        worst.0, worst.1
    );
}

/// The crank angle's column against fourth-order central differences of the outputs through
/// fmi2SetReal/fmi2GetReal (the load tables moving with the angle: a step that keeps every
/// table angle at least 3 steps away); the number of dependent pairs checked.
fn check_angle_column(
    case: &Case,
    session: &Session,
    outputs: &[u32],
    known: u32,
    depends: &[bool],
) -> usize {
    assert!(depends.iter().any(|d| *d), "{}", case.name);
    let value = session.reals(&[known])[0];
    let values = session.reals(outputs);
    let exact = derivative(session, outputs, &[known], &[1.0])
        .unwrap_or_else(|e| panic!("{}: crank angle: {e:?}", case.name));
    let h = 1e-3f64.min(case.distance_to_table_angle(value) / 3.0);
    let (mut fd, scale) = angle_differences(session, outputs, known, value, h);
    // |stress| of the larger fibre: the differences of that fibre's stress with its sign
    // (the output has a kink where the fibres cross; the derivative is the larger one's).
    for (i, &o) in outputs.iter().enumerate() {
        if let Some(probe) = case.name_of(o).strip_suffix(".stress_max_abs") {
            let fibre = |side: &str| {
                let name = format!("{probe}.stress_{side}_y");
                outputs
                    .iter()
                    .position(|&v| case.name_of(v) == name)
                    .unwrap()
            };
            let (minus, plus) = (fibre("minus"), fibre("plus"));
            let k = if values[minus].abs() >= values[plus].abs() {
                minus
            } else {
                plus
            };
            assert_eq!(values[i], values[k].abs(), "{}", case.name_of(o));
            fd[i] = values[k].signum() * fd[k];
        }
    }
    let mut pairs = 0;
    let mut worst = (0.0f64, String::new());
    // Measured at most 5.8e-9 of the output's size at the levels linear and stiffened (a
    // six-bar shear force) and 5.6e-7 at the exact level (a slider-crank reaction: its
    // internal forces are differences of the total positions, with a round-off of 1e-12 of
    // the largest reaction, here 5 times this one, over h).
    let relative = if case.level == 2 { 2e-6 } else { 2e-8 };
    for (i, &o) in outputs.iter().enumerate() {
        let what = format!("{}: d {} / d crank.angle", case.name, case.name_of(o));
        if depends[i] {
            pairs += 1;
            // The differences' own error: h^4 f^(5) / 30 of the configuration's harmonics
            // and the positions' loop-closure tolerance (1e-12 of the links) over h, both
            // relative to the output's size per radian.
            let size = exact[i].abs().max(values[i].abs());
            let error = (exact[i] - fd[i]).abs();
            if error > worst.0 * size {
                worst = (error / size, what.clone());
            }
            assert!(
                error <= relative * size + 1e-13 * scale[i] / h,
                "{what}: {} against differences {} (h {h})",
                exact[i],
                fd[i]
            );
        } else {
            assert_eq!(exact[i], 0.0, "{what}");
            assert!(
                fd[i].abs() <= 1e-12 * scale[i] / h,
                "{what}: declared independent but moves: {}",
                fd[i]
            );
        }
    }
    eprintln!(
        "{}: crank angle, {pairs} pairs, h {h:.1e}: largest difference {:.1e} of the output's size ({})",
        case.name, worst.0, worst.1
    );
    // Setting the angle back gives the same outputs, bit for bit.
    assert_eq!(
        bits(&session.reals(outputs)),
        bits(&values),
        "{}",
        case.name
    );
    pairs
}

fn bits(values: &[f64]) -> Vec<u64> {
    values.iter().map(|v| v.to_bits()).collect()
}

/// The driving torque answers a crank acceleration set at the communication point through
/// the effective inertia; setting the step's value back restores the step's outputs bit for
/// bit; reading outputs does not change the step; a saved state carries answered outputs.
#[test]
fn outputs_answer_the_inputs_set_at_the_communication_point() {
    let case = case("benchmark angle", None, Drive::Angle);
    let (speed, acceleration, torque) = (
        case.vr("crank.speed"),
        case.vr("crank.acceleration"),
        case.vr("crank.torque"),
    );
    let outputs = case.outputs();
    let run = |read: bool| {
        let (session, status) =
            Session::of_description(c"answer", &case.text, &case.md, &[(speed, SPEED)]);
        assert_eq!(status, OK);
        for k in 0..5 {
            assert_eq!(session.step(k as f64 * H, H), OK);
        }
        let before = session.reals(&outputs);
        assert_eq!(session.set_reals(&[acceleration], &[500.0]), OK);
        let answered = session.reals(&outputs);
        if read {
            let inertia = derivative(&session, &[torque], &[acceleration], &[1.0]).unwrap()[0];
            let i = outputs.iter().position(|&o| o == torque).unwrap();
            // Affine in the acceleration: the torque moved by exactly I_eff * 500.
            let moved = answered[i] - before[i];
            assert!(
                (moved - 500.0 * inertia).abs() <= 1e-9 * before[i].abs().max(moved.abs()),
                "{moved} against {}",
                500.0 * inertia
            );
            assert!(inertia > 0.0);
            // Back to the step's own acceleration (0): the step's outputs, bit for bit.
            assert_eq!(session.set_reals(&[acceleration], &[0.0]), OK);
            assert_eq!(bits(&session.reals(&outputs)), bits(&before));
            assert_eq!(session.set_reals(&[acceleration], &[500.0]), OK);
            assert_eq!(bits(&session.reals(&outputs)), bits(&answered));
            // A saved state carries the answered outputs.
            let state = session.get_state();
            assert_eq!(session.step(5.0 * H, H), OK);
            assert_eq!(session.set_state(state), OK);
            assert_eq!(bits(&session.reals(&outputs)), bits(&answered));
            session.free_state(state);
        }
        assert_eq!(session.step(5.0 * H, H), OK);
        session.reals(&outputs)
    };
    assert_eq!(bits(&run(true)), bits(&run(false)));
}

/// d crank.torque / d crank.acceleration, the effective inertia with the elastic dofs free
/// (2.9e-7 kg m^2 at the defaults), is small against the torque (about 1e3 N m) and its
/// round-off: after a run at 600 rpm it agrees with central differences of 1e5 and 1e6 rad/s^2
/// (the torque is affine in the acceleration) to 1e-9 at every level (with a unit spacing
/// inside the FMU it was 8e-4 off at the stiffened level after 103 steps).
#[test]
fn the_effective_inertia_holds_its_digits_after_a_run() {
    for level in [0, 1, 2] {
        let mut mechanism = Mechanism::four_bar_benchmark();
        mechanism.set_elements_per_link(12);
        let case = at_level(
            level,
            case_of("defaults", mechanism.to_json(), Drive::Angle),
        );
        let (angle, speed, acceleration, torque) = (
            case.vr("crank.angle"),
            case.vr("crank.speed"),
            case.vr("crank.acceleration"),
            case.vr("crank.torque"),
        );
        let (session, status) = case.initialized(&[(speed, SPEED)]);
        assert_eq!(status, OK);
        for k in 0..103 {
            let t = k as f64 * H;
            assert_eq!(session.set_reals(&[angle, speed], &[SPEED * t, SPEED]), OK);
            assert_eq!(session.step(t, H), OK);
        }
        let t = 103.0 * H;
        assert_eq!(session.set_reals(&[angle, speed], &[SPEED * t, SPEED]), OK);
        let inertia = derivative(&session, &[torque], &[acceleration], &[1.0]).unwrap()[0];
        for h in [1e5, 1e6] {
            let at = |a: f64| {
                assert_eq!(session.set_reals(&[acceleration], &[a]), OK);
                session.reals(&[torque])[0]
            };
            let fd = (at(h) - at(-h)) / (2.0 * h);
            at(0.0);
            assert!(
                (inertia - fd).abs() <= 1e-9 * inertia,
                "level {level}, step {h}: {inertia} against differences {fd}"
            );
        }
        assert!(
            (2.8e-7..3.0e-7).contains(&inertia),
            "level {level}: {inertia}"
        );
    }
}

/// The torque drive's crank acceleration answers the input torque at once.
#[test]
fn the_torque_drive_crank_acceleration_answers_the_torque() {
    let case = case("benchmark torque", None, Drive::Torque);
    let session = case.session();
    let (torque, acceleration) = (case.vr("crank.torque"), case.vr("crank.acceleration"));
    let a35 = session.reals(&[acceleration])[0];
    assert_eq!(session.set_reals(&[torque], &[45.0]), OK);
    let a45 = session.reals(&[acceleration])[0];
    let slope = derivative(&session, &[acceleration], &[torque], &[1.0]).unwrap()[0];
    assert!(slope > 0.0);
    assert!(
        ((a45 - a35) - 10.0 * slope).abs() <= 1e-9 * a45.abs().max(1.0),
        "{a35} {a45} {slope}"
    );
}

#[test]
fn bad_input_is_refused_with_a_clear_error() {
    let case = case("benchmark angle", None, Drive::Angle);
    let torque = case.vr("crank.torque");
    let acceleration = case.vr("crank.acceleration");
    let angle = case.vr("crank.angle");
    let length = case.vr("crank.length");
    let refused = |unknowns: &[u32], knowns: &[u32], seed: &[f64], fragment: &str| {
        let session = case.session();
        let (status, error) = derivative(&session, unknowns, knowns, seed).expect_err(fragment);
        assert_eq!(status, ERROR);
        assert!(error.contains(fragment), "{error} lacks {fragment:?}");
        // In the error state the getters still answer and fmi2Reset makes the instance new.
        assert_eq!(session.reals(&[torque]).len(), 1);
        assert_eq!(unsafe { (fmi().reset)(session.c) }, OK);
        assert_eq!(session.set_reals(&[length], &[0.1]), OK);
    };
    refused(
        &[99_999],
        &[acceleration],
        &[1.0],
        "unknown value reference 99999",
    );
    refused(
        &[torque],
        &[99_999],
        &[1.0],
        "unknown value reference 99999",
    );
    refused(
        &[acceleration],
        &[acceleration],
        &[1.0],
        "vUnknown_ref: variable crank.acceleration",
    );
    refused(&[torque], &[length], &[1.0], "has causality parameter");
    refused(
        &[torque],
        &[torque],
        &[1.0],
        "vKnown_ref: variable crank.torque",
    );
    refused(&[torque], &[acceleration], &[f64::NAN], "dvKnown = NaN");
    // A seed whose product overflows (the derivatives themselves are finite).
    refused(
        &[torque],
        &[angle],
        &[1e308],
        "the directional derivative of crank.torque overflows (inf)",
    );
    // Zero counts with null arrays, null arrays with counts.
    for (n_unknown, n_known, null_unknowns, fragment) in [
        (0, 1, true, "nUnknown = 0"),
        (1, 0, false, "nKnown = 0"),
        (1, 1, true, "vUnknown_ref[] = NULL"),
    ] {
        let session = case.session();
        let (unknown, known, seed, mut out) = ([torque], [acceleration], [1.0], [0.0]);
        // SAFETY: a live component; the null arrays are refused before any read, the others
        // have one element.
        let status = unsafe {
            (fmi().get_directional_derivative)(
                session.c,
                if null_unknowns {
                    null()
                } else {
                    unknown.as_ptr()
                },
                n_unknown,
                if n_known == 0 { null() } else { known.as_ptr() },
                n_known,
                if n_known == 0 { null() } else { seed.as_ptr() },
                if null_unknowns {
                    null_mut()
                } else {
                    out.as_mut_ptr()
                },
            )
        };
        assert_error(&session, status, fragment);
    }
    // Before initialization (illegal call sequence) and in initialization mode.
    let (session, status) = Session::of_description(c"early", &case.text, &case.md, &[]);
    assert_eq!(status, OK);
    assert_eq!(unsafe { (fmi().reset)(session.c) }, OK);
    let (status, error) = derivative(&session, &[torque], &[acceleration], &[1.0]).unwrap_err();
    assert_eq!(status, ERROR);
    assert!(error.contains("Illegal call sequence"), "{error}");
    assert_eq!(unsafe { (fmi().reset)(session.c) }, OK);
    unsafe {
        assert_eq!((fmi().setup_experiment)(session.c, 0, 0.0, 0.0, 0, 1.0), OK);
        assert_eq!((fmi().enter_initialization_mode)(session.c), OK);
    }
    let (status, error) = derivative(&session, &[torque], &[acceleration], &[1.0]).unwrap_err();
    assert_eq!(status, ERROR);
    assert!(error.contains("once the model is initialized"), "{error}");
}
