//! The mesh of a mechanism description: the only place of [`crate::fem`] that reads
//! [`crate::mechanism`].
//!
//! Every link is a body carrying one beam from its first joint along its local x (the body
//! frame: origin at the first joint, x towards the second). Every joint becomes a revolute
//! joint (a ground pivot if grounded) at the link ends that meet there, listed in the links'
//! order; the driven link's rotation at its pivot is prescribed ([`DRIVEN_ROTATION`]); the
//! rigid inertias sit at their link's end node at their joint. A joint on a slider becomes a
//! ground guide along the slider's direction (the link ends stay pinned to each other and to
//! the block), the block's mass a lumped mass (no rotary inertia) at the joint's first node,
//! after the description's inertias. Load k becomes point load k at its link's point, with
//! its constant value. Indices carry over: body i =
//! beam i = link i, mesh joint j = description joint j, probe k = description probe k.

use super::{
    Beam, JointKind, Mesh, NodeInertia, NodeRef, PointLoad, PrescribedDof, Probe, RayleighDamping,
};
use crate::fem::element::BeamProperties;
use crate::mechanism::{Damping, Mechanism};

/// The handle of the driven link's prescribed rotation at its pivot in a mesh built by
/// [`Mesh::from_mechanism`]: its reaction is the driving torque's elastic part.
pub const DRIVEN_ROTATION: PrescribedDof = PrescribedDof(0);

impl From<Damping> for RayleighDamping {
    fn from(d: Damping) -> Self {
        RayleighDamping {
            alpha: d.alpha,
            beta: d.beta,
        }
    }
}

impl Mesh {
    /// The mesh of a validated mechanism description.
    pub fn from_mechanism(mechanism: &Mechanism) -> Mesh {
        let mut mesh = Mesh {
            gravity: mechanism.gravity,
            damping: mechanism.damping.into(),
            ..Mesh::default()
        };
        for (i, link) in mechanism.links.iter().enumerate() {
            let material = mechanism.link_material(i);
            let section = mechanism.link_section(i);
            let body = mesh.add_body(link.name.clone());
            mesh.add_beam(Beam {
                name: link.name.clone(),
                body,
                start: [0.0, 0.0],
                direction: [1.0, 0.0],
                length: link.length,
                elements: link.elements,
                properties: BeamProperties {
                    axial_stiffness: material.youngs_modulus * section.area,
                    bending_stiffness: material.youngs_modulus * section.second_moment,
                    shear_stiffness: section.shear_correction
                        * material.shear_modulus
                        * section.area,
                    mass_per_length: material.density * section.area,
                    rotary_inertia_per_length: material.density * section.second_moment,
                },
                outer_fibre: section.outer_fibre,
                youngs_modulus: material.youngs_modulus,
            });
        }
        // The node of link `link` at joint `joint`.
        let end_node = |mesh: &Mesh, link: usize, joint: &str| -> Option<NodeRef> {
            let end = mechanism.links[link]
                .joints
                .iter()
                .position(|n| n == joint)?;
            Some(if end == 0 {
                mesh.start(link)
            } else {
                mesh.end(link)
            })
        };
        for joint in &mechanism.joints {
            let nodes: Vec<NodeRef> = (0..mechanism.links.len())
                .filter_map(|link| end_node(&mesh, link, &joint.name))
                .collect();
            let slider = mechanism.sliders.iter().position(|s| s.joint == joint.name);
            let kind = if joint.ground.is_some() {
                JointKind::GroundPivot
            } else if let Some(slider) = slider {
                JointKind::GroundGuide {
                    direction: mechanism.slider_direction(slider),
                }
            } else {
                JointKind::Revolute
            };
            mesh.add_joint(joint.name.clone(), kind, &nodes);
        }
        let driver = mechanism.driver_index();
        let driven = mesh.prescribe_rotation(mechanism.driver.link.clone(), mesh.start(driver));
        debug_assert_eq!(driven, DRIVEN_ROTATION);
        for inertia in &mechanism.inertias {
            let link = mechanism.link_index(&inertia.link).expect("validated");
            mesh.inertias.push(NodeInertia {
                name: inertia.name.clone(),
                node: end_node(&mesh, link, &inertia.joint).expect("validated"),
                inertia: inertia.inertia,
                mass: inertia.mass,
            });
        }
        // The slider blocks' masses at their joints (after the description's inertias, whose
        // indices carry over).
        for slider in &mechanism.sliders {
            let joint = mechanism.joint_index(&slider.joint).expect("validated");
            let node = mesh.joints[joint].nodes[0];
            mesh.inertias.push(NodeInertia {
                name: slider.name.clone(),
                node,
                inertia: 0.0,
                mass: slider.mass,
            });
        }
        // The loads at their constant values (the simulation adds the table and the input).
        for (k, load) in mechanism.loads.iter().enumerate() {
            let (beam, position) = mechanism.load_place(k);
            mesh.loads.push(PointLoad {
                name: load.name.clone(),
                beam,
                position,
                force: load.force,
                moment: load.moment,
            });
        }
        for probe in &mechanism.probes {
            mesh.probes.push(Probe {
                name: probe.name.clone(),
                beam: mechanism.link_index(&probe.link).expect("validated"),
                position: probe.position,
            });
        }
        mesh
    }
}

/// The benchmark four-bar's mesh with `elements` elements per link, for the unit tests of
/// the finite-element layer.
#[cfg(test)]
pub(crate) fn benchmark_mesh(elements: usize) -> Mesh {
    let mut mechanism = Mechanism::four_bar_benchmark();
    mechanism.set_elements_per_link(elements);
    Mesh::from_mechanism(&mechanism)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_benchmark_becomes_three_beams_four_joints_and_the_driven_crank() {
        let mechanism = Mechanism::four_bar_benchmark();
        let mesh = Mesh::from_mechanism(&mechanism);
        assert_eq!(mesh.bodies.len(), 3);
        assert_eq!(mesh.beams.len(), 3);
        assert_eq!(mesh.beams[1].length, 0.9144);
        let kinds: Vec<JointKind> = mesh.joints.iter().map(|j| j.kind).collect();
        assert_eq!(
            kinds,
            [
                JointKind::GroundPivot,
                JointKind::Revolute,
                JointKind::Revolute,
                JointKind::GroundPivot
            ]
        );
        // C joins the coupler's end and the rocker's end (the rocker runs D -> C).
        assert_eq!(
            mesh.joints[2].nodes,
            [NodeRef { beam: 1, node: 2 }, NodeRef { beam: 2, node: 2 }]
        );
        assert_eq!(mesh.prescribed[0].node, NodeRef { beam: 0, node: 0 });
        assert_eq!(mesh.prescribed_index("crank"), Some(DRIVEN_ROTATION));
        assert_eq!(mesh.inertias[0].node, NodeRef { beam: 2, node: 0 });
        assert_eq!(mesh.inertias[0].inertia, 8.065e-2);
        assert_eq!(mesh.probes.len(), mechanism.probes.len());
    }
}
