//! Embedded finite-element foundations for the friction-coupled wheelset–track eigen-solver
//! (issue 3): the typed inputs of the model and their checks by value ([`inputs`]), the CHN60
//! rail section and its quadrilateral mesh ([`section`]), the 8-node hexahedron with
//! incompatible modes ([`hex`]), extrusion and sparse assembly with constraint elimination
//! ([`assemble`]), the track and wheelset substructures ([`track`], [`wheelset`]) joined by the
//! contact ([`contact`]) into the section model ([`model`]), the symmetric and complex
//! eigenproblems ([`eigen`]) and the what-if projection ([`projection`]); reference solvers for
//! tests, benchmarks and examples only ([`reference`]).
//! SI units throughout: metres, kilograms, seconds, newtons, pascals; frequencies in Hz.
//! Everything here is pure computation: no I/O, and no configuration types (the driver,
//! [`crate::modes`], builds the inputs).

pub mod assemble;
pub mod beam;
pub mod contact;
pub mod eigen;
pub mod hex;
pub mod inputs;
pub mod model;
pub mod projection;
pub mod reference;
pub mod section;
pub mod substructure;
pub mod track;
pub mod wheelset;

/// Errors of the FE layer; each message is one line naming the place and what was expected.
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
pub enum FeError {
    /// A parameter is outside its physical range.
    #[error("fe::{place}: {name} = {value} is outside the allowed range {allowed}")]
    BadParameter {
        place: &'static str,
        name: &'static str,
        value: f64,
        allowed: &'static str,
    },
    /// An element has a non-positive Jacobian somewhere (inverted or degenerate geometry).
    #[error("fe::hex: element {element} has Jacobian determinant {det_j:e} <= 0 at a Gauss point")]
    BadJacobian { element: usize, det_j: f64 },
    /// A matrix that must be symmetric positive definite is not.
    #[error("fe::{place}: {what} is not positive definite (Cholesky failed)")]
    NotPositiveDefinite {
        place: &'static str,
        what: &'static str,
    },
    /// A dense or sparse eigen-solve failed to converge.
    #[error("fe::{place}: eigen-solver did not converge ({why})")]
    NoConvergence { place: &'static str, why: String },
    /// Matrix dimensions disagree.
    #[error("fe::{place}: {what} has size {got}, expected {expected}")]
    Dimension {
        place: &'static str,
        what: &'static str,
        got: usize,
        expected: usize,
    },
    /// A degree of freedom index is out of range.
    #[error("fe::assemble: constrained DOF {dof} is out of range (model has {n_dof} DOF)")]
    DofOutOfRange { dof: usize, n_dof: usize },
    /// A wheel carries no load in the curve (quasi-static balance of the centrifugal force,
    /// gravity and the cant): the contact is lost and there is no wheel–rail model.
    #[error(
        "fe::model: the {side} wheel lifts ({load_n:.0} N) at {speed_kmh:.0} km/h on R {radius_m:.0} m \
         with {superelevation_mm:.0} mm superelevation (equilibrium speed {equilibrium_kmh:.0} km/h); \
         expected a speed and cant at which both wheels stay loaded"
    )]
    WheelLift {
        side: &'static str,
        load_n: f64,
        speed_kmh: f64,
        radius_m: f64,
        superelevation_mm: f64,
        equilibrium_kmh: f64,
    },
    /// Sparse matrix construction failed.
    #[error("fe::assemble: sparse matrix construction failed ({why})")]
    Sparse { why: String },
}
