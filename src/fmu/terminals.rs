//! Terminals of the FMUs: `terminalsAndIcons/terminalsAndIcons.xml`, which groups variables
//! into connectors a tool can connect in one gesture.
//!
//! FMI 2.0.4 (section 2.3, "Terminals and Icons") lets an FMI 2.0 FMU carry the FMI 3.0 file
//! `terminalsAndIcons/terminalsAndIcons.xml` (schema `fmi3TerminalsAndIcons.xsd`, root
//! `fmiTerminalsAndIcons` with `fmiVersion="3.0"`, the version that defines the file). Two kinds
//! of terminal are declared, the same in both drives (only the causality of the members
//! changes, and that is the model description's):
//!
//! - **The crank flange**, named after the crank link, `terminalKind`
//!   `Modelica.Mechanics.Rotational.Interfaces.Flange_a`, following that library's sign
//!   convention: member `phi` = `<crank>.angle` \[rad\] and `tau` = `<crank>.torque` [N m], the
//!   cut torque acting on the mechanism at the flange, positive in the direction of `phi`
//!   (counter-clockwise), hence `variableKind="inflow"` (Kirchhoff's law: a driver's flange
//!   carries the opposite torque). A co-simulation partner also needs the angle's derivatives:
//!   `w` = `<crank>.speed` [rad/s] and `a` = `<crank>.acceleration` [rad/s2], named as in
//!   Modelica.Mechanics.Rotational's components (`w = der(phi)`, `a = der(w)`), `signal`s.
//!   Angle drive: `phi`, `w`, `a` inputs, `tau` output (the torque the driver must apply);
//!   torque drive: `tau` input, `phi`, `w`, `a` outputs. `matchingRule="plug"`: the angle drive
//!   needs all three kinematic inputs, so a partner that supplies only some of the members
//!   must not be connected silently.
//! - **One terminal per load** (`loads` of the description), named after the load (`<name>.load`
//!   if that is the crank's name), members `fx` = `<load>.force.x` \[N\], `fy` = `<load>.force.y`
//!   \[N\] (global frame) and `t` = `<load>.moment` [N m] (counter-clockwise), the run-time force
//!   and moment applied to the mechanism (`inflow`, the names of a planar frame's cut force and
//!   torque), all inputs. `matchingRule="bus"`: a partner may supply any subset; a member left
//!   unconnected keeps its start value 0.

use std::borrow::Cow;

use quick_xml::Writer;
use quick_xml::events::attributes::Attribute;
use quick_xml::events::{BytesDecl, Event};
use quick_xml::name::QName;

use crate::fmi2::xml::escape_attribute;
use crate::mechanism::Mechanism;

/// Path of the terminals file inside the FMU archive.
pub const TERMINALS_FILE: &str = "terminalsAndIcons/terminalsAndIcons.xml";

/// The `fmiVersion` of the file: the FMI version that defines it (FMI 3.0), as FMI 2.0.4 asks.
pub const TERMINALS_FMI_VERSION: &str = "3.0";

/// The `terminalKind` of the crank flange.
pub const FLANGE_KIND: &str = "Modelica.Mechanics.Rotational.Interfaces.Flange_a";

/// How a member is connected (FMI 3.0, table "Predefined kinds of variables").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VariableKind {
    /// The values in connected terminals are equal (potential quantities: angle, speed).
    Signal,
    /// A flow quantity obeying Kirchhoff's law, positive into the FMU (force, torque).
    Inflow,
}

impl VariableKind {
    /// The attribute value.
    pub fn name(self) -> &'static str {
        match self {
            VariableKind::Signal => "signal",
            VariableKind::Inflow => "inflow",
        }
    }
}

/// How the members of two terminals are matched (FMI 3.0, table "Predefined matching rules").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MatchingRule {
    /// By member name, all members present.
    Plug,
    /// By member name, any subset present.
    Bus,
}

impl MatchingRule {
    /// The attribute value.
    pub fn name(self) -> &'static str {
        match self {
            MatchingRule::Plug => "plug",
            MatchingRule::Bus => "bus",
        }
    }
}

/// One member of a terminal: a model variable under a member name.
#[derive(Debug, Clone, PartialEq)]
pub struct Member {
    /// Name the partner's member is matched by (`phi`, `tau`, `fx`, ...).
    pub member_name: &'static str,
    /// The model variable (`crank.angle`, ...).
    pub variable_name: String,
    pub kind: VariableKind,
}

/// One terminal.
#[derive(Debug, Clone, PartialEq)]
pub struct Terminal {
    /// Unique among the FMU's terminals.
    pub name: String,
    pub matching_rule: MatchingRule,
    /// Domain-specific kind, `None` where no standard kind fits.
    pub terminal_kind: Option<&'static str>,
    pub description: String,
    pub members: Vec<Member>,
}

/// The terminals of `mechanism`'s FMUs (either drive): the crank flange, then one per load.
pub fn terminals(mechanism: &Mechanism) -> Vec<Terminal> {
    let crank = &mechanism.driver.link;
    let member = |member_name, variable_name: String, kind| Member {
        member_name,
        variable_name,
        kind,
    };
    let mut out = vec![Terminal {
        name: crank.clone(),
        matching_rule: MatchingRule::Plug,
        terminal_kind: Some(FLANGE_KIND),
        description: format!(
            "Rotational flange of the crank {crank} at its ground pivot (Modelica.Mechanics.Rotational sign convention): angle phi [rad], speed w [rad/s], acceleration a [rad/s2], torque tau [N.m] acting on the mechanism"
        ),
        members: vec![
            member("phi", format!("{crank}.angle"), VariableKind::Signal),
            member("w", format!("{crank}.speed"), VariableKind::Signal),
            member("a", format!("{crank}.acceleration"), VariableKind::Signal),
            member("tau", format!("{crank}.torque"), VariableKind::Inflow),
        ],
    }];
    for load in &mechanism.loads {
        let n = &load.name;
        let name = if n == crank {
            format!("{n}.load")
        } else {
            n.clone()
        };
        out.push(Terminal {
            name,
            matching_rule: MatchingRule::Bus,
            terminal_kind: None,
            description: format!(
                "Run-time force fx, fy [N, global] and moment t [N.m, counter-clockwise] applied to the mechanism by load {n}"
            ),
            members: vec![
                member("fx", format!("{n}.force.x"), VariableKind::Inflow),
                member("fy", format!("{n}.force.y"), VariableKind::Inflow),
                member("t", format!("{n}.moment"), VariableKind::Inflow),
            ],
        });
    }
    out
}

/// An attribute whose value is escaped by [`escape_attribute`] (the escaping of
/// `modelDescription.xml`), so that the project's XML files treat text alike.
pub(crate) fn attribute<'a>(key: &'a str, value: &str) -> Attribute<'a> {
    Attribute {
        key: QName(key),
        value: Cow::Owned(escape_attribute(value)),
    }
}

/// The XML declaration every file of the package starts with.
pub(crate) fn declaration<W: std::io::Write>(writer: &mut Writer<W>) -> std::io::Result<()> {
    writer.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)))
}

/// `terminalsAndIcons.xml` declaring `terminals`.
pub fn terminals_and_icons_xml(terminals: &[Terminal]) -> std::io::Result<String> {
    let mut writer = Writer::new_with_indent(Vec::new(), b' ', 2);
    declaration(&mut writer)?;
    writer
        .create_element("fmiTerminalsAndIcons")
        .with_attribute(attribute("fmiVersion", TERMINALS_FMI_VERSION))
        .write_inner_content(|w| {
            w.create_element("Terminals").write_inner_content(|w| {
                for t in terminals {
                    let mut element = w
                        .create_element("Terminal")
                        .with_attribute(attribute("name", &t.name))
                        .with_attribute(attribute("matchingRule", t.matching_rule.name()));
                    if let Some(kind) = t.terminal_kind {
                        element = element.with_attribute(attribute("terminalKind", kind));
                    }
                    element
                        .with_attribute(attribute("description", &t.description))
                        .write_inner_content(|w| {
                            for m in &t.members {
                                w.create_element("TerminalMemberVariable")
                                    .with_attribute(attribute("variableName", &m.variable_name))
                                    .with_attribute(attribute("memberName", m.member_name))
                                    .with_attribute(attribute("variableKind", m.kind.name()))
                                    .write_empty()?;
                            }
                            Ok(())
                        })?;
                }
                Ok(())
            })?;
            Ok(())
        })?;
    let mut bytes = writer.into_inner();
    bytes.push(b'\n');
    String::from_utf8(bytes).map_err(std::io::Error::other)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmi2::slave::Causality;
    use crate::fmu::{Drive, model_identifier, variables, variant_mechanism};

    /// Every member names a variable of both drives' model descriptions, with the causality the
    /// drive gives it: the flange's kinematics in and torque out for the angle drive, the
    /// reverse for the torque drive, the loads in for both.
    #[test]
    fn members_are_variables_of_both_drives_with_their_causality() {
        let mut m =
            Mechanism::from_json(include_str!("../../examples/four_bar_loaded.json")).unwrap();
        m.loads[0].name = "crank".into();
        m.validate().unwrap();
        let ts = terminals(&m);
        assert_eq!(ts.len(), 2);
        assert_eq!(ts[0].name, "crank");
        assert_eq!(ts[1].name, "crank.load", "terminal names stay unique");
        for drive in Drive::ALL {
            let variant = variant_mechanism(&m, drive);
            let (md, _) = variables::description(&variant, drive, &model_identifier(&m, drive));
            for t in &ts {
                for member in &t.members {
                    let v = md
                        .variables
                        .iter()
                        .find(|v| v.name == member.variable_name)
                        .unwrap_or_else(|| panic!("{} is no variable", member.variable_name));
                    let expected = match (drive, member.member_name) {
                        (Drive::Angle, "tau") => Causality::Output,
                        (Drive::Torque, "phi" | "w" | "a") => Causality::Output,
                        _ => Causality::Input,
                    };
                    assert_eq!(v.causality, expected, "{drive:?} {}", v.name);
                }
            }
        }
    }

    #[test]
    fn file_declares_every_terminal_and_member() {
        let m = Mechanism::four_bar_benchmark();
        let xml = terminals_and_icons_xml(&terminals(&m)).unwrap();
        assert!(xml.starts_with("<?xml version=\"1.0\" encoding=\"UTF-8\"?>"));
        assert!(xml.contains("<fmiTerminalsAndIcons fmiVersion=\"3.0\">"));
        assert!(xml.contains(&format!(
            "<Terminal name=\"crank\" matchingRule=\"plug\" terminalKind=\"{FLANGE_KIND}\""
        )));
        for (variable, member, kind) in [
            ("crank.angle", "phi", "signal"),
            ("crank.speed", "w", "signal"),
            ("crank.acceleration", "a", "signal"),
            ("crank.torque", "tau", "inflow"),
        ] {
            assert!(
                xml.contains(&format!(
                    "<TerminalMemberVariable variableName=\"{variable}\" memberName=\"{member}\" variableKind=\"{kind}\"/>"
                )),
                "{xml}"
            );
        }
        assert_eq!(xml.matches("<Terminal ").count(), 1 + m.loads.len());
    }
}
