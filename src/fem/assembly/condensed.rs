//! The kineto-static solve K(theta) d = P - M d2(R0) by static condensation of each beam's
//! interior nodes.
//!
//! All elements of a beam turn with one rigid angle, so in the beam's own frame its stiffness
//! is constant: K_b = T_b K0_b T_b^T. Its interior nodes (free, in the global basis and
//! touched by no other beam) are condensed once, at construction, in that frame:
//!
//! ```text
//! [K_II K_IB] [d_I]   [f_I]      Phi = K_II^-1 K_IB,   S = K_BB - K_IB^T Phi,
//! [K_BI K_BB] [d_B] = [f_B],     S d_B = f_B - Phi^T f_I,   d_I = K_II^-1 f_I - Phi d_B,
//! ```
//!
//! so that a configuration only turns the loads and the condensed matrices S (one 3 x 3 block
//! rotation per boundary node) and factors the small system of the boundary dofs (the
//! joints' nodes). The interior loads of a configuration, P - M d2(R0), are the beam's mass
//! times a rigid body's acceleration field (gravity included) plus the point loads, and a
//! rigid field on a beam's nodes is a combination of five unit fields of its frame
//! ([`FIELDS`]): their responses K_II^-1 f_I and Phi^T f_I, and those of each point load, are
//! condensed at construction, so a configuration needs no interior solve. The result is
//! K(theta)^-1 f to round-off (tested against the assembled solve), at a fraction of the
//! assembled matrix's factorization per configuration: this is the stiffened level's
//! kineto-static solve of every step, and with the same responses the solve of its angle
//! rate ([`Condensation::solve_rate`]).

use super::ElasticLinkage;
use crate::fem::element::ElementVector;
use crate::fem::skyline::{SkylineError, SkylineMatrix, SkylinePattern};

/// The condensation of one beam's interior nodes.
#[derive(Debug, Clone)]
struct BeamCondensation {
    beam: usize,
    /// All-dof ids (u, v, psi) of the interior nodes, node after node (free, global basis).
    interior: Vec<usize>,
    /// All-dof ids (u, v, psi) of the boundary nodes, node after node (any may be
    /// constrained).
    boundary: Vec<usize>,
    /// Translation basis (cos, sin) of each boundary node; `[1, 0]` for the global one.
    bases: Vec<[f64; 2]>,
    /// Phi = K_II^-1 K_IB, column-major (interior rows, boundary columns).
    influence: Vec<f64>,
    /// S = K_BB - K_IB^T Phi in the beam's frame, column-major.
    condensed: Vec<f64>,
    /// Each boundary dof's index in the boundary system (`None` if constrained).
    reduced_dofs: Vec<Option<usize>>,
    /// Interior displacements K_II^-1 f_I, then d_I, in the beam's frame.
    work: Vec<f64>,
    /// (sin, cos) of each boundary node's turn from its basis to the beam's frame.
    turns: Vec<(f64, f64)>,
    /// Boundary loads, then displacements (one node after the other).
    boundary_work: Vec<f64>,
    /// S turned into the boundary nodes' bases, R S R^T.
    turned: Vec<f64>,
    /// The beam's first element and element count.
    elements: std::ops::Range<usize>,
    /// Each beam node's first dof in the interior (Ok) or boundary (Err) list.
    places: Vec<Result<usize, usize>>,
    /// Responses to the interior loads M0 phi_k of the beam frame's unit rigid fields
    /// ([`FIELDS`]).
    fields: Response,
    /// (point load, response to its unit force along the beam's x and y and unit moment) of
    /// every point load with a share on interior nodes.
    point_loads: Vec<(usize, Response)>,
    /// Phi^T f_I of the last solve, in the beam's frame.
    condensed_load: Vec<f64>,
    /// Boundary loads, then displacements, of the angle rate's solve.
    boundary_rate: Vec<f64>,
    /// S d_B + Phi^T f_I of the angle rate's solve.
    rate_scratch: Vec<f64>,
}

/// The unit rigid fields of a beam's frame, node by node at distance xi from its start:
/// (1, 0, 0), (0, 1, 0), (xi, 0, 0), (0, xi, 0), (0, 0, 1). A rigid body's acceleration field
/// (and its angle rate) on the beam's nodes is a combination of them.
pub(super) const FIELDS: usize = 5;

/// The condensed response to interior loads h_k (column-major, one column per load):
/// K_II^-1 h_k (interior) and Phi^T h_k (boundary), in the beam's frame.
#[derive(Debug, Clone)]
struct Response {
    interior: Vec<f64>,
    boundary: Vec<f64>,
}

impl Response {
    /// The response to the interior loads `h` (`ni` rows, column-major).
    fn new(
        mut h: Vec<f64>,
        interior_stiffness: &SkylineMatrix,
        influence: &[f64],
        ni: usize,
        nb: usize,
    ) -> Self {
        let count = h.len().checked_div(ni).unwrap_or(0);
        let mut boundary = vec![0.0; nb * count];
        for k in 0..count {
            let column = &h[k * ni..(k + 1) * ni];
            for j in 0..nb {
                let phi = &influence[j * ni..(j + 1) * ni];
                boundary[j + k * nb] = phi.iter().zip(column).map(|(a, b)| a * b).sum();
            }
        }
        if ni > 0 {
            interior_stiffness.solve_many_in_place(&mut h, count);
        }
        Response {
            interior: h,
            boundary,
        }
    }
}

/// What the angle rate of the kineto-static solution takes, per beam in its frame
/// ([`Condensation::solve_rate`]).
pub(super) struct RateLoads<'a> {
    /// Each beam's body rate d phi / d theta [-].
    pub(super) beam_rates: &'a [f64],
    /// Each beam's coefficients of [`FIELDS`] in G = d f/d theta - r J f on its interior
    /// nodes [N/rad per unit field].
    pub(super) fields: &'a [[f64; FIELDS]],
    /// Each point load's force (beam frame) and moment of G [N/rad, N m/rad].
    pub(super) point_loads: &'a [[f64; 3]],
    /// d f / d theta on all dofs (only the boundary dofs are read) [N/rad, N m/rad].
    pub(super) boundary_rate: &'a [f64],
    /// The kineto-static solution of the configuration (free dofs) [m, rad].
    pub(super) displacement: &'a [f64],
}

/// The static condensation of every beam's interior nodes of a model.
#[derive(Debug, Clone)]
pub(super) struct Condensation {
    beams: Vec<BeamCondensation>,
    /// Index in the boundary system of each free dof; `usize::MAX` for interior dofs.
    reduced_index: Vec<usize>,
    /// The boundary system S(theta) d_B = g.
    reduced: SkylineMatrix,
    rhs: Vec<f64>,
    /// The beams' axes (cos, sin) `reduced` was last factored at (empty: not factored).
    factored_at: Vec<[f64; 2]>,
}

/// Marks a dof touched by more than one beam.
const SHARED: usize = usize::MAX;

impl Condensation {
    /// The condensation of `model`'s beams (the elastic stiffness of its construction); `None`
    /// if some beam's interior is not positive definite (the assembled solve is used then).
    pub(super) fn new(model: &ElasticLinkage) -> Option<Self> {
        let free = model.free;
        let mut owner = vec![None; model.rigid_velocity.len()];
        for el in &model.elements {
            for &d in &el.dofs {
                owner[d] = match owner[d] {
                    None => Some(el.beam),
                    Some(b) if b == el.beam => Some(b),
                    Some(_) => Some(SHARED),
                };
            }
        }
        let mut reduced_index = vec![0; free];
        let mut beams = Vec::with_capacity(model.beams.len());
        for (b, beam) in model.beams.iter().enumerate() {
            let nodes = &model.node_dofs[b];
            let last = nodes.len() - 1;
            let is_interior = |k: usize| {
                let n = &nodes[k];
                let dofs = [n.translations[0], n.translations[1], n.rotation];
                k != 0
                    && k != last
                    && n.basis.is_none()
                    && dofs.iter().all(|&d| d < free && owner[d] == Some(b))
            };
            // Position of each node's dofs in the interior (Ok) or boundary (Err) list.
            let mut place = Vec::with_capacity(nodes.len());
            let (mut interior, mut boundary, mut bases) = (Vec::new(), Vec::new(), Vec::new());
            for (k, n) in nodes.iter().enumerate() {
                let dofs = [n.translations[0], n.translations[1], n.rotation];
                if is_interior(k) {
                    place.push(Ok(interior.len()));
                    interior.extend(dofs);
                } else {
                    place.push(Err(boundary.len()));
                    boundary.extend(dofs);
                    bases.push(n.basis.unwrap_or([1.0, 0.0]));
                }
            }
            for &d in &interior {
                reduced_index[d] = usize::MAX;
            }
            let (ni, nb) = (interior.len(), boundary.len());
            // Each element dof's place: Ok(interior index) or Err(boundary index).
            let element_places = |e: usize| -> [Result<usize, usize>; 9] {
                std::array::from_fn(|i| match place[2 * e + i / 3] {
                    Ok(p) => Ok(p + i % 3),
                    Err(p) => Err(p + i % 3),
                })
            };
            let k0 = &beam.local_stiffness;
            let groups: Vec<Vec<usize>> = (0..beam.elements)
                .map(|e| element_places(e).into_iter().flatten().collect())
                .collect();
            let mut interior_stiffness = SkylineMatrix::new(SkylinePattern::from_groups(
                ni,
                groups.iter().map(|g| g.as_slice()),
            ));
            // K_IB (interior rows, boundary columns) and K_BB, column-major.
            let mut coupling = vec![0.0; ni * nb];
            let mut condensed = vec![0.0; nb * nb];
            for e in 0..beam.elements {
                let places = element_places(e);
                let interior_dofs: Vec<Option<usize>> = places.iter().map(|p| p.ok()).collect();
                interior_stiffness.add_element(&interior_dofs, |i, j| k0[(i, j)]);
                for (j, pj) in places.iter().enumerate() {
                    let Err(c) = *pj else { continue };
                    for (i, pi) in places.iter().enumerate() {
                        match *pi {
                            Ok(r) => coupling[r + c * ni] += k0[(i, j)],
                            Err(r) => condensed[r + c * nb] += k0[(i, j)],
                        }
                    }
                }
            }
            if ni > 0 && interior_stiffness.factor().is_err() {
                return None;
            }
            // Phi = K_II^-1 K_IB, then S = K_BB - K_IB^T Phi.
            let mut influence = coupling.clone();
            if ni > 0 {
                interior_stiffness.solve_many_in_place(&mut influence, nb);
            }
            for j in 0..nb {
                for i in 0..nb {
                    let column = &coupling[i * ni..(i + 1) * ni];
                    let phi = &influence[j * ni..(j + 1) * ni];
                    condensed[i + j * nb] -=
                        column.iter().zip(phi).map(|(a, b)| a * b).sum::<f64>();
                }
            }
            // The unit rigid fields' interior loads: the beam's mass (and lumped inertias on
            // interior nodes) times the field.
            let half = 0.5 * beam.element_length;
            let field = |k: usize, node: usize, dof: usize| -> f64 {
                let xi = half * node as f64;
                match (k, dof) {
                    (0, 0) | (1, 1) | (4, 2) => 1.0,
                    (2, 0) | (3, 1) => xi,
                    _ => 0.0,
                }
            };
            let mut loads = vec![0.0; ni * FIELDS];
            let mass = &model.masses[b];
            for e in 0..beam.elements {
                let places = element_places(e);
                for (k, column) in loads.chunks_exact_mut(ni.max(1)).enumerate().take(FIELDS) {
                    let phi = ElementVector::from_fn(|i, _| field(k, 2 * e + i / 3, i % 3));
                    let h = mass * phi;
                    for (i, p) in places.iter().enumerate() {
                        if let Ok(r) = *p {
                            column[r] += h[i];
                        }
                    }
                }
            }
            for inertia in &model.inertias {
                for (node, p) in place.iter().enumerate() {
                    let Ok(r) = *p else { continue };
                    if interior[r + 2] != inertia.rotation {
                        continue;
                    }
                    for (k, column) in loads.chunks_exact_mut(ni).enumerate() {
                        for dof in 0..2 {
                            column[r + dof] += inertia.mass * field(k, node, dof);
                        }
                        column[r + 2] += inertia.inertia * field(k, node, 2);
                    }
                }
            }
            let fields = Response::new(loads, &interior_stiffness, &influence, ni, nb);
            let mut point_loads = Vec::new();
            for (index, load) in model.point_loads.iter().enumerate() {
                let el = &model.elements[load.element];
                if el.beam != b {
                    continue;
                }
                let e = load.element - beam.first_element;
                let mut h = vec![0.0; 3 * ni];
                let mut inside = false;
                for (n, &weight) in load.weights.iter().enumerate() {
                    if let Ok(r) = place[2 * e + n] {
                        inside = true;
                        for j in 0..3 {
                            h[r + j + j * ni] = weight;
                        }
                    }
                }
                if inside {
                    let response = Response::new(h, &interior_stiffness, &influence, ni, nb);
                    point_loads.push((index, response));
                }
            }
            beams.push(BeamCondensation {
                beam: b,
                interior,
                boundary,
                bases,
                influence,
                condensed,
                reduced_dofs: Vec::new(),
                work: vec![0.0; ni],
                turns: vec![(0.0, 1.0); nb / 3],
                boundary_work: vec![0.0; nb],
                turned: vec![0.0; nb * nb],
                elements: beam.first_element..beam.first_element + beam.elements,
                places: place,
                fields,
                point_loads,
                condensed_load: vec![0.0; nb],
                boundary_rate: vec![0.0; nb],
                rate_scratch: vec![0.0; nb],
            });
        }
        let mut reduced = 0;
        for r in reduced_index.iter_mut() {
            if *r != usize::MAX {
                *r = reduced;
                reduced += 1;
            }
        }
        for c in &mut beams {
            c.reduced_dofs = c
                .boundary
                .iter()
                .map(|&d| (d < free).then(|| reduced_index[d]))
                .collect();
        }
        let groups: Vec<Vec<usize>> = beams
            .iter()
            .map(|c| c.reduced_dofs.iter().flatten().copied().collect())
            .collect();
        let pattern = SkylinePattern::from_groups(reduced, groups.iter().map(|g| g.as_slice()));
        Some(Condensation {
            beams,
            reduced_index,
            reduced: SkylineMatrix::new(pattern),
            rhs: vec![0.0; reduced],
            factored_at: Vec::new(),
        })
    }

    /// Solves K(theta) d = f for the free dofs into `out`, with the beams at the angles
    /// (cos, sin) `beam_axis`: `f` (all dofs) is read on the boundary dofs, the interior loads
    /// are given as combinations of the condensed responses (`fields`: each beam's
    /// coefficients of [`FIELDS`]; `point_loads`: each point load's force along its beam's x
    /// and y and its moment), which the loads P - M d2(R0) of a configuration are: no
    /// interior solve.
    pub(super) fn solve(
        &mut self,
        beam_axis: &[[f64; 2]],
        f: &[f64],
        fields: &[[f64; FIELDS]],
        point_loads: &[[f64; 3]],
        out: &mut [f64],
    ) -> Result<(), SkylineError> {
        // The boundary system of the beams' axes of the last solve is factored already.
        let same_axes =
            self.factored_at.len() == beam_axis.len()
                && self.factored_at.iter().zip(beam_axis).all(|(a, b)| {
                    a[0].to_bits() == b[0].to_bits() && a[1].to_bits() == b[1].to_bits()
                });
        if !same_axes {
            self.factored_at.clear();
            self.reduced.set_zero();
        }
        for (d, &r) in self.reduced_index.iter().enumerate() {
            if r != usize::MAX {
                self.rhs[r] = f[d];
            }
        }
        for c in &mut self.beams {
            let [cb, sb] = beam_axis[c.beam];
            let (ni, nb) = (c.interior.len(), c.boundary.len());
            for (turn, &[cg, sg]) in c.turns.iter_mut().zip(&c.bases) {
                *turn = (sb * cg - cb * sg, cb * cg + sb * sg);
            }
            // Phi^T f_I and K_II^-1 f_I from the condensed responses.
            let (g, y) = (&mut c.condensed_load, &mut c.work);
            g.iter_mut().for_each(|v| *v = 0.0);
            y.iter_mut().for_each(|v| *v = 0.0);
            let mut add = |a: f64, response: &Response, k: usize| {
                if a != 0.0 {
                    axpy(g, a, &response.boundary[k * nb..(k + 1) * nb]);
                    axpy(y, a, &response.interior[k * ni..(k + 1) * ni]);
                }
            };
            for (k, &a) in fields[c.beam].iter().enumerate() {
                add(a, &c.fields, k);
            }
            for (index, response) in &c.point_loads {
                for (k, &a) in point_loads[*index].iter().enumerate() {
                    add(a, response, k);
                }
            }
            // -Phi^T f_I, turned into each boundary node's basis, on the boundary loads.
            for (node, &(s, co)) in c.turns.iter().enumerate() {
                let g = &c.condensed_load[3 * node..3 * node + 3];
                let turned = [co * g[0] - s * g[1], s * g[0] + co * g[1], g[2]];
                for (value, r) in turned.into_iter().zip(&c.reduced_dofs[3 * node..]) {
                    if let Some(r) = *r {
                        self.rhs[r] -= value;
                    }
                }
            }
            if !same_axes {
                turn_blocks(&c.turns, &c.condensed, nb, &mut c.turned);
                self.reduced.add_element_matrix(&c.reduced_dofs, &c.turned);
            }
        }
        if !self.rhs.is_empty() {
            if !same_axes {
                self.reduced.factor()?;
                self.factored_at.extend_from_slice(beam_axis);
            }
            self.reduced.solve_in_place(&mut self.rhs);
        }
        for (d, &r) in self.reduced_index.iter().enumerate() {
            if r != usize::MAX {
                out[d] = self.rhs[r];
            }
        }
        for c in &mut self.beams {
            let [cb, sb] = beam_axis[c.beam];
            let ni = c.interior.len();
            // The boundary displacements in the beam's frame.
            for (node, &(s, co)) in c.turns.iter().enumerate() {
                let value = |j: usize| c.reduced_dofs[3 * node + j].map_or(0.0, |r| self.rhs[r]);
                let (x, y) = (value(0), value(1));
                c.boundary_work[3 * node] = co * x + s * y;
                c.boundary_work[3 * node + 1] = -s * x + co * y;
                c.boundary_work[3 * node + 2] = value(2);
            }
            for (j, &u) in c.boundary_work.iter().enumerate() {
                if u != 0.0 {
                    let column = &c.influence[j * ni..(j + 1) * ni];
                    for (w, p) in c.work.iter_mut().zip(column) {
                        *w -= p * u;
                    }
                }
            }
            for (node, dofs) in c.interior.chunks_exact(3).enumerate() {
                let (u, v) = (c.work[3 * node], c.work[3 * node + 1]);
                out[dofs[0]] = cb * u - sb * v;
                out[dofs[1]] = sb * u + cb * v;
                out[dofs[2]] = c.work[3 * node + 2];
            }
        }
        Ok(())
    }

    /// The elements with a node on some beam's boundary (the rows of d f / d theta that
    /// [`Condensation::solve_rate`] reads come from them and the lumped inertias alone).
    pub(super) fn boundary_elements(&self) -> impl Iterator<Item = usize> + '_ {
        self.beams.iter().flat_map(|c| {
            c.elements.clone().filter(move |&e| {
                let k = 2 * (e - c.elements.start);
                c.places[k..k + 3].iter().any(|p| p.is_err())
            })
        })
    }

    /// The angle rate of the kineto-static solution of the last [`Condensation::solve`] (the
    /// same configuration: its factorization is used again), as every element's local rate
    /// d/dtheta (T^T d_ks) [m/rad, rad/rad] into `out` (element order).
    ///
    /// With r a beam's body rate and J the quarter turn of the translations, the rate y of
    /// a beam's local displacement (global basis: y = d_ks' - r J d_ks on its nodes) solves
    /// K_II y_I + K_IB y_B = G_I, G = f' - r J f (the interior equilibrium K_b d_ks = f
    /// differentiated), so y_I = K_II^-1 G_I - Phi y_B; the joints' rates solve the
    /// factored boundary system S d_B' = f_B' - sum over beams of
    /// [Phi^T G_I + r (J S - S J) d_B + r J Phi^T f_I]. A rigid body's acceleration field and
    /// its rate are combinations of [`FIELDS`] (the mass commutes with J), so G_I is a
    /// combination of the responses condensed at construction: no interior solve.
    pub(super) fn solve_rate(&mut self, loads: &RateLoads, out: &mut [ElementVector]) {
        let free = self.reduced_index.len();
        for (d, &r) in self.reduced_index.iter().enumerate() {
            if r != usize::MAX {
                self.rhs[r] = loads.boundary_rate[d];
            }
        }
        for c in &mut self.beams {
            let nb = c.boundary.len();
            let rate = loads.beam_rates[c.beam];
            // d_B in the beam's frame (kept in boundary_work for the second pass).
            for (node, &(s, co)) in c.turns.iter().enumerate() {
                let dofs = &c.boundary[3 * node..3 * node + 3];
                let [x, y, psi] = [0, 1, 2].map(|j| {
                    if dofs[j] < free {
                        loads.displacement[dofs[j]]
                    } else {
                        0.0
                    }
                });
                c.boundary_work[3 * node] = co * x + s * y;
                c.boundary_work[3 * node + 1] = -s * x + co * y;
                c.boundary_work[3 * node + 2] = psi;
            }
            // g = Phi^T G_I + r (J (S d_B + Phi^T f_I) - S J d_B) in the beam's frame.
            let g = &mut c.boundary_rate;
            g.iter_mut().for_each(|v| *v = 0.0);
            for (k, &a) in loads.fields[c.beam].iter().enumerate() {
                if a != 0.0 {
                    axpy(g, a, &c.fields.boundary[k * nb..(k + 1) * nb]);
                }
            }
            for (index, response) in &c.point_loads {
                for (k, &a) in loads.point_loads[*index].iter().enumerate() {
                    if a != 0.0 {
                        axpy(g, a, &response.boundary[k * nb..(k + 1) * nb]);
                    }
                }
            }
            if rate != 0.0 {
                let sd = &mut c.rate_scratch;
                sd.copy_from_slice(&c.condensed_load);
                for node in 0..nb / 3 {
                    let (x, y) = (c.boundary_work[3 * node], c.boundary_work[3 * node + 1]);
                    let column = |j: usize| &c.condensed[j * nb..(j + 1) * nb];
                    // S d_B, and -S J d_B with J d_B = (-y, x, 0) on the node.
                    axpy(sd, x, column(3 * node));
                    axpy(sd, y, column(3 * node + 1));
                    axpy(sd, c.boundary_work[3 * node + 2], column(3 * node + 2));
                    axpy(g, rate * y, column(3 * node));
                    axpy(g, -rate * x, column(3 * node + 1));
                }
                for node in 0..nb / 3 {
                    g[3 * node] -= rate * sd[3 * node + 1];
                    g[3 * node + 1] += rate * sd[3 * node];
                }
            }
            for (node, &(s, co)) in c.turns.iter().enumerate() {
                let g = &c.boundary_rate[3 * node..3 * node + 3];
                let values = [co * g[0] - s * g[1], s * g[0] + co * g[1], g[2]];
                for (value, r) in values.into_iter().zip(&c.reduced_dofs[3 * node..]) {
                    if let Some(r) = *r {
                        self.rhs[r] -= value;
                    }
                }
            }
        }
        if !self.rhs.is_empty() {
            self.reduced.solve_in_place(&mut self.rhs);
        }
        for c in &mut self.beams {
            let ni = c.interior.len();
            let rate = loads.beam_rates[c.beam];
            // y_B = d_B' - r J d_B in the beam's frame.
            for (node, &(s, co)) in c.turns.iter().enumerate() {
                let [x, y, psi] =
                    [0, 1, 2].map(|j| c.reduced_dofs[3 * node + j].map_or(0.0, |r| self.rhs[r]));
                let (dx, dy) = (c.boundary_work[3 * node], c.boundary_work[3 * node + 1]);
                c.boundary_rate[3 * node] = co * x + s * y + rate * dy;
                c.boundary_rate[3 * node + 1] = -s * x + co * y - rate * dx;
                c.boundary_rate[3 * node + 2] = psi;
            }
            // y_I = the condensed responses' sum - Phi y_B.
            let y = &mut c.work;
            y.iter_mut().for_each(|w| *w = 0.0);
            for (k, &a) in loads.fields[c.beam].iter().enumerate() {
                if a != 0.0 {
                    axpy(y, a, &c.fields.interior[k * ni..(k + 1) * ni]);
                }
            }
            for (index, response) in &c.point_loads {
                for (k, &a) in loads.point_loads[*index].iter().enumerate() {
                    if a != 0.0 {
                        axpy(y, a, &response.interior[k * ni..(k + 1) * ni]);
                    }
                }
            }
            for (j, &u) in c.boundary_rate.iter().enumerate() {
                if u != 0.0 {
                    axpy(y, -u, &c.influence[j * ni..(j + 1) * ni]);
                }
            }
            for e in c.elements.clone() {
                let k = 2 * (e - c.elements.start);
                let rate = &mut out[e];
                for (n, place) in c.places[k..k + 3].iter().enumerate() {
                    let values = match *place {
                        Ok(r) => &c.work[r..r + 3],
                        Err(r) => &c.boundary_rate[r..r + 3],
                    };
                    rate.as_mut_slice()[3 * n..3 * n + 3].copy_from_slice(values);
                }
            }
        }
    }
}

/// `y += a x` over the shorter of the two.
#[inline]
fn axpy(y: &mut [f64], a: f64, x: &[f64]) {
    for (y, x) in y.iter_mut().zip(x) {
        *y += a * x;
    }
}

/// `out = R a R^T` for the symmetric column-major `n x n` matrix `a`, R block-diagonal with
/// the rotation [[c, -s, 0], [s, c, 0], [0, 0, 1]] of `turns[k]` = (s, c) on node k's dofs.
fn turn_blocks(turns: &[(f64, f64)], a: &[f64], n: usize, out: &mut [f64]) {
    for (p, &(sp, cp)) in turns.iter().enumerate() {
        for (q, &(sq, cq)) in turns.iter().enumerate().skip(p) {
            let (r, c) = (3 * p, 3 * q);
            // Rows of R_p A_pq, then its columns times R_q^T.
            let mut rows = [[0.0; 3]; 3];
            for j in 0..3 {
                let column = &a[r + (c + j) * n..r + (c + j) * n + 3];
                rows[0][j] = cp * column[0] - sp * column[1];
                rows[1][j] = sp * column[0] + cp * column[1];
                rows[2][j] = column[2];
            }
            for (i, row) in rows.iter().enumerate() {
                let turned = [cq * row[0] - sq * row[1], sq * row[0] + cq * row[1], row[2]];
                for (j, value) in turned.into_iter().enumerate() {
                    out[(r + i) + (c + j) * n] = value;
                    out[(c + j) + (r + i) * n] = value;
                }
            }
        }
    }
}

#[cfg(test)]
pub(super) mod tests {
    use crate::fem::Mesh;
    use crate::fem::assembly::{ElasticLinkage, FemOptions, ModelLevel};
    use crate::kinematics::Kinematics;
    use crate::mechanism::Mechanism;
    use crate::motion::{CrankMotion, LinkMotion};

    /// Every shipped example's description (the benchmark's empty).
    pub(in crate::fem::assembly) const EXAMPLES: [(&str, &str); 6] = [
        (
            "four_bar_loaded",
            include_str!("../../../examples/four_bar_loaded.json"),
        ),
        ("six_bar", include_str!("../../../examples/six_bar.json")),
        (
            "six_bar_ternary",
            include_str!("../../../examples/six_bar_ternary.json"),
        ),
        (
            "slider_crank",
            include_str!("../../../examples/slider_crank.json"),
        ),
        (
            "slider_crank_gas",
            include_str!("../../../examples/slider_crank_gas.json"),
        ),
        ("benchmark", ""),
    ];

    /// The example of description `text` (the benchmark for an empty one).
    pub(in crate::fem::assembly) fn example(text: &str) -> Mechanism {
        if text.is_empty() {
            Mechanism::four_bar_benchmark()
        } else {
            Mechanism::from_json(text).expect("example")
        }
    }

    /// The mesh, the stiffened model and the kinematics of the example of description `text`
    /// at `elements` elements per link.
    pub(in crate::fem::assembly) fn stiffened_model(
        text: &str,
        elements: usize,
    ) -> (Mesh, ElasticLinkage, Kinematics) {
        let mut m = example(text);
        m.set_elements_per_link(elements);
        let mesh = Mesh::from_mechanism(&m);
        let options = FemOptions {
            level: ModelLevel::Stiffened,
            ..Default::default()
        };
        let fem = ElasticLinkage::new(&mesh, options).expect("model");
        let mut kinematics = Kinematics::new(m.linkage()).expect("kinematics");
        kinematics.compute_jerks(true);
        (mesh, fem, kinematics)
    }

    /// The condensed kineto-static solution equals the assembled K(theta)^-1 f to round-off
    /// on every example (pins, welded plates, sliders on guides, point loads, flywheels), at
    /// one and at several elements per link and at crank angles all round.
    #[test]
    fn the_condensed_kineto_static_solution_is_the_assembled_one() {
        for (name, text) in EXAMPLES {
            for elements in [1, 3, 12] {
                let (mesh, mut fem, mut kinematics) = stiffened_model(text, elements);
                assert!(fem.condensation.is_some(), "{name}: condensed");
                let mut motions = vec![LinkMotion::default(); mesh.bodies.len()];
                for load in 0..mesh.loads.len() {
                    fem.set_point_load(load, [1.0e3, -2.0e3], 50.0);
                }
                for k in 0..12 {
                    let crank = CrankMotion {
                        angle: 0.3 + k as f64 * std::f64::consts::TAU / 12.0,
                        speed: 60.0,
                        acceleration: 400.0,
                    };
                    kinematics.solve(&crank, &mut motions).expect("assembles");
                    fem.set_configuration(&motions).expect("configuration");
                    let mut condensed = vec![0.0; fem.free_dofs()];
                    fem.kineto_static(&mut condensed).expect("condensed solve");
                    let mut assembled = fem.load().to_vec();
                    fem.stiffness_solve(&mut assembled)
                        .expect("assembled solve");
                    let size = assembled.iter().fold(0.0_f64, |a, b| a.max(b.abs()));
                    let gap = condensed
                        .iter()
                        .zip(&assembled)
                        .fold(0.0_f64, |a, (x, y)| a.max((x - y).abs()));
                    assert!(size > 0.0, "{name}");
                    assert!(
                        gap <= 1e-10 * size,
                        "{name}, {elements} el., step {k}: {gap:e} of {size:e}"
                    );
                }
            }
        }
    }
}
