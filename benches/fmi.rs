//! Cost of one co-simulation step through the FMI 2.0 C ABI against the engine step it wraps,
//! for the 18-dof (1 element per link) and the 144-dof (8 elements per link) four-bar.
//!
//! - `fmi2DoStep+io`: what an importer pays per communication step: three `fmi2SetReal`
//!   calls (crank angle, speed, acceleration), one `fmi2DoStep` of h = `solver.max_step`
//!   (so exactly one integration sub-step) and one `fmi2GetReal` of three outputs, all
//!   through `libked_fmu.so` loaded with libloading.
//! - `Simulation::step`: the engine's step with the same h and crank motion (as in
//!   `benches/step.rs`).
//! - `Simulation::step+outputs`: the same plus the three outputs read through the Rust API,
//!   so that `fmi2DoStep+io` minus this is the FFI/FMI-layer overhead alone and this minus
//!   `Simulation::step` is the cost of evaluating the outputs.
//! - `fmi2SetReal*3+fmi2GetReal`: the four calls of `fmi2DoStep+io` around the step alone
//!   (the same inputs again, the outputs evaluated again), to see the per-call cost without
//!   the step's noise.
//!
//! Run: `cargo bench --bench fmi`. The library is the one cargo built beside the bench
//! executable (`<target>/release/deps/`, else `<target>/release/`); set `KED_FMU_LIBRARY` to
//! measure another build of it.

#![allow(unsafe_code)]

#[path = "../tests/common/mod.rs"]
mod common;

use std::ffi::{CStr, CString, c_char, c_int, c_void};
use std::hint::black_box;
use std::path::PathBuf;
use std::ptr::null;

use common::{CO_SIMULATION, CallbackFunctions, Component, Fmi, OK, Status, file_uri};
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use ked_fmu::fmi2::slave::{ModelDescription, Start};
use ked_fmu::fmu::{Drive, export};
use ked_fmu::mechanism::Mechanism;
use ked_fmu::motion::CrankMotion;
use ked_fmu::sim::{AngleDrivenSimulation, ModelOptions};

/// 600 rpm [rad/s].
const SPEED: f64 = 600.0 * 2.0 * std::f64::consts::PI / 60.0;
/// The outputs read after each step.
const OUTPUTS: [&str; 3] = [
    "crank.torque",
    "rocker.midspan.stress",
    "rocker.midspan.deflection",
];

/// Prints what the FMU reports (with loggingOn = false: warnings and errors only). The FMI
/// logger is variadic in C; the FMU always calls it with the format "%s" and one string,
/// which on x86-64 System V and AArch64 Linux arrives where the sixth fixed parameter of
/// `common::Logger` is read (read only there).
unsafe extern "C" fn log_to_stderr(
    _environment: *mut c_void,
    _instance: *const c_char,
    status: Status,
    category: *const c_char,
    _format: *const c_char,
    message: *const c_char,
) {
    // SAFETY: NUL-terminated strings (FMI 2.0 logger contract); the message is read only
    // where it is passed in the sixth parameter's register (see above).
    unsafe {
        let category = CStr::from_ptr(category).to_string_lossy();
        if cfg!(all(
            target_os = "linux",
            any(target_arch = "x86_64", target_arch = "aarch64")
        )) {
            let message = CStr::from_ptr(message).to_string_lossy();
            eprintln!("FMU status {status} [{category}]: {message}");
        } else {
            eprintln!("FMU status {status} [{category}]");
        }
    }
}

/// `libked_fmu.so`: `KED_FMU_LIBRARY`, else beside the bench executable
/// (`<target>/release/deps/`, then `<target>/release/`).
fn library_path() -> PathBuf {
    if let Some(path) = std::env::var_os("KED_FMU_LIBRARY") {
        return PathBuf::from(path);
    }
    common::find_library().unwrap_or_else(|e| panic!("{e}; set KED_FMU_LIBRARY"))
}

fn value_reference(md: &ModelDescription, name: &str) -> u32 {
    md.variables
        .iter()
        .find(|v| v.name == name)
        .unwrap_or_else(|| panic!("no variable {name}"))
        .value_reference
}

fn real_start(md: &ModelDescription, name: &str) -> f64 {
    match md
        .variables
        .iter()
        .find(|v| v.name == name)
        .map(|v| &v.start)
    {
        Some(Some(Start::Real(x))) => *x,
        other => panic!("{name} has no Real start value: {other:?}"),
    }
}

/// The value references of the bench, looked up by name.
struct Vrs {
    inputs: [u32; 3],
    outputs: [u32; 3],
    elements: u32,
    dofs: u32,
}

impl Vrs {
    fn new(md: &ModelDescription) -> Vrs {
        Vrs {
            inputs: ["crank.angle", "crank.speed", "crank.acceleration"]
                .map(|name| value_reference(md, name)),
            outputs: OUTPUTS.map(|name| value_reference(md, name)),
            elements: value_reference(md, "mesh.elements_per_link"),
            dofs: value_reference(md, "mesh.dofs"),
        }
    }
}

/// An initialized instance (no stop time, crank at angle 0 turning at 600 rpm) and the time
/// of its next communication point.
struct Instance<'a> {
    fmi: &'a Fmi,
    c: Component,
    time: f64,
    _callbacks: Box<CallbackFunctions>,
}

impl<'a> Instance<'a> {
    fn new(fmi: &'a Fmi, guid: &str, resources: &CStr, vrs: &Vrs, elements: usize) -> Self {
        let callbacks = Box::new(CallbackFunctions {
            logger: Some(log_to_stderr),
            allocate_memory: null(),
            free_memory: null(),
            step_finished: null(),
            component_environment: std::ptr::null_mut(),
        });
        let guid = CString::new(guid).unwrap();
        // SAFETY: valid C strings and callbacks that outlive the instance; every array has
        // the length passed with it.
        unsafe {
            let c = (fmi.instantiate)(
                c"bench".as_ptr(),
                CO_SIMULATION,
                guid.as_ptr(),
                resources.as_ptr(),
                &*callbacks,
                0,
                0,
            );
            assert!(!c.is_null(), "fmi2Instantiate failed");
            let elements = c_int::try_from(elements).unwrap();
            assert_eq!((fmi.set_integer)(c, &vrs.elements, 1, &elements), OK);
            assert_eq!((fmi.setup_experiment)(c, 0, 0.0, 0.0, 0, 0.0), OK);
            assert_eq!((fmi.enter_initialization_mode)(c), OK);
            let start = [0.0, SPEED, 0.0];
            assert_eq!(
                (fmi.set_real)(c, vrs.inputs.as_ptr(), 3, start.as_ptr()),
                OK
            );
            assert_eq!((fmi.exit_initialization_mode)(c), OK);
            Instance {
                fmi,
                c,
                time: 0.0,
                _callbacks: callbacks,
            }
        }
    }

    fn dofs(&self, vrs: &Vrs) -> usize {
        let mut dofs = 0;
        // SAFETY: arrays of length 1.
        assert_eq!(
            unsafe { (self.fmi.get_integer)(self.c, &vrs.dofs, 1, &mut dofs) },
            OK
        );
        usize::try_from(dofs).unwrap()
    }

    /// The input and output calls of [`Instance::step`] without the step.
    fn exchange(&mut self, vrs: &Vrs, outputs: &mut [f64; 3]) {
        let inputs = [SPEED * self.time, SPEED, 0.0];
        // SAFETY: a live component; every array has the length passed with it.
        unsafe {
            for (vr, value) in vrs.inputs.iter().zip(&inputs) {
                assert_eq!((self.fmi.set_real)(self.c, vr, 1, value), OK);
            }
            assert_eq!(
                (self.fmi.get_real)(self.c, vrs.outputs.as_ptr(), 3, outputs.as_mut_ptr()),
                OK
            );
        }
    }

    /// One communication step of `h` as an importer makes it: the three inputs set one by
    /// one, fmi2DoStep, the outputs read in one call.
    fn step(&mut self, vrs: &Vrs, h: f64, outputs: &mut [f64; 3]) {
        let t = self.time;
        let inputs = [SPEED * t, SPEED, 0.0];
        // SAFETY: a live component; every array has the length passed with it.
        unsafe {
            for (vr, value) in vrs.inputs.iter().zip(&inputs) {
                assert_eq!((self.fmi.set_real)(self.c, vr, 1, value), OK);
            }
            assert_eq!((self.fmi.do_step)(self.c, t, h, 1), OK);
            assert_eq!(
                (self.fmi.get_real)(self.c, vrs.outputs.as_ptr(), 3, outputs.as_mut_ptr()),
                OK
            );
        }
        // The same sum the instance forms, so the next communication point matches exactly.
        self.time = t + h;
    }
}

impl Drop for Instance<'_> {
    fn drop(&mut self) {
        // SAFETY: the component is live and freed exactly once.
        unsafe { (self.fmi.free_instance)(self.c) };
    }
}

/// The engine of the same model, started as the FMU starts it.
fn engine(elements: usize) -> AngleDrivenSimulation {
    let mut mechanism = Mechanism::four_bar_benchmark();
    mechanism.set_elements_per_link(elements);
    let mut sim =
        AngleDrivenSimulation::new(mechanism, ModelOptions::default()).expect("benchmark model");
    sim.start_quasi_static(CrankMotion {
        angle: 0.0,
        speed: SPEED,
        acceleration: 0.0,
    })
    .expect("start");
    sim
}

fn engine_step(sim: &mut AngleDrivenSimulation, h: f64) {
    let crank = sim.crank();
    let next = CrankMotion {
        angle: crank.angle + SPEED * h,
        speed: SPEED,
        acceleration: 0.0,
    };
    sim.step(black_box(h), next).expect("step");
}

fn fmi_overhead(c: &mut Criterion) {
    let mechanism = Mechanism::four_bar_benchmark();
    let md = export::description(&mechanism, Drive::Angle, Drive::Angle.model_identifier());
    let vrs = Vrs::new(&md);
    // h = solver.max_step: every fmi2DoStep is exactly one integration sub-step.
    let h = real_start(&md, "solver.max_step");

    let resources = std::env::temp_dir().join(format!("ked-fmu-bench-{}", std::process::id()));
    std::fs::create_dir_all(&resources).unwrap();
    std::fs::write(resources.join("mechanism.json"), mechanism.to_json()).unwrap();
    let uri = file_uri(&resources);
    let fmi = Fmi::load(&library_path());

    let mut group = c.benchmark_group("fmi_step");
    for elements in [1usize, 8] {
        let mut instance = Instance::new(&fmi, &md.guid, &uri, &vrs, elements);
        let dofs = instance.dofs(&vrs);
        let mut sim = engine(elements);
        assert_eq!(sim.dof_count(), dofs);
        let rocker = sim
            .mechanism()
            .probes
            .iter()
            .position(|p| p.name == "rocker.midspan")
            .expect("rocker.midspan probe");

        let mut outputs = [0.0; 3];
        group.bench_with_input(BenchmarkId::new("fmi2DoStep+io", dofs), &dofs, |b, _| {
            b.iter(|| {
                instance.step(&vrs, h, &mut outputs);
                black_box(&outputs);
            })
        });
        group.bench_with_input(
            BenchmarkId::new("fmi2SetReal*3+fmi2GetReal", dofs),
            &dofs,
            |b, _| {
                b.iter(|| {
                    instance.exchange(&vrs, &mut outputs);
                    black_box(&outputs);
                })
            },
        );
        let mut direct = sim.clone();
        group.bench_with_input(BenchmarkId::new("Simulation::step", dofs), &dofs, |b, _| {
            b.iter(|| engine_step(&mut direct, h))
        });
        group.bench_with_input(
            BenchmarkId::new("Simulation::step+outputs", dofs),
            &dofs,
            |b, _| {
                b.iter(|| {
                    engine_step(&mut sim, h);
                    let probe = sim.probe(rocker);
                    black_box([sim.crank_torque(), probe.stress, probe.deflection]);
                })
            },
        );
        assert!(outputs.iter().all(|v| v.is_finite()), "{outputs:?}");
    }
    group.finish();
    let _ = std::fs::remove_dir_all(&resources);
}

criterion_group!(benches, fmi_overhead);
criterion_main!(benches);
