//! The shifted pencil K − σM: one symbolic (AMD-ordered) analysis of the union pattern for every
//! shift, numeric LDLᵀ factorisations with their inertia (the Sturm count: negative pivots =
//! eigenvalues below σ), solves with the factor; buffers kept across factorisations. Also the
//! deterministic start vectors of the Krylov iterations.

use super::FeError;
use crate::fe::assemble::combine;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::cholesky::{
    self as chol, CholeskySymbolicParams, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::{SparseColMat, SparseColMatRef};
use faer::{Conj, Par, Side};

/// The pencil K − σM on one sparsity pattern (the union of K's and M's) with one symbolic
/// (AMD-ordered) Cholesky analysis shared by every shift.
pub struct ShiftedPencil {
    n: usize,
    pub(crate) pattern: SparseColMat<usize, f64>,
    kv: Vec<f64>,
    mv: Vec<f64>,
    pub(crate) symbolic: SymbolicCholesky<usize>,
    /// Factor value buffers of dropped factorisations, reused by the next one: a fresh
    /// 200 MB buffer per shift costs page faults and kernel page clearing comparable to a
    /// third of the factorisation.
    spare: std::sync::Mutex<Vec<Vec<f64>>>,
    /// The numeric factorisation's scratch, likewise kept.
    scratch: std::sync::Mutex<Option<MemBuffer>>,
    /// The values of K − σM and the triangular solves' scratch, likewise kept.
    shifted: std::sync::Mutex<Vec<f64>>,
    solve_scratch: std::sync::Mutex<Option<MemBuffer>>,
}

/// A numeric LDLᵀ factorisation of K − σM with its inertia.
pub struct ShiftedFactor<'a> {
    pencil: &'a ShiftedPencil,
    /// The shift σ, rad²/s².
    pub sigma: f64,
    values: Vec<f64>,
    /// Number of negative pivots = number of eigenvalues ω² < σ (Sylvester's law of inertia).
    pub negatives: usize,
}

impl ShiftedPencil {
    /// Analyses the pattern of K − σM (K, M square, equal size, both triangles stored).
    pub fn new(
        k: &SparseColMat<usize, f64>,
        m: &SparseColMat<usize, f64>,
    ) -> Result<Self, FeError> {
        let n = k.nrows();
        if k.ncols() != n || m.nrows() != n || m.ncols() != n {
            return Err(FeError::Dimension {
                place: "eigen::ShiftedPencil",
                what: "M",
                got: m.nrows().max(m.ncols()),
                expected: n,
            });
        }
        // Same triplet order in both calls, so both come out on the same (union) pattern.
        let kp = combine(1.0, k, 0.0, m)?;
        let mp = combine(0.0, k, 1.0, m)?;
        if kp.symbolic().col_ptr() != mp.symbolic().col_ptr()
            || kp.symbolic().row_idx() != mp.symbolic().row_idx()
        {
            return Err(FeError::Sparse {
                why: "K and M union patterns differ".into(),
            });
        }
        let symbolic = chol::factorize_symbolic_cholesky(
            kp.symbolic(),
            Side::Lower,
            SymmetricOrdering::Amd,
            CholeskySymbolicParams::default(),
        )
        .map_err(|e| FeError::Sparse {
            why: format!("symbolic Cholesky: {e:?}"),
        })?;
        Ok(ShiftedPencil {
            n,
            kv: kp.val().to_vec(),
            mv: mp.val().to_vec(),
            pattern: kp,
            symbolic,
            spare: std::sync::Mutex::new(Vec::new()),
            scratch: std::sync::Mutex::new(None),
            shifted: std::sync::Mutex::new(Vec::new()),
            solve_scratch: std::sync::Mutex::new(None),
        })
    }

    /// Number of DOF.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Non-zeros of the factor L (fill-in measure).
    pub fn factor_nnz(&self) -> usize {
        self.symbolic.len_val()
    }

    pub(crate) fn shifted_values(&self, sigma: f64) -> Vec<f64> {
        let mut v = self
            .shifted
            .lock()
            .map(|mut s| std::mem::take(&mut *s))
            .unwrap_or_default();
        v.clear();
        v.extend(self.kv.iter().zip(&self.mv).map(|(k, m)| k - sigma * m));
        v
    }

    /// LDLᵀ of K − σM (no pivoting, so σ must not sit on an eigenvalue: a zero or non-finite
    /// pivot is reported as `NoConvergence`) and its inertia.
    pub fn ldlt(&self, sigma: f64) -> Result<ShiftedFactor<'_>, FeError> {
        let a_vals = self.shifted_values(sigma);
        let a = SparseColMatRef::new(self.pattern.symbolic(), &a_vals);
        let len = self.symbolic.len_val();
        let mut values = match self.spare.lock().ok().and_then(|mut s| s.pop()) {
            Some(mut v) => {
                v.clear();
                v.resize(len, 0.0);
                v
            }
            None => vec![0.0; len],
        };
        let req = self
            .symbolic
            .factorize_numeric_ldlt_scratch::<f64>(Par::Seq, Default::default());
        // The factorisation's scratch, kept for the next one (same symbolic, same size).
        let mut scratch = self.scratch.lock().ok().and_then(|mut s| s.take());
        let buf = scratch.get_or_insert_with(|| MemBuffer::new(req));
        let factored = self
            .symbolic
            .factorize_numeric_ldlt(
                &mut values,
                a,
                Side::Lower,
                faer::linalg::cholesky::ldlt::factor::LdltRegularization::default(),
                Par::Seq,
                MemStack::new(buf),
                Default::default(),
            )
            .map(|_| ());
        if let Ok(mut s) = self.scratch.lock() {
            *s = scratch;
        }
        if let Ok(mut s) = self.shifted.lock() {
            *s = a_vals;
        }
        factored.map_err(|e| FeError::NoConvergence {
            place: "eigen::ShiftedPencil::ldlt",
            why: format!("LDLT of K - sigma*M failed at sigma = {sigma:e} ({e:?})"),
        })?;
        let mut negatives = 0usize;
        let mut bad = None;
        let mut visit = |d: f64| {
            if !d.is_finite() || d == 0.0 {
                bad = Some(d);
            } else if d < 0.0 {
                negatives += 1;
            }
        };
        match self.symbolic.raw() {
            SymbolicCholeskyRaw::Simplicial(s) => {
                let (cp, ri) = (s.col_ptr(), s.row_idx());
                for j in 0..self.n {
                    // The diagonal (D) is the first stored entry of each column of L.
                    debug_assert_eq!(ri[cp[j]], j);
                    visit(values[cp[j]]);
                }
            }
            SymbolicCholeskyRaw::Supernodal(s) => {
                let r = chol::supernodal::SupernodalLdltRef::new(s, &values);
                for sn in 0..s.n_supernodes() {
                    let v = r.supernode(sn).val();
                    for i in 0..v.ncols() {
                        visit(v[(i, i)]);
                    }
                }
            }
        }
        if let Some(d) = bad {
            self.give_back(values);
            return Err(FeError::NoConvergence {
                place: "eigen::ShiftedPencil::ldlt",
                why: format!("pivot {d:e} at sigma = {sigma:e} (shift on an eigenvalue?)"),
            });
        }
        Ok(ShiftedFactor {
            pencil: self,
            sigma,
            values,
            negatives,
        })
    }

    /// Sturm count: the number of eigenvalues ω² < `sigma`.
    pub fn count_below(&self, sigma: f64) -> Result<usize, FeError> {
        Ok(self.ldlt(sigma)?.negatives)
    }

    /// Keeps a factor value buffer for the next factorisation (at most two are kept).
    fn give_back(&self, values: Vec<f64>) {
        if let Ok(mut s) = self.spare.lock() {
            if s.len() < 2 {
                s.push(values);
            }
        }
    }
}

impl Drop for ShiftedFactor<'_> {
    fn drop(&mut self) {
        self.pencil.give_back(std::mem::take(&mut self.values));
    }
}

impl ShiftedFactor<'_> {
    /// Solves (K − σM) x = b in place (columns of `rhs`).
    pub fn solve_in_place(&self, rhs: faer::MatMut<'_, f64>) {
        let sym = &self.pencil.symbolic;
        let req = sym.solve_in_place_scratch::<f64>(rhs.ncols(), Par::Seq);
        // Kept across solves (a fresh n × columns buffer per block step is fresh pages).
        let mut kept = self
            .pencil
            .solve_scratch
            .lock()
            .ok()
            .and_then(|mut s| s.take())
            .filter(|b| b.len() >= req.size_bytes());
        let buf = kept.get_or_insert_with(|| MemBuffer::new(req));
        chol::LdltRef::new(sym, &self.values).solve_in_place_with_conj(
            Conj::No,
            rhs,
            Par::Seq,
            MemStack::new(buf),
        );
        if let Ok(mut s) = self.pencil.solve_scratch.lock() {
            *s = kept;
        }
    }
}

/// A deterministic pseudo-random start vector (xorshift from `seed`), entries in [−½, ½).
pub(crate) fn start_vector(n: usize, seed: u64) -> Vec<f64> {
    let mut state = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407)
        | 1;
    (0..n)
        .map(|_| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        })
        .collect()
}
