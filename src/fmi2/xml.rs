//! `modelDescription.xml` from a [`ModelDescription`], and the standard's rules on the
//! variable table ([`check_description`]).
//!
//! The variable table is the single source of the getters and setters of the FMI layer and of
//! the XML written here, so the XML cannot disagree with what the binary does.
//!
//! Rules enforced (FMI 2.0.4, sections 2.2.7 and 2.2.8):
//!
//! ```text
//!                 parameter  calculatedParameter  input  output  local  independent
//!  constant          -              -               -     (A)     (A)       -
//!  fixed            (A)            (B)              -      -      (B)       -
//!  tunable          (A)            (B)              -      -      (B)       -
//!  discrete          -              -              (D)    (C)     (C)       -
//!  continuous        -              -              (D)    (C)     (C)      (E)
//!
//!  (A) initial = exact (default)              (B) initial = approx | calculated (default)
//!  (C) initial = exact | approx | calculated (default calculated)
//!  (D) no initial attribute, start required   (E) no initial attribute, no start, Real only
//! ```
//!
//! A start value is required when the (effective) initial is exact or approx, or the causality
//! is input; it is forbidden when initial is calculated or the causality is independent. Only
//! Real variables may be continuous, and only Real variables carry units.
//! `ModelStructure/InitialUnknowns` lists, in index order, the outputs whose initial is approx
//! or calculated and all calculated parameters (a Co-Simulation FMU without exposed states).

use std::collections::{HashMap, HashSet};
use std::fmt::Write as _;

use super::logging::LogCategory;
use super::slave::{
    BaseUnit, Causality, Initial, ModelDescription, Start, Variability, Variable, VariableType,
};

/// The XML spelling of a causality.
pub fn causality_name(causality: Causality) -> &'static str {
    match causality {
        Causality::Parameter => "parameter",
        Causality::CalculatedParameter => "calculatedParameter",
        Causality::Input => "input",
        Causality::Output => "output",
        Causality::Local => "local",
        Causality::Independent => "independent",
    }
}

/// The XML spelling of a variability.
pub fn variability_name(variability: Variability) -> &'static str {
    match variability {
        Variability::Constant => "constant",
        Variability::Fixed => "fixed",
        Variability::Tunable => "tunable",
        Variability::Discrete => "discrete",
        Variability::Continuous => "continuous",
    }
}

/// The XML spelling of an initial attribute.
pub fn initial_name(initial: Initial) -> &'static str {
    match initial {
        Initial::Exact => "exact",
        Initial::Approx => "approx",
        Initial::Calculated => "calculated",
    }
}

/// The element name of a variable type (`Real`, `Integer`, ...).
pub fn type_name(variable_type: VariableType) -> &'static str {
    match variable_type {
        VariableType::Real => "Real",
        VariableType::Integer => "Integer",
        VariableType::Boolean => "Boolean",
        VariableType::String => "String",
    }
}

/// The `initial` values the standard allows for a causality/variability combination, the
/// default first; empty where the attribute is not allowed (input, independent) and `None`
/// where the combination itself is not allowed.
pub fn allowed_initials(
    causality: Causality,
    variability: Variability,
) -> Option<&'static [Initial]> {
    use Causality as C;
    use Initial::{Approx, Calculated, Exact};
    use Variability as V;
    const A: &[Initial] = &[Exact];
    const B: &[Initial] = &[Calculated, Approx];
    const C_: &[Initial] = &[Calculated, Exact, Approx];
    const NONE: &[Initial] = &[];
    match (variability, causality) {
        (V::Constant, C::Output | C::Local) => Some(A),
        (V::Fixed | V::Tunable, C::Parameter) => Some(A),
        (V::Fixed | V::Tunable, C::CalculatedParameter | C::Local) => Some(B),
        (V::Discrete | V::Continuous, C::Input) => Some(NONE),
        (V::Discrete | V::Continuous, C::Output | C::Local) => Some(C_),
        (V::Continuous, C::Independent) => Some(NONE),
        _ => None,
    }
}

/// The initial value of a variable that applies: its own, or the standard's default; `None`
/// for inputs and the independent variable (no initial attribute) and for forbidden
/// combinations.
pub fn effective_initial(variable: &Variable) -> Option<Initial> {
    let allowed = allowed_initials(variable.causality, variable.variability)?;
    variable.initial.or_else(|| allowed.first().copied())
}

/// Whether the standard requires a start value for this variable.
pub fn start_required(variable: &Variable) -> bool {
    variable.causality == Causality::Input
        || matches!(
            effective_initial(variable),
            Some(Initial::Exact | Initial::Approx)
        )
}

/// 1-based indices (into `ModelVariables`) of the outputs, for `ModelStructure/Outputs`.
pub fn output_indices(md: &ModelDescription) -> Vec<usize> {
    md.variables
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output)
        .map(|(i, _)| i + 1)
        .collect()
}

/// 1-based indices of `ModelStructure/InitialUnknowns`: outputs with initial approx or
/// calculated, and calculated parameters, in index order.
pub fn initial_unknown_indices(md: &ModelDescription) -> Vec<usize> {
    md.variables
        .iter()
        .enumerate()
        .filter(|(_, v)| match v.causality {
            Causality::Output => matches!(
                effective_initial(v),
                Some(Initial::Approx | Initial::Calculated)
            ),
            Causality::CalculatedParameter => true,
            _ => false,
        })
        .map(|(i, _)| i + 1)
        .collect()
}

/// An `xs:double` that reads back to the same `f64`: the shortest round-trip representation
/// (`0.1`, `1e-7`, `1.0`), and the schema's `INF`, `-INF`, `NaN` for non-finite values (which
/// [`check_description`] rejects in a table).
pub fn format_real(value: f64) -> String {
    if value.is_nan() {
        "NaN".to_owned()
    } else if value.is_infinite() {
        if value > 0.0 { "INF" } else { "-INF" }.to_owned()
    } else {
        format!("{value:?}")
    }
}

/// Escapes text for an XML attribute value in double quotes. Characters XML 1.0 cannot carry
/// (control characters other than tab, line feed and carriage return) become U+FFFD; tab, line
/// feed and carriage return are written as character references so that attribute-value
/// normalisation keeps them.
pub fn escape_attribute(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\t' => out.push_str("&#9;"),
            '\n' => out.push_str("&#10;"),
            '\r' => out.push_str("&#13;"),
            c if (c as u32) < 0x20 || c == '\u{FFFE}' || c == '\u{FFFF}' => out.push('\u{FFFD}'),
            c => out.push(c),
        }
    }
    out
}

fn boolean(value: bool) -> &'static str {
    if value { "true" } else { "false" }
}

/// Writes ` name="value"` with the value escaped.
fn attribute(out: &mut String, name: &str, value: &str) {
    let _ = write!(out, " {name}=\"{}\"", escape_attribute(value));
}

fn base_unit_attributes(out: &mut String, base: &BaseUnit) {
    for (name, exponent) in [
        ("kg", base.kg),
        ("m", base.m),
        ("s", base.s),
        ("A", base.a),
        ("K", base.k),
        ("mol", base.mol),
        ("cd", base.cd),
        ("rad", base.rad),
    ] {
        if exponent != 0 {
            attribute(out, name, &exponent.to_string());
        }
    }
    if base.factor != 1.0 {
        attribute(out, "factor", &format_real(base.factor));
    }
    if base.offset != 0.0 {
        attribute(out, "offset", &format_real(base.offset));
    }
}

/// The complete `modelDescription.xml` (UTF-8, FMI 2.0 Co-Simulation). Deterministic: the same
/// description always gives the same bytes (no generation date is written). The description
/// is expected to pass [`check_description`]; this function writes what it is given.
pub fn model_description_xml(md: &ModelDescription) -> String {
    let mut out = String::new();
    out.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    out.push_str("<fmiModelDescription");
    attribute(&mut out, "fmiVersion", "2.0");
    attribute(&mut out, "modelName", &md.model_name);
    attribute(&mut out, "guid", &md.guid);
    if !md.description.is_empty() {
        attribute(&mut out, "description", &md.description);
    }
    if !md.version.is_empty() {
        attribute(&mut out, "version", &md.version);
    }
    if !md.generation_tool.is_empty() {
        attribute(&mut out, "generationTool", &md.generation_tool);
    }
    attribute(&mut out, "variableNamingConvention", "structured");
    attribute(&mut out, "numberOfEventIndicators", "0");
    out.push_str(">\n");

    let caps = &md.capabilities;
    out.push_str("  <CoSimulation");
    attribute(&mut out, "modelIdentifier", &md.model_identifier);
    attribute(&mut out, "needsExecutionTool", "false");
    attribute(
        &mut out,
        "canHandleVariableCommunicationStepSize",
        boolean(caps.can_handle_variable_communication_step_size),
    );
    attribute(
        &mut out,
        "canInterpolateInputs",
        boolean(caps.can_interpolate_inputs),
    );
    attribute(
        &mut out,
        "maxOutputDerivativeOrder",
        &caps.max_output_derivative_order.to_string(),
    );
    attribute(&mut out, "canRunAsynchronuously", "false");
    attribute(&mut out, "canBeInstantiatedOnlyOncePerProcess", "false");
    attribute(&mut out, "canNotUseMemoryManagementFunctions", "true");
    attribute(
        &mut out,
        "canGetAndSetFMUstate",
        boolean(caps.can_get_and_set_fmu_state),
    );
    attribute(
        &mut out,
        "canSerializeFMUstate",
        boolean(caps.can_serialize_fmu_state),
    );
    attribute(
        &mut out,
        "providesDirectionalDerivative",
        boolean(caps.provides_directional_derivative),
    );
    out.push_str("/>\n");

    if !md.unit_definitions.is_empty() {
        out.push_str("  <UnitDefinitions>\n");
        for unit in &md.unit_definitions {
            out.push_str("    <Unit");
            attribute(&mut out, "name", &unit.name);
            out.push_str(">\n      <BaseUnit");
            base_unit_attributes(&mut out, &unit.base_unit);
            out.push_str("/>\n");
            for display in &unit.display_units {
                out.push_str("      <DisplayUnit");
                attribute(&mut out, "name", &display.name);
                if display.factor != 1.0 {
                    attribute(&mut out, "factor", &format_real(display.factor));
                }
                if display.offset != 0.0 {
                    attribute(&mut out, "offset", &format_real(display.offset));
                }
                out.push_str("/>\n");
            }
            out.push_str("    </Unit>\n");
        }
        out.push_str("  </UnitDefinitions>\n");
    }

    out.push_str("  <LogCategories>\n");
    for category in LogCategory::ALL {
        out.push_str("    <Category");
        attribute(&mut out, "name", category.name());
        attribute(&mut out, "description", category.description());
        out.push_str("/>\n");
    }
    out.push_str("  </LogCategories>\n");

    let experiment = &md.default_experiment;
    out.push_str("  <DefaultExperiment");
    attribute(&mut out, "startTime", &format_real(experiment.start_time));
    attribute(&mut out, "stopTime", &format_real(experiment.stop_time));
    attribute(&mut out, "tolerance", &format_real(experiment.tolerance));
    attribute(&mut out, "stepSize", &format_real(experiment.step_size));
    out.push_str("/>\n");

    out.push_str("  <ModelVariables>\n");
    for (index, variable) in md.variables.iter().enumerate() {
        let _ = writeln!(out, "    <!-- {} -->", index + 1);
        out.push_str("    <ScalarVariable");
        attribute(&mut out, "name", &variable.name);
        attribute(
            &mut out,
            "valueReference",
            &variable.value_reference.to_string(),
        );
        if !variable.description.is_empty() {
            attribute(&mut out, "description", &variable.description);
        }
        attribute(&mut out, "causality", causality_name(variable.causality));
        attribute(
            &mut out,
            "variability",
            variability_name(variable.variability),
        );
        if let Some(initial) = variable.initial {
            attribute(&mut out, "initial", initial_name(initial));
        }
        out.push_str(">\n      <");
        out.push_str(type_name(variable.variable_type));
        if variable.variable_type == VariableType::Real {
            if let Some(unit) = &variable.unit {
                attribute(&mut out, "unit", unit);
            }
            if let Some(display_unit) = &variable.display_unit {
                attribute(&mut out, "displayUnit", display_unit);
            }
        }
        for (name, bound) in [("min", variable.min), ("max", variable.max)] {
            match (bound, variable.variable_type) {
                (Some(value), VariableType::Real) => {
                    attribute(&mut out, name, &format_real(value));
                }
                (Some(value), VariableType::Integer) => {
                    attribute(&mut out, name, &(value as i64).to_string());
                }
                _ => {}
            }
        }
        match &variable.start {
            Some(Start::Real(value)) => attribute(&mut out, "start", &format_real(*value)),
            Some(Start::Integer(value)) => attribute(&mut out, "start", &value.to_string()),
            Some(Start::Boolean(value)) => attribute(&mut out, "start", boolean(*value)),
            Some(Start::String(value)) => attribute(&mut out, "start", value),
            None => {}
        }
        out.push_str("/>\n    </ScalarVariable>\n");
    }
    out.push_str("  </ModelVariables>\n");

    out.push_str("  <ModelStructure>\n");
    // 1-based indices of the variables by value reference (Reals: the inputs and outputs).
    let index_of: HashMap<u32, usize> = md
        .variables
        .iter()
        .enumerate()
        .filter(|(_, v)| v.variable_type == VariableType::Real)
        .map(|(i, v)| (v.value_reference, i + 1))
        .collect();
    for (element, indices, with_dependencies) in [
        ("Outputs", output_indices(md), true),
        ("InitialUnknowns", initial_unknown_indices(md), false),
    ] {
        if indices.is_empty() {
            continue;
        }
        let _ = writeln!(out, "    <{element}>");
        for index in indices {
            let variable = &md.variables[index - 1];
            let dependencies = with_dependencies
                .then(|| md.output_dependencies.get(&variable.name))
                .flatten();
            match dependencies {
                // Initial unknowns depend on every known of the initialization (the
                // inputs and the exact parameters): no attribute.
                None => {
                    let _ = writeln!(out, "      <Unknown index=\"{index}\"/>");
                }
                Some(inputs) => {
                    let list: Vec<String> = inputs
                        .iter()
                        .filter_map(|vr| index_of.get(vr).map(usize::to_string))
                        .collect();
                    let kinds = if list.is_empty() {
                        String::new()
                    } else {
                        let kinds = vec!["dependent"; list.len()].join(" ");
                        format!(" dependenciesKind=\"{kinds}\"")
                    };
                    let _ = writeln!(
                        out,
                        "      <Unknown index=\"{index}\" dependencies=\"{}\"{kinds}/>",
                        list.join(" ")
                    );
                }
            }
        }
        let _ = writeln!(out, "    </{element}>");
    }
    out.push_str("  </ModelStructure>\n");
    out.push_str("</fmiModelDescription>\n");
    out
}

/// Whether `name` follows `variableNamingConvention="structured"` (FMI 2.0.4, 2.2.9):
/// `a.b[1,2].c`, quoted names `'a b'`, and `der(x)` / `der(x,2)`.
pub fn is_structured_name(name: &str) -> bool {
    let bytes = name.as_bytes();
    if let Some(inner) = name.strip_prefix("der(").and_then(|s| s.strip_suffix(')')) {
        let inner = inner.as_bytes();
        return match parse_identifier(inner) {
            Some(length) => match &inner[length..] {
                [] => true,
                [b',', order @ ..] => !order.is_empty() && order.iter().all(u8::is_ascii_digit),
                _ => false,
            },
            None => false,
        };
    }
    parse_identifier(bytes) == Some(bytes.len())
}

/// Parses `identifier` from the start of `s`; returns the number of bytes consumed.
fn parse_identifier(s: &[u8]) -> Option<usize> {
    let mut position = 0;
    loop {
        position += parse_bname(&s[position..])?;
        if s.get(position) == Some(&b'[') {
            position += parse_array_indices(&s[position..])?;
        }
        if s.get(position) == Some(&b'.') {
            position += 1;
        } else {
            return Some(position);
        }
    }
}

fn is_nondigit(b: u8) -> bool {
    b == b'_' || b.is_ascii_alphabetic()
}

fn parse_bname(s: &[u8]) -> Option<usize> {
    match s.first()? {
        b'\'' => {
            let mut position = 1;
            let mut count = 0;
            loop {
                match *s.get(position)? {
                    b'\'' if count > 0 => return Some(position + 1),
                    b'\\' => {
                        if !matches!(
                            s.get(position + 1)?,
                            b'\''
                                | b'"'
                                | b'?'
                                | b'\\'
                                | b'a'
                                | b'b'
                                | b'f'
                                | b'n'
                                | b'r'
                                | b't'
                                | b'v'
                        ) {
                            return None;
                        }
                        position += 2;
                    }
                    b if b.is_ascii_alphanumeric()
                        || b"_!#$%&()*+,-./:;<>=?@[]^{}|~ ".contains(&b) =>
                    {
                        position += 1;
                    }
                    _ => return None,
                }
                count += 1;
            }
        }
        &b if is_nondigit(b) => Some(
            1 + s[1..]
                .iter()
                .take_while(|&&b| is_nondigit(b) || b.is_ascii_digit())
                .count(),
        ),
        _ => None,
    }
}

fn parse_array_indices(s: &[u8]) -> Option<usize> {
    let mut position = 1;
    loop {
        let digits = s[position..]
            .iter()
            .take_while(|b| b.is_ascii_digit())
            .count();
        if digits == 0 {
            return None;
        }
        position += digits;
        match s.get(position)? {
            b',' => position += 1,
            b']' => return Some(position + 1),
            _ => return None,
        }
    }
}

/// Whether `name` is a C identifier (the model identifier names the shared library and, for
/// source FMUs, prefixes the C functions).
fn is_c_identifier(name: &str) -> bool {
    let mut bytes = name.bytes();
    matches!(bytes.next(), Some(b) if is_nondigit(b))
        && bytes.all(|b| is_nondigit(b) || b.is_ascii_digit())
}

fn start_type(start: &Start) -> VariableType {
    match start {
        Start::Real(_) => VariableType::Real,
        Start::Integer(_) => VariableType::Integer,
        Start::Boolean(_) => VariableType::Boolean,
        Start::String(_) => VariableType::String,
    }
}

/// Checks a model description against the standard's rules (see the module documentation):
/// unique names and value references (per type), allowed causality/variability/initial
/// combinations, start values present where required and absent where forbidden, units and
/// display units defined, a valid default experiment and capability flags. Returns every
/// problem found, separated by `"; "`.
pub fn check_description(md: &ModelDescription) -> Result<(), String> {
    let mut problems: Vec<String> = Vec::new();

    if md.model_name.trim().is_empty() {
        problems.push("modelName is empty".to_owned());
    }
    if !is_c_identifier(&md.model_identifier) {
        problems.push(format!(
            "modelIdentifier \"{}\" is not a C identifier",
            md.model_identifier
        ));
    }
    if md.guid.trim().is_empty() {
        problems.push("guid is empty".to_owned());
    }

    let mut units: HashMap<&str, HashSet<&str>> = HashMap::new();
    for unit in &md.unit_definitions {
        if unit.name.is_empty() {
            problems.push("a unit has an empty name".to_owned());
        }
        let base = &unit.base_unit;
        if !base.factor.is_finite() || base.factor == 0.0 {
            problems.push(format!(
                "unit \"{}\": BaseUnit factor {} must be finite and non-zero (1 for SI units)",
                unit.name,
                format_real(base.factor)
            ));
        }
        if !base.offset.is_finite() {
            problems.push(format!(
                "unit \"{}\": BaseUnit offset {} must be finite",
                unit.name,
                format_real(base.offset)
            ));
        }
        let mut display_names = HashSet::new();
        for display in &unit.display_units {
            if display.name.is_empty() {
                problems.push(format!(
                    "unit \"{}\": a display unit has an empty name",
                    unit.name
                ));
            }
            if !display_names.insert(display.name.as_str()) {
                problems.push(format!(
                    "unit \"{}\": display unit \"{}\" is defined twice",
                    unit.name, display.name
                ));
            }
            if !display.factor.is_finite() || display.factor == 0.0 || !display.offset.is_finite() {
                problems.push(format!(
                    "unit \"{}\": display unit \"{}\" needs a finite non-zero factor and a finite offset",
                    unit.name, display.name
                ));
            }
        }
        if units.insert(unit.name.as_str(), display_names).is_some() {
            problems.push(format!("unit \"{}\" is defined twice", unit.name));
        }
    }

    let experiment = &md.default_experiment;
    if !experiment.start_time.is_finite()
        || !experiment.stop_time.is_finite()
        || experiment.stop_time <= experiment.start_time
    {
        problems.push(format!(
            "DefaultExperiment: startTime {} and stopTime {} must be finite with stopTime > startTime",
            format_real(experiment.start_time),
            format_real(experiment.stop_time)
        ));
    }
    if !(experiment.tolerance.is_finite() && experiment.tolerance > 0.0) {
        problems.push(format!(
            "DefaultExperiment: tolerance {} must be finite and > 0",
            format_real(experiment.tolerance)
        ));
    }
    if !(experiment.step_size.is_finite() && experiment.step_size > 0.0) {
        problems.push(format!(
            "DefaultExperiment: stepSize {} must be finite and > 0",
            format_real(experiment.step_size)
        ));
    }
    if md.capabilities.can_serialize_fmu_state && !md.capabilities.can_get_and_set_fmu_state {
        problems.push("canSerializeFMUstate requires canGetAndSetFMUstate".to_owned());
    }

    let mut names = HashSet::new();
    let mut references: HashMap<(&'static str, u32), &str> = HashMap::new();
    let mut independents = 0;
    for variable in &md.variables {
        let name = variable.name.as_str();
        let what = || {
            format!(
                "variable \"{name}\" ({} vr {})",
                type_name(variable.variable_type),
                variable.value_reference
            )
        };
        if !is_structured_name(name) {
            problems.push(format!(
                "{}: the name is not a structured name (FMI 2.0 section 2.2.9)",
                what()
            ));
        }
        if !names.insert(name) {
            problems.push(format!("{}: the name is not unique", what()));
        }
        if (variable.min.is_some() || variable.max.is_some())
            && !matches!(
                variable.variable_type,
                VariableType::Real | VariableType::Integer
            )
        {
            problems.push(format!("{}: only Real and Integer have min/max", what()));
        }
        let start = match variable.start {
            Some(Start::Real(v)) => Some(v),
            Some(Start::Integer(v)) => Some(f64::from(v)),
            _ => None,
        };
        let lower = variable.min.unwrap_or(f64::NEG_INFINITY);
        let upper = variable.max.unwrap_or(f64::INFINITY);
        if lower.is_nan() || upper.is_nan() || lower > upper {
            problems.push(format!("{}: min {lower} > max {upper}", what()));
        } else if let Some(start) = start
            && !(lower..=upper).contains(&start)
        {
            problems.push(format!(
                "{}: start {start} outside [min {lower}, max {upper}]",
                what()
            ));
        }
        let key = (type_name(variable.variable_type), variable.value_reference);
        if let Some(other) = references.insert(key, name) {
            problems.push(format!(
                "{}: the value reference is also used by \"{other}\"",
                what()
            ));
        }

        let causality = causality_name(variable.causality);
        let variability = variability_name(variable.variability);
        let Some(allowed) = allowed_initials(variable.causality, variable.variability) else {
            problems.push(format!(
                "{}: causality {causality} with variability {variability} is not allowed",
                what()
            ));
            continue;
        };
        if variable.variability == Variability::Continuous
            && variable.variable_type != VariableType::Real
        {
            problems.push(format!(
                "{}: only Real variables may have variability continuous",
                what()
            ));
        }
        if variable.causality == Causality::Independent {
            independents += 1;
            if variable.variable_type != VariableType::Real {
                problems.push(format!("{}: the independent variable must be Real", what()));
            }
        }
        if let Some(initial) = variable.initial {
            if allowed.is_empty() {
                problems.push(format!(
                    "{}: causality {causality} does not allow an initial attribute",
                    what()
                ));
            } else if !allowed.contains(&initial) {
                problems.push(format!(
                    "{}: initial {} is not allowed with causality {causality} and variability {variability}",
                    what(),
                    initial_name(initial)
                ));
            }
        }
        let initial = effective_initial(variable);
        match &variable.start {
            None if start_required(variable) => problems.push(format!(
                "{}: a start value is required (causality {causality}, initial {})",
                what(),
                initial.map_or("none", initial_name)
            )),
            Some(_) if variable.causality == Causality::Independent => problems.push(format!(
                "{}: the independent variable must not have a start value",
                what()
            )),
            Some(_) if initial == Some(Initial::Calculated) => problems.push(format!(
                "{}: initial calculated forbids a start value",
                what()
            )),
            Some(start) if start_type(start) != variable.variable_type => problems.push(format!(
                "{}: the start value is of type {}",
                what(),
                type_name(start_type(start))
            )),
            Some(Start::Real(value)) if !value.is_finite() => problems.push(format!(
                "{}: start value {} is not finite",
                what(),
                format_real(*value)
            )),
            _ => {}
        }
        if variable.variable_type != VariableType::Real
            && (variable.unit.is_some() || variable.display_unit.is_some())
        {
            problems.push(format!("{}: only Real variables have units", what()));
        }
        match (&variable.unit, &variable.display_unit) {
            (Some(unit), display) => match units.get(unit.as_str()) {
                None => problems.push(format!(
                    "{}: unit \"{unit}\" is not in UnitDefinitions",
                    what()
                )),
                Some(display_units) => match display {
                    Some(display) if !display_units.contains(display.as_str()) => {
                        problems.push(format!(
                            "{}: display unit \"{display}\" is not a display unit of \"{unit}\"",
                            what()
                        ))
                    }
                    _ => {}
                },
            },
            (None, Some(display)) => problems.push(format!(
                "{}: display unit \"{display}\" without a unit",
                what()
            )),
            (None, None) => {}
        }
    }
    if independents > 1 {
        problems.push(format!(
            "{independents} variables have causality independent; at most one is allowed"
        ));
    }
    // ModelStructure/Outputs dependencies: from outputs on Real inputs.
    let real = |vr: u32| {
        md.variables
            .iter()
            .find(|v| v.variable_type == VariableType::Real && v.value_reference == vr)
    };
    for (output, inputs) in &md.output_dependencies {
        if !md
            .variables
            .iter()
            .any(|v| &v.name == output && v.causality == Causality::Output)
        {
            problems.push(format!(
                "dependencies are declared for {output}, which is not an output"
            ));
        }
        for &input in inputs {
            match real(input) {
                Some(v) if v.causality == Causality::Input => {}
                _ => problems.push(format!(
                    "output {output} is declared to depend on vr {input}, which is not a Real input"
                )),
            }
        }
    }

    if problems.is_empty() {
        Ok(())
    } else {
        Err(problems.join("; "))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmi2::test_slave;

    fn toy() -> ModelDescription {
        test_slave::description()
    }

    fn variable_mut<'a>(md: &'a mut ModelDescription, name: &str) -> &'a mut Variable {
        md.variables
            .iter_mut()
            .find(|v| v.name == name)
            .expect("variable in the toy table")
    }

    fn rejected(md: &ModelDescription, fragment: &str) {
        let error = check_description(md).expect_err("the broken table must be rejected");
        assert!(
            error.contains(fragment),
            "expected a problem containing {fragment:?}, got {error:?}"
        );
    }

    #[test]
    fn toy_description_is_valid() {
        check_description(&toy()).unwrap();
    }

    fn vr_of(md: &ModelDescription, name: &str) -> u32 {
        md.variables
            .iter()
            .find(|v| v.name == name)
            .expect("in the toy table")
            .value_reference
    }

    /// Outputs' dependencies are written as 1-based indices of the inputs with one kind each
    /// (an empty list without kinds), the initial unknowns without (they depend on every
    /// known), and the capability follows the flag.
    #[test]
    fn output_dependencies_are_written_as_input_indices() {
        let mut md = toy();
        let force = vr_of(&md, "force");
        let velocity = vr_of(&md, "velocity");
        md.output_dependencies
            .insert("position".into(), vec![force]);
        md.output_dependencies.insert("velocity".into(), vec![]);
        md.capabilities.provides_directional_derivative = true;
        check_description(&md).unwrap();
        let xml = model_description_xml(&md);
        let index = |name: &str| 1 + md.variables.iter().position(|v| v.name == name).unwrap();
        let (p, f, v) = (index("position"), index("force"), index("velocity"));
        let outputs = xml
            .split("<Outputs>")
            .nth(1)
            .unwrap()
            .split("</Outputs>")
            .next()
            .unwrap();
        assert!(
            outputs.contains(&format!(
                "<Unknown index=\"{p}\" dependencies=\"{f}\" dependenciesKind=\"dependent\"/>"
            )),
            "{outputs}"
        );
        assert!(outputs.contains(&format!("<Unknown index=\"{v}\" dependencies=\"\"/>")));
        let initial = xml.split("<InitialUnknowns>").nth(1).unwrap();
        assert!(
            initial.contains(&format!("<Unknown index=\"{p}\"/>")),
            "{initial}"
        );
        assert!(xml.contains("providesDirectionalDerivative=\"true\""));
        // On a known that is not an input, or for an unknown that is not an output: refused.
        md.output_dependencies
            .insert("position".into(), vec![velocity]);
        rejected(&md, "which is not a Real input");
        md.output_dependencies.remove("position");
        md.output_dependencies.insert("force".into(), vec![]);
        rejected(&md, "force, which is not an output");
    }

    #[test]
    fn xml_is_deterministic_and_complete() {
        let md = toy();
        let first = model_description_xml(&md);
        let second = model_description_xml(&md.clone());
        assert_eq!(first, second);
        for fragment in [
            "fmiVersion=\"2.0\"",
            "variableNamingConvention=\"structured\"",
            "numberOfEventIndicators=\"0\"",
            "<CoSimulation modelIdentifier=\"toy\"",
            "canBeInstantiatedOnlyOncePerProcess=\"false\"",
            "canNotUseMemoryManagementFunctions=\"true\"",
            "needsExecutionTool=\"false\"",
            "canGetAndSetFMUstate=\"true\"",
            "canSerializeFMUstate=\"true\"",
            "<BaseUnit kg=\"1\" m=\"1\" s=\"-2\"/>",
            "<DisplayUnit name=\"mm\" factor=\"1000.0\"/>",
            "<Category name=\"logStatusError\"",
            "<Category name=\"logStatusWarning\"",
            "<Category name=\"logEvents\"",
            "<Category name=\"logAll\"",
            "<DefaultExperiment startTime=\"0.0\" stopTime=\"2.0\" tolerance=\"1e-6\" stepSize=\"0.01\"/>",
            "<Real unit=\"m\" displayUnit=\"mm\"/>",
            "<Boolean start=\"true\"/>",
            "description=\"label &lt;with&gt; &quot;markup&quot; &amp; more\"",
        ] {
            assert!(first.contains(fragment), "missing {fragment:?} in\n{first}");
        }
        assert!(!first.contains("inf") && !first.contains("NaN"));
        // Parameters keep their default initial: no initial attribute is written for them.
        assert!(!first.contains("initial=\"exact\" causality"));
    }

    #[test]
    fn variables_appear_in_table_order_with_1_based_structure_indices() {
        let md = toy();
        let xml = model_description_xml(&md);
        let mut position = 0;
        for variable in &md.variables {
            let needle = format!("name=\"{}\"", variable.name);
            let found = xml[position..].find(&needle).expect("variable in the XML");
            position += found;
        }
        let outputs = output_indices(&md);
        let expected: Vec<usize> = md
            .variables
            .iter()
            .enumerate()
            .filter(|(_, v)| v.causality == Causality::Output)
            .map(|(i, _)| i + 1)
            .collect();
        assert_eq!(outputs, expected);
        // position, velocity (calculated) and the natural frequency (calculatedParameter);
        // the step counter is an output with initial exact and is not an initial unknown.
        let initial_unknowns: Vec<&str> = initial_unknown_indices(&md)
            .into_iter()
            .map(|i| md.variables[i - 1].name.as_str())
            .collect();
        assert_eq!(
            initial_unknowns,
            ["position", "velocity", "naturalFrequency"]
        );
        for index in outputs {
            assert!(xml.contains(&format!("<Unknown index=\"{index}\"/>")));
        }
    }

    #[test]
    fn reals_round_trip() {
        for value in [
            0.1,
            1.0,
            -0.0,
            1e-7,
            123456.789,
            6.02214076e23,
            f64::MIN_POSITIVE,
        ] {
            let text = format_real(value);
            assert_eq!(text.parse::<f64>().unwrap().to_bits(), value.to_bits());
        }
        assert_eq!(format_real(f64::INFINITY), "INF");
        assert_eq!(format_real(f64::NEG_INFINITY), "-INF");
        assert_eq!(format_real(f64::NAN), "NaN");
    }

    #[test]
    fn escaping() {
        assert_eq!(
            escape_attribute("a<b>&\"c'\n\u{1}"),
            "a&lt;b&gt;&amp;&quot;c&apos;&#10;\u{FFFD}"
        );
    }

    #[test]
    fn structured_names() {
        for good in [
            "x",
            "_a1.b2",
            "rocker.midspan.stress",
            "a[1].b[2,3]",
            "'quoted name'",
            "a.'b c'.d",
            "der(x)",
            "der(a.b,2)",
            "'it\\'s'",
        ] {
            assert!(is_structured_name(good), "{good}");
        }
        for bad in [
            "", "1a", "a..b", "a.", "a[]", "a[1", "a b", "''", "a[x]", "der()",
        ] {
            assert!(!is_structured_name(bad), "{bad}");
        }
    }

    #[test]
    fn duplicate_value_reference_is_rejected() {
        let mut md = toy();
        let vr = variable_mut(&mut md, "mass").value_reference;
        variable_mut(&mut md, "stiffness").value_reference = vr;
        rejected(&md, "value reference is also used by \"mass\"");
    }

    #[test]
    fn same_value_reference_in_another_type_is_fine() {
        let md = toy();
        let integer = md
            .variables
            .iter()
            .find(|v| v.variable_type == VariableType::Integer)
            .unwrap();
        assert!(
            md.variables
                .iter()
                .any(|v| v.variable_type == VariableType::Real
                    && v.value_reference == integer.value_reference)
        );
        check_description(&md).unwrap();
    }

    #[test]
    fn duplicate_name_is_rejected() {
        let mut md = toy();
        variable_mut(&mut md, "stiffness").name = "mass".to_owned();
        rejected(&md, "the name is not unique");
    }

    #[test]
    fn input_without_start_is_rejected() {
        let mut md = toy();
        variable_mut(&mut md, "force").start = None;
        rejected(&md, "\"force\" (Real vr 1): a start value is required");
    }

    #[test]
    fn parameter_without_start_is_rejected() {
        let mut md = toy();
        variable_mut(&mut md, "damping").start = None;
        rejected(&md, "\"damping\" (Real vr 6): a start value is required");
    }

    #[test]
    fn output_with_start_and_initial_calculated_is_rejected() {
        let mut md = toy();
        let position = variable_mut(&mut md, "position");
        position.initial = Some(Initial::Calculated);
        position.start = Some(Start::Real(0.0));
        rejected(&md, "initial calculated forbids a start value");
    }

    #[test]
    fn output_with_initial_approx_needs_start() {
        let mut md = toy();
        variable_mut(&mut md, "velocity").initial = Some(Initial::Approx);
        rejected(&md, "\"velocity\" (Real vr 3): a start value is required");
    }

    #[test]
    fn forbidden_combinations_are_rejected() {
        let mut md = toy();
        variable_mut(&mut md, "force").variability = Variability::Fixed;
        rejected(&md, "causality input with variability fixed is not allowed");

        let mut md = toy();
        variable_mut(&mut md, "mass").variability = Variability::Continuous;
        rejected(&md, "causality parameter with variability continuous");

        let mut md = toy();
        variable_mut(&mut md, "mass").initial = Some(Initial::Calculated);
        rejected(
            &md,
            "initial calculated is not allowed with causality parameter",
        );

        let mut md = toy();
        variable_mut(&mut md, "force").initial = Some(Initial::Exact);
        rejected(&md, "causality input does not allow an initial attribute");

        let mut md = toy();
        variable_mut(&mut md, "time").start = Some(Start::Real(0.0));
        rejected(&md, "independent variable must not have a start value");

        let mut md = toy();
        variable_mut(&mut md, "stepCount").variability = Variability::Continuous;
        rejected(&md, "only Real variables may have variability continuous");
    }

    #[test]
    fn start_of_wrong_type_or_not_finite_is_rejected() {
        let mut md = toy();
        variable_mut(&mut md, "mass").start = Some(Start::Integer(1));
        rejected(&md, "the start value is of type Integer");

        let mut md = toy();
        variable_mut(&mut md, "mass").start = Some(Start::Real(f64::NAN));
        rejected(&md, "start value NaN is not finite");
    }

    #[test]
    fn units_must_be_defined() {
        let mut md = toy();
        variable_mut(&mut md, "mass").unit = Some("lb".to_owned());
        rejected(&md, "unit \"lb\" is not in UnitDefinitions");

        let mut md = toy();
        variable_mut(&mut md, "mass").display_unit = Some("mm".to_owned());
        rejected(&md, "display unit \"mm\" is not a display unit of \"kg\"");

        let mut md = toy();
        variable_mut(&mut md, "substeps").unit = Some("m".to_owned());
        rejected(&md, "only Real variables have units");

        let mut md = toy();
        md.unit_definitions[0].base_unit.factor = 0.0;
        rejected(&md, "BaseUnit factor 0.0 must be finite and non-zero");
    }

    #[test]
    fn model_level_problems_are_rejected() {
        let mut md = toy();
        md.model_identifier = "my-model".to_owned();
        rejected(&md, "is not a C identifier");

        let mut md = toy();
        md.default_experiment.stop_time = md.default_experiment.start_time;
        rejected(&md, "stopTime > startTime");

        let mut md = toy();
        md.capabilities.can_get_and_set_fmu_state = false;
        rejected(&md, "canSerializeFMUstate requires canGetAndSetFMUstate");

        let mut md = toy();
        variable_mut(&mut md, "label").name = "a b".to_owned();
        rejected(&md, "not a structured name");
    }
}
