//! The dof map of a mesh: which dofs the beam nodes share (the joints' rules, see
//! [`crate::fem::mesh`]), which are constrained, where each dof's rigid motion comes from,
//! and the numbering (free dofs first in a reverse Cuthill-McKee order that keeps the
//! matrices banded, the constrained ones after them).

use super::{FemError, RigidSource};
use crate::fem::mesh::{JointKind, Mesh, NodeRef};
use crate::fem::skyline::reverse_cuthill_mckee;

/// The dofs of one beam node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NodeDofs {
    /// All-dof ids of the translations: global (u, v), or (along, across) a ground guide.
    pub translations: [usize; 2],
    /// All-dof id of the rotation psi.
    pub rotation: usize,
    /// (cos, sin) of the angle of the translation basis from the global X axis: `None` for
    /// the global basis, the guide's direction at a ground guide.
    pub basis: Option<[f64; 2]>,
}

impl NodeDofs {
    /// The elastic translation of the node in the global frame from the displacements `x`
    /// (free dofs; constrained ones are zero) \[m\].
    pub fn global_translation(&self, x: &[f64]) -> [f64; 2] {
        // Constrained ids lie beyond the free dofs of `x`.
        let get = |id: usize| x.get(id).copied().unwrap_or(0.0);
        let (a, b) = (get(self.translations[0]), get(self.translations[1]));
        match self.basis {
            None => [a, b],
            Some([c, s]) => [c * a - s * b, s * a + c * b],
        }
    }
}

/// The numbered dofs of a mesh.
#[derive(Debug, Clone)]
pub(super) struct DofMap {
    /// Number of free dofs (ids below it).
    pub free: usize,
    /// The rigid motion of every dof, by all-dof id.
    pub rigid: Vec<RigidSource>,
    /// The dofs of every node, by beam and node.
    pub nodes: Vec<Vec<NodeDofs>>,
    /// All-dof id of each prescribed rotation, in the mesh's order.
    pub prescribed: Vec<usize>,
}

/// Union-find with path halving.
struct Classes(Vec<usize>);

impl Classes {
    fn find(&mut self, mut i: usize) -> usize {
        while self.0[i] != i {
            self.0[i] = self.0[self.0[i]];
            i = self.0[i];
        }
        i
    }

    fn union(&mut self, a: usize, b: usize) {
        let (a, b) = (self.find(a), self.find(b));
        if a != b {
            self.0[a.max(b)] = a.min(b);
        }
    }
}

/// How a translation class is held.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Support {
    Free,
    Guide([f64; 2]),
    Fixed,
}

fn invalid(field: String, value: f64, reason: &'static str) -> FemError {
    FemError::InvalidMesh {
        field,
        value,
        reason,
    }
}

impl DofMap {
    /// Numbers the dofs of a mesh whose beams and bodies are valid; checks the node
    /// references and the joints.
    pub fn new(mesh: &Mesh) -> Result<Self, FemError> {
        let offsets: Vec<usize> = mesh
            .beams
            .iter()
            .scan(0, |next, b| {
                let o = *next;
                *next += b.node_count();
                Some(o)
            })
            .collect();
        let node_total: usize = mesh.beams.iter().map(|b| b.node_count()).sum();
        let index = |field: &dyn Fn() -> String, n: NodeRef| -> Result<usize, FemError> {
            let beam = mesh.beams.get(n.beam).ok_or_else(|| {
                invalid(
                    format!("{}.beam", field()),
                    n.beam as f64,
                    "names no beam of the mesh",
                )
            })?;
            if n.node >= beam.node_count() {
                return Err(invalid(
                    format!("{}.node", field()),
                    n.node as f64,
                    "is beyond the beam's last node (2 elements)",
                ));
            }
            Ok(offsets[n.beam] + n.node)
        };
        let mut translations = Classes((0..node_total).collect());
        let mut rotations = Classes((0..node_total).collect());
        for joint in &mesh.joints {
            if joint.nodes.is_empty() {
                return Err(invalid(
                    format!("joints[{}].nodes", joint.name),
                    0.0,
                    "a joint needs at least one node",
                ));
            }
            let mut first = None;
            for (k, &n) in joint.nodes.iter().enumerate() {
                let g = index(&|| format!("joints[{}].nodes[{k}]", joint.name), n)?;
                let f = *first.get_or_insert(g);
                translations.union(f, g);
                if joint.kind == JointKind::Weld {
                    if mesh.beams[n.beam].body != mesh.beams[joint.nodes[0].beam].body {
                        return Err(invalid(
                            format!("joints[{}].nodes[{k}].beam", joint.name),
                            n.beam as f64,
                            "a weld joins beams of one body",
                        ));
                    }
                    rotations.union(f, g);
                }
            }
        }
        let mut support = vec![Support::Free; node_total];
        for joint in &mesh.joints {
            let g = index(
                &|| format!("joints[{}].nodes[0]", joint.name),
                joint.nodes[0],
            )?;
            let root = translations.find(g);
            let new = match joint.kind {
                JointKind::GroundPivot => Support::Fixed,
                JointKind::GroundGuide { direction } => {
                    let length = direction[0].hypot(direction[1]);
                    if !(length.is_finite() && length > 0.0) {
                        return Err(invalid(
                            format!("joints[{}].direction length", joint.name),
                            length,
                            "a guide direction must be finite and not zero",
                        ));
                    }
                    Support::Guide([direction[0] / length, direction[1] / length])
                }
                JointKind::Revolute | JointKind::Weld => continue,
            };
            support[root] = match (support[root], new) {
                (Support::Free, s) => s,
                (Support::Guide(a), Support::Guide(b))
                    if (a[0] * b[1] - a[1] * b[0]).abs() < 1e-12 =>
                {
                    Support::Guide(a)
                }
                _ => Support::Fixed,
            };
        }
        let mut prescribed_class = vec![false; node_total];
        let mut prescribed_nodes = Vec::with_capacity(mesh.prescribed.len());
        for rule in &mesh.prescribed {
            let g = index(&|| format!("prescribed[{}].node", rule.name), rule.node)?;
            let root = rotations.find(g);
            if prescribed_class[root] {
                return Err(invalid(
                    format!("prescribed[{}].node.node", rule.name),
                    rule.node.node as f64,
                    "this rotation is already prescribed",
                ));
            }
            prescribed_class[root] = true;
            prescribed_nodes.push(root);
        }
        // Provisional ids in the documented order; `fixed` marks the constrained ones.
        let mut rigid = Vec::new();
        let mut fixed = Vec::new();
        let mut translation_id = vec![usize::MAX; node_total];
        let mut rotation_id = vec![usize::MAX; node_total];
        let mut basis = vec![None; node_total];
        let node_of = |g: usize| -> (usize, usize) {
            let beam = offsets.partition_point(|&o| o <= g) - 1;
            (beam, g - offsets[beam])
        };
        let mut number_translations =
            |g: usize,
             classes: &mut Classes,
             rigid: &mut Vec<RigidSource>,
             fixed: &mut Vec<bool>| {
                let root = classes.find(g);
                if translation_id[root] != usize::MAX {
                    return;
                }
                translation_id[root] = rigid.len();
                let (beam, node) = node_of(g);
                let b = &mesh.beams[beam];
                let s = node_position(b.length, b.elements, node);
                let on_axis = b.start[1] == 0.0 && b.direction == [1.0, 0.0];
                let point = [
                    b.start[0] + s * b.direction[0],
                    b.start[1] + s * b.direction[1],
                ];
                match support[root] {
                    Support::Guide([c, sn]) => {
                        basis[root] = Some([c, sn]);
                        for (direction, held) in [([c, sn], false), ([-sn, c], true)] {
                            rigid.push(RigidSource::Point {
                                body: b.body,
                                point,
                                direction,
                            });
                            fixed.push(held);
                        }
                    }
                    other => {
                        for axis in 0..2 {
                            rigid.push(if on_axis {
                                RigidSource::Translation {
                                    body: b.body,
                                    s: b.start[0] + s,
                                    axis,
                                }
                            } else {
                                let mut direction = [0.0; 2];
                                direction[axis] = 1.0;
                                RigidSource::Point {
                                    body: b.body,
                                    point,
                                    direction,
                                }
                            });
                            fixed.push(other == Support::Fixed);
                        }
                    }
                }
            };
        for joint in &mesh.joints {
            for (k, &n) in joint.nodes.iter().enumerate() {
                let g = index(&|| format!("joints[{}].nodes[{k}]", joint.name), n)?;
                number_translations(g, &mut translations, &mut rigid, &mut fixed);
            }
        }
        for (beam, b) in mesh.beams.iter().enumerate() {
            for node in 0..b.node_count() {
                let g = offsets[beam] + node;
                number_translations(g, &mut translations, &mut rigid, &mut fixed);
                let root = rotations.find(g);
                if rotation_id[root] == usize::MAX {
                    rotation_id[root] = rigid.len();
                    rigid.push(RigidSource::Rotation { body: b.body });
                    fixed.push(prescribed_class[root]);
                }
            }
        }
        let node_dofs = |g: usize, t: &mut Classes, r: &mut Classes| {
            let (tr, rr) = (t.find(g), r.find(g));
            let first = translation_id[tr];
            NodeDofs {
                translations: [first, first + 1],
                rotation: rotation_id[rr],
                basis: basis[tr],
            }
        };
        let mut nodes: Vec<Vec<NodeDofs>> = mesh
            .beams
            .iter()
            .enumerate()
            .map(|(beam, b)| {
                (0..b.node_count())
                    .map(|node| node_dofs(offsets[beam] + node, &mut translations, &mut rotations))
                    .collect()
            })
            .collect();
        let mut prescribed: Vec<usize> = prescribed_nodes.iter().map(|&r| rotation_id[r]).collect();
        // Free dofs renumbered (bandwidth-reducing) first, the constrained after them.
        let mut provisional_free = vec![usize::MAX; fixed.len()];
        let mut free = 0;
        for (id, &f) in fixed.iter().enumerate() {
            if !f {
                provisional_free[id] = free;
                free += 1;
            }
        }
        let groups: Vec<Vec<usize>> = nodes
            .iter()
            .zip(&mesh.beams)
            .flat_map(|(b, beam)| (0..beam.elements).map(move |e| element_dofs_of(b, e)))
            .map(|dofs| {
                dofs.iter()
                    .map(|&id| provisional_free[id])
                    .filter(|&i| i != usize::MAX)
                    .collect()
            })
            .collect();
        let order = reverse_cuthill_mckee(free, groups.iter().map(|g| g.as_slice()));
        let mut new_id = vec![0usize; rigid.len()];
        let mut next_fixed = free;
        for (id, &f) in fixed.iter().enumerate() {
            new_id[id] = if f {
                next_fixed += 1;
                next_fixed - 1
            } else {
                order[provisional_free[id]]
            };
        }
        let mut renumbered = vec![RigidSource::Rotation { body: 0 }; rigid.len()];
        for (id, r) in rigid.iter().enumerate() {
            renumbered[new_id[id]] = *r;
        }
        for d in nodes.iter_mut().flatten() {
            d.translations = d.translations.map(|id| new_id[id]);
            d.rotation = new_id[d.rotation];
        }
        for p in &mut prescribed {
            *p = new_id[*p];
        }
        Ok(DofMap {
            free,
            rigid: renumbered,
            nodes,
            prescribed,
        })
    }

    /// All-dof ids of element `element` (0-based along beam `beam`) in element order
    /// (u1, v1, psi1, u2, v2, psi2, u3, v3, psi3).
    pub fn element_dofs(&self, beam: usize, element: usize) -> [usize; 9] {
        element_dofs_of(&self.nodes[beam], element)
    }
}

fn element_dofs_of(nodes: &[NodeDofs], element: usize) -> [usize; 9] {
    let mut dofs = [0; 9];
    for n in 0..3 {
        let d = &nodes[2 * element + n];
        dofs[3 * n] = d.translations[0];
        dofs[3 * n + 1] = d.translations[1];
        dofs[3 * n + 2] = d.rotation;
    }
    dofs
}

/// Distance of node `node` from the start of a beam of length `length` \[m\] with `elements`
/// elements \[m\]: the ends exactly at 0 and `length`, the others at equal steps.
pub(super) fn node_position(length: f64, elements: usize, node: usize) -> f64 {
    if node == 0 {
        0.0
    } else if node == 2 * elements {
        length
    } else {
        node as f64 * (length / (2 * elements) as f64)
    }
}
