//! Cost of one Newmark step of the KED model (kinematics + configuration update + effective
//! matrix refactorization + solve), for 1..64 elements per link of the benchmark four-bar and
//! for the slider-crank example (`examples/slider_crank.json`, 8 elements per link, angle
//! drive at its 150 rad/s), and of the periodic steady state of the 8-element benchmark. Run:
//! `cargo bench --bench step`.

use ked_fmu::sim::ModelLevel;
use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use ked_fmu::mechanism::Mechanism;
use ked_fmu::motion::CrankMotion;
use ked_fmu::sim::{AngleDrivenSimulation, ModelOptions};

const SPEED: f64 = 600.0 * 2.0 * std::f64::consts::PI / 60.0;
const STEPS_PER_REV: usize = 1080;
/// The slider-crank example's crank speed [rad/s].
const SLIDER_CRANK_SPEED: f64 = 150.0;

fn simulation(elements: usize, level: ModelLevel) -> AngleDrivenSimulation {
    let mut mechanism = Mechanism::four_bar_benchmark();
    mechanism.set_elements_per_link(elements);
    started(mechanism, level, SPEED)
}

/// The description's model started quasi-statically at crank angle 0 and `speed` [rad/s].
fn started(mechanism: Mechanism, level: ModelLevel, speed: f64) -> AngleDrivenSimulation {
    let mut sim = AngleDrivenSimulation::new(
        mechanism,
        ModelOptions {
            level,
            ..Default::default()
        },
    )
    .expect("benchmark model");
    sim.start_quasi_static(CrankMotion {
        angle: 0.0,
        speed,
        acceleration: 0.0,
    })
    .expect("start");
    sim
}

/// One group of step benchmarks for the given meshes.
fn step_group(c: &mut Criterion, name: &str, meshes: &[usize], level: ModelLevel) {
    let h = 2.0 * std::f64::consts::PI / SPEED / STEPS_PER_REV as f64;
    let mut group = c.benchmark_group(name);
    for &elements in meshes {
        let mut sim = simulation(elements, level);
        let dofs = sim.dof_count();
        group.bench_with_input(BenchmarkId::new("dofs", dofs), &dofs, |b, _| {
            b.iter(|| {
                let crank = sim.crank();
                let next = CrankMotion {
                    angle: crank.angle + SPEED * h,
                    speed: SPEED,
                    acceleration: 0.0,
                };
                sim.step(black_box(h), next).expect("step");
            })
        });
    }
    group.finish();
}

fn newmark_step(c: &mut Criterion) {
    step_group(
        c,
        "newmark_step",
        &[1, 2, 4, 8, 16, 32, 64],
        ModelLevel::Linear,
    );
    step_group(
        c,
        "newmark_step_geometric_stiffening",
        &[1, 8, 16],
        ModelLevel::Stiffened,
    );
    step_group(c, "newmark_step_exact", &[1, 8, 16], ModelLevel::Exact);
}

/// One step of the slider-crank example at 8 elements per link (crank and rod), 1080 steps
/// per revolution at 150 rad/s, prescribed crank angle.
fn slider_crank_step(c: &mut Criterion) {
    let mut mechanism = Mechanism::from_json(include_str!("../examples/slider_crank.json"))
        .expect("examples/slider_crank.json");
    mechanism.set_elements_per_link(8);
    let mut sim = started(mechanism, ModelLevel::Linear, SLIDER_CRANK_SPEED);
    let h = 2.0 * std::f64::consts::PI / SLIDER_CRANK_SPEED / STEPS_PER_REV as f64;
    let dofs = sim.dof_count();
    let mut group = c.benchmark_group("slider_crank_step");
    group.bench_with_input(BenchmarkId::new("dofs", dofs), &dofs, |b, _| {
        b.iter(|| {
            let crank = sim.crank();
            let next = CrankMotion {
                angle: crank.angle + SLIDER_CRANK_SPEED * h,
                speed: SLIDER_CRANK_SPEED,
                acceleration: 0.0,
            };
            sim.step(black_box(h), next).expect("step");
        })
    });
    group.finish();
}

fn steady_state(c: &mut Criterion) {
    let mut group = c.benchmark_group("periodic_steady_state");
    group.sample_size(10);
    for elements in [1usize, 8] {
        let sim = simulation(elements, ModelLevel::Linear);
        let dofs = sim.dof_count();
        group.bench_with_input(BenchmarkId::new("dofs", dofs), &dofs, |b, _| {
            b.iter(|| {
                let mut s = sim.clone();
                s.start_periodic(0.0, SPEED, STEPS_PER_REV)
                    .expect("steady state");
                black_box(s.crank_torque())
            })
        });
    }
    group.finish();
}

criterion_group!(benches, newmark_step, slider_crank_step, steady_state);
criterion_main!(benches);
