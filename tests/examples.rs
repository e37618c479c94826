//! Every example description (`examples/*.json`) through `ked steady`, `ked modes` and
//! `ked export` (both drives) without error and with finite outputs; the loaded four-bar's
//! static crank torque against virtual work.

mod common;

use std::path::PathBuf;
use std::process::Command;

use ked_fmu::kinematics::four_bar_closed_form;
use ked_fmu::mechanism::Mechanism;
use ked_fmu::motion::CrankMotion;
use ked_fmu::sim::{AngleDrivenSimulation, ModelOptions};

/// Every example and the crank speed it is meant for [rpm].
const EXAMPLES: &[(&str, f64)] = &[
    ("slider_crank.json", 1432.394488),
    ("slider_crank_gas.json", 1432.394488),
    ("four_bar_loaded.json", 600.0),
    ("six_bar.json", 300.0),
    ("six_bar_ternary.json", 300.0),
];

fn path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("examples")
        .join(name)
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ked-examples-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// The shared library `ked export` packs, as `cargo test` builds it (given with `--library`
/// so that the export tests do not depend on a `cargo build` having run first).
fn library() -> String {
    common::find_library()
        .expect("the library beside the test")
        .to_string_lossy()
        .into_owned()
}

fn ked(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_ked"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "ked {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// Header and rows of a CSV whose cells after the header are all numbers.
fn csv(text: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(|c| c.parse::<f64>().unwrap()).collect())
        .collect();
    (header, rows)
}

#[test]
fn every_example_is_listed_and_describes_itself() {
    let mut on_disk: Vec<String> = std::fs::read_dir(path(""))
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.ends_with(".json"))
        .collect();
    on_disk.sort();
    let mut listed: Vec<String> = EXAMPLES.iter().map(|(n, _)| n.to_string()).collect();
    listed.sort();
    assert_eq!(on_disk, listed);
    for (name, _) in EXAMPLES {
        let m = Mechanism::from_json(&std::fs::read_to_string(path(name)).unwrap()).unwrap();
        assert!(m.description.len() > 80, "{name} needs a description");
    }
}

#[test]
fn every_example_runs_through_steady_modes_and_export() {
    for (name, rpm) in EXAMPLES {
        let file = path(name);
        let file = file.to_str().unwrap();
        let rpm = rpm.to_string();
        let text = ked(&["steady", "--mechanism", file, "--speed-rpm", &rpm]);
        let (header, rows) = csv(&text);
        assert_eq!(rows.len(), 360, "{name}");
        assert!(rows.iter().flatten().all(|v| v.is_finite()), "{name}");
        let m = Mechanism::from_json(&std::fs::read_to_string(file).unwrap()).unwrap();
        assert_eq!(header.len(), 2 + 2 * m.probes.len(), "{name}: {header:?}");
        let text = ked(&["modes", "--mechanism", file, "--speed-rpm", &rpm]);
        let (_, rows) = csv(&text);
        assert_eq!(rows.len(), 4, "{name}");
        assert!(
            rows.iter().flatten().all(|v| v.is_finite() && *v >= 0.0),
            "{name}"
        );
        for drive in ["angle", "torque"] {
            let out = scratch(&format!("{name}.{drive}.fmu"));
            let out = out.to_str().unwrap();
            let lib = library();
            ked(&[
                "export",
                "--library",
                &lib,
                "--mechanism",
                file,
                "--drive",
                drive,
                "-o",
                out,
            ]);
            assert!(
                std::fs::metadata(out).unwrap().len() > 1000,
                "{name} {drive}"
            );
        }
    }
}

#[test]
fn slider_crank_steady_columns_are_named_after_its_probe() {
    let file = path("slider_crank.json");
    let text = ked(&[
        "steady",
        "--mechanism",
        file.to_str().unwrap(),
        "--speed-rpm",
        "1432.394488",
    ]);
    let (header, _) = csv(&text);
    assert_eq!(
        header,
        [
            "crank_angle_deg",
            "crank_torque_Nm",
            "rod_midspan_deflection_m",
            "rod_midspan_stress_Pa"
        ]
    );
}

/// At rest the driver holds the loaded four-bar against gravity and the load torque: by
/// virtual work tau = -sum m_i g . dG_i/dtheta - M dphi_rocker/dtheta (rigid bars, E and G
/// x1000 in the model; the flywheel has no mass).
#[test]
fn loaded_four_bar_static_torque_is_the_virtual_work_one() {
    let mut m =
        Mechanism::from_json(&std::fs::read_to_string(path("four_bar_loaded.json")).unwrap())
            .unwrap();
    for material in &mut m.materials {
        material.youngs_modulus *= 1e3;
        material.shear_modulus *= 1e3;
    }
    let (a, b, c, d) = (0.3048, 0.9144, 0.762, 0.9144);
    let rho_a = m.materials[0].density * 0.0254 * 0.0254;
    let g = m.gravity[1];
    let moment = m.loads[0].moment;
    let mut sim = AngleDrivenSimulation::new(m, ModelOptions::default()).unwrap();
    for deg in [0.0f64, 40.0, 135.0, 210.0, 300.0] {
        let theta = deg.to_radians();
        sim.freeze_at(theta).unwrap();
        let unit = CrankMotion {
            angle: theta,
            speed: 1.0,
            acceleration: 0.0,
        };
        let f = four_bar_closed_form(a, b, c, d, &unit, true).unwrap();
        let (phi2, w2) = (f.coupler[0], f.coupler[1]);
        let (phi3, w3) = (f.rocker[0], f.rocker[1]);
        // dy/dtheta of each bar's centre.
        let y1 = a / 2.0 * theta.cos();
        let y2 = a * theta.cos() + b / 2.0 * phi2.cos() * w2;
        let y3 = c / 2.0 * phi3.cos() * w3;
        let generalized = rho_a * g * (a * y1 + b * y2 + c * y3) + moment * w3;
        let reference = -generalized;
        let torque = sim.crank_torque();
        assert!(
            (torque - reference).abs() < 1e-3 * reference.abs().max(1.0),
            "{deg} deg: {torque} N m against {reference} N m"
        );
    }
}

/// The six-bar assembles on the branch its description states: E near (1.406, 0.879) at crank
/// angle 0, 0.6 m from C and 0.9 m from F.
#[test]
fn six_bar_assembles_with_e_above_c_f() {
    let m = Mechanism::from_json(&std::fs::read_to_string(path("six_bar.json")).unwrap()).unwrap();
    let (c, e) = (m.joint_index("C").unwrap(), m.joint_index("E").unwrap());
    let mut sim = AngleDrivenSimulation::new(m, ModelOptions::default()).unwrap();
    sim.freeze_at(0.0).unwrap();
    let kinematics = sim.core().kinematics();
    let [pc, pe] = [
        kinematics.joint_positions()[c],
        kinematics.joint_positions()[e],
    ];
    assert!(
        (pe[0] - 1.406).abs() < 5e-3 && (pe[1] - 0.879).abs() < 5e-3,
        "E at {pe:?}"
    );
    assert!(((pe[0] - pc[0]).hypot(pe[1] - pc[1]) - 0.6).abs() < 1e-9);
    assert!(((pe[0] - 1.6).hypot(pe[1]) - 0.9).abs() < 1e-9);
}
