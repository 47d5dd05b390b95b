//! Tests of the production eigen-solvers against closed forms and the reference solvers.

use super::dense::{check_pairs, real_schur_pairs};
use super::*;
use crate::fe::reference::{
    dense_symmetric, krylov_schur_lowest, modes_below_with, state_space_modes, SliceMethod,
};
use faer::c64;
use faer::sparse::SparseColMat;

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
        let w2 = 2.0 * k * (1.0 - (j as f64 * std::f64::consts::PI / (n_chain as f64 + 1.0)).cos());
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
    let real =
        real_schur_pairs(a.as_ref()).and_then(|(l, v)| check_pairs(a.as_ref(), &l, v).map(|_| ()));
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
    let (k, m) = asm::assemble(&mesh, &hex::Material::STEEL, hex::HexKind::Incompatible).unwrap();
    let fixed: Vec<usize> = mesh
        .layer_nodes(0)
        .flat_map(|nd| (0..3).map(move |c| asm::dof(nd, c)))
        .collect();
    let red = asm::Reduction::new(mesh.n_dof(), &fixed).unwrap();
    (red.reduce(&k).unwrap(), red.reduce(&m).unwrap())
}

/// Sparse K and M, their dense copies, and all modes by the dense reference solver.
type WithDense = (Sparse, Sparse, Mat<f64>, Mat<f64>, Modes);
type Sparse = SparseColMat<usize, f64>;

/// The cantilever, its dense K and M, and all its modes by the dense reference solver.
fn cantilever_dense() -> WithDense {
    let (k, m) = cantilever();
    let (kd, md) = (
        crate::fe::assemble::to_dense(&k),
        crate::fe::assemble::to_dense(&m),
    );
    let dense = dense_symmetric(kd.as_ref(), md.as_ref(), k.nrows(), -1.0).unwrap();
    (k, m, kd, md, dense)
}

#[test]
fn sliced_modes_match_dense_with_sturm_count() {
    let (k, m, kd, md, dense) = cantilever_dense();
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
            ..Default::default()
        };
        let method = if block == 1 {
            SliceMethod::Lanczos
        } else {
            SliceMethod::BlockKrylov { always_twice }
        };
        let (modes, stats) = modes_below_with(&k, &m, f_max, opt, method).unwrap();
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
    let (k, m, _, _, dense) = cantilever_dense();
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
    let (k, m, _, md, dense) = cantilever_dense();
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
