//! Welded multi-beam bodies of the mechanism description (`bodies`).
//!
//! - An L-shaped welded crank held at rest is a cantilever clamped at its pivot (the driven
//!   rotation fixed, the pivot grounded) whose tip carries a load; the coupler to a free
//!   slider transmits nothing. Its tip deflection against the unit-load method of frame
//!   theory with bending, shear and axial compliance. Arm 1 from the clamp A along x (length
//!   a), arm 2 from the corner K along y (length b), tip B = (a, b), tip force (F_x, F_y):
//!
//! ```text
//! delta_x = F_x (b^3 / 3 + a b^2) / EI - F_y a^2 b / (2 EI) + F_x b / (k G A) + F_x a / (EA)
//! delta_y = F_y a^3 / (3 EI) - F_x a^2 b / (2 EI) + F_y a / (k G A) + F_y b / (EA)
//! psi     = F_y a^2 / (2 EI) - F_x (b^2 / 2 + a b) / EI
//! ```
//!
//! - A straight link described as a welded body of two collinear beams is the same model as
//!   the link with their elements: the benchmark's periodic steady state with the rocker
//!   split so, in a body frame placed and turned anywhere, equals the link's to round-off, and
//!   so does the slider-crank's with its rod split (the slider's joint a body point: slider
//!   position, speed and acceleration too).
//! - The ternary six-bar example runs, and the rigid motion keeps its welded plate's shape.
//! - A welded body as the crank of the torque drive: a torque step accelerates it as the rigid
//!   rotor, arms and coupler (to 2e-3).

use ked_fmu::fem::mesh::NodeRef;
use ked_fmu::mechanism::Mechanism;
use ked_fmu::motion::CrankMotion;
use ked_fmu::sim::{
    AngleDrivenSimulation, DriveInputs, ModelOptions, Start, TorqueDrivenSimulation,
};

const A: f64 = 0.4;
const B: f64 = 0.25;
const E: f64 = 2.1e11;
const G: f64 = 8.1e10;
const H: f64 = 0.02;
const F: [f64; 2] = [300.0, -500.0];

fn l_crank(elements: usize) -> Mechanism {
    let json = serde_json::json!({
        "name": "L-crank",
        "materials": [{"name": "steel", "youngs_modulus": E, "shear_modulus": G, "density": 7850.0}],
        "sections": [{"name": "bar", "shape": "rectangle", "width": H, "height": H}],
        "joints": [
            {"name": "A", "ground": [0.0, 0.0]},
            {"name": "B", "guess": [A, B]},
            {"name": "C", "guess": [A + 0.5, B]}
        ],
        "links": [
            {"name": "coupler", "joints": ["B", "C"], "length": 0.5, "section": "bar",
             "material": "steel", "elements": 2}
        ],
        "bodies": [{
            "name": "crank",
            "points": [
                {"name": "A", "local": [0.0, 0.0]},
                {"name": "K", "local": [A, 0.0]},
                {"name": "B", "local": [A, B]}
            ],
            "beams": [
                {"name": "arm_ak", "points": ["A", "K"], "section": "bar", "material": "steel",
                 "elements": elements},
                {"name": "arm_kb", "points": ["K", "B"], "section": "bar", "material": "steel",
                 "elements": elements}
            ]
        }],
        "sliders": [{"name": "slider", "joint": "C", "point": [0.0, B], "direction": [1.0, 0.0]}],
        "driver": {"link": "crank"},
        "loads": [{"name": "tip", "joint": "B", "link": "arm_kb", "force": F}],
        "probes": [{"name": "clamp", "link": "arm_ak", "position": 0.0}]
    });
    Mechanism::from_json(&json.to_string()).unwrap()
}

#[test]
fn an_l_shaped_welded_crank_at_rest_deflects_as_frame_theory_says() {
    let area = H * H;
    let ei = E * H.powi(4) / 12.0;
    let kga = 5.0 / 6.0 * G * area;
    let ea = E * area;
    let [fx, fy] = F;
    let dx = fx * (B.powi(3) / 3.0 + A * B * B) / ei - fy * A * A * B / (2.0 * ei)
        + fx * B / kga
        + fx * A / ea;
    let dy = fy * A.powi(3) / (3.0 * ei) - fx * A * A * B / (2.0 * ei) + fy * A / kga + fy * B / ea;
    let psi = fy * A * A / (2.0 * ei) - fx * (B * B / 2.0 + A * B) / ei;
    for elements in [1, 4] {
        let m = l_crank(elements);
        let b = m.joint_index("B").unwrap();
        let sim = AngleDrivenSimulation::new(m, ModelOptions::default()).unwrap();
        let x = &sim.state().displacement;
        let [u, v] = sim.fem().joint_displacement(b, x);
        // Quadratic Timoshenko elements are exact for a linear moment and constant shear.
        assert!(
            (u - dx).abs() < 1e-9 * dx.abs(),
            "{elements} el.: {u} vs {dx}"
        );
        assert!(
            (v - dy).abs() < 1e-9 * dy.abs(),
            "{elements} el.: {v} vs {dy}"
        );
        // The tip rotation, from the bending moment's slope at the tip beam's end: the probe
        // gives the clamp moment M = a F_y - b F_x, the statics of the whole frame, with its
        // sign (M = EI psi': a cantilever along +x under an upward tip load curves upwards).
        let clamp = sim.probe(0);
        let moment = A * fy - B * fx;
        assert!(
            (clamp.bending_moment - moment).abs() < 1e-9 * moment.abs(),
            "{} vs {moment}",
            clamp.bending_moment
        );
        // The slider and coupler carry nothing: the crank torque, the driver's power per unit
        // crank speed, balances the tip load alone at its displaced point (turning the crank
        // turns the deflected frame): -(r_B + delta) x F.
        let torque = sim.crank_torque();
        let expected = -((A + u) * fy - (B + v) * fx);
        assert!(
            (torque - expected).abs() < 1e-9 * expected.abs(),
            "{torque} vs {expected}"
        );
        // The tip rotation: the rotation dof of the tip beam's end node (beams: the coupler,
        // then the crank's arm_ak and arm_kb).
        let tip_node = NodeRef {
            beam: 2,
            node: 2 * elements,
        };
        let tip = x[sim.fem().node_dofs(tip_node).rotation];
        assert!((tip - psi).abs() < 1e-9 * psi.abs(), "{tip} vs {psi}");
    }
}

/// `json` with its link `name` as a welded body of two collinear beams of one element each,
/// its frame at `origin` turned by `turn` [rad]; the link's probes move to the first beam's
/// midpoint (the link's quarter point).
fn split_link(json: &str, name: &str, origin: [f64; 2], turn: f64) -> Mechanism {
    let mut v: serde_json::Value = serde_json::from_str(json).unwrap();
    let links = v["links"].as_array_mut().unwrap();
    let k = links.iter().position(|l| l["name"] == name).unwrap();
    let link = links.remove(k);
    let length = link["length"].as_f64().unwrap();
    let [first, second] = [&link["joints"][0], &link["joints"][1]];
    let at = |s: f64| [origin[0] + s * turn.cos(), origin[1] + s * turn.sin()];
    let beam = |beam: &str, p: &serde_json::Value, q: &serde_json::Value| {
        serde_json::json!({"name": beam, "points": [p, q], "section": link["section"],
            "material": link["material"], "elements": 1})
    };
    let mid = serde_json::Value::from("mid");
    v["bodies"] = serde_json::json!([{
        "name": name,
        "points": [
            {"name": first, "local": at(0.0)},
            {"name": "mid", "local": at(0.5 * length)},
            {"name": second, "local": at(length)}
        ],
        "beams": [beam("lower", first, &mid), beam("upper", &mid, second)]
    }]);
    for probe in v["probes"].as_array_mut().unwrap() {
        if probe["link"] == name {
            probe["link"] = "lower".into();
            probe["position"] = 0.5.into();
        }
    }
    Mechanism::from_json(&v.to_string()).unwrap()
}

/// `m` with link `name` in 2 elements and its probes at its quarter point.
fn two_elements(mut m: Mechanism, name: &str) -> Mechanism {
    let link = m.link_index(name).unwrap();
    m.links[link].elements = 2;
    for probe in &mut m.probes {
        if probe.link == name {
            probe.position = 0.25;
        }
    }
    m
}

/// Crank torque, every probe's stress and every slider's position, speed and acceleration
/// over one revolution of the periodic steady state at `speed` [rad/s], 360 steps.
fn revolution(m: Mechanism, speed: f64) -> Vec<f64> {
    let mut sim = AngleDrivenSimulation::new(m, ModelOptions::default()).unwrap();
    let steps = 360;
    let crank = CrankMotion {
        angle: 0.0,
        speed,
        acceleration: 0.0,
    };
    let inputs = DriveInputs {
        crank,
        ..Default::default()
    };
    sim.start(
        &inputs,
        Start::Periodic {
            steps_per_revolution: steps,
            check_stability: true,
        },
    )
    .unwrap();
    let h = std::f64::consts::TAU / speed / steps as f64;
    let mut out = Vec::new();
    for k in 0..steps {
        out.push(sim.crank_torque());
        let core = sim.core();
        for p in 0..core.probe_count() {
            out.push(sim.probe(p).stress);
        }
        for s in 0..core.slider_count() {
            out.extend([
                core.slider_position(s),
                core.slider_speed(s),
                core.slider_acceleration(s),
            ]);
        }
        let crank = CrankMotion {
            angle: speed * h * (k + 1) as f64,
            ..crank
        };
        sim.step(h, crank).unwrap();
    }
    out
}

/// Largest difference of the two runs relative to the largest magnitude of each quantity.
fn relative_gap(a: &[f64], b: &[f64], per_step: usize) -> f64 {
    assert_eq!(a.len(), b.len());
    (0..per_step)
        .map(|q| {
            let column = |v: &[f64]| {
                v.iter()
                    .skip(q)
                    .step_by(per_step)
                    .copied()
                    .collect::<Vec<_>>()
            };
            let (x, y) = (column(a), column(b));
            let scale = y.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            x.iter()
                .zip(&y)
                .fold(0.0_f64, |m, (p, q)| m.max((p - q).abs()))
                / scale
        })
        .fold(0.0, f64::max)
}

#[test]
fn a_straight_link_as_a_welded_body_of_two_beams_is_the_link_with_two_elements() {
    let json = ked_fmu::mechanism::FOUR_BAR_JSON;
    let reference = revolution(
        two_elements(Mechanism::from_json(json).unwrap(), "rocker"),
        20.0 * std::f64::consts::PI,
    );
    for (origin, turn) in [([0.0, 0.0], 0.0), ([1.5, -2.0], 2.0)] {
        let body = revolution(
            split_link(json, "rocker", origin, turn),
            20.0 * std::f64::consts::PI,
        );
        let gap = relative_gap(&body, &reference, 3);
        assert!(gap < 1e-9, "frame at {origin:?} turned {turn}: gap {gap:e}");
    }
}

#[test]
fn a_slider_on_a_welded_body_is_the_slider_on_the_link() {
    // The slider-crank's rod as a welded body: the slider's joint B is a body point.
    let path = format!("{}/examples/slider_crank.json", env!("CARGO_MANIFEST_DIR"));
    let json = std::fs::read_to_string(path).unwrap();
    let reference = revolution(
        two_elements(Mechanism::from_json(&json).unwrap(), "rod"),
        150.0,
    );
    let body = revolution(split_link(&json, "rod", [0.3, 0.1], -1.0), 150.0);
    // Torque, the rod's probe, the slider's position, speed and acceleration.
    let gap = relative_gap(&body, &reference, 5);
    assert!(gap < 1e-9, "gap {gap:e}");
}

#[test]
fn the_ternary_six_bar_runs_and_its_plate_stays_rigid() {
    let path = format!(
        "{}/examples/six_bar_ternary.json",
        env!("CARGO_MANIFEST_DIR")
    );
    let m = Mechanism::from_json(&std::fs::read_to_string(path).unwrap()).unwrap();
    let [d, c, g] = ["D", "C", "G"].map(|n| m.joint_index(n).unwrap());
    let mut sim = AngleDrivenSimulation::new(m, ModelOptions::default()).unwrap();
    let speed = 10.0 * std::f64::consts::PI; // 300 rpm, the design speed
    let steps = 360;
    let h = std::f64::consts::TAU / speed / steps as f64;
    let distance = |p: [f64; 2], q: [f64; 2]| (p[0] - q[0]).hypot(p[1] - q[1]);
    for k in 0..steps {
        let crank = CrankMotion {
            angle: speed * h * (k + 1) as f64,
            speed,
            acceleration: 0.0,
        };
        sim.step(h, crank).unwrap();
        // The rigid motion keeps the plate's triangle D (0, 0), C (0.762, 0), G (0.381, -0.3).
        let [pd, pc, pg] = [d, c, g].map(|j| sim.core().kinematics().joint_positions()[j]);
        assert!((distance(pd, pc) - 0.762).abs() < 1e-10);
        assert!((distance(pc, pg) - 0.381f64.hypot(0.3)).abs() < 1e-10);
        assert!((distance(pg, pd) - 0.381f64.hypot(0.3)).abs() < 1e-10);
        // G to the right of D -> C.
        let cross = (pc[0] - pd[0]) * (pg[1] - pd[1]) - (pc[1] - pd[1]) * (pg[0] - pd[0]);
        assert!(cross < 0.0);
        for p in 0..sim.core().probe_count() {
            assert!(sim.probe(p).stress.is_finite());
        }
    }
}

#[test]
fn a_welded_body_crank_takes_the_torque_drive() {
    // The L-crank with a rotor on it (the torque-driven FMU's `drive` inertia names the body):
    // 10 N m more than its static torque accelerate it as they would the rigid rotor, arms
    // and coupler.
    let mut m = ked_fmu::fmu::variant_mechanism(&l_crank(2), ked_fmu::fmu::Drive::Torque);
    let rotor = m.inertias.iter_mut().find(|i| i.name == "drive").unwrap();
    assert_eq!((rotor.link.as_str(), rotor.joint.as_str()), ("crank", "A"));
    rotor.inertia = 2.0;
    let held = AngleDrivenSimulation::new(m.clone(), ModelOptions::default())
        .unwrap()
        .crank_torque();
    let acceleration = |torque: f64| {
        let mut sim = TorqueDrivenSimulation::new(m.clone(), ModelOptions::default()).unwrap();
        sim.start_quasi_static(0.0, 0.0, torque).unwrap();
        for _ in 0..10 {
            sim.step(1e-4, torque).unwrap();
        }
        sim.crank().acceleration
    };
    let rho_a = 7850.0 * H * H;
    let arms = rho_a * A.powi(3) / 3.0 + rho_a * B * (A * A + B * B / 3.0);
    // The coupler B -> C (length l = 0.5 m along x, C on the x guide): per unit crank rate B
    // moves at (-b, a), C at (-b, 0), so its centre at (-b, a / 2) and it turns at -a / l.
    let (l, coupler_mass) = (0.5, rho_a * 0.5);
    let coupler =
        coupler_mass * (B * B + A * A / 4.0) + coupler_mass * l * l / 12.0 * (A / l).powi(2);
    let rigid = 10.0 / (2.0 + arms + coupler);
    let (a0, a10) = (acceleration(held), acceleration(held + 10.0));
    assert!(a0.is_finite() && a10.is_finite());
    assert!(
        ((a10 - a0) - rigid).abs() < 2e-3 * rigid,
        "{a10} - {a0} vs {rigid}"
    );
}
