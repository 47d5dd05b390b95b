//! Eigenproblems of the FE model. Symmetric: K φ = ω² M φ for the lowest modes, dense (Cholesky
//! transform M = L Lᵀ, then faer's self-adjoint eigen-solver on L⁻¹ K L⁻ᵀ) for small models, and
//! shift-invert Lanczos with full M-reorthogonalisation over a sparse Cholesky of K − σM for
//! large ones. Production for large models: [`modes_below`], all modes below a frequency by
//! spectrum slicing — Sturm counts from the inertia of sparse LDLᵀ factorisations of K − σM
//! (faer's supernodal/simplicial LDLᵀ, AMD ordering, one symbolic analysis for every shift),
//! (boundaries by regula falsi on the count, in ω), then per slice shift-invert block Krylov
//! (block Lanczos, 12 vectors per block, full reorthogonalisation: a local pass against the
//! last two blocks, then one classical Gram–Schmidt pass against all, repeated only when it
//! removed more than 1 − 1/√2 of a column's norm) in the M inner product at the slice centre,
//! restarted with deflation until the slice's Sturm count is met (finds repeated eigenvalues of symmetric models); a missing mode is a `NoConvergence` error naming the slice. faer's matrix-free
//! Krylov–Schur (`matrix_free::eigen::partial_self_adjoint_eigen`) is wrapped in
//! [`krylov_schur_lowest`] (symmetric operator L⁻¹PMPᵀL⁻ᵀ, single shift below the spectrum)
//! for comparison: it agrees to 1e-11 but needs a Krylov space of 2× the wanted modes and has
//! no count check (measurements in `examples/fe_bench.rs`). Complex: the first-order state matrix A = [[0, ω₀I], [−M⁻¹K/ω₀, −M⁻¹C]] (state
//! [x; ẋ/ω₀], so A's eigenvalues λ are the physical ones, ω₀ only scales) through [`general_eigen`]
//! (faer, sequential blocked QR: the parallel path can hang); per mode the effective damping ratio ζ = −2·Re(λ)/|Im(λ)| and the unstable flag
//! ζ < −1e-5. Units: ω rad/s, f Hz, λ 1/s.

// Dense element and small-matrix kernels read most clearly with explicit indices.
#![allow(clippy::needless_range_loop)]

use super::assemble::{combine, mul_vec};
use super::FeError;
use faer::linalg::solvers::Solve;
use faer::sparse::SparseColMat;
use faer::{c64, Mat, MatRef, Par, Side};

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

fn check_square(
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

/// Eigenvalues and, with `vectors`, right eigenvectors (unit 2-norm columns; else n × 0) of a
/// real non-symmetric matrix, by faer's Hessenberg reduction and blocked multishift QR with
/// aggressive early deflation, **sequential** (`Par::Seq`). faer 0.24.4's parallel path
/// (`Par::rayon`, which `Mat::eigen()` takes from the global setting) never returns on the
/// 1006 × 1006 coarse state matrix of the demo line's tangent short-sleeper section (whose
/// left–right symmetry gives 139 eigenvalue pairs repeated to 1e-9); the same matrix takes
/// 0.52 s sequentially (an earlier note here blamed the blocked QR itself; the sequential
/// blocked QR returns on every state matrix we have, the unblocked `lahqr` takes 2.8× longer).
/// The real-Schur eigenvector back-substitution can return vectors with ‖Au − λu‖ up to
/// 6e-5·‖A‖ for repeated eigenvalues (LAPACK `dgeev`: 3e-13·‖A‖), where the complex Schur
/// form gives 1.5e-14·‖A‖. So vectors come from the real Schur form first (0.64 s on the
/// 1026 × 1026 Suzhou state matrix against scipy's `eig` 0.68 s, one core:
/// `cargo run --release --example dense_eigen_bench target/fe_bench_suzhou/A.mtx`), accepted
/// only if every pair passes the residual check, else from the complex Schur form;
/// eigenvalues alone from the real one. faer discards the QR's non-convergence flag, so every
/// pair is checked: ‖Au − λu‖ ≤ 1e-10·‖A‖_F, else `NoConvergence`.
pub fn general_eigen(a: MatRef<'_, f64>, vectors: bool) -> Result<(Vec<c64>, Mat<c64>), FeError> {
    use faer::linalg::evd::{self, ComputeEigenvectors, EvdParams};
    const PLACE: &str = "eigen::general_eigen";
    let n = a.nrows();
    check_square(PLACE, "A", a, n)?;
    if let Some((i, j)) = (0..n)
        .flat_map(|j| (0..n).map(move |i| (i, j)))
        .find(|&(i, j)| !a[(i, j)].is_finite())
    {
        return Err(FeError::BadParameter {
            place: PLACE,
            name: "matrix entry",
            value: a[(i, j)],
            allowed: "finite",
        });
    }
    let failed = |why: String| FeError::NoConvergence {
        place: PLACE,
        why: format!("{n}x{n} dense eigen: {why}"),
    };
    let stack = |req| faer::dyn_stack::MemBuffer::new(req);
    if !vectors {
        let (lambda, _) = real_schur(a, false)?;
        if lambda
            .iter()
            .any(|z| !(z.re.is_finite() && z.im.is_finite()))
        {
            return Err(failed("non-finite eigenvalue".into()));
        }
        return Ok((lambda, Mat::zeros(n, 0)));
    }
    // Real Schur first (about a third of the complex path's work); its vectors are accepted
    // only if every pair passes the residual check, else the complex path runs.
    if let Ok((lambda, v)) = real_schur_pairs(a) {
        return Ok((lambda, v));
    }
    let ac = Mat::<c64>::from_fn(n, n, |i, j| c64::new(a[(i, j)], 0.0));
    let spec = faer::Spec::new(<EvdParams as faer::Auto<c64>>::auto());
    let mut s = faer::diag::Diag::<c64>::zeros(n);
    let mut v = Mat::<c64>::zeros(n, n);
    let req = evd::evd_scratch::<c64>(
        n,
        ComputeEigenvectors::No,
        ComputeEigenvectors::Yes,
        Par::Seq,
        spec,
    );
    let mut buf = stack(req);
    evd::evd_cplx(
        ac.as_ref(),
        s.as_mut(),
        None,
        Some(v.as_mut()),
        Par::Seq,
        faer::dyn_stack::MemStack::new(&mut buf),
        spec,
    )
    .map_err(|e| failed(format!("{e:?}")))?;
    let sv = s.column_vector();
    let lambda: Vec<c64> = (0..n).map(|i| sv[i]).collect();
    let v = check_pairs(a, &lambda, v)?;
    Ok((lambda, v))
}

/// Eigenvalues from faer's real Schur form (sequential blocked QR) and, with `vectors`, the right
/// eigenvectors in faer's real storage (see [`real_schur_pairs`]).
fn real_schur(a: MatRef<'_, f64>, vectors: bool) -> Result<(Vec<c64>, Option<Mat<f64>>), FeError> {
    use faer::linalg::evd::{self, ComputeEigenvectors, EvdParams};
    let n = a.nrows();
    let spec = faer::Spec::new(<EvdParams as faer::Auto<f64>>::auto());
    let mut s_re = faer::diag::Diag::<f64>::zeros(n);
    let mut s_im = faer::diag::Diag::<f64>::zeros(n);
    let mut ur = vectors.then(|| Mat::<f64>::zeros(n, n));
    let compute = if vectors {
        ComputeEigenvectors::Yes
    } else {
        ComputeEigenvectors::No
    };
    let req = evd::evd_scratch::<f64>(n, ComputeEigenvectors::No, compute, Par::Seq, spec);
    let mut buf = faer::dyn_stack::MemBuffer::new(req);
    evd::evd_real(
        a,
        s_re.as_mut(),
        s_im.as_mut(),
        None,
        ur.as_mut().map(|u| u.as_mut()),
        Par::Seq,
        faer::dyn_stack::MemStack::new(&mut buf),
        spec,
    )
    .map_err(|e| FeError::NoConvergence {
        place: "eigen::general_eigen",
        why: format!("{n}x{n} dense eigen (real Schur): {e:?}"),
    })?;
    let (re, im) = (s_re.column_vector(), s_im.column_vector());
    Ok(((0..n).map(|i| c64::new(re[i], im[i])).collect(), ur))
}

/// Eigenpairs from faer's real Schur form (sequential blocked QR), the vectors unpacked from the real
/// storage (a complex pair in columns k, k + 1 as real and imaginary part of the eigenvalue
/// with positive imaginary part; its conjugate's vector is the conjugate), unit 2-norm, each
/// checked as in [`check_pairs`] (‖Au − λu‖ ≤ 1e-10·‖A‖_F) on the real storage: one real
/// product A·U, and a conjugate's residual is its partner's.
fn real_schur_pairs(a: MatRef<'_, f64>) -> Result<(Vec<c64>, Mat<c64>), FeError> {
    let n = a.nrows();
    let (lambda, ur) = real_schur(a, true)?;
    let ur = ur.expect("vectors requested");
    let failed = |why: String| FeError::NoConvergence {
        place: "eigen::general_eigen",
        why: format!("{n}x{n} dense eigen (real Schur): {why}"),
    };
    let re: Vec<f64> = lambda.iter().map(|z| z.re).collect();
    let im: Vec<f64> = lambda.iter().map(|z| z.im).collect();
    let a_norm = a.norm_l2().max(1e-300);
    let au = a * &ur;
    let check = |k: usize, r: f64, norm: f64| {
        if !(norm > 0.0 && norm.is_finite()) {
            return Err(failed(format!("eigenpair {k} is zero or not finite")));
        }
        let r = r / norm;
        if r.is_nan() || r > 1e-10 * a_norm {
            return Err(failed(format!(
                "pair {k} (λ = {:.6e}{:+.6e}i) has residual {r:.1e} for ‖A‖ {a_norm:.1e}",
                re[k], im[k]
            )));
        }
        Ok(1.0 / norm)
    };
    let mut v = Mat::<c64>::zeros(n, n);
    let mut k = 0;
    while k < n {
        if !(re[k].is_finite() && im[k].is_finite()) {
            return Err(failed(format!("eigenvalue {k} is not finite")));
        }
        if im[k] == 0.0 {
            let (mut r, mut norm) = (0.0, 0.0);
            for i in 0..n {
                r += (au[(i, k)] - re[k] * ur[(i, k)]).powi(2);
                norm += ur[(i, k)].powi(2);
            }
            let s = check(k, r.sqrt(), norm.sqrt())?;
            for i in 0..n {
                v[(i, k)] = c64::new(ur[(i, k)] * s, 0.0);
            }
            k += 1;
        } else {
            if k + 1 >= n || im[k + 1] != -im[k] || re[k + 1] != re[k] {
                return Err(failed(format!("eigenvalue {k} has no conjugate partner")));
            }
            let (mut r, mut norm) = (0.0, 0.0);
            for i in 0..n {
                let z = c64::new(ur[(i, k)], ur[(i, k + 1)]);
                let az = c64::new(au[(i, k)], au[(i, k + 1)]);
                r += (az - lambda[k] * z).norm_sqr();
                norm += z.norm_sqr();
            }
            let s = check(k, r.sqrt(), norm.sqrt())?;
            for i in 0..n {
                let z = c64::new(ur[(i, k)], ur[(i, k + 1)]) * s;
                v[(i, k)] = z;
                v[(i, k + 1)] = z.conj();
            }
            k += 2;
        }
    }
    Ok((lambda, v))
}

/// Normalises every column of `v` to unit 2-norm and checks ‖Au − λu‖ ≤ 1e-10·‖A‖_F for every
/// pair (faer discards the QR's own non-convergence flag).
fn check_pairs(a: MatRef<'_, f64>, lambda: &[c64], mut v: Mat<c64>) -> Result<Mat<c64>, FeError> {
    const PLACE: &str = "eigen::general_eigen";
    let n = a.nrows();
    let failed = |why: String| FeError::NoConvergence {
        place: PLACE,
        why: format!("{n}x{n} dense eigen: {why}"),
    };
    for k in 0..n {
        let norm = (0..n).map(|i| v[(i, k)].norm_sqr()).sum::<f64>().sqrt();
        if !(norm > 0.0 && norm.is_finite() && lambda[k].re.is_finite() && lambda[k].im.is_finite())
        {
            return Err(failed(format!("eigenpair {k} is zero or not finite")));
        }
        for i in 0..n {
            v[(i, k)] /= norm;
        }
    }
    // Residual check, A applied to the real and imaginary parts separately.
    let a_norm = a.norm_l2().max(1e-300);
    let v_re = Mat::<f64>::from_fn(n, n, |i, k| v[(i, k)].re);
    let v_im = Mat::<f64>::from_fn(n, n, |i, k| v[(i, k)].im);
    let (av_re, av_im) = (a * &v_re, a * &v_im);
    let av = Mat::<c64>::from_fn(n, n, |i, k| c64::new(av_re[(i, k)], av_im[(i, k)]));
    for k in 0..n {
        let r = (0..n)
            .map(|i| (av[(i, k)] - lambda[k] * v[(i, k)]).norm_sqr())
            .sum::<f64>()
            .sqrt();
        if r.is_nan() || r > 1e-10 * a_norm {
            return Err(failed(format!(
                "pair {k} (λ = {:.6e}{:+.6e}i) has residual {r:.1e} for ‖A‖ {a_norm:.1e}",
                lambda[k].re, lambda[k].im
            )));
        }
    }
    Ok(v)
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
    let mut state = opt
        .seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407)
        | 1;
    let r0: Vec<f64> = (0..n)
        .map(|_| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        })
        .collect();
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
            // Wanted: the largest |θ| (nearest σ).
            let mut order: Vec<usize> = (0..mm).collect();
            order.sort_by(|&a, &b| th[b].abs().total_cmp(&th[a].abs()));
            let want: Vec<usize> = order.into_iter().take(nev).collect();
            let b_last = beta[mm - 1];
            let converged = want.len() == nev
                && want
                    .iter()
                    .all(|&i| (b_last * s[(mm - 1, i)]).abs() <= opt.tol * th[i].abs());
            if converged {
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

// ---------------------------------------------------------------------------------------------
// Spectrum slicing: all modes below a frequency, with Sturm counts from the LDLᵀ inertia.
// ---------------------------------------------------------------------------------------------

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::cholesky::{
    self as chol, CholeskySymbolicParams, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::SparseColMatRef;
use faer::{Col, Conj};

/// The pencil K − σM on one sparsity pattern (the union of K's and M's) with one symbolic
/// (AMD-ordered) Cholesky analysis shared by every shift.
pub struct ShiftedPencil {
    n: usize,
    pattern: SparseColMat<usize, f64>,
    kv: Vec<f64>,
    mv: Vec<f64>,
    symbolic: SymbolicCholesky<usize>,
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

    fn shifted_values(&self, sigma: f64) -> Vec<f64> {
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

fn start_vector(n: usize, seed: u64) -> Vec<f64> {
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

/// Shift-invert Lanczos in the M inner product for the `nev` eigenpairs nearest `f.sigma`,
/// deflated against `locked` (n × l, M-orthonormal, already found): full reorthogonalisation
/// (twice, blocked through faer matrix–vector products). Returns (ω², shapes) unsorted.
fn si_lanczos(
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
            let b_last = beta[mm - 1];
            let converged = want.len() == nev
                && want
                    .iter()
                    .all(|&i| (b_last * s[(mm - 1, i)]).abs() <= tol * th[i].abs());
            if converged || invariant || mm == room {
                if !converged && want.len() < nev.min(mm) {
                    return Err(FeError::NoConvergence {
                        place: "eigen::si_lanczos",
                        why: format!("{nev} modes not converged after {mm} steps"),
                    });
                }
                // Keep only converged pairs; the caller checks the count against Sturm.
                let keep: Vec<usize> = want
                    .into_iter()
                    .filter(|&i| (b_last * s[(mm - 1, i)]).abs() <= tol * th[i].abs())
                    .collect();
                let sm = Mat::<f64>::from_fn(mm, keep.len(), |r, c| s[(r, keep[c])]);
                let shapes = q.get(.., ..mm) * &sm;
                let omega2 = keep.iter().map(|&i| f.sigma + 1.0 / th[i]).collect();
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

/// Block shift-invert Krylov (block Lanczos with full reorthogonalisation) in the M inner
/// product for the `nev` eigenpairs nearest `f.sigma`, deflated against `locked`: every step
/// solves (K − σM) W = M Q_j for a block of `block` vectors at once (faer's supernodal
/// triangular solves are memory-bound for one vector: measured 18 ms per vector alone, 4.2 ms
/// in blocks of 8 on a 40k-DOF section model, `examples/rhs_bench.rs`). The Gram–Schmidt
/// coefficients (local pass, full pass, a second full pass only where needed; M inner product)
/// form the projected matrix T = Qᵀ M Op Q; Ritz pairs
/// (θ, Q s) converge when ‖R_{k+1} s_k‖ ≤ tol·|θ| (the block residual of the Krylov
/// relation). Returns (ω² = σ + 1/θ, shapes), unsorted, converged pairs only.
fn si_block_krylov(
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
struct Columns {
    data: Vec<f64>,
}

impl Columns {
    /// Columns of n rows that fit.
    fn cols(&self, n: usize) -> usize {
        self.data.len().checked_div(n).unwrap_or(0)
    }
    /// Room for `cap` columns of n rows, the first `keep` kept (copied when the buffer grows).
    fn reserve(&mut self, n: usize, cap: usize, keep: usize) {
        if self.data.len() >= n * cap {
            return;
        }
        let mut fresh = vec![0.0; n * cap];
        fresh[..n * keep].copy_from_slice(&self.data[..n * keep]);
        self.data = fresh;
    }
    fn view(&self, n: usize, cols: usize) -> MatRef<'_, f64> {
        MatRef::from_column_major_slice(&self.data[..n * cols], n, cols)
    }
    fn view_mut(&mut self, n: usize, cols: usize) -> faer::MatMut<'_, f64> {
        faer::MatMut::from_column_major_slice_mut(&mut self.data[..n * cols], n, cols)
    }
}

/// Work blocks of [`si_block_krylov`] kept across its runs (n × columns; growing only).
struct KrylovWork {
    q: Columns,
    mq: Columns,
    mlocked: Columns,
    h: Mat<f64>,
    /// The Ritz vectors of the last run (n × the returned count).
    ritz: Columns,
    /// Orthogonalised blocks, and of them those that needed the second full pass.
    steps: usize,
    second_passes: usize,
}

impl KrylovWork {
    fn new() -> Self {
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

/// Options of [`modes_below`].
#[derive(Debug, Clone, Copy)]
pub struct SliceOptions {
    /// Largest number of modes per spectrum slice (one LDLᵀ and one Lanczos run each).
    pub max_per_slice: usize,
    /// Relative residual tolerance of the Ritz pairs.
    pub tol: f64,
    /// Deflated Lanczos restarts per slice before giving up (finds repeated eigenvalues).
    pub max_rounds: usize,
    /// Seed of the deterministic start vectors.
    pub seed: u64,
    /// Block size of the shift-invert Krylov iteration (1: single-vector Lanczos).
    pub block: usize,
    /// Deflate the previous slice's modes in every run of a slice: the modes just below the
    /// slice, whose shift-inverted eigenvalues are nearly as large as those of the slice's
    /// lowest modes and slow their convergence, are then projected out.
    pub deflate_previous: bool,
    /// Always run the full Gram–Schmidt pass twice (classical CGS2), not only where the first
    /// removed more than 1 − 1/√2 of a column's norm: the reference for benchmarks and tests.
    pub always_twice: bool,
}

impl Default for SliceOptions {
    fn default() -> Self {
        SliceOptions {
            max_per_slice: 200,
            tol: 1e-10,
            max_rounds: 4,
            seed: 0x5eed,
            block: 12,
            deflate_previous: true,
            always_twice: false,
        }
    }
}

/// Statistics of a [`modes_below`] run.
#[derive(Debug, Clone, Default)]
pub struct SliceStats {
    /// Number of LDLᵀ factorisations (Sturm counts and shifts).
    pub factorisations: usize,
    /// Slices as (lower ω², upper ω², Sturm count).
    pub slices: Vec<(f64, f64, usize)>,
    /// Lanczos runs (including deflated restarts).
    pub lanczos_runs: usize,
    /// Block Krylov: orthogonalised blocks, and of them those whose full Gram–Schmidt pass had
    /// to be repeated.
    pub block_steps: usize,
    pub second_passes: usize,
    /// Wall seconds in the LDLᵀ factorisations (Sturm counts and shifts).
    pub factorisation_s: f64,
}

/// ALL modes of K φ = ω² M φ with f < `f_max_hz` (K symmetric positive semi-definite, M
/// positive definite, both triangles stored): the Sturm count of K − ω²_max M (LDLᵀ inertia)
/// gives their number; the interval [−10⁻⁴ω²_max, ω²_max) is cut (more Sturm counts, regula falsi)
/// into slices of 60–100 % of `max_per_slice` modes; each slice is solved by shift-invert
/// block Krylov (`block` > 1) or Lanczos (`block` = 1) at its centre, restarted with deflation
/// until the slice's count is met (repeated eigenvalues of symmetric models need that).
/// With `deflate_previous` (default) every run of a slice also deflates the previous slice's
/// modes, which would otherwise compete with the slice's lowest modes (1.07× on the default
/// Suzhou model, 1.16× on the coarse one, eigenvalues within 1e-12: `basis_bench -- default
/// 8:120:1e-10:0 8:120`). Shapes are M-orthonormal, ω² ascending. Defaults: block 12 and
/// slices ≤ 200 modes; one run, CPU seconds, eigenvalues within 2e-7 of the (2π·1 Hz)² floor
/// across all runs (`basis_bench -- default 12:200 8:200 12:200:1e-10:1:1 16:200 12:160`,
/// `basis_bench -- tangent 12:200 8:200 12:200:1e-10:1:1`):
///
/// | model                         | 12:200 | 8:200 | 16:200 | 12:160 | 12:200 always twice |
/// |-------------------------------|--------|-------|--------|--------|---------------------|
/// | Suzhou default, 513 modes     | 27.5   | 29.1  | 31.0   | 30.9   | 38.0                |
/// | demo tangent S01, 617 modes   | 37.1   | 36.5  |        |        | 49.7                |
///
/// (block 1 / slices ≤ 60 on the coarse Suzhou-like model: 1.8× slower than block 8.)
pub fn modes_below(
    k: &SparseColMat<usize, f64>,
    m: &SparseColMat<usize, f64>,
    f_max_hz: f64,
    opt: SliceOptions,
) -> Result<(Modes, SliceStats), FeError> {
    const PLACE: &str = "eigen::modes_below";
    if !(f_max_hz > 0.0 && f_max_hz.is_finite()) {
        return Err(FeError::BadParameter {
            place: PLACE,
            name: "f_max_hz",
            value: f_max_hz,
            allowed: "> 0 Hz",
        });
    }
    if opt.max_per_slice == 0 || !(opt.tol > 0.0 && opt.tol < 1e-3) {
        return Err(FeError::BadParameter {
            place: PLACE,
            name: "max_per_slice/tol",
            value: opt.tol,
            allowed: "max_per_slice >= 1, 0 < tol < 1e-3",
        });
    }
    let pencil = ShiftedPencil::new(k, m)?;
    let n = pencil.n();
    let mut stats = SliceStats::default();
    let top = (2.0 * std::f64::consts::PI * f_max_hz).powi(2);
    let bottom = -1e-4 * top;
    let n_bottom = timed(&mut stats.factorisation_s, || pencil.count_below(bottom))?;
    let n_top = timed(&mut stats.factorisation_s, || pencil.count_below(top))?;
    stats.factorisations += 2;
    if n_bottom != 0 {
        return Err(FeError::NoConvergence {
            place: PLACE,
            why: format!(
                "{n_bottom} eigenvalues below {bottom:e} rad^2/s^2 (K not semi-definite?)"
            ),
        });
    }
    // Slice boundaries, greedily from the bottom: the next boundary is the highest counted
    // shift whose count adds at most `max_per_slice` modes, accepted when it adds at least 60 %
    // of that (or reaches the top); otherwise a new shift is counted where the counts known
    // so far, interpolated linearly in ω, predict 85 % (regula falsi on the monotone count).
    // Plain bisection of ω² needed 8 counts between the ends for the demo tangent model's 617
    // modes and cut them into 119, 87, 113, 23, 28, 27, 43, 78, 99 (a small slice costs one
    // more factorisation and a Krylov run of 6× its modes instead of 2–3×); this needs 5 for
    // 144, 175, 168, 130 (`basis_bench -- tangent`; 36.8 s CPU for the basis).
    let mut known: Vec<(f64, usize)> = vec![(bottom, 0), (top, n_top)];
    let mut slices: Vec<(f64, f64, usize)> = Vec::new();
    let (mut xa, mut na) = (bottom, 0usize);
    let cap = opt.max_per_slice;
    let mut tries = 0usize;
    while na < n_top {
        // Highest known point within reach, and the first one beyond it.
        let il = known
            .iter()
            .rposition(|&(_, c)| c <= na + cap)
            .expect("the lower boundary is a known point");
        let (xl, nl) = known[il];
        if nl > na && (nl == n_top || nl - na >= (cap * 6 / 10).max(1)) {
            slices.push((xa, xl, nl - na));
            (xa, na) = (xl, nl);
            tries = 0;
            continue;
        }
        let (xr, nr) = known[il + 1];
        if xr - xl <= 1e-9 * top {
            // The count jumps by more than 30 % of a slice within 1e-9 of the range: a cluster
            // (repeated modes). It closes the slice, or is one slice of its own.
            let (xb, nb) = if nl > na { (xl, nl) } else { (xr, nr) };
            slices.push((xa, xb, nb - na));
            (xa, na) = (xb, nb);
            tries = 0;
            continue;
        }
        let target = (na + cap * 85 / 100) as f64;
        // Every third refinement of a boundary bisects (in ω): regula falsi alone converges
        // one-sidedly on a step of the count (a cluster of modes).
        tries += 1;
        let t = if tries % 3 == 0 {
            0.5
        } else {
            ((target - nl as f64) / (nr - nl) as f64).clamp(0.05, 0.95)
        };
        // In ω, not ω²: the section models' modes crowd at low frequency (a third of them
        // below 8 % of the band's ω²), a linear guess in ω² overshoots many times.
        let (wl, wr) = (xl.max(0.0).sqrt(), xr.max(0.0).sqrt());
        let x = (wl + (wr - wl) * t).powi(2).max(xl + 0.05 * (xr - xl));
        let c = timed(&mut stats.factorisation_s, || pencil.count_below(x))?;
        stats.factorisations += 1;
        let pos = known.partition_point(|&(kx, _)| kx < x);
        known.insert(pos, (x, c));
    }
    stats.slices = slices.clone();
    let mut omega2: Vec<f64> = Vec::with_capacity(n_top);
    let mut shapes = Mat::<f64>::zeros(n, n_top);
    let mut filled = 0usize;
    let mut work = KrylovWork::new();
    let mut found = Columns::default();
    for (si, &(a, b, count)) in slices.iter().enumerate() {
        let f = timed(&mut stats.factorisation_s, || pencil.ldlt(0.5 * (a + b)))?;
        stats.factorisations += 1;
        // Deflated in every run: the previous slice's modes (first `prev` columns), then this
        // slice's modes found so far (allocated once).
        let prev = if opt.deflate_previous && si > 0 {
            slices[si - 1].2
        } else {
            0
        };
        // One block for every slice (columns written before they are read).
        found.reserve(n, prev + count, 0);
        if prev > 0 {
            found
                .view_mut(n, prev)
                .copy_from(shapes.get(.., filled - prev..filled));
        }
        let mut w2: Vec<f64> = Vec::new();
        let mut rounds = 0;
        while w2.len() < count {
            if rounds == opt.max_rounds {
                return Err(FeError::NoConvergence {
                    place: PLACE,
                    why: format!(
                        "slice {:.2}..{:.2} Hz: {} of {count} modes (Sturm count) after {rounds} Lanczos runs",
                        a.max(0.0).sqrt() / (2.0 * std::f64::consts::PI),
                        b.sqrt() / (2.0 * std::f64::consts::PI),
                        w2.len()
                    ),
                });
            }
            let seed = opt.seed.wrapping_add((si * 31 + rounds) as u64);
            let locked = found.view(n, prev + w2.len());
            let lanczos_vecs;
            let (ev, vecs) = if opt.block <= 1 {
                let (ev, v) = si_lanczos(m, &f, count - w2.len(), locked, opt.tol, seed)?;
                lanczos_vecs = v;
                (ev, lanczos_vecs.as_ref())
            } else {
                let ev = si_block_krylov(
                    m,
                    &f,
                    count - w2.len(),
                    locked,
                    (opt.tol, opt.block, opt.always_twice),
                    seed,
                    &mut work,
                )?;
                let k = ev.len();
                (ev, work.ritz.view(n, k))
            };
            stats.lanczos_runs += 1;
            rounds += 1;
            let inside: Vec<usize> = (0..ev.len()).filter(|&i| ev[i] >= a && ev[i] < b).collect();
            if w2.len() + inside.len() > count {
                return Err(FeError::NoConvergence {
                    place: PLACE,
                    why: format!(
                        "slice {si}: {} modes found, Sturm count {count}",
                        w2.len() + inside.len()
                    ),
                });
            }
            for &i in &inside {
                found
                    .view_mut(n, prev + count)
                    .col_mut(prev + w2.len())
                    .copy_from(vecs.col(i));
                w2.push(ev[i]);
            }
        }
        if w2.len() != count {
            return Err(FeError::NoConvergence {
                place: PLACE,
                why: format!("slice {si}: {} modes found, Sturm count {count}", w2.len()),
            });
        }
        // Ascending within the slice; the slices are disjoint and ascending, so the whole
        // basis comes out ascending without a second copy of it.
        let mut order: Vec<usize> = (0..count).collect();
        order.sort_by(|&x, &y| w2[x].total_cmp(&w2[y]));
        for (c, &i) in order.iter().enumerate() {
            shapes
                .col_mut(filled + c)
                .copy_from(found.view(n, prev + count).col(prev + i));
            omega2.push(w2[i]);
        }
        filled += count;
    }
    stats.block_steps = work.steps;
    stats.second_passes = work.second_passes;
    debug_assert!(omega2.windows(2).all(|p| p[0] <= p[1]));
    Ok((Modes { omega2, shapes }, stats))
}

/// Runs `f`, adding its wall time to `acc` (seconds).
fn timed<T>(acc: &mut f64, f: impl FnOnce() -> T) -> T {
    let t = std::time::Instant::now();
    let r = f();
    *acc += t.elapsed().as_secs_f64();
    r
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

/// One eigenvalue of the damped (possibly non-symmetric) system.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ComplexMode {
    /// Real part of λ, 1/s.
    pub re: f64,
    /// Imaginary part of λ (≥ 0: one of each conjugate pair), rad/s.
    pub im: f64,
    /// Frequency |Im λ| / 2π, Hz.
    pub freq_hz: f64,
    /// Effective damping ratio −2·Re(λ)/|Im(λ)| (±∞ for real λ).
    pub zeta: f64,
    /// ζ < −1e-5 (a real λ > 0 counts as unstable).
    pub unstable: bool,
}

/// The mode of one eigenvalue λ = re + i·im of a real system, or None for the member with
/// Im λ < 0 of a conjugate pair; |Im λ| ≤ 1e-12·`scale` counts as real.
pub fn complex_mode(re: f64, im: f64, scale: f64) -> Option<ComplexMode> {
    if im < -1e-12 * scale {
        return None;
    }
    let im = if im.abs() <= 1e-12 * scale { 0.0 } else { im };
    let zeta = if im > 0.0 {
        -2.0 * re / im
    } else if re > 0.0 {
        f64::NEG_INFINITY
    } else {
        f64::INFINITY
    };
    Some(ComplexMode {
        re,
        im,
        freq_hz: im / (2.0 * std::f64::consts::PI),
        zeta,
        unstable: zeta < UNSTABLE_ZETA,
    })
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Two identical, uncoupled fixed–fixed spring–mass chains (m = 1, k, N masses each) with
    /// stiffness-proportional damping C = βK: every eigenvalue is double, the structure of a
    /// left–right symmetric track. Closed form per chain mode j: ω_j² = 2k(1 − cos(jπ/(N+1))),
    /// λ = −βω²/2 ± iω√(1 − (βω/2)²). All 4N eigenvalues must match and every returned vector
    /// must satisfy A u = λ u to 1e-12·‖A‖ (faer's default real path leaves ~1e-5 here).
    /// On a matrix with distinct eigenvalues (real and complex), the real-Schur fast path is
    /// accepted (every pair's residual ≤ 1e-10·‖A‖) and gives the eigenvalues of the complex
    /// Schur path, conjugate pairs with conjugate vectors.
    #[test]
    fn real_schur_path_matches_complex_path() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let n = 120;
        let a = Mat::<f64>::from_fn(n, n, |_, _| rng.gen_range(-1.0..1.0));
        let (l_real, v_real) = real_schur_pairs(a.as_ref()).unwrap();
        let v_real = check_pairs(a.as_ref(), &l_real, v_real).expect("real path accepted");
        let n_complex = l_real.iter().filter(|z| z.im != 0.0).count();
        assert!(
            n_complex >= 20 && n_complex < n,
            "{n_complex} complex eigenvalues"
        );
        for k in 0..n - 1 {
            if l_real[k].im > 0.0 {
                assert_eq!(l_real[k + 1], l_real[k].conj());
                for i in 0..n {
                    assert_eq!(v_real[(i, k + 1)], v_real[(i, k)].conj());
                }
            }
        }
        // The complex path, forced, as the oracle of the eigenvalues.
        let ac = Mat::<c64>::from_fn(n, n, |i, j| c64::new(a[(i, j)], 0.0));
        let l_cplx = ac.eigenvalues().unwrap();
        let mut unmatched = l_cplx.clone();
        for p in &l_real {
            let (j, d) = unmatched
                .iter()
                .enumerate()
                .map(|(j, q)| (j, (p - q).norm()))
                .min_by(|x, y| x.1.partial_cmp(&y.1).unwrap())
                .unwrap();
            assert!(
                d < 1e-10 * a.norm_l2(),
                "{p}: nearest complex-path eigenvalue {d:e} away"
            );
            unmatched.swap_remove(j);
        }
    }

    #[test]
    fn general_eigen_repeated_eigenvalues_closed_form_and_residuals() {
        let (n_chain, k, beta) = (60usize, 4.0e6, 2.0e-5);
        let n = 2 * n_chain;
        let mut kk = Mat::<f64>::zeros(n, n);
        for c in 0..2 {
            let o = c * n_chain;
            for i in 0..n_chain {
                kk[(o + i, o + i)] = 2.0 * k;
                if i + 1 < n_chain {
                    kk[(o + i, o + i + 1)] = -k;
                    kk[(o + i + 1, o + i)] = -k;
                }
            }
        }
        let w0 = (2.0 * k).sqrt();
        let a = Mat::<f64>::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
            (true, true) => 0.0,
            (true, false) => {
                if j - n == i {
                    w0
                } else {
                    0.0
                }
            }
            (false, true) => -kk[(i - n, j)] / w0,
            (false, false) => -beta * kk[(i - n, j - n)],
        });
        let (lambda, v) = general_eigen(a.as_ref(), true).unwrap();
        assert_eq!(lambda.len(), 2 * n);
        let mut expected: Vec<c64> = Vec::new();
        for j in 1..=n_chain {
            let w2 =
                2.0 * k * (1.0 - (j as f64 * std::f64::consts::PI / (n_chain as f64 + 1.0)).cos());
            let w = w2.sqrt();
            let re = -beta * w2 / 2.0;
            let im = w * (1.0 - (beta * w / 2.0).powi(2)).sqrt();
            for _ in 0..2 {
                expected.push(c64::new(re, im));
                expected.push(c64::new(re, -im));
            }
        }
        let key = |z: &c64| (z.im, z.re);
        let mut got = lambda.clone();
        got.sort_by(|x, y| key(x).partial_cmp(&key(y)).unwrap());
        expected.sort_by(|x, y| key(x).partial_cmp(&key(y)).unwrap());
        let scale = expected.iter().map(|z| z.norm()).fold(0.0, f64::max);
        for (g, e) in got.iter().zip(&expected) {
            assert!(
                (g - e).norm() < 1e-10 * scale,
                "eigenvalue {g} vs closed form {e}"
            );
        }
        let a_norm = a.norm_l2();
        let ac = Mat::<c64>::from_fn(2 * n, 2 * n, |i, j| c64::new(a[(i, j)], 0.0));
        let av = &ac * &v;
        for c in 0..2 * n {
            let r = (0..2 * n)
                .map(|i| (av[(i, c)] - lambda[c] * v[(i, c)]).norm_sqr())
                .sum::<f64>()
                .sqrt();
            assert!(
                r < 1e-12 * a_norm,
                "pair {c}: residual {r:e}, ‖A‖ {a_norm:e}"
            );
        }
        // The real-Schur fast path is rejected here by the residual check (faer 0.24.4's
        // vectors for repeated eigenvalues are wrong), so the result above came from the
        // complex fallback. Should this start to pass, faer has fixed the defect.
        let real = real_schur_pairs(a.as_ref())
            .and_then(|(l, v)| check_pairs(a.as_ref(), &l, v).map(|_| ()));
        assert!(
            matches!(real, Err(FeError::NoConvergence { .. })),
            "real Schur path: {real:?}"
        );
        // Eigenvalues alone (real path) agree as well.
        let (only, _) = general_eigen(a.as_ref(), false).unwrap();
        let mut only = only;
        only.sort_by(|x, y| key(x).partial_cmp(&key(y)).unwrap());
        for (g, e) in only.iter().zip(&expected) {
            assert!(
                (g - e).norm() < 1e-10 * scale,
                "eigenvalue {g} vs closed form {e}"
            );
        }
    }

    #[test]
    fn general_eigen_rejects_non_finite_entries() {
        let mut a = Mat::<f64>::identity(3, 3);
        a[(1, 2)] = f64::NAN;
        let e = general_eigen(a.as_ref(), true).unwrap_err().to_string();
        assert!(e.contains("finite"), "{e}");
    }

    #[test]
    fn damped_oscillator_zeta_matches_definition() {
        // m = 1, c = 2ζω, k = ω²: λ = −ζω ± iω√(1−ζ²), ζ_eff = 2ζ/√(1−ζ²).
        let (w, z) = (100.0, 0.05);
        let m = Mat::<f64>::from_fn(1, 1, |_, _| 1.0);
        let c = Mat::<f64>::from_fn(1, 1, |_, _| 2.0 * z * w);
        let k = Mat::<f64>::from_fn(1, 1, |_, _| w * w);
        let modes = state_space_modes(m.as_ref(), Some(c.as_ref()), k.as_ref(), w).unwrap();
        assert_eq!(modes.len(), 1);
        let md = modes[0];
        assert!((md.re + z * w).abs() < 1e-9 * w);
        assert!((md.im - w * (1.0 - z * z).sqrt()).abs() < 1e-9 * w);
        assert!((md.zeta - 2.0 * z / (1.0 - z * z).sqrt()).abs() < 1e-10);
        assert!(!md.unstable);
    }

    /// Cantilever steel bar 20 × 20 mm × 0.4 m (square: bending pairs are exactly repeated),
    /// clamped at z = 0; returns free K, M.
    fn cantilever() -> (SparseColMat<usize, f64>, SparseColMat<usize, f64>) {
        use crate::fe::{assemble as asm, hex, section};
        let sec = section::rectangle_mesh(0.02, 0.02, 2, 2).unwrap();
        let z = asm::uniform_layers(0.4, 14).unwrap();
        let mesh = asm::extrude(&sec, &z).unwrap();
        let (k, m) =
            asm::assemble(&mesh, &hex::Material::STEEL, hex::HexKind::Incompatible).unwrap();
        let fixed: Vec<usize> = mesh
            .layer_nodes(0)
            .flat_map(|nd| (0..3).map(move |c| asm::dof(nd, c)))
            .collect();
        let red = asm::Reduction::new(mesh.n_dof(), &fixed).unwrap();
        (red.reduce(&k).unwrap(), red.reduce(&m).unwrap())
    }

    #[test]
    fn sliced_modes_match_dense_with_sturm_count() {
        let (k, m) = cantilever();
        let n = k.nrows();
        let (kd, md) = (
            crate::fe::assemble::to_dense(&k),
            crate::fe::assemble::to_dense(&m),
        );
        let dense = dense_symmetric(kd.as_ref(), md.as_ref(), n, -1.0).unwrap();
        let f_max = 20_000.0;
        let w2max = (2.0 * std::f64::consts::PI * f_max).powi(2);
        let n_dense = dense.omega2.iter().filter(|&&w| w < w2max).count();
        // Sturm counts at several shifts against the dense spectrum.
        let pencil = ShiftedPencil::new(&k, &m).unwrap();
        for f in [50.0, 700.0, 5000.0, f_max] {
            let s = (2.0 * std::f64::consts::PI * f).powi(2);
            let want = dense.omega2.iter().filter(|&&w| w < s).count();
            assert_eq!(
                pencil.count_below(s).unwrap(),
                want,
                "Sturm count at {f} Hz"
            );
        }
        // Single-vector Lanczos (block 1) and block Krylov (2, 3, 7 vectors per block), with
        // and without the previous slice's modes deflated, selective and always-twice
        // Gram–Schmidt.
        for (block, deflate_previous, always_twice) in [
            (1, true, false),
            (2, true, false),
            (3, true, false),
            (7, true, false),
            (3, false, false),
            (3, true, true),
        ] {
            // Small slices force several shifts and deflated restarts on the repeated pairs.
            let opt = SliceOptions {
                max_per_slice: 7,
                block,
                deflate_previous,
                always_twice,
                ..Default::default()
            };
            let (modes, stats) = modes_below(&k, &m, f_max, opt).unwrap();
            assert!(stats.slices.len() >= 3, "{stats:?}");
            assert!(stats.slices.iter().all(|s| s.2 <= 7), "{stats:?}");
            if block > 1 {
                assert!(stats.block_steps > 0, "{stats:?}");
                if always_twice {
                    // Every block after the start block (no Q, no locked modes) gets two passes.
                    assert!(stats.second_passes >= stats.block_steps - stats.lanczos_runs);
                }
            }
            assert!(n_dense >= 20, "test model too stiff: {n_dense} modes");
            assert_eq!(modes.omega2.len(), n_dense);
            for (a, b) in modes.omega2.iter().zip(&dense.omega2) {
                assert!((a - b).abs() <= 1e-8 * b, "{a} vs {b}");
            }
            // M-orthonormal and K-diagonal.
            let phi = &modes.shapes;
            let g = phi.transpose() * &md * phi;
            let h = phi.transpose() * &kd * phi;
            for i in 0..g.nrows() {
                for j in 0..g.ncols() {
                    let e = if i == j { 1.0 } else { 0.0 };
                    assert!(
                        (g[(i, j)] - e).abs() < 1e-8,
                        "M-orth {i} {j}: {}",
                        g[(i, j)]
                    );
                    let ke = if i == j { modes.omega2[i] } else { 0.0 };
                    assert!((h[(i, j)] - ke).abs() < 1e-7 * modes.omega2[n_dense - 1]);
                }
            }
        }
    }

    #[test]
    fn slicing_with_tiny_slices_terminates_and_keeps_every_mode() {
        // Slices of at most 1 or 2 modes: the cut search must make progress on every step and
        // keep a pair of repeated eigenvalues (the cantilever is square: bending pairs) as one
        // slice when it cannot be cut.
        let (k, m) = cantilever();
        let (kd, md) = (
            crate::fe::assemble::to_dense(&k),
            crate::fe::assemble::to_dense(&m),
        );
        let dense = dense_symmetric(kd.as_ref(), md.as_ref(), k.nrows(), -1.0).unwrap();
        let f_max = 5_000.0;
        let top = (2.0 * std::f64::consts::PI * f_max).powi(2);
        let want: Vec<f64> = dense.omega2.iter().copied().filter(|&w| w < top).collect();
        assert!(want.len() >= 6, "{} modes", want.len());
        for cap in [1, 2] {
            let opt = SliceOptions {
                max_per_slice: cap,
                block: 2,
                ..Default::default()
            };
            let (modes, stats) = modes_below(&k, &m, f_max, opt).unwrap();
            assert_eq!(modes.omega2.len(), want.len(), "cap {cap}: {stats:?}");
            for (a, b) in modes.omega2.iter().zip(&want) {
                assert!((a - b).abs() <= 1e-8 * b, "cap {cap}: {a} vs {b}");
            }
            for &(lo, hi, count) in &stats.slices {
                assert!(count >= 1, "cap {cap}: empty slice {stats:?}");
                // More than `cap` only for a cluster: its modes within the cut tolerance.
                if count > cap {
                    let inside: Vec<f64> = want
                        .iter()
                        .copied()
                        .filter(|&w| w >= lo && w < hi)
                        .collect();
                    let spread = inside.last().unwrap() - inside.first().unwrap();
                    assert!(
                        spread <= 1e-8 * top,
                        "cap {cap}: slice {lo}..{hi} of {count} modes spread {spread}"
                    );
                }
            }
        }
    }

    #[test]
    fn faer_krylov_schur_matches_dense() {
        let (k, m) = cantilever();
        let n = k.nrows();
        let (kd, md) = (
            crate::fe::assemble::to_dense(&k),
            crate::fe::assemble::to_dense(&m),
        );
        let dense = dense_symmetric(kd.as_ref(), md.as_ref(), n, -1.0).unwrap();
        let ks = krylov_schur_lowest(&k, &m, 24, -1.0, 1e-12).unwrap();
        for (a, b) in ks.omega2.iter().zip(&dense.omega2) {
            assert!((a - b).abs() <= 1e-8 * b, "{a} vs {b}");
        }
        let g = ks.shapes.transpose() * &md * &ks.shapes;
        for i in 0..g.nrows() {
            assert!((g[(i, i)] - 1.0).abs() < 1e-8);
        }
    }

    #[test]
    fn modes_below_rejects_bad_frequency() {
        let (k, m) = cantilever();
        let e = modes_below(&k, &m, -5.0, SliceOptions::default()).unwrap_err();
        assert!(matches!(
            e,
            FeError::BadParameter {
                name: "f_max_hz",
                ..
            }
        ));
    }
}
