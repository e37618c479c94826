//! The outputs for sizing parts (`<probe>.shear_force|stress_minus_y|stress_plus_y|
//! stress_max_abs`, `joint.<name>.reaction.x|y`) of both benchmark FMUs through the C ABI of
//! the built library equal the engine's ([`ked_fmu::sim::Core`]) bit for bit, step by step;
//! the older variables keep their value references. See `tests/fmi_abi.rs` for the harness.
#![cfg(not(all(target_vendor = "apple", target_arch = "aarch64")))]
#![allow(unsafe_code)]

mod common;

use common::{CO_SIMULATION, H, OK, STOP, Session, fmi, resources};
use ked_fmu::fmi2::slave::{ModelDescription, VariableType};
use ked_fmu::fmu::{Drive, export, variant_mechanism};
use ked_fmu::mechanism::Mechanism;
use ked_fmu::motion::CrankMotion;
use ked_fmu::sim::{
    AngleDrivenSimulation, Core, DriveInputs, DrivenSimulation, ModelOptions, Start,
    TorqueDrivenSimulation,
};

/// 600 rpm [rad/s].
const OMEGA: f64 = 600.0 * 2.0 * std::f64::consts::PI / 60.0;
/// Input torque and rotor inertia of the torque-driven session [N m, kg m2].
const TORQUE: f64 = 80.0;
const INERTIA: f64 = 0.05;
/// The FMUs' default solver.max_step [s].
const MAX_STEP: f64 = ked_fmu::fmu::variables::DEFAULT_MAX_STEP;

fn real(md: &ModelDescription, name: &str) -> u32 {
    common::vr_in(md, name, VariableType::Real)
}

/// The names of the new outputs and how the engine gives each.
/// An output read from the engine.
type Reader = Box<dyn Fn(&Core) -> f64>;

fn new_outputs(m: &Mechanism) -> Vec<(String, Reader)> {
    let mut out: Vec<(String, Reader)> = Vec::new();
    for (i, p) in m.probes.iter().enumerate() {
        let n = &p.name;
        out.push((
            format!("{n}.shear_force"),
            Box::new(move |c: &Core| c.probe(i).shear_force),
        ));
        out.push((
            format!("{n}.stress_minus_y"),
            Box::new(move |c: &Core| c.probe(i).stress_minus_y),
        ));
        out.push((
            format!("{n}.stress_plus_y"),
            Box::new(move |c: &Core| c.probe(i).stress_plus_y),
        ));
        out.push((
            format!("{n}.stress_max_abs"),
            Box::new(move |c: &Core| c.probe(i).stress_max_abs),
        ));
    }
    for (j, joint) in m.joints.iter().enumerate() {
        for axis in 0..2 {
            out.push((
                format!("joint.{}.reaction.{}", joint.name, ["x", "y"][axis]),
                Box::new(move |c: &Core| c.joint_reaction(j)[axis]),
            ));
        }
    }
    out
}

/// Instantiates the `drive` FMU of the benchmark, sets `parameters`, initializes it with
/// `inputs` and runs `steps` communication steps of 1 ms; after initialization and after each
/// step, the bits of every new output.
fn through_abi(
    drive: Drive,
    parameters: &[(&str, f64)],
    inputs: &[(&str, f64)],
    steps: usize,
) -> Vec<Vec<u64>> {
    let mechanism = Mechanism::four_bar_benchmark();
    let md = export::description(&mechanism, drive, drive.model_identifier());
    let (_dir, uri) = resources();
    let (session, messages) = Session::try_new(c"outputs", CO_SIMULATION, &md.guid, Some(&uri));
    let session = session.unwrap_or_else(|| panic!("instantiation failed: {messages:?}"));
    let vrs: Vec<u32> = new_outputs(&variant_mechanism(&mechanism, drive))
        .iter()
        .map(|(name, _)| real(&md, name))
        .collect();
    let set = |pairs: &[(&str, f64)]| {
        for &(name, value) in pairs {
            assert_eq!(
                session.set_reals(&[real(&md, name)], &[value]),
                OK,
                "{name}"
            );
        }
    };
    set(parameters);
    // SAFETY: a live component.
    unsafe {
        assert_eq!(
            (fmi().setup_experiment)(session.c, 1, 1e-6, 0.0, 1, STOP),
            OK
        );
        assert_eq!((fmi().enter_initialization_mode)(session.c), OK);
        set(inputs);
        assert_eq!(
            (fmi().exit_initialization_mode)(session.c),
            OK,
            "{:?}",
            session.recorder.errors()
        );
    }
    let bits = |values: Vec<f64>| values.iter().map(|v| v.to_bits()).collect::<Vec<u64>>();
    let mut rows = vec![bits(session.reals(&vrs))];
    for i in 0..steps {
        let t = i as f64 * H;
        if drive == Drive::Angle {
            set(&[
                ("crank.angle", OMEGA * t),
                ("crank.speed", OMEGA),
                ("crank.acceleration", 0.0),
            ]);
        }
        assert_eq!(session.step(t, H), OK, "{:?}", session.recorder.errors());
        rows.push(bits(session.reals(&vrs)));
    }
    rows
}

/// The engine's rows for the same run.
fn direct(
    sim: &mut dyn DrivenSimulation,
    start: DriveInputs,
    steps: usize,
    follow_crank: bool,
) -> Vec<Vec<u64>> {
    let outputs = new_outputs(sim.core().mechanism());
    let bits = |core: &Core| {
        outputs
            .iter()
            .map(|(_, f)| f(core).to_bits())
            .collect::<Vec<u64>>()
    };
    sim.start(&start, Start::QuasiStatic).unwrap();
    let mut rows = vec![bits(sim.core())];
    for i in 0..steps {
        let mut inputs = start;
        if follow_crank {
            inputs.crank.angle = OMEGA * (i as f64 * H);
        }
        sim.advance(H, &inputs, MAX_STEP).unwrap();
        rows.push(bits(sim.core()));
    }
    rows
}

#[test]
fn the_new_outputs_of_the_angle_driven_fmu_are_the_engines() {
    let abi = through_abi(
        Drive::Angle,
        &[],
        &[
            ("crank.angle", 0.0),
            ("crank.speed", OMEGA),
            ("crank.acceleration", 0.0),
        ],
        60,
    );
    let mechanism = Mechanism::four_bar_benchmark();
    let mut sim = AngleDrivenSimulation::new(
        mechanism,
        ModelOptions {
            // The FMU's default level.
            level: ked_fmu::fmu::variables::DEFAULT_LEVEL,
            ..Default::default()
        },
    )
    .unwrap();
    let start = DriveInputs {
        crank: CrankMotion {
            angle: 0.0,
            speed: OMEGA,
            acceleration: 0.0,
        },
        ..Default::default()
    };
    let engine = direct(&mut sim, start, 60, true);
    assert_eq!(abi.len(), engine.len());
    for (k, (a, e)) in abi.iter().zip(&engine).enumerate() {
        assert_eq!(a, e, "after step {k}");
    }
    // The outputs move: bearing forces of thousands of newtons.
    let last = abi.last().unwrap();
    assert!(last.iter().any(|b| f64::from_bits(*b).abs() > 1e3));
}

#[test]
fn the_new_outputs_of_the_torque_driven_fmu_are_the_engines() {
    let abi = through_abi(
        Drive::Torque,
        &[("crank.speed0", OMEGA), ("drive.inertia", INERTIA)],
        &[("crank.torque", TORQUE)],
        60,
    );
    let mut mechanism = variant_mechanism(&Mechanism::four_bar_benchmark(), Drive::Torque);
    mechanism
        .inertias
        .iter_mut()
        .find(|i| i.name == "drive")
        .unwrap()
        .inertia = INERTIA;
    let mut sim = TorqueDrivenSimulation::new(
        mechanism,
        ModelOptions {
            // The FMU's default level.
            level: ked_fmu::fmu::variables::DEFAULT_LEVEL,
            ..Default::default()
        },
    )
    .unwrap();
    // The torque drive's crank inputs are its start (the slave passes them once).
    let start = DriveInputs {
        crank: CrankMotion {
            angle: 0.0,
            speed: OMEGA,
            acceleration: 0.0,
        },
        torque: TORQUE,
        torque_rate: 0.0,
    };
    let engine = direct(&mut sim, start, 60, false);
    assert_eq!(abi, engine);
}

/// The variables that were there before keep their value references: the new ones follow
/// `mesh.dofs`, the last of the older table, and the stability check and the integrator
/// parameters (the angle drive's first, the torque drive's later) follow the outputs.
#[test]
fn older_value_references_stay() {
    for drive in Drive::ALL {
        let md = export::description(
            &Mechanism::four_bar_benchmark(),
            drive,
            drive.model_identifier(),
        );
        let dofs = common::vr_in(&md, "mesh.dofs", VariableType::Integer);
        let first_new = real(&md, "rocker.midspan.shear_force");
        assert_eq!(first_new, dofs + 1);
        let newest: Vec<&str> = md
            .variables
            .iter()
            .skip_while(|v| v.name != "joint.D.reaction.y")
            .map(|v| v.name.as_str())
            .collect();
        let expected = [
            "joint.D.reaction.y",
            "init.stability_check",
            "solver.integrator",
            "solver.rho_inf",
        ];
        assert_eq!(newest, expected);
        // The angle-driven table's older references, as the committed XML of the branch point
        // gave them.
        if drive == Drive::Angle {
            for (name, vr) in [
                ("crank.angle", 0),
                ("crank.torque", 3),
                ("rocker.midspan.stress", 5),
            ] {
                assert_eq!(real(&md, name), vr, "{name}");
            }
            assert_eq!(dofs, 42);
        }
    }
}
