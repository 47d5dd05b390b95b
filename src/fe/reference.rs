//! Reference solvers, used only by tests, benchmarks and examples: nothing on the production
//! path ([`crate::modes`], [`super::model`], [`super::projection`]) calls them. Dense symmetric
//! eigen ([`dense_symmetric`], the oracle of the sparse solvers), shift-invert Lanczos with
//! full reorthogonalisation ([`lanczos`], the lowest modes of a substructure; `si_lanczos`, its
//! deflated per-slice form), faer's matrix-free Krylov–Schur ([`krylov_schur_lowest`]: agrees
//! with [`super::eigen::modes_below`] to 1e-11 but needs a Krylov space of 2× the wanted modes
//! and has no count check; `examples/fe_bench.rs`), the dense state-space eigenvalues of
//! M ẍ + C ẋ + K x = 0 ([`state_space_modes`]), and spectrum slicing with single-vector
//! Lanczos or always-twice Gram–Schmidt in every slice ([`modes_below_with`]:
//! `examples/basis_bench.rs`).

// Dense kernels read most clearly with explicit indices.
#![allow(clippy::needless_range_loop)]

use super::assemble::{combine, mul_vec};
use super::eigen::pencil::{start_vector, ShiftedFactor, ShiftedPencil};
/// Spectrum slicing with another solver in every slice: single-vector shift-invert Lanczos
/// (`SliceMethod::Lanczos`, `si_lanczos`; the reference of the block size, `basis_bench` with
/// block 1), or block Krylov with the full Gram–Schmidt pass always run twice (classical CGS2,
/// `SliceMethod::BlockKrylov { always_twice: true }`; the reference of the selective second
/// pass). `BlockKrylov { always_twice: false }` is [`super::eigen::modes_below`] itself.
pub use super::eigen::slicing::{slice_modes as modes_below_with, Method as SliceMethod};
use super::eigen::{
    check_square, complex_mode, general_eigen, symmetric_eigen, ComplexMode, Modes,
};
use super::FeError;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::solvers::Solve;
use faer::sparse::linalg::cholesky::{self as chol, SymbolicCholesky, SymbolicCholeskyRaw};
use faer::sparse::{SparseColMat, SparseColMatRef};
use faer::{Col, Conj, Mat, MatRef, Par, Side};

/// The Ritz pairs of a Lanczos tridiagonal T (diagonal α, off-diagonal β), and the `nev`
/// wanted: the largest |θ| (nearest the shift) first.
struct Ritz {
    th: Vec<f64>,
    s: Mat<f64>,
    want: Vec<usize>,
    /// The last β (the residual's factor).
    b_last: f64,
}

impl Ritz {
    fn of(alpha: &[f64], beta: &[f64], nev: usize) -> Result<Ritz, FeError> {
        let mm = alpha.len();
        let t = Mat::<f64>::from_fn(mm, mm, |i, k| {
            if i == k {
                alpha[i]
            } else if i + 1 == k {
                beta[i]
            } else if k + 1 == i {
                beta[k]
            } else {
                0.0
            }
        });
        let (th, s) = symmetric_eigen(t.as_ref())?;
        let mut order: Vec<usize> = (0..mm).collect();
        order.sort_by(|&a, &b| th[b].abs().total_cmp(&th[a].abs()));
        let want: Vec<usize> = order.into_iter().take(nev).collect();
        Ok(Ritz {
            th,
            s,
            want,
            b_last: beta[mm - 1],
        })
    }

    /// Ritz pair i meets ‖β_last·s_last,i‖ ≤ tol·|θ_i|.
    fn ok(&self, i: usize, tol: f64) -> bool {
        (self.b_last * self.s[(self.s.nrows() - 1, i)]).abs() <= tol * self.th[i].abs()
    }

    /// All `nev` wanted pairs found and converged.
    fn converged(&self, nev: usize, tol: f64) -> bool {
        self.want.len() == nev && self.want.iter().all(|&i| self.ok(i, tol))
    }
}

/// The `n_modes` modes of K φ = ω² M φ nearest the shift `sigma` (rad²/s²), dense: with
/// K − σM = L Lᵀ (σ below the spectrum makes it positive definite, e.g. a small negative value
/// for free structures) the symmetric matrix L⁻¹ M L⁻ᵀ has eigenvalues 1/(ω² − σ); transforming
/// with K − σM instead of M keeps the lowest modes accurate to a few ε relative, where the
/// M-transform's error grows like ε·ω²_max/ω² (measured 2e-7 on a 252-DOF bar).
pub fn dense_symmetric(
    k: MatRef<'_, f64>,
    m: MatRef<'_, f64>,
    n_modes: usize,
    sigma: f64,
) -> Result<Modes, FeError> {
    let n = k.nrows();
    check_square("eigen::dense_symmetric", "K", k, n)?;
    check_square("eigen::dense_symmetric", "M", m, n)?;
    let ks = Mat::<f64>::from_fn(n, n, |i, j| k[(i, j)] - sigma * m[(i, j)]);
    let llt = ks
        .llt(Side::Lower)
        .map_err(|_| FeError::NotPositiveDefinite {
            place: "eigen::dense_symmetric",
            what: "K - sigma*M (shift inside the spectrum?)",
        })?;
    let l = llt.L();
    let mut x = m.to_owned();
    faer::linalg::triangular_solve::solve_lower_triangular_in_place(l, x.as_mut(), Par::Seq);
    let mut c = x.transpose().to_owned();
    faer::linalg::triangular_solve::solve_lower_triangular_in_place(l, c.as_mut(), Par::Seq);
    let cs = Mat::<f64>::from_fn(n, n, |i, j| 0.5 * (c[(i, j)] + c[(j, i)]));
    let (mu, u) = symmetric_eigen(cs.as_ref())?;
    // Largest μ = nearest σ; ascending μ, so take from the end.
    let nm = n_modes.min(n);
    let idx: Vec<usize> = (0..nm).map(|i| n - 1 - i).collect();
    if let Some(&bad) = idx.iter().find(|&&i| mu[i] <= 0.0) {
        return Err(FeError::NoConvergence {
            place: "eigen::dense_symmetric",
            why: format!("non-positive inverse eigenvalue {}", mu[bad]),
        });
    }
    let mut shapes = Mat::<f64>::from_fn(n, nm, |r, c| u[(r, idx[c])]);
    faer::linalg::triangular_solve::solve_upper_triangular_in_place(
        l.transpose(),
        shapes.as_mut(),
        Par::Seq,
    );
    // yᵀy = 1 gives φᵀ(K − σM)φ = 1, so φᵀMφ = μ: rescale to M-orthonormal.
    for (c, &i) in idx.iter().enumerate() {
        let s = 1.0 / mu[i].sqrt();
        shapes.col_mut(c).iter_mut().for_each(|v| *v *= s);
    }
    Ok(Modes {
        omega2: idx.iter().map(|&i| sigma + 1.0 / mu[i]).collect(),
        shapes,
    })
}

/// Options of the shift-invert Lanczos solver.
#[derive(Debug, Clone, Copy)]
pub struct LanczosOptions {
    /// Shift σ (rad²/s²); the modes nearest σ are found. Below the spectrum (e.g. a small
    /// negative value for free structures) gives the lowest modes.
    pub sigma: f64,
    /// Relative residual tolerance ‖Kφ − ω²Mφ‖-estimate / |θ|.
    pub tol: f64,
    /// Seed of the deterministic start vector.
    pub seed: u64,
}

impl Default for LanczosOptions {
    fn default() -> Self {
        LanczosOptions {
            sigma: -1.0,
            tol: 1e-10,
            seed: 0x5eed,
        }
    }
}

/// The `n_modes` modes of K φ = ω² M φ nearest the shift (sparse K, M symmetric, both triangles
/// stored): shift-invert Lanczos with full reorthogonalisation; the Krylov space grows until
/// every wanted Ritz pair meets the tolerance.
pub fn lanczos(
    k: &SparseColMat<usize, f64>,
    m: &SparseColMat<usize, f64>,
    n_modes: usize,
    opt: LanczosOptions,
) -> Result<Modes, FeError> {
    let n = k.nrows();
    if m.nrows() != n || k.ncols() != n || m.ncols() != n {
        return Err(FeError::Dimension {
            place: "eigen::lanczos",
            what: "M",
            got: m.nrows(),
            expected: n,
        });
    }
    let nev = n_modes.min(n);
    if nev == 0 {
        return Ok(Modes {
            omega2: vec![],
            shapes: Mat::zeros(n, 0),
        });
    }
    let ks = combine(1.0, k, -opt.sigma, m)?;
    let llt = ks
        .sp_cholesky(Side::Lower)
        .map_err(|_| FeError::NotPositiveDefinite {
            place: "eigen::lanczos",
            what: "K - sigma*M (shift inside the spectrum?)",
        })?;
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let solve = |rhs: &[f64]| {
        let mut buf = Mat::<f64>::from_fn(n, 1, |i, _| rhs[i]);
        llt.solve_in_place(buf.as_mut());
        (0..n).map(|i| buf[(i, 0)]).collect::<Vec<f64>>()
    };
    // Deterministic start vector, mapped once through the operator to lie in the range of M.
    let r0 = start_vector(n, opt.seed);
    let mut mr = vec![0.0; n];
    mul_vec(m, &r0, &mut mr);
    let r = solve(&mr);
    mul_vec(m, &r, &mut mr);
    let b0 = dot(&r, &mr).sqrt();
    let mut q: Vec<Vec<f64>> = vec![r.iter().map(|x| x / b0).collect()];
    let mut mq: Vec<Vec<f64>> = vec![mr.iter().map(|x| x / b0).collect()];
    let (mut alpha, mut beta): (Vec<f64>, Vec<f64>) = (Vec::new(), Vec::new());
    let mut next_check = (2 * nev + 10).min(n);
    loop {
        let j = alpha.len();
        let mut w = solve(&mq[j]);
        alpha.push(dot(&w, &mq[j]));
        // Full reorthogonalisation (twice) in the M inner product.
        for _ in 0..2 {
            for i in 0..=j {
                let c = dot(&w, &mq[i]);
                w.iter_mut().zip(&q[i]).for_each(|(x, y)| *x -= c * y);
            }
        }
        let mut mw = vec![0.0; n];
        mul_vec(m, &w, &mut mw);
        let b = dot(&w, &mw).max(0.0).sqrt();
        let invariant = b <= 1e-13 * alpha[j].abs().max(f64::MIN_POSITIVE);
        beta.push(if invariant { 0.0 } else { b });
        let mm = alpha.len();
        if mm >= next_check || invariant || mm == n {
            let ritz = Ritz::of(&alpha, &beta, nev)?;
            if ritz.converged(nev, opt.tol) {
                let Ritz { th, s, want, .. } = ritz;
                let mut pairs: Vec<(f64, usize)> =
                    want.iter().map(|&i| (opt.sigma + 1.0 / th[i], i)).collect();
                pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
                let shapes = Mat::<f64>::from_fn(n, nev, |r, c| {
                    let i = pairs[c].1;
                    (0..mm).map(|k| q[k][r] * s[(k, i)]).sum()
                });
                return Ok(Modes {
                    omega2: pairs.iter().map(|p| p.0).collect(),
                    shapes,
                });
            }
            if invariant || mm == n {
                return Err(FeError::NoConvergence {
                    place: "eigen::lanczos",
                    why: format!(
                        "{nev} modes not converged after {mm} Lanczos steps (model has {n} DOF)"
                    ),
                });
            }
            next_check = (mm + nev.max(10)).min(n);
        }
        q.push(w.iter().map(|x| x / b).collect());
        mq.push(mw.iter().map(|x| x / b).collect());
    }
}

/// Shift-invert Lanczos in the M inner product for the `nev` eigenpairs nearest `f.sigma`,
/// deflated against `locked` (n × l, M-orthonormal, already found): full reorthogonalisation
/// (twice, blocked through faer matrix–vector products). Returns (ω², shapes) unsorted.
pub(crate) fn si_lanczos(
    m: &SparseColMat<usize, f64>,
    f: &ShiftedFactor<'_>,
    nev: usize,
    locked: MatRef<'_, f64>,
    tol: f64,
    seed: u64,
) -> Result<(Vec<f64>, Mat<f64>), FeError> {
    let n = m.nrows();
    let room = n.saturating_sub(locked.ncols());
    let nev = nev.min(room);
    if nev == 0 {
        return Ok((vec![], Mat::zeros(n, 0)));
    }
    let mut cap = (2 * nev + 20).min(room);
    // Q and M·Q are both stored, so the reorthogonalisation costs no extra M products.
    let mut q = Mat::<f64>::zeros(n, cap);
    let mut mqm = Mat::<f64>::zeros(n, cap);
    let mut mlocked = Mat::<f64>::zeros(n, locked.ncols());
    let mut mw = vec![0.0; n];
    for c in 0..locked.ncols() {
        let x: Vec<f64> = (0..n).map(|i| locked[(i, c)]).collect();
        mul_vec(m, &x, &mut mw);
        mlocked.col_mut(c).copy_from(faer::ColRef::from_slice(&mw));
    }
    // M-orthogonalise w against Q[:, ..j] and `locked`, twice (cᵢ = (Mqᵢ)ᵀw); returns M·w.
    let reorth =
        |w: &mut Col<f64>, qv: MatRef<'_, f64>, mqv: MatRef<'_, f64>, mw: &mut Vec<f64>| {
            for _ in 0..2 {
                for (basis, mbasis) in [(qv, mqv), (locked, mlocked.as_ref())] {
                    if basis.ncols() > 0 {
                        let c = mbasis.transpose() * &*w;
                        *w -= basis * &c;
                    }
                }
            }
            mul_vec(m, w.as_ref().try_as_col_major().unwrap().as_slice(), mw);
        };
    // Start vector through the operator once (range of (K − σM)⁻¹M), then deflated.
    let r0 = start_vector(n, seed);
    mul_vec(m, &r0, &mut mw);
    let mut w = Col::<f64>::from_fn(n, |i| mw[i]);
    f.solve_in_place(w.as_mat_mut());
    reorth(&mut w, q.get(.., ..0), mqm.get(.., ..0), &mut mw);
    let b0 = w.iter().zip(&mw).map(|(a, b)| a * b).sum::<f64>().sqrt();
    if b0.is_nan() || b0 <= 0.0 {
        return Err(FeError::NoConvergence {
            place: "eigen::si_lanczos",
            why: "start vector lies in the deflated space".into(),
        });
    }
    q.col_mut(0).copy_from(&w * (1.0 / b0));
    mqm.col_mut(0)
        .copy_from(faer::ColRef::from_slice(&mw) * (1.0 / b0));
    let (mut alpha, mut beta): (Vec<f64>, Vec<f64>) = (Vec::new(), Vec::new());
    let mut next_check = (nev + nev / 2 + 10).min(room);
    loop {
        let j = alpha.len();
        let mut w = mqm.col(j).to_owned();
        f.solve_in_place(w.as_mat_mut());
        let aj: f64 = mqm.col(j).transpose() * &w;
        alpha.push(aj);
        reorth(&mut w, q.get(.., ..j + 1), mqm.get(.., ..j + 1), &mut mw);
        let b = w
            .iter()
            .zip(&mw)
            .map(|(a, b)| a * b)
            .sum::<f64>()
            .max(0.0)
            .sqrt();
        let invariant = b <= 1e-13 * alpha[j].abs().max(f64::MIN_POSITIVE);
        beta.push(if invariant { 0.0 } else { b });
        let mm = alpha.len();
        if mm >= next_check || invariant || mm == room {
            let ritz = Ritz::of(&alpha, &beta, nev)?;
            let converged = ritz.converged(nev, tol);
            if converged || invariant || mm == room {
                if !converged && ritz.want.len() < nev.min(mm) {
                    return Err(FeError::NoConvergence {
                        place: "eigen::si_lanczos",
                        why: format!("{nev} modes not converged after {mm} steps"),
                    });
                }
                // Keep only converged pairs; the caller checks the count against Sturm.
                let keep: Vec<usize> = ritz
                    .want
                    .iter()
                    .copied()
                    .filter(|&i| ritz.ok(i, tol))
                    .collect();
                let sm = Mat::<f64>::from_fn(mm, keep.len(), |r, c| ritz.s[(r, keep[c])]);
                let shapes = q.get(.., ..mm) * &sm;
                let omega2 = keep.iter().map(|&i| f.sigma + 1.0 / ritz.th[i]).collect();
                return Ok((omega2, shapes));
            }
            next_check = (mm + nev / 2 + 10).min(room);
        }
        if mm >= cap {
            cap = (cap + cap / 2 + 10).min(room);
            q.resize_with(n, cap, |_, _| 0.0);
            mqm.resize_with(n, cap, |_, _| 0.0);
        }
        q.col_mut(mm).copy_from(&w * (1.0 / b));
        mqm.col_mut(mm)
            .copy_from(faer::ColRef::from_slice(&mw) * (1.0 / b));
    }
}

/// faer's matrix-free Krylov–Schur (`matrix_free::eigen::partial_self_adjoint_eigen`) on the
/// symmetric shift-invert operator L⁻¹ P M Pᵀ L⁻ᵀ, K − σM = Pᵀ L Lᵀ P (σ below the spectrum):
/// the `n_modes` lowest modes, M-orthonormal, ascending. Kept for comparison with
/// [`modes_below`] (see `examples/fe_bench.rs`); it has no inertia check of its own.
pub fn krylov_schur_lowest(
    k: &SparseColMat<usize, f64>,
    m: &SparseColMat<usize, f64>,
    n_modes: usize,
    sigma: f64,
    tol: f64,
) -> Result<Modes, FeError> {
    const PLACE: &str = "eigen::krylov_schur_lowest";
    let pencil = ShiftedPencil::new(k, m)?;
    let n = pencil.n();
    let nev = n_modes.min(n);
    let a_vals = pencil.shifted_values(sigma);
    let a = SparseColMatRef::new(pencil.pattern.symbolic(), &a_vals);
    let sym = &pencil.symbolic;
    let mut values = vec![0.0; sym.len_val()];
    {
        let req = sym.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default());
        let mut buf = MemBuffer::new(req);
        sym.factorize_numeric_llt(
            &mut values,
            a,
            Side::Lower,
            Default::default(),
            Par::Seq,
            MemStack::new(&mut buf),
            Default::default(),
        )
        .map_err(|_| FeError::NotPositiveDefinite {
            place: PLACE,
            what: "K - sigma*M (shift inside the spectrum?)",
        })?;
    }
    let op = ShiftInvertOp {
        sym,
        values: &values,
        m,
    };
    let mut vecs = Mat::<f64>::zeros(n, nev);
    let mut vals = vec![0.0; nev];
    let v0 = Col::<f64>::from_fn(n, |i| start_vector(n, 0x5eed)[i]);
    let params = faer::matrix_free::eigen::PartialEigenParams::default();
    let req =
        faer::matrix_free::eigen::partial_self_adjoint_eigen_scratch(&op, nev, Par::Seq, params);
    let mut buf = MemBuffer::new(req);
    let info = faer::matrix_free::eigen::partial_self_adjoint_eigen(
        vecs.as_mut(),
        &mut vals,
        &op,
        v0.as_ref(),
        tol,
        Par::Seq,
        MemStack::new(&mut buf),
        params,
    );
    if info.n_converged_eigen < nev {
        return Err(FeError::NoConvergence {
            place: PLACE,
            why: format!("{} of {nev} eigenpairs converged", info.n_converged_eigen),
        });
    }
    // φ = Pᵀ L⁻ᵀ y, scaled by 1/√θ to be M-orthonormal.
    op.l_transpose_solve(vecs.as_mut());
    let perm = sym.perm();
    let mut order: Vec<usize> = (0..nev).collect();
    order.sort_by(|&x, &y| vals[y].total_cmp(&vals[x]));
    if let Some(&bad) = order.iter().find(|&&i| vals[i] <= 0.0) {
        return Err(FeError::NoConvergence {
            place: PLACE,
            why: format!("non-positive inverse eigenvalue {}", vals[bad]),
        });
    }
    let shapes = Mat::<f64>::from_fn(n, nev, |r, c| {
        let i = order[c];
        let rp = perm.map_or(r, |p| p.arrays().1[r]);
        vecs[(rp, i)] / vals[i].sqrt()
    });
    Ok(Modes {
        omega2: order.iter().map(|&i| sigma + 1.0 / vals[i]).collect(),
        shapes,
    })
}

struct ShiftInvertOp<'a> {
    sym: &'a SymbolicCholesky<usize>,
    values: &'a [f64],
    m: &'a SparseColMat<usize, f64>,
}

impl std::fmt::Debug for ShiftInvertOp<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "ShiftInvertOp(n = {})", self.m.nrows())
    }
}

impl ShiftInvertOp<'_> {
    fn l_solve(&self, x: faer::MatMut<'_, f64>) {
        match self.sym.raw() {
            SymbolicCholeskyRaw::Simplicial(s) => {
                let l = SparseColMatRef::new(s.factor(), self.values);
                faer::sparse::linalg::triangular_solve::solve_lower_triangular_in_place(
                    l,
                    Conj::No,
                    x,
                    Par::Seq,
                );
            }
            SymbolicCholeskyRaw::Supernodal(s) => {
                let mut buf = MemBuffer::new(s.solve_in_place_scratch::<f64>(x.ncols(), Par::Seq));
                chol::supernodal::SupernodalLltRef::new(s, self.values).l_solve_with_conj(
                    Conj::No,
                    x,
                    Par::Seq,
                    MemStack::new(&mut buf),
                );
            }
        }
    }
    fn l_transpose_solve(&self, x: faer::MatMut<'_, f64>) {
        match self.sym.raw() {
            SymbolicCholeskyRaw::Simplicial(s) => {
                let l = SparseColMatRef::new(s.factor(), self.values);
                faer::sparse::linalg::triangular_solve::solve_lower_triangular_transpose_in_place(
                    l,
                    Conj::No,
                    x,
                    Par::Seq,
                );
            }
            SymbolicCholeskyRaw::Supernodal(s) => {
                let mut buf = MemBuffer::new(s.solve_in_place_scratch::<f64>(x.ncols(), Par::Seq));
                chol::supernodal::SupernodalLltRef::new(s, self.values)
                    .l_transpose_solve_with_conj(Conj::No, x, Par::Seq, MemStack::new(&mut buf));
            }
        }
    }
}

impl faer::matrix_free::LinOp<f64> for ShiftInvertOp<'_> {
    fn apply_scratch(&self, _rhs_ncols: usize, _par: Par) -> faer::dyn_stack::StackReq {
        faer::dyn_stack::StackReq::EMPTY
    }
    fn nrows(&self) -> usize {
        self.m.nrows()
    }
    fn ncols(&self) -> usize {
        self.m.nrows()
    }
    fn apply(
        &self,
        out: faer::MatMut<'_, f64>,
        rhs: MatRef<'_, f64>,
        _par: Par,
        _stack: &mut MemStack,
    ) {
        let n = self.m.nrows();
        let mut out = out;
        let mut y = rhs.to_owned();
        self.l_transpose_solve(y.as_mut());
        let (fwd, inv) = match self.sym.perm() {
            Some(p) => (p.arrays().0.to_vec(), p.arrays().1.to_vec()),
            None => ((0..n).collect(), (0..n).collect()),
        };
        let mut x = vec![0.0; n];
        let mut mx = vec![0.0; n];
        for c in 0..y.ncols() {
            // Pᵀ: x[fwd[i]] = y[i]; then M; then P: z[i] = (Mx)[fwd[i]].
            for i in 0..n {
                x[fwd[i]] = y[(i, c)];
            }
            mul_vec(self.m, &x, &mut mx);
            for i in 0..n {
                out[(i, c)] = mx[fwd[i]];
            }
        }
        let _ = inv;
        self.l_solve(out);
    }
    fn conj_apply(
        &self,
        out: faer::MatMut<'_, f64>,
        rhs: MatRef<'_, f64>,
        par: Par,
        stack: &mut MemStack,
    ) {
        self.apply(out, rhs, par, stack)
    }
}

/// Eigenvalues of M ẍ + C ẋ + K x = 0 (K may be non-symmetric) through the scaled state matrix;
/// returns one mode per conjugate pair (Im ≥ 0), sorted by frequency. `omega0` (rad/s, > 0)
/// scales the velocity states for conditioning. Real eigenvalues are reported with im = 0.
pub fn state_space_modes(
    m: MatRef<'_, f64>,
    c: Option<MatRef<'_, f64>>,
    k: MatRef<'_, f64>,
    omega0: f64,
) -> Result<Vec<ComplexMode>, FeError> {
    let n = m.nrows();
    check_square("eigen::state_space_modes", "M", m, n)?;
    check_square("eigen::state_space_modes", "K", k, n)?;
    if let Some(c) = c {
        check_square("eigen::state_space_modes", "C", c, n)?;
    }
    if !(omega0 > 0.0 && omega0.is_finite()) {
        return Err(FeError::BadParameter {
            place: "eigen::state_space_modes",
            name: "omega0",
            value: omega0,
            allowed: "> 0 rad/s",
        });
    }
    let llt = m
        .llt(Side::Lower)
        .map_err(|_| FeError::NotPositiveDefinite {
            place: "eigen::state_space_modes",
            what: "M",
        })?;
    let mk = llt.solve(k);
    let mc = c.map(|c| llt.solve(c));
    let a = Mat::<f64>::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
        (true, true) => 0.0,
        (true, false) => {
            if j - n == i {
                omega0
            } else {
                0.0
            }
        }
        (false, true) => -mk[(i - n, j)] / omega0,
        (false, false) => mc.as_ref().map_or(0.0, |c| -c[(i - n, j - n)]),
    });
    let (ev, _) = general_eigen(a.as_ref(), false)?;
    let mut out: Vec<ComplexMode> = Vec::new();
    let scale = ev
        .iter()
        .map(|z| z.re.abs().max(z.im.abs()))
        .fold(0.0, f64::max)
        .max(1e-300);
    for z in &ev {
        if let Some(md) = complex_mode(z.re, z.im, scale) {
            out.push(md);
        }
    }
    out.sort_by(|a, b| a.freq_hz.total_cmp(&b.freq_hz).then(a.re.total_cmp(&b.re)));
    Ok(out)
}
