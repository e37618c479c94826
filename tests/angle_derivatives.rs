//! The kinematics' angle derivatives of the bodies' motions (the link jerks) against
//! differences of the motions themselves, on the benchmark and every shipped example.

use std::path::PathBuf;

use ked_fmu::kinematics::Kinematics;
use ked_fmu::mechanism::Mechanism;
use ked_fmu::motion::{CrankMotion, LinkMotion};

fn mechanisms() -> Vec<(String, Mechanism)> {
    let mut all = vec![("benchmark".to_string(), Mechanism::four_bar_benchmark())];
    for name in [
        "slider_crank.json",
        "slider_crank_gas.json",
        "four_bar_loaded.json",
        "six_bar.json",
        "six_bar_ternary.json",
    ] {
        let file = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("examples")
            .join(name);
        let text = std::fs::read_to_string(file).unwrap();
        all.push((name.to_string(), Mechanism::from_json(&text).unwrap()));
    }
    all
}

/// The fields of a motion in a fixed order.
fn fields(m: &LinkMotion) -> [f64; 9] {
    [
        m.origin[0],
        m.origin[1],
        m.origin_velocity[0],
        m.origin_velocity[1],
        m.origin_acceleration[0],
        m.origin_acceleration[1],
        m.angle,
        m.angular_velocity,
        m.angular_acceleration,
    ]
}

#[test]
fn angle_derivatives_of_the_motions_equal_their_differences() {
    // Fourth-order central differences of solve() at +-h, +-2h (h = 1e-3 rad), the speed and
    // acceleration held: their truncation error is h^4 f^(5) / 30, their round-off about
    // 1e-12 (loop closure) / h; measured within 2e-11 of each field's scale on every example.
    let h = 1e-3;
    for (name, mechanism) in mechanisms() {
        let mut kinematics = Kinematics::new(mechanism.linkage()).unwrap();
        kinematics.compute_jerks(true);
        let bodies = kinematics.body_count();
        let mut worst: f64 = 0.0;
        for k in 0..12 {
            let crank = CrankMotion {
                angle: 0.3 + k as f64 * std::f64::consts::TAU / 12.0,
                speed: 40.0,
                acceleration: 900.0,
            };
            let mut at = |angle: f64| {
                let mut motions = vec![LinkMotion::default(); bodies];
                kinematics
                    .solve(&CrankMotion { angle, ..crank }, &mut motions)
                    .unwrap();
                motions
            };
            let shifted: Vec<Vec<LinkMotion>> = [-2.0, -1.0, 1.0, 2.0]
                .iter()
                .map(|s| at(crank.angle + s * h))
                .collect();
            let here = at(crank.angle);
            let mut rates = vec![LinkMotion::default(); bodies];
            kinematics.angle_derivatives(&crank, &mut rates).unwrap();
            for b in 0..bodies {
                let f: Vec<[f64; 9]> = shifted.iter().map(|m| fields(&m[b])).collect();
                let analytic_fields = fields(&rates[b]);
                let value = fields(&here[b]);
                for i in 0..9 {
                    let analytic = analytic_fields[i];
                    let difference =
                        (f[0][i] - 8.0 * f[1][i] + 8.0 * f[2][i] - f[3][i]) / (12.0 * h);
                    // Scale: the field's size per radian over the motion (positions 1 m,
                    // velocities 40 m/s, accelerations 1600 m/s^2 for unit arms).
                    let scale = analytic.abs().max(value[i].abs()).max(
                        [1.0, 1.0, 40.0, 40.0, 1600.0, 1600.0, 1.0, 40.0, 1600.0][i]
                            * mechanism_size(&here),
                    );
                    let error = (analytic - difference).abs() / scale;
                    worst = worst.max(error);
                    assert!(
                        error < 1e-9,
                        "{name}, angle {:.3}, body {b}, field {i}: analytic {analytic:e}, differences {difference:e}",
                        crank.angle
                    );
                }
            }
        }
        eprintln!("{name}: largest relative gap {worst:.2e}");
    }
}

/// A length scale of the configuration [m]: the largest origin distance from the first body's.
fn mechanism_size(motions: &[LinkMotion]) -> f64 {
    let o = motions[0].origin;
    motions
        .iter()
        .map(|m| (m.origin[0] - o[0]).hypot(m.origin[1] - o[1]))
        .fold(0.1, f64::max)
}
