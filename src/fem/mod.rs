//! Finite elements of the KED model: element kernels, the mesh (plain data, built from a
//! mechanism description by the one builder [`Mesh::from_mechanism`]), assembly of the elastic
//! model, the banded solver, time integration, periodic steady state and modes.
//!
//! The system equation (seed paper, eq. 22):
//!
//! ```text
//! M d2(delta) + C d(delta) + [K(theta) + K_G(theta)] delta = P - M d2(R0)
//! ```
//!
//! `delta`: elastic nodal dofs (u, v, psi) in GLOBAL coordinates; M constant; K = T K0 T^T
//! with the beams' rigid angles; C = alpha M + beta K (Rayleigh); K_G the optional geometric
//! stiffness from the kineto-static axial forces; d2(R0) the rigid-body nodal accelerations.

pub mod assembly;
pub mod element;
pub mod integrator;
pub mod mesh;
pub mod modes;
pub mod reissner;
pub mod skyline;
pub mod sparse;
pub mod steady;

pub use assembly::{ElasticLinkage, FemError, ModelLevel, ProbeResult};
pub use integrator::{ElasticState, Integrator, IntegratorKind};
pub use mesh::{Mesh, PrescribedDof};
