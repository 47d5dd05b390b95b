//! Shift-invert block Krylov (block Lanczos with full, selective reorthogonalisation) in the M
//! inner product for the eigenpairs of one spectrum slice, deflated against the modes already
//! found; its work blocks grow only and are touched only where written.

use super::pencil::{start_vector, ShiftedFactor};
use super::{symmetric_eigen, FeError};
use crate::fe::assemble::mul_vec;
use faer::sparse::SparseColMat;
use faer::{Col, Mat, MatRef, Par, Side};

/// Block shift-invert Krylov (block Lanczos with full reorthogonalisation) in the M inner
/// product for the `nev` eigenpairs nearest `f.sigma`, deflated against `locked`: every step
/// solves (K − σM) W = M Q_j for a block of `block` vectors at once (faer's supernodal
/// triangular solves are memory-bound for one vector: measured 18 ms per vector alone, 4.2 ms
/// in blocks of 8 on a 40k-DOF section model, `examples/rhs_bench.rs`). The Gram–Schmidt
/// coefficients (local pass, full pass, a second full pass only where needed; M inner product)
/// form the projected matrix T = Qᵀ M Op Q; Ritz pairs
/// (θ, Q s) converge when ‖R_{k+1} s_k‖ ≤ tol·|θ| (the block residual of the Krylov
/// relation). Returns (ω² = σ + 1/θ, shapes), unsorted, converged pairs only.
pub(crate) fn si_block_krylov(
    m: &SparseColMat<usize, f64>,
    f: &ShiftedFactor<'_>,
    nev: usize,
    locked: MatRef<'_, f64>,
    (tol, block, always_twice): (f64, usize, bool),
    seed: u64,
    work: &mut KrylovWork,
) -> Result<Vec<f64>, FeError> {
    const PLACE: &str = "eigen::si_block_krylov";
    let n = m.nrows();
    let room = n.saturating_sub(locked.ncols());
    let nev = nev.min(room);
    if nev == 0 {
        return Ok(vec![]);
    }
    let b = block.clamp(1, nev);
    let max_cols = room - room % b;
    if max_cols == 0 {
        return Err(FeError::NoConvergence {
            place: PLACE,
            why: format!("no room for a block of {b} vectors"),
        });
    }
    // Room for 3 basis vectors per wanted mode (1.7–2.7 measured on the slices of the section
    // models), so the blocks rarely grow (each growth copies the used columns into
    // fresh memory); pages of unused room are never touched ([`Columns`]).
    let mut cap = (3 * nev + 2 * b).min(max_cols);
    cap -= cap % b;
    // The big blocks come from `work` (kept across runs and slices; every column is written
    // before it is read, H is cleared).
    let KrylovWork {
        q,
        mq,
        mlocked,
        h,
        ritz,
        steps,
        second_passes,
    } = work;
    cap = cap.max(q.cols(n).min(max_cols) / b * b);
    q.reserve(n, cap, 0);
    mq.reserve(n, cap, 0);
    h.resize_with(cap + b, cap, |_, _| 0.0);
    h.fill(0.0);
    mlocked.reserve(n, locked.ncols(), 0);
    let mut mlocked = mlocked.view_mut(n, locked.ncols());
    let mut tmp = vec![0.0; n];
    // y = M x, straight into the output column when both are contiguous (columns of a Mat).
    let mut mul_m = |src: faer::ColRef<'_, f64>, dst: faer::ColMut<'_, f64>| {
        let mut dst = dst;
        match (
            src.try_as_col_major(),
            faer::reborrow::ReborrowMut::rb_mut(&mut dst).try_as_col_major_mut(),
        ) {
            (Some(x), Some(y)) => mul_vec(m, x.as_slice(), y.as_slice_mut()),
            _ => {
                let x: Vec<f64> = src.iter().copied().collect();
                mul_vec(m, &x, &mut tmp);
                dst.copy_from(faer::ColRef::from_slice(&tmp));
            }
        }
    };
    faer::sparse::linalg::matmul::sparse_dense_matmul(
        faer::reborrow::ReborrowMut::rb_mut(&mut mlocked),
        faer::Accum::Replace,
        m.as_ref(),
        locked,
        1.0,
        Par::Seq,
    );
    let mlocked = faer::reborrow::IntoConst::into_const(mlocked);
    // M-orthonormalises the block `w` (n × b) against Q[:, ..cols] (coefficients added to
    // `coef`, (cols) × b, when given) and `locked`, then within itself (Cholesky QR twice,
    // modified Gram–Schmidt where that fails); returns (orthonormal block, its M-image, R (b × b
    // upper), deficient columns replaced by fresh random directions with a zero R column).
    let mut fresh = 0u64;
    // n × b work blocks, allocated once per run: fresh multi-megabyte matrices per block step
    // cost page faults and page clearing comparable to the products themselves.
    let mut saved = Mat::<f64>::zeros(n, b);
    let mut scratch_nb = Mat::<f64>::zeros(n, b);
    let mut orthonormalise = |w: &mut Mat<f64>,
                              mw: &mut Mat<f64>,
                              q: MatRef<'_, f64>,
                              mq: MatRef<'_, f64>,
                              mut coef: Option<faer::MatMut<'_, f64>>,
                              mul_m: &mut dyn FnMut(
        faer::ColRef<'_, f64>,
        faer::ColMut<'_, f64>,
    )|
     -> Result<Mat<f64>, FeError> {
        use faer::linalg::matmul::matmul;
        use faer::Accum;
        let bw = w.ncols();
        let add_coef = |coef: &mut Option<faer::MatMut<'_, f64>>, row0: usize, c: &Mat<f64>| {
            if let Some(cf) = coef.as_mut() {
                for jj in 0..c.ncols() {
                    for ii in 0..c.nrows() {
                        cf[(row0 + ii, jj)] += c[(ii, jj)];
                    }
                }
            }
        };
        // Local pass against the last two blocks first: in exact arithmetic Op Q_j lies in
        // span(Q_{j−1}, Q_j, Q_{j+1}) (block three-term recurrence), so this removes the large
        // components, and what the full pass below then sees of the older vectors and of the
        // locked modes is at round-off level (Q is kept orthogonal to working precision).
        let nq = q.ncols();
        let nl = (2 * bw).min(nq);
        if nl > 0 {
            let c = project_out(w.as_mut(), q.get(.., nq - nl..), mq.get(.., nq - nl..));
            add_coef(&mut coef, nq - nl, &c);
        }
        // Full classical Gram–Schmidt pass against Q and the locked modes, repeated only where
        // it took more than 1 − 1/√2 of a column's M-norm (Kahan–Parlett "twice is enough":
        // a column that kept ≥ 1/√2 of its norm is orthogonal to working precision). By
        // Pythagoras ‖w_before‖² = ‖w_after‖² + ‖c‖², so the test is ‖c‖² ≤ ‖w_after‖²_M,
        // with ‖w_after‖²_M from the M W the block step needs anyway. Measured: the second
        // pass ran in 0 of 177 block steps on the demo tangent model (block 8), and the modes
        // agreed with those of two full passes within 5e-11 (`SliceStats::second_passes`).
        let mut passes = 0;
        loop {
            let mut removed = vec![0.0f64; bw];
            // Only Q's coefficients enter H (the locked modes are outside the Krylov space).
            for (basis, image, into_h) in [(q, mq, true), (locked, mlocked, false)] {
                if basis.ncols() == 0 {
                    continue;
                }
                let c = project_out(w.as_mut(), basis, image);
                if into_h {
                    add_coef(&mut coef, 0, &c);
                }
                for jj in 0..bw {
                    removed[jj] += c.col(jj).squared_norm_l2();
                }
            }
            passes += 1;
            // M W for the whole block at once (M is read once, not once per column).
            faer::sparse::linalg::matmul::sparse_dense_matmul(
                mw.as_mut(),
                Accum::Replace,
                m.as_ref(),
                w.as_ref(),
                1.0,
                Par::Seq,
            );
            let kept = (0..bw).all(|jj| {
                let after: f64 = w.col(jj).transpose() * mw.col(jj);
                removed[jj] <= after
            });
            if (kept && !always_twice) || passes == 2 || (nq == 0 && locked.ncols() == 0) {
                break;
            }
        }
        *steps += 1;
        *second_passes += passes - 1;
        // Within the block: Cholesky QR twice in the M inner product (one M product per
        // column; W = Q R, G = WᵀMW = LLᵀ, Q = W L⁻ᵀ), unless W is nearly rank-deficient
        // (κ(L) > 1e6), then modified Gram–Schmidt below.
        let saved = saved.get_mut(.., ..bw);
        let mut saved = saved;
        saved.copy_from(&*w);
        let mut r_tot = Mat::<f64>::identity(bw, bw);
        let mut chol_ok = true;
        for _ in 0..2 {
            let g = w.transpose() * &*mw;
            let g = Mat::<f64>::from_fn(bw, bw, |i, k| 0.5 * (g[(i, k)] + g[(k, i)]));
            let Ok(llt) = g.llt(Side::Lower) else {
                chol_ok = false;
                break;
            };
            let l = llt.L();
            let d: Vec<f64> = (0..bw).map(|i| l[(i, i)]).collect();
            let dmax = d.iter().cloned().fold(0.0, f64::max);
            if !(d.iter().all(|x| x.is_finite() && *x > 1e-6 * dmax) && dmax > 0.0) {
                chol_ok = false;
                break;
            }
            let mut linv = Mat::<f64>::zeros(bw, bw);
            faer::linalg::triangular_inverse::invert_lower_triangular(linv.as_mut(), l, Par::Seq);
            let mut tmp = scratch_nb.get_mut(.., ..bw);
            matmul(
                tmp.as_mut(),
                Accum::Replace,
                w.as_ref(),
                linv.transpose(),
                1.0,
                Par::Seq,
            );
            w.copy_from(&tmp);
            matmul(
                tmp.as_mut(),
                Accum::Replace,
                mw.as_ref(),
                linv.transpose(),
                1.0,
                Par::Seq,
            );
            mw.copy_from(&tmp);
            r_tot = l.transpose() * &r_tot;
        }
        if chol_ok {
            return Ok(r_tot);
        }
        w.copy_from(&saved);
        let mut r = Mat::<f64>::zeros(bw, bw);
        for c in 0..bw {
            let mut tries = 0;
            loop {
                let mut col = w.col(c).to_owned();
                let mut mcol = Col::<f64>::zeros(n);
                mul_m(col.as_ref(), mcol.as_mut());
                let norm0 = (col.transpose() * &mcol).max(0.0).sqrt();
                for _ in 0..2 {
                    for p in 0..c {
                        let d: f64 = mw.col(p).transpose() * &col;
                        if tries == 0 {
                            r[(p, c)] += d;
                        }
                        col -= w.col(p) * d;
                    }
                }
                mul_m(col.as_ref(), mcol.as_mut());
                let norm = (col.transpose() * &mcol).max(0.0).sqrt();
                if norm > 1e-10 * norm0.max(f64::MIN_POSITIVE) && norm.is_finite() {
                    if tries == 0 {
                        r[(c, c)] = norm;
                    }
                    w.col_mut(c).copy_from(&col * (1.0 / norm));
                    mw.col_mut(c).copy_from(&mcol * (1.0 / norm));
                    break;
                }
                // Breakdown: an invariant direction; continue with a new random one, deflated.
                tries += 1;
                if tries > 3 {
                    return Err(FeError::NoConvergence {
                        place: PLACE,
                        why: "cannot extend the Krylov basis (deflated space exhausted?)".into(),
                    });
                }
                for p in 0..bw {
                    r[(p, c)] = if p < c { r[(p, c)] } else { 0.0 };
                }
                fresh += 1;
                let v = start_vector(n, seed ^ (0x9e37_79b9_7f4a_7c15u64.wrapping_mul(fresh)));
                let mut nv = Mat::<f64>::from_fn(n, 1, |i, _| v[i]);
                for _ in 0..2 {
                    for (basis, image) in [(q, mq), (locked, mlocked)] {
                        if basis.ncols() > 0 {
                            project_out(nv.as_mut(), basis, image);
                        }
                    }
                }
                w.col_mut(c).copy_from(nv.col(0));
            }
        }
        Ok(r)
    };
    // Start block: random vectors through the operator once (range of (K − σM)⁻¹M).
    let mut w = Mat::<f64>::zeros(n, b);
    for c in 0..b {
        let v = start_vector(n, seed.wrapping_add(c as u64 * 7919));
        let mut mc = Col::<f64>::zeros(n);
        mul_m(faer::ColRef::from_slice(&v), mc.as_mut());
        w.col_mut(c).copy_from(&mc);
    }
    f.solve_in_place(w.as_mut());
    let mut mw = Mat::<f64>::zeros(n, b);
    orthonormalise(
        &mut w,
        &mut mw,
        q.view(n, 0),
        mq.view(n, 0),
        None,
        &mut mul_m,
    )?;
    q.view_mut(n, b).copy_from(&w);
    mq.view_mut(n, b).copy_from(&mw);
    let mut cols = b;
    let first_check = (nev + nev / 2 + b).min(max_cols);
    loop {
        let j0 = cols - b;
        // W = Op Q_j = (K − σM)⁻¹ M Q_j.
        w.copy_from(mq.view(n, cols).get(.., j0..cols));
        f.solve_in_place(w.as_mut());
        let coef = h.get_mut(0..cols, j0..cols);
        let r = {
            let (qv, mqv) = (q.view(n, cols), mq.view(n, cols));
            orthonormalise(&mut w, &mut mw, qv, mqv, Some(coef), &mut mul_m)?
        };
        h.get_mut(cols..cols + b, j0..cols).copy_from(&r);
        let full = cols + b > max_cols;
        if cols >= first_check || full {
            let t = Mat::<f64>::from_fn(cols, cols, |i, k| 0.5 * (h[(i, k)] + h[(k, i)]));
            let (th, s) = symmetric_eigen(t.as_ref())?;
            let mut order: Vec<usize> = (0..cols).collect();
            order.sort_by(|&a, &b| th[b].abs().total_cmp(&th[a].abs()));
            let want: Vec<usize> = order.into_iter().take(nev).collect();
            // Residual of Ritz pair i: ‖R s_i[last block]‖ (Q M-orthonormal).
            let resid = |i: usize| {
                let mut acc = 0.0;
                for a in 0..b {
                    let mut v = 0.0;
                    for c in 0..b {
                        v += r[(a, c)] * s[(j0 + c, i)];
                    }
                    acc += v * v;
                }
                acc.sqrt()
            };
            let ok = |i: usize| resid(i) <= tol * th[i].abs();
            let converged = want.len() == nev && want.iter().all(|&i| ok(i));
            if converged || full {
                let keep: Vec<usize> = want.into_iter().filter(|&i| ok(i)).collect();
                let sm = Mat::<f64>::from_fn(cols, keep.len(), |rr, c| s[(rr, keep[c])]);
                ritz.reserve(n, keep.len(), 0);
                faer::linalg::matmul::matmul(
                    ritz.view_mut(n, keep.len()),
                    faer::Accum::Replace,
                    q.view(n, cols),
                    sm.as_ref(),
                    1.0,
                    Par::Seq,
                );
                return Ok(keep.iter().map(|&i| f.sigma + 1.0 / th[i]).collect());
            }
        }
        if cols + b > cap {
            cap = (cap + cap / 2 + b).min(max_cols);
            cap -= cap % b;
            q.reserve(n, cap, cols);
            mq.reserve(n, cap, cols);
            h.resize_with(cap + b, cap, |_, _| 0.0);
        }
        q.view_mut(n, cols + b).get_mut(.., cols..).copy_from(&w);
        mq.view_mut(n, cols + b).get_mut(.., cols..).copy_from(&mw);
        cols += b;
    }
}

/// w ← w − B (Bₘᵀ w) for a basis B with M-image Bₘ (one classical Gram–Schmidt pass in the M
/// inner product); returns the coefficients Bₘᵀ w.
fn project_out(
    mut w: faer::MatMut<'_, f64>,
    basis: MatRef<'_, f64>,
    image: MatRef<'_, f64>,
) -> Mat<f64> {
    use faer::reborrow::{Reborrow, ReborrowMut};
    let c: Mat<f64> = image.transpose() * w.rb();
    faer::linalg::matmul::matmul(
        w.rb_mut(),
        faer::Accum::Add,
        basis,
        c.as_ref(),
        -1.0,
        Par::Seq,
    );
    c
}

/// n × columns storage that grows only and whose pages are touched only where written: the
/// buffer comes zeroed from the allocator (`vec![0.0; len]` is `calloc`, fresh pages from the
/// kernel), not from a fill. On the demo tangent model the page faults of the basis step cost
/// 11–19 s of system time (≈ 10 µs each on the benchmark VM) before this and the reuse
/// of these blocks.
#[derive(Default)]
pub(crate) struct Columns {
    data: Vec<f64>,
}

impl Columns {
    /// Columns of n rows that fit.
    pub(crate) fn cols(&self, n: usize) -> usize {
        self.data.len().checked_div(n).unwrap_or(0)
    }
    /// Room for `cap` columns of n rows, the first `keep` kept (copied when the buffer grows).
    pub(crate) fn reserve(&mut self, n: usize, cap: usize, keep: usize) {
        if self.data.len() >= n * cap {
            return;
        }
        let mut fresh = vec![0.0; n * cap];
        fresh[..n * keep].copy_from_slice(&self.data[..n * keep]);
        self.data = fresh;
    }
    pub(crate) fn view(&self, n: usize, cols: usize) -> MatRef<'_, f64> {
        MatRef::from_column_major_slice(&self.data[..n * cols], n, cols)
    }
    pub(crate) fn view_mut(&mut self, n: usize, cols: usize) -> faer::MatMut<'_, f64> {
        faer::MatMut::from_column_major_slice_mut(&mut self.data[..n * cols], n, cols)
    }
}

/// Work blocks of [`si_block_krylov`] kept across its runs (n × columns; growing only).
pub(crate) struct KrylovWork {
    pub(crate) q: Columns,
    pub(crate) mq: Columns,
    pub(crate) mlocked: Columns,
    pub(crate) h: Mat<f64>,
    /// The Ritz vectors of the last run (n × the returned count).
    pub(crate) ritz: Columns,
    /// Orthogonalised blocks, and of them those that needed the second full pass.
    pub(crate) steps: usize,
    pub(crate) second_passes: usize,
}

impl KrylovWork {
    pub(crate) fn new() -> Self {
        KrylovWork {
            q: Columns::default(),
            mq: Columns::default(),
            mlocked: Columns::default(),
            h: Mat::new(),
            ritz: Columns::default(),
            steps: 0,
            second_passes: 0,
        }
    }
}
