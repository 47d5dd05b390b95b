//! The dense non-symmetric eigen step of the what-if engine: eigenvalues and right
//! eigenvectors of the projected state matrix ([`general_eigen`], faer's sequential blocked
//! QR, real Schur vectors where every pair passes the residual check, else the complex Schur
//! form), and one eigenvalue as a mode with its damping ratio ([`complex_mode`]).

use super::{check_square, FeError, UNSTABLE_ZETA};
use faer::{c64, Mat, MatRef, Par};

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
pub(super) fn real_schur_pairs(a: MatRef<'_, f64>) -> Result<(Vec<c64>, Mat<c64>), FeError> {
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
pub(super) fn check_pairs(
    a: MatRef<'_, f64>,
    lambda: &[c64],
    mut v: Mat<c64>,
) -> Result<Mat<c64>, FeError> {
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
