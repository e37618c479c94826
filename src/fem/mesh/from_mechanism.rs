//! The mesh of a mechanism description: the only place of [`crate::fem`] that reads
//! [`crate::mechanism`].
//!
//! Every link is a body carrying one beam from its first joint along its local x (the body
//! frame: origin at the first joint, x towards the second); every welded body of the
//! description is a body carrying its beams, in its own frame (the frame its points are given
//! in, which the kinematics moves). Every joint becomes a revolute joint (a ground pivot if
//! grounded) at one node of each body that meets there (the first of its beams' ends there,
//! in beam order: links, then the bodies' beams); a body with several beams at a joint, or at
//! an internal corner, has them welded there (weld joints after the description's joints); the driven link's rotation at its pivot is prescribed ([`DRIVEN_ROTATION`]); the
//! rigid inertias sit at their link's end node at their joint. A joint on a slider becomes a
//! ground guide along the slider's direction (the link ends stay pinned to each other and to
//! the block), the block's mass a lumped mass (no rotary inertia) at the joint's first node,
//! after the description's inertias. Load k becomes point load k at its link's point, with
//! its constant value. Indices carry over: body i = beam i = link i (the welded bodies' beams
//! follow), mesh joint j = description joint j, probe k = description probe k.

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
        for link in &mechanism.links {
            mesh.add_body(link.name.clone());
        }
        for body in &mechanism.bodies {
            mesh.add_body(body.name.clone());
        }
        for i in 0..mechanism.beam_count() {
            let beam = mechanism.beam(i);
            let material = mechanism.beam_material(i);
            let section = mechanism.beam_section(i);
            let direction = [
                (beam.end[0] - beam.start[0]) / beam.length,
                (beam.end[1] - beam.start[1]) / beam.length,
            ];
            mesh.add_beam(Beam {
                name: beam.name.to_string(),
                body: beam.body,
                start: beam.start,
                direction,
                length: beam.length,
                elements: beam.elements,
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
        // The node of beam `beam` at its end `end` (0: first, 1: second).
        let end_node = |mesh: &Mesh, (beam, end): (usize, usize)| -> NodeRef {
            if end == 0 {
                mesh.start(beam)
            } else {
                mesh.end(beam)
            }
        };
        // The nodes at point `point`, grouped by body in beam order.
        let by_body = |mesh: &Mesh, point: &str| -> Vec<Vec<NodeRef>> {
            let mut groups: Vec<(usize, Vec<NodeRef>)> = Vec::new();
            for place in mechanism.beam_ends_at(point) {
                let body = mesh.beams[place.0].body;
                let node = end_node(mesh, place);
                match groups.iter_mut().find(|(b, _)| *b == body) {
                    Some((_, nodes)) => nodes.push(node),
                    None => groups.push((body, vec![node])),
                }
            }
            groups.into_iter().map(|(_, nodes)| nodes).collect()
        };
        let mut welds = Vec::new();
        for joint in &mechanism.joints {
            let groups = by_body(&mesh, &joint.name);
            let nodes: Vec<NodeRef> = groups.iter().map(|g| g[0]).collect();
            welds.extend(
                groups
                    .into_iter()
                    .filter(|g| g.len() > 1)
                    .map(|g| (joint.name.clone(), g)),
            );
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
        // A welded body's beams at a joint, then at its internal corners, are welded (after
        // the description's joints, whose indices carry over).
        for (name, nodes) in welds {
            mesh.add_joint(name, JointKind::Weld, &nodes);
        }
        for body in &mechanism.bodies {
            for point in &body.points {
                if mechanism.joint_index(&point.name).is_some() {
                    continue;
                }
                for nodes in by_body(&mesh, &point.name) {
                    if nodes.len() > 1 {
                        mesh.add_joint(
                            format!("{}.{}", body.name, point.name),
                            JointKind::Weld,
                            &nodes,
                        );
                    }
                }
            }
        }
        let pivot = end_node(&mesh, mechanism.driver_pivot_place());
        let driven = mesh.prescribe_rotation(mechanism.driver.link.clone(), pivot);
        debug_assert_eq!(driven, DRIVEN_ROTATION);
        for k in 0..mechanism.inertias.len() {
            let inertia = &mechanism.inertias[k];
            mesh.inertias.push(NodeInertia {
                name: inertia.name.clone(),
                node: end_node(&mesh, mechanism.inertia_place(k)),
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
                beam: mechanism.beam_index(&probe.link).expect("validated"),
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
