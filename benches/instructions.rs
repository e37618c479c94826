//! Fixed work for instruction counting under callgrind (not a timing benchmark): builds the
//! benchmark four-bar (1 element per link, 18 dofs, 600 rpm) in each drive and runs `steps`
//! time steps of 1/1080 revolution. `scripts/count-instructions.sh` runs it twice with
//! different step counts and prints the instructions per step (the difference removes the
//! set-up cost).
//!
//! Usage: `instructions DRIVE STEPS [ELEMENTS [MECHANISM SPEED]]` with DRIVE `angle`,
//! `angle-stiffened`, `angle-exact` (the angle drive at model level stiffened or exact),
//! `torque`, `torque-stiffened` or `torque-exact` (the torque drive at level linear,
//! stiffened or exact); MECHANISM a
//! description (JSON file) to run instead of the benchmark, at the crank speed SPEED [rad/s]
//! (1/1080 revolution per step), e.g. `examples/slider_crank.json 150`.

use std::hint::black_box;

use ked_fmu::mechanism::Mechanism;
use ked_fmu::motion::CrankMotion;
use ked_fmu::sim::TorqueDrivenSimulation;
use ked_fmu::sim::{AngleDrivenSimulation, ModelLevel, ModelOptions};

const SPEED: f64 = 600.0 * 2.0 * std::f64::consts::PI / 60.0;
const STEPS_PER_REV: usize = 1080;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    // `cargo bench` passes `--bench`: nothing to time here.
    if args.is_empty() || args.iter().any(|a| a.starts_with("--")) {
        return;
    }
    let drive = args[0].as_str();
    let steps: usize = args.get(1).and_then(|s| s.parse().ok()).expect("STEPS");
    let elements: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    let (mut mechanism, speed) = match args.get(3) {
        Some(path) => {
            let text = std::fs::read_to_string(path).expect("MECHANISM file");
            let speed: f64 = args.get(4).and_then(|s| s.parse().ok()).expect("SPEED");
            (Mechanism::from_json(&text).expect("MECHANISM"), speed)
        }
        None => (Mechanism::four_bar_benchmark(), SPEED),
    };
    mechanism.set_elements_per_link(elements);
    let h = 2.0 * std::f64::consts::PI / speed / STEPS_PER_REV as f64;
    let options = ModelOptions::default();
    match drive {
        "angle" | "angle-stiffened" | "angle-exact" => {
            let level = match drive {
                "angle" => ModelLevel::Linear,
                "angle-stiffened" => ModelLevel::Stiffened,
                _ => ModelLevel::Exact,
            };
            let options = ModelOptions { level, ..options };
            let mut sim = AngleDrivenSimulation::new(mechanism, options).expect("benchmark model");
            sim.start_quasi_static(CrankMotion {
                angle: 0.0,
                speed,
                acceleration: 0.0,
            })
            .expect("start");
            for _ in 0..steps {
                let crank = sim.crank();
                let next = CrankMotion {
                    angle: crank.angle + speed * h,
                    speed,
                    acceleration: 0.0,
                };
                sim.step(black_box(h), next).expect("step");
            }
            println!("torque {:.9e}", sim.crank_torque());
        }
        "torque" | "torque-stiffened" | "torque-exact" => {
            // The torque drive's motor rotor (as the torque FMU adds it), 1 kg m^2.
            let mut mechanism =
                ked_fmu::fmu::variant_mechanism(&mechanism, ked_fmu::fmu::Drive::Torque);
            if let Some(rotor) = mechanism
                .inertias
                .iter_mut()
                .find(|i| i.name == ked_fmu::fmu::DRIVE_INERTIA)
            {
                rotor.inertia = 1.0;
            }
            let level = match drive {
                "torque" => ModelLevel::Linear,
                "torque-stiffened" => ModelLevel::Stiffened,
                _ => ModelLevel::Exact,
            };
            let options = ModelOptions { level, ..options };
            let mut sim = TorqueDrivenSimulation::new(mechanism, options).expect("benchmark model");
            sim.start_quasi_static(0.0, speed, 0.0).expect("start");
            for _ in 0..steps {
                sim.step(black_box(h), 0.0).expect("step");
            }
            println!("speed {:.9e}", sim.crank().speed);
        }
        other => panic!(
            "unknown drive {other}: angle, angle-stiffened, angle-exact, torque, torque-stiffened or torque-exact"
        ),
    }
}
