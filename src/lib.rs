//! # ked-fmu
//!
//! Kineto-elastodynamic (KED) analysis of flexible planar linkages with 3-node isoparametric
//! Timoshenko beam elements, packaged as FMI 2.0 Co-Simulation FMUs.
//!
//! Layers, each using only the ones below it:
//!
//! ```text
//! fmi2 (C ABI, the only unsafe code)  ->  fmu (variables, FMU packaging)  ->  sim (simulation:
//!                                                                          core + drives)
//!                                                                               |
//!                                              +--------------------------------+
//!                                              v                                v
//!                                    fem (elements, assembly,          kinematics (rigid-body
//!                                    solvers, integrators)             motion of the linkage)
//! ```
//!
//! `fem` and `kinematics` do not import each other: the rigid motion of each link passes
//! between them as plain data ([`motion::LinkMotion`]). [`codec`], the record format of every
//! saved state, and [`shown`], the numbers in messages, depend on nothing else in the crate.
//!
//! Units are SI everywhere inside: m, kg, s, rad, N, Pa.
#![deny(unsafe_code)]
// The documentation is the developers' (`cargo doc --document-private-items`, checked without
// warnings by `scripts/test-all.sh`): public items may link the private ones they rest on.
#![allow(rustdoc::private_intra_doc_links)]

pub mod codec;
pub mod fem;
pub mod fmi2;
pub mod fmu;
pub mod kinematics;
pub mod mechanism;
pub mod motion;
pub mod shown;
pub mod sim;

// The FMI 2.0 functions of this library: the generic layer with the KED models' factory.
export_fmi2!(crate::fmu::create_slave);
