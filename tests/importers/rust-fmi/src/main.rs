//! Replays a scenario of FMI 2.0 Co-Simulation calls on a packaged FMU through rust-fmi (the
//! `fmi` crate) and prints the values the FMU answered, as JSON.
//!
//! Usage: `ked-rust-fmi-driver FMU SCENARIO.json` (JSON on standard output). The scenario:
//! real and integer parameters and start inputs set before initialization, then for each
//! step the inputs set at its communication point, `fmi2DoStep` and the outputs read after
//! it; at the end the directional derivatives of some outputs with respect to some inputs
//! (one column per input, a unit seed each, one output per call). Every call's status other than fmi2OK is an error (exit 1, the
//! call named). Numbers travel as JSON numbers, exact both ways (shortest round-trip form).

use std::collections::HashMap;
use std::process::ExitCode;

use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{CoSimulation, Common};
use fmi::traits::FmiImport;
use serde::{Deserialize, Serialize};

#[derive(Deserialize)]
struct Scenario {
    /// Real parameters (name, value) set after fmi2SetupExperiment.
    parameters: Vec<(String, f64)>,
    /// Integer parameters (name, value) set after the real ones.
    integer_parameters: Vec<(String, i32)>,
    /// Inputs set before fmi2EnterInitializationMode (name, value).
    start_inputs: Vec<(String, f64)>,
    /// The inputs each step sets.
    inputs: Vec<String>,
    /// The outputs read after each step.
    outputs: Vec<String>,
    /// Communication points: (t, h, the inputs' values at t).
    steps: Vec<(f64, f64, Vec<f64>)>,
    /// Directional derivatives at the end: unknowns (outputs) and knowns (inputs).
    unknowns: Vec<String>,
    knowns: Vec<String>,
}

#[derive(Serialize)]
struct Answers {
    /// The FMU's model identifier and GUID as rust-fmi read them.
    model_identifier: String,
    guid: String,
    /// One row of outputs per step.
    rows: Vec<Vec<f64>>,
    /// d unknowns / d knowns[k], one column per known.
    derivatives: Vec<Vec<f64>>,
}

fn run(fmu: &str, scenario: &Scenario) -> Result<Answers, String> {
    let import: Fmi2Import =
        fmi::import::from_path(fmu).map_err(|e| format!("importing {fmu}: {e}"))?;
    let description = import.model_description();
    let references: HashMap<&str, u32> = description
        .model_variables
        .variables
        .iter()
        .map(|v| (v.name.as_str(), v.value_reference))
        .collect();
    let refs = |names: &[String]| -> Result<Vec<u32>, String> {
        names
            .iter()
            .map(|n| {
                references
                    .get(n.as_str())
                    .copied()
                    .ok_or_else(|| format!("no variable {n} in the model description"))
            })
            .collect()
    };
    let model_identifier = description
        .co_simulation
        .as_ref()
        .map(|cs| cs.model_identifier.clone())
        .ok_or("the FMU declares no CoSimulation")?;
    let guid = description.guid.clone();
    let mut instance = import
        .instantiate_cs("rust-fmi", false, false)
        .map_err(|e| format!("fmi2Instantiate: {e}"))?;
    let call = |what: &str, r: Result<fmi::fmi2::Fmi2Res, fmi::fmi2::Fmi2Error>| match r {
        Ok(fmi::fmi2::Fmi2Res::OK) => Ok(()),
        Ok(other) => Err(format!("{what}: {other:?}")),
        Err(e) => Err(format!("{what}: {e}")),
    };
    let start = scenario.steps.first().map_or(0.0, |s| s.0);
    call(
        "fmi2SetupExperiment",
        instance.setup_experiment(None, start, None),
    )?;
    let (names, values): (Vec<String>, Vec<f64>) = scenario
        .parameters
        .iter()
        .chain(&scenario.start_inputs)
        .cloned()
        .unzip();
    call(
        "fmi2SetReal (parameters and start inputs)",
        instance.set_real(&refs(&names)?, &values),
    )?;
    let (names, values): (Vec<String>, Vec<i32>) =
        scenario.integer_parameters.iter().cloned().unzip();
    call(
        "fmi2SetInteger (parameters)",
        instance.set_integer(&refs(&names)?, &values),
    )?;
    call(
        "fmi2EnterInitializationMode",
        instance.enter_initialization_mode(),
    )?;
    call(
        "fmi2ExitInitializationMode",
        instance.exit_initialization_mode(),
    )?;
    let (inputs, outputs) = (refs(&scenario.inputs)?, refs(&scenario.outputs)?);
    let mut rows = Vec::with_capacity(scenario.steps.len());
    for (k, (t, h, values)) in scenario.steps.iter().enumerate() {
        if !inputs.is_empty() {
            call(
                &format!("fmi2SetReal (inputs) at step {k}"),
                instance.set_real(&inputs, values),
            )?;
        }
        call(
            &format!("fmi2DoStep({t}, {h}) at step {k}"),
            instance.do_step(*t, *h, true),
        )?;
        let mut row = vec![0.0; outputs.len()];
        call(
            &format!("fmi2GetReal at step {k}"),
            instance.get_real(&outputs, &mut row),
        )?;
        rows.push(row);
    }
    let (unknowns, knowns) = (refs(&scenario.unknowns)?, refs(&scenario.knowns)?);
    let mut derivatives = Vec::with_capacity(knowns.len());
    for known in &knowns {
        // One unknown per call: rust-fmi 0.8 asserts as many unknowns as knowns.
        let mut column = vec![0.0; unknowns.len()];
        for (unknown, value) in unknowns.iter().zip(&mut column) {
            call(
                "fmi2GetDirectionalDerivative",
                instance.get_directional_derivative(
                    &[*unknown],
                    &[*known],
                    &[1.0],
                    std::slice::from_mut(value),
                ),
            )?;
        }
        derivatives.push(column);
    }
    call("fmi2Terminate", instance.terminate())?;
    Ok(Answers {
        model_identifier,
        guid,
        rows,
        derivatives,
    })
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().collect();
    if args.len() != 3 {
        eprintln!("usage: {} FMU SCENARIO.json", args[0]);
        return ExitCode::from(2);
    }
    let scenario: Scenario = match std::fs::read_to_string(&args[2])
        .map_err(|e| e.to_string())
        .and_then(|text| serde_json::from_str(&text).map_err(|e| e.to_string()))
    {
        Ok(s) => s,
        Err(e) => {
            eprintln!("reading the scenario {}: {e}", args[2]);
            return ExitCode::from(2);
        }
    };
    match run(&args[1], &scenario) {
        Ok(answers) => {
            println!(
                "{}",
                serde_json::to_string(&answers).expect("numbers are finite")
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("{e}");
            ExitCode::FAILURE
        }
    }
}
