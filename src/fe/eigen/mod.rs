//! Eigenproblems of the FE model (production path). Symmetric: [`modes_below`], all modes
//! below a frequency by spectrum slicing — Sturm counts from the inertia of sparse LDLᵀ
//! factorisations of K − σM ([`pencil`]: faer's supernodal/simplicial LDLᵀ, AMD ordering, one
//! symbolic analysis for every shift; boundaries by regula falsi on the count, in ω), then per
//! slice shift-invert block Krylov ([`krylov`]: block Lanczos, 12 vectors per block, full
//! reorthogonalisation: a local pass against the last two blocks, then one classical
//! Gram–Schmidt pass against all, repeated only when it removed more than 1 − 1/√2 of a
//! column's norm) in the M inner product at the slice centre, restarted with deflation until
//! the slice's Sturm count is met ([`slicing`]; finds repeated eigenvalues of symmetric
//! models); a missing mode is a `NoConvergence` error naming the slice. Complex: the dense
//! non-symmetric step [`general_eigen`] ([`dense`]: faer, sequential blocked QR — the parallel
//! path can hang; real Schur vectors where every pair passes the residual check, else the
//! complex Schur form); per mode the effective damping ratio ζ = −2·Re(λ)/|Im(λ)| and the
//! unstable flag ζ < −1e-5 ([`complex_mode`]). Units: ω rad/s, f Hz, λ 1/s.
//!
//! The reference solvers that tests, benchmarks and examples compare against (dense
//! symmetric, plain Lanczos, faer's Krylov–Schur, the dense state-space eigen, slicing with
//! single-vector Lanczos or always-twice Gram–Schmidt) are in [`super::reference`], outside
//! this path.

// Dense element and small-matrix kernels read most clearly with explicit indices.
#![allow(clippy::needless_range_loop)]

mod dense;
pub(crate) mod krylov;
pub(crate) mod pencil;
pub(crate) mod slicing;
#[cfg(test)]
mod tests;

pub use dense::{complex_mode, general_eigen, ComplexMode};
pub use pencil::{ShiftedFactor, ShiftedPencil};
pub use slicing::{modes_below, SliceOptions, SliceStats};

use super::FeError;
use faer::{Mat, MatRef, Par};

/// Threshold on ζ below which a mode is flagged unstable.
pub const UNSTABLE_ZETA: f64 = -1e-5;

/// Undamped modes: ω² ascending and M-orthonormal shapes (one column per mode).
#[derive(Debug, Clone)]
pub struct Modes {
    /// Eigenvalues ω², rad²/s².
    pub omega2: Vec<f64>,
    /// Mode shapes, n × n_modes, φᵀ M φ = I.
    pub shapes: Mat<f64>,
}

impl Modes {
    /// Natural frequencies f = √max(ω², 0) / 2π, Hz.
    pub fn freq_hz(&self) -> Vec<f64> {
        self.omega2
            .iter()
            .map(|w| w.max(0.0).sqrt() / (2.0 * std::f64::consts::PI))
            .collect()
    }
}

pub(crate) fn check_square(
    place: &'static str,
    what: &'static str,
    a: MatRef<'_, f64>,
    n: usize,
) -> Result<(), FeError> {
    if a.nrows() != n || a.ncols() != n {
        return Err(FeError::Dimension {
            place,
            what,
            got: a.nrows().max(a.ncols()),
            expected: n,
        });
    }
    Ok(())
}

/// Symmetric eigen-decomposition (lower triangle read) by faer's tridiagonal QR iteration:
/// the divide-and-conquer default loses accuracy on the strongly graded spectra of FE models
/// (measured: backward error ~2e8·ε·‖A‖ at n = 252), QR iteration keeps it at the ε·‖A‖ level.
pub fn symmetric_eigen(a: MatRef<'_, f64>) -> Result<(Vec<f64>, Mat<f64>), FeError> {
    use faer::linalg::evd::{self, ComputeEigenvectors, SelfAdjointEvdParams};
    let n = a.nrows();
    let mut params = <SelfAdjointEvdParams as faer::Auto<f64>>::auto();
    params.recursion_threshold = usize::MAX;
    let mut u = Mat::<f64>::zeros(n, n);
    let mut s = faer::diag::Diag::<f64>::zeros(n);
    let req =
        evd::self_adjoint_evd_scratch::<f64>(n, ComputeEigenvectors::Yes, Par::Seq, params.into());
    let mut buf = faer::dyn_stack::MemBuffer::new(req);
    evd::self_adjoint_evd(
        a,
        s.as_mut(),
        Some(u.as_mut()),
        Par::Seq,
        faer::dyn_stack::MemStack::new(&mut buf),
        params.into(),
    )
    .map_err(|e| FeError::NoConvergence {
        place: "eigen::symmetric_eigen",
        why: format!("{e:?}"),
    })?;
    let sv = s.column_vector();
    Ok(((0..n).map(|i| sv[i]).collect(), u))
}
