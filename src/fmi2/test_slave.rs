//! A small model behind the unit tests of the FMI layer: a damped mass-spring oscillator,
//! `m x'' + c x' + k x = F(t)`, with the variable shapes the layer must handle (an input,
//! outputs, fixed, tunable and calculated parameters, the independent variable, Integer,
//! Boolean and String variables). The label `"fail"`, `"fatal"` or `"panic"` makes
//! `do_step` fail that way. Compiled for the unit tests only.

use super::slave::*;
use std::path::Path;

pub const GUID: &str = "{6d1c3a2e-toy-oscillator-0001}";

fn unit(name: &str, base_unit: BaseUnit, display_units: Vec<DisplayUnit>) -> UnitDefinition {
    UnitDefinition {
        name: name.to_owned(),
        base_unit: BaseUnit {
            factor: 1.0,
            ..base_unit
        },
        display_units,
    }
}

#[allow(clippy::too_many_arguments)]
fn variable(
    name: &str,
    value_reference: u32,
    variable_type: VariableType,
    causality: Causality,
    variability: Variability,
    initial: Option<Initial>,
    start: Option<Start>,
    unit: Option<&str>,
    description: &str,
) -> Variable {
    Variable {
        name: name.to_owned(),
        value_reference,
        variable_type,
        causality,
        variability,
        initial,
        start,
        unit: unit.map(str::to_owned),
        display_unit: None,
        description: description.to_owned(),
        min: None,
        max: None,
    }
}

pub fn description() -> ModelDescription {
    use Causality as C;
    use Variability as V;
    use VariableType as T;
    let real = |name: &str,
                vr: u32,
                causality: Causality,
                variability: Variability,
                initial: Option<Initial>,
                start: Option<f64>,
                unit: &str,
                text: &str| {
        variable(
            name,
            vr,
            T::Real,
            causality,
            variability,
            initial,
            start.map(Start::Real),
            Some(unit),
            text,
        )
    };
    let mut position = real(
        "position",
        2,
        C::Output,
        V::Continuous,
        None,
        None,
        "m",
        "Position of the mass [m]",
    );
    position.display_unit = Some("mm".to_owned());
    ModelDescription {
        model_name: "Toy oscillator".to_owned(),
        model_identifier: "toy".to_owned(),
        guid: GUID.to_owned(),
        description: "Damped mass-spring oscillator for tests of the FMI layer".to_owned(),
        generation_tool: "ked-fmu tests".to_owned(),
        version: "1.0".to_owned(),
        unit_definitions: vec![
            unit(
                "N",
                BaseUnit {
                    kg: 1,
                    m: 1,
                    s: -2,
                    ..Default::default()
                },
                vec![],
            ),
            unit(
                "m",
                BaseUnit {
                    m: 1,
                    ..Default::default()
                },
                vec![DisplayUnit {
                    name: "mm".to_owned(),
                    factor: 1000.0,
                    offset: 0.0,
                }],
            ),
            unit(
                "m/s",
                BaseUnit {
                    m: 1,
                    s: -1,
                    ..Default::default()
                },
                vec![],
            ),
            unit(
                "kg",
                BaseUnit {
                    kg: 1,
                    ..Default::default()
                },
                vec![],
            ),
            unit(
                "N/m",
                BaseUnit {
                    kg: 1,
                    s: -2,
                    ..Default::default()
                },
                vec![],
            ),
            unit(
                "N.s/m",
                BaseUnit {
                    kg: 1,
                    s: -1,
                    ..Default::default()
                },
                vec![],
            ),
            unit(
                "rad/s",
                BaseUnit {
                    s: -1,
                    rad: 1,
                    ..Default::default()
                },
                vec![],
            ),
            unit(
                "s",
                BaseUnit {
                    s: 1,
                    ..Default::default()
                },
                vec![],
            ),
        ],
        variables: vec![
            real(
                "time",
                0,
                C::Independent,
                V::Continuous,
                None,
                None,
                "s",
                "Simulation time [s]",
            ),
            real(
                "force",
                1,
                C::Input,
                V::Continuous,
                None,
                Some(0.0),
                "N",
                "External force on the mass [N]",
            ),
            position,
            real(
                "velocity",
                3,
                C::Output,
                V::Continuous,
                None,
                None,
                "m/s",
                "Velocity of the mass [m/s]",
            ),
            real(
                "mass",
                4,
                C::Parameter,
                V::Fixed,
                None,
                Some(1.0),
                "kg",
                "Mass [kg]",
            ),
            real(
                "stiffness",
                5,
                C::Parameter,
                V::Fixed,
                None,
                Some(100.0),
                "N/m",
                "Spring stiffness [N/m]",
            ),
            real(
                "damping",
                6,
                C::Parameter,
                V::Tunable,
                None,
                Some(0.5),
                "N.s/m",
                "Viscous damping [N.s/m]",
            ),
            real(
                "initialPosition",
                7,
                C::Parameter,
                V::Fixed,
                None,
                Some(0.01),
                "m",
                "Position at the start time [m]",
            ),
            real(
                "naturalFrequency",
                8,
                C::CalculatedParameter,
                V::Fixed,
                None,
                None,
                "rad/s",
                "Undamped natural frequency sqrt(k/m) [rad/s]",
            ),
            variable(
                "substeps",
                0,
                T::Integer,
                C::Parameter,
                V::Fixed,
                None,
                Some(Start::Integer(10)),
                None,
                "Integration substeps per communication step",
            ),
            variable(
                "stepCount",
                1,
                T::Integer,
                C::Output,
                V::Discrete,
                Some(Initial::Exact),
                Some(Start::Integer(0)),
                None,
                "Number of communication steps taken",
            ),
            variable(
                "dampingEnabled",
                0,
                T::Boolean,
                C::Parameter,
                V::Tunable,
                None,
                Some(Start::Boolean(true)),
                None,
                "Whether the damper acts",
            ),
            variable(
                "label",
                0,
                T::String,
                C::Parameter,
                V::Fixed,
                None,
                Some(Start::String("oscillator".to_owned())),
                None,
                "label <with> \"markup\" & more",
            ),
        ],
        default_experiment: DefaultExperiment {
            start_time: 0.0,
            stop_time: 2.0,
            tolerance: 1e-6,
            step_size: 0.01,
        },
        capabilities: Capabilities {
            can_handle_variable_communication_step_size: true,
            can_interpolate_inputs: true,
            max_output_derivative_order: 1,
            can_get_and_set_fmu_state: true,
            can_serialize_fmu_state: true,
            provides_directional_derivative: false,
        },
        output_dependencies: Default::default(),
    }
}

#[derive(Debug, Clone, PartialEq)]
struct State {
    time: f64,
    force: f64,
    force_rate: f64,
    position: f64,
    velocity: f64,
    mass: f64,
    stiffness: f64,
    damping: f64,
    initial_position: f64,
    substeps: i32,
    step_count: i32,
    damping_enabled: bool,
    label: String,
}

impl State {
    fn start() -> State {
        State {
            time: 0.0,
            force: 0.0,
            force_rate: 0.0,
            position: 0.01,
            velocity: 0.0,
            mass: 1.0,
            stiffness: 100.0,
            damping: 0.5,
            initial_position: 0.01,
            substeps: 10,
            step_count: 0,
            damping_enabled: true,
            label: "oscillator".to_owned(),
        }
    }

    fn acceleration(&self, force: f64) -> f64 {
        let damping = if self.damping_enabled {
            self.damping
        } else {
            0.0
        };
        (force - damping * self.velocity - self.stiffness * self.position) / self.mass
    }
}

pub struct Oscillator {
    description: ModelDescription,
    state: State,
}

impl Oscillator {
    pub fn new() -> Oscillator {
        Oscillator::with_description(description())
    }

    /// The oscillator behind another (for example a deliberately broken) table.
    pub fn with_description(description: ModelDescription) -> Oscillator {
        Oscillator {
            description,
            state: State::start(),
        }
    }
}

/// The [`SlaveFactory`] of the test model: checks the GUID and that `resources` exists.
pub fn create(guid: &str, resources: Option<&Path>) -> Result<Box<dyn Slave>, SlaveError> {
    if guid != GUID {
        return Err(SlaveError::error(format!(
            "GUID mismatch: the FMU was built with {GUID:?} but {guid:?} was requested"
        )));
    }
    match resources {
        None => Err(SlaveError::error(
            "the resources folder is missing (no fmuResourceLocation)",
        )),
        Some(path) if !path.is_dir() => Err(SlaveError::error(format!(
            "the resources folder {} does not exist",
            path.display()
        ))),
        Some(_) => Ok(Box::new(Oscillator::new())),
    }
}

fn unknown(vr: u32) -> SlaveError {
    SlaveError::error(format!("no such value reference {vr}"))
}

impl Slave for Oscillator {
    fn description(&self) -> &ModelDescription {
        &self.description
    }

    fn get_real(&self, vr: u32) -> Result<f64, SlaveError> {
        let s = &self.state;
        Ok(match vr {
            0 => s.time,
            1 => s.force,
            2 => s.position,
            3 => s.velocity,
            4 => s.mass,
            5 => s.stiffness,
            6 => s.damping,
            7 => s.initial_position,
            8 => (s.stiffness / s.mass).sqrt(),
            _ => return Err(unknown(vr)),
        })
    }

    fn set_real(&mut self, vr: u32, value: f64) -> Result<(), SlaveError> {
        let s = &mut self.state;
        match vr {
            1 => {
                s.force = value;
                s.force_rate = 0.0;
            }
            4 if value <= 0.0 => {
                return Err(SlaveError::error(format!("mass must be > 0, got {value}")));
            }
            4 => s.mass = value,
            5 => s.stiffness = value,
            6 => s.damping = value,
            7 => {
                s.initial_position = value;
                s.position = value;
            }
            _ => return Err(unknown(vr)),
        }
        Ok(())
    }

    fn get_integer(&self, vr: u32) -> Result<i32, SlaveError> {
        match vr {
            0 => Ok(self.state.substeps),
            1 => Ok(self.state.step_count),
            _ => Err(unknown(vr)),
        }
    }

    fn set_integer(&mut self, vr: u32, value: i32) -> Result<(), SlaveError> {
        match vr {
            0 if value >= 1 => {
                self.state.substeps = value;
                Ok(())
            }
            0 => Err(SlaveError::error(format!(
                "substeps must be >= 1, got {value}"
            ))),
            _ => Err(unknown(vr)),
        }
    }

    fn get_boolean(&self, vr: u32) -> Result<bool, SlaveError> {
        match vr {
            0 => Ok(self.state.damping_enabled),
            _ => Err(unknown(vr)),
        }
    }

    fn set_boolean(&mut self, vr: u32, value: bool) -> Result<(), SlaveError> {
        match vr {
            0 => {
                self.state.damping_enabled = value;
                Ok(())
            }
            _ => Err(unknown(vr)),
        }
    }

    fn get_string(&self, vr: u32) -> Result<String, SlaveError> {
        match vr {
            0 => Ok(self.state.label.clone()),
            _ => Err(unknown(vr)),
        }
    }

    fn set_string(&mut self, vr: u32, value: &str) -> Result<(), SlaveError> {
        match vr {
            0 => {
                self.state.label = value.to_owned();
                Ok(())
            }
            _ => Err(unknown(vr)),
        }
    }

    fn set_real_input_derivative(
        &mut self,
        vr: u32,
        order: i32,
        value: f64,
    ) -> Result<(), SlaveError> {
        match (vr, order) {
            (1, 1) => {
                self.state.force_rate = value;
                Ok(())
            }
            _ => Err(SlaveError::error(format!(
                "no input derivative of order {order} for vr {vr}"
            ))),
        }
    }

    fn get_real_output_derivative(&self, vr: u32, order: i32) -> Result<f64, SlaveError> {
        match (vr, order) {
            (2, 1) => Ok(self.state.velocity),
            (3, 1) => Ok(self.state.acceleration(self.state.force)),
            _ => Err(SlaveError::error(format!(
                "no output derivative of order {order} for vr {vr}"
            ))),
        }
    }

    fn setup_experiment(
        &mut self,
        start_time: f64,
        _stop_time: Option<f64>,
    ) -> Result<(), SlaveError> {
        self.state.time = start_time;
        Ok(())
    }

    fn exit_initialization(&mut self) -> Result<Vec<String>, SlaveError> {
        self.state.position = self.state.initial_position;
        self.state.velocity = 0.0;
        Ok(vec![format!(
            "initial state: position {} m, velocity 0 m/s",
            self.state.position
        )])
    }

    fn do_step(&mut self, current_time: f64, step: f64) -> Result<(), SlaveError> {
        match self.state.label.as_str() {
            "fail" => return Err(SlaveError::error("the step failed (label \"fail\")")),
            "fatal" => {
                return Err(SlaveError::Fatal(
                    "the model is corrupted (label \"fatal\")".to_owned(),
                ));
            }
            "panic" => panic!("the model panicked (label \"panic\")"),
            _ => {}
        }
        let s = &mut self.state;
        let substep = step / f64::from(s.substeps);
        for i in 0..s.substeps {
            let force = s.force + s.force_rate * (f64::from(i) * substep);
            let acceleration = s.acceleration(force);
            s.velocity += acceleration * substep;
            s.position += s.velocity * substep;
        }
        s.force += s.force_rate * step;
        s.time = current_time + step;
        s.step_count += 1;
        Ok(())
    }

    fn reset(&mut self) -> Result<(), SlaveError> {
        self.state = State::start();
        Ok(())
    }

    fn snapshot(&self) -> Vec<u8> {
        let s = &self.state;
        let mut out = Vec::new();
        for value in [
            s.time,
            s.force,
            s.force_rate,
            s.position,
            s.velocity,
            s.mass,
            s.stiffness,
            s.damping,
            s.initial_position,
        ] {
            out.extend_from_slice(&value.to_bits().to_le_bytes());
        }
        out.extend_from_slice(&s.substeps.to_le_bytes());
        out.extend_from_slice(&s.step_count.to_le_bytes());
        out.push(u8::from(s.damping_enabled));
        out.extend_from_slice(s.label.as_bytes());
        out
    }

    fn restore(&mut self, bytes: &[u8]) -> Result<(), SlaveError> {
        const FIXED: usize = 9 * 8 + 4 + 4 + 1;
        if bytes.len() < FIXED {
            return Err(SlaveError::error(format!(
                "a snapshot has at least {FIXED} bytes, got {}",
                bytes.len()
            )));
        }
        let real = |i: usize| {
            let mut word = [0; 8];
            word.copy_from_slice(&bytes[8 * i..8 * i + 8]);
            f64::from_bits(u64::from_le_bytes(word))
        };
        let integer = |at: usize| {
            let mut word = [0; 4];
            word.copy_from_slice(&bytes[at..at + 4]);
            i32::from_le_bytes(word)
        };
        let label = String::from_utf8(bytes[FIXED..].to_vec())
            .map_err(|_| SlaveError::error("the label in the snapshot is not UTF-8"))?;
        self.state = State {
            time: real(0),
            force: real(1),
            force_rate: real(2),
            position: real(3),
            velocity: real(4),
            mass: real(5),
            stiffness: real(6),
            damping: real(7),
            initial_position: real(8),
            substeps: integer(72),
            step_count: integer(76),
            damping_enabled: bytes[80] != 0,
            label,
        };
        Ok(())
    }
}
