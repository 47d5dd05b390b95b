//! The what-if engine of the friction-coupled complex eigenvalue analysis (issue 3, "Cheap
//! what-ifs"): the undamped modal basis Φ (n × r, M-orthonormal, ω² from
//! [`super::eigen::modes_below`]) is computed once per track form and vehicle; the physical
//! dashpot matrix C and every friction/contact matrix K_c,i (one per wheel and creep direction,
//! non-symmetric) are projected once, Φᵀ C Φ and Φᵀ K_c,i Φ (r × r). A case (weights wᵢ per
//! friction matrix, damping scale s) is then a small dense problem: K_r = diag(ω²) + Σ wᵢ·ΦᵀK_c,iΦ,
//! C_r = s·ΦᵀCΦ, M_r = I, through the scaled first-order state matrix
//! A = [[0, ω₀I], [−K_r/ω₀, −C_r]] (state [q; q̇/ω₀]) and faer's dense `eigen()`. This is the
//! projection route of ABAQUS's complex-frequency step. Per mode: frequency, ζ = −2·Re λ/|Im λ|,
//! the unstable flag (ζ < [`UNSTABLE_ZETA`]) and the modal-coordinate eigenvector q (physical
//! shape Φq, normalised qᴴq = 1, i.e. unit modal kinetic-energy norm). Participation: kinetic-
//! energy fractions per DOF group, Re((Φq)_gᴴ (MΦq)_g) / Re((Φq)ᴴ MΦq), from per-group r × r
//! blocks B_g = Φ_gᵀ (MΦ)_g precomputed once; Σ_g B_g = ΦᵀMΦ, so the fractions always sum
//! to one. When M is block-diagonal per group (our models: every mass term joins DOFs of one group)
//! each fraction is a true kinetic energy in [0, 1]; otherwise the cross terms are split
//! symmetrically between the two groups (a fraction may then be slightly negative).
//! Units: ω² rad²/s², λ 1/s, f Hz; matrices in SI (N/m, N·s/m, kg).

// Small dense kernels read most clearly with explicit indices.
#![allow(clippy::needless_range_loop)]

use super::assemble::mul_vec;
use super::eigen::{complex_mode, ComplexMode, Modes};
use super::FeError;
use faer::sparse::SparseColMat;
use faer::{c64, Mat, MatRef};

pub use super::eigen::UNSTABLE_ZETA;

/// One complex mode of a projected case.
#[derive(Debug, Clone)]
pub struct ProjectedMode {
    /// Eigenvalue, frequency, ζ and unstable flag.
    pub mode: ComplexMode,
    /// Modal-coordinate eigenvector (length r, qᴴq = 1, largest entry real positive); the
    /// physical displacement shape is Φq.
    pub q: Vec<c64>,
}

/// Precomputed projections of one modal basis (see the module documentation).
#[derive(Debug, Clone)]
pub struct Projection<G> {
    omega2: Vec<f64>,
    omega0: f64,
    names: Vec<String>,
    friction: Vec<Mat<f64>>,
    damping: Mat<f64>,
    groups: Vec<(G, Mat<f64>)>,
}

/// Φᵀ A Φ for a sparse A (n × n): Y = AΦ only on the non-zero rows of A, then Φ_Rᵀ Y_R.
fn project(phi: MatRef<'_, f64>, a: &SparseColMat<usize, f64>) -> Mat<f64> {
    let (n, r) = (phi.nrows(), phi.ncols());
    let mut rows: Vec<usize> = a.symbolic().row_idx().to_vec();
    rows.sort_unstable();
    rows.dedup();
    let mut y = Mat::<f64>::zeros(rows.len(), r);
    let mut x = vec![0.0; n];
    let mut ax = vec![0.0; n];
    for c in 0..r {
        for i in 0..n {
            x[i] = phi[(i, c)];
        }
        mul_vec(a, &x, &mut ax);
        for (k, &i) in rows.iter().enumerate() {
            y[(k, c)] = ax[i];
        }
    }
    let phi_r = Mat::<f64>::from_fn(rows.len(), r, |k, c| phi[(rows[k], c)]);
    phi_r.transpose() * &y
}

impl<G: Copy + Eq> Projection<G> {
    /// Projects C (physical dashpots, optional) and the named friction matrices onto the basis
    /// `modes` (M-orthonormal shapes of K0 φ = ω² M φ); `groups` labels each DOF for the
    /// participation blocks. All matrices are n × n with n = rows of the shapes.
    pub fn new(
        modes: &Modes,
        m: &SparseColMat<usize, f64>,
        c: Option<&SparseColMat<usize, f64>>,
        friction: &[(String, SparseColMat<usize, f64>)],
        groups: &[G],
    ) -> Result<Self, FeError> {
        const PLACE: &str = "projection::Projection::new";
        let phi = modes.shapes.as_ref();
        let (n, r) = (phi.nrows(), phi.ncols());
        if r == 0 || modes.omega2.len() != r {
            return Err(FeError::Dimension {
                place: PLACE,
                what: "modal basis (omega2 vs shapes)",
                got: modes.omega2.len(),
                expected: r.max(1),
            });
        }
        let check = |what: &'static str, a: &SparseColMat<usize, f64>| {
            if a.nrows() != n || a.ncols() != n {
                Err(FeError::Dimension {
                    place: PLACE,
                    what,
                    got: a.nrows().max(a.ncols()),
                    expected: n,
                })
            } else {
                Ok(())
            }
        };
        check("M", m)?;
        if let Some(c) = c {
            check("C", c)?;
        }
        for (_, k) in friction {
            check("friction matrix", k)?;
        }
        if groups.len() != n {
            return Err(FeError::Dimension {
                place: PLACE,
                what: "group labels",
                got: groups.len(),
                expected: n,
            });
        }
        // Rigid-body modes come out at ω² ≈ ±ε·‖K‖/‖M‖: accept tiny negatives relative to
        // the largest ω² (they are zero-frequency modes), reject real negative stiffness.
        let w2max = modes.omega2.iter().cloned().fold(0.0, f64::max);
        let floor = -1e-10 * w2max.max(1.0);
        if let Some(w) = modes
            .omega2
            .iter()
            .find(|w| !(w.is_finite() && **w > floor))
        {
            return Err(FeError::BadParameter {
                place: PLACE,
                name: "omega2",
                value: *w,
                allowed: ">= 0 rad^2/s^2 (finite)",
            });
        }
        let omega0 = w2max.sqrt().max(1.0);
        let damping = c.map_or_else(|| Mat::zeros(r, r), |c| project(phi, c));
        let friction_p: Vec<Mat<f64>> = friction.iter().map(|(_, k)| project(phi, k)).collect();
        // Per-group blocks B_g = Φ_gᵀ (MΦ)_g.
        let mut mphi = Mat::<f64>::zeros(n, r);
        let mut x = vec![0.0; n];
        let mut mx = vec![0.0; n];
        for col in 0..r {
            for i in 0..n {
                x[i] = phi[(i, col)];
            }
            mul_vec(m, &x, &mut mx);
            for i in 0..n {
                mphi[(i, col)] = mx[i];
            }
        }
        let mut labels: Vec<G> = Vec::new();
        for g in groups {
            if !labels.contains(g) {
                labels.push(*g);
            }
        }
        let mut blocks = Vec::with_capacity(labels.len());
        for g in labels {
            let rows: Vec<usize> = (0..n).filter(|&i| groups[i] == g).collect();
            let pg = Mat::<f64>::from_fn(rows.len(), r, |k, c| phi[(rows[k], c)]);
            let mg = Mat::<f64>::from_fn(rows.len(), r, |k, c| mphi[(rows[k], c)]);
            blocks.push((g, pg.transpose() * &mg));
        }
        Ok(Projection {
            omega2: modes.omega2.iter().map(|w| w.max(0.0)).collect(),
            omega0,
            names: friction.iter().map(|(s, _)| s.clone()).collect(),
            friction: friction_p,
            damping,
            groups: blocks,
        })
    }

    /// Number of retained modes r.
    pub fn n_modes(&self) -> usize {
        self.omega2.len()
    }

    /// Names of the friction matrices, in the order of the weights of [`Self::solve_case`].
    pub fn friction_names(&self) -> &[String] {
        &self.names
    }

    /// The reduced state matrix A (2r × 2r) of a case; see the module documentation.
    pub fn state_matrix(&self, weights: &[f64], damping_scale: f64) -> Result<Mat<f64>, FeError> {
        const PLACE: &str = "projection::solve_case";
        if weights.len() != self.friction.len() {
            return Err(FeError::Dimension {
                place: PLACE,
                what: "weights",
                got: weights.len(),
                expected: self.friction.len(),
            });
        }
        if let Some(w) = weights.iter().find(|w| !w.is_finite()) {
            return Err(FeError::BadParameter {
                place: PLACE,
                name: "weight",
                value: *w,
                allowed: "finite",
            });
        }
        if !(damping_scale >= 0.0 && damping_scale.is_finite()) {
            return Err(FeError::BadParameter {
                place: PLACE,
                name: "damping_scale",
                value: damping_scale,
                allowed: ">= 0",
            });
        }
        let r = self.n_modes();
        let w0 = self.omega0;
        let mut kr = Mat::<f64>::zeros(r, r);
        for i in 0..r {
            kr[(i, i)] = self.omega2[i];
        }
        for (w, p) in weights.iter().zip(&self.friction) {
            if *w != 0.0 {
                kr += p * faer::Scale(*w);
            }
        }
        Ok(Mat::<f64>::from_fn(2 * r, 2 * r, |i, j| {
            match (i < r, j < r) {
                (true, true) => 0.0,
                (true, false) => {
                    if j - r == i {
                        w0
                    } else {
                        0.0
                    }
                }
                (false, true) => -kr[(i - r, j)] / w0,
                (false, false) => -damping_scale * self.damping[(i - r, j - r)],
            }
        }))
    }

    /// Complex modes of one case (one per conjugate pair, Im λ ≥ 0, sorted by frequency).
    pub fn solve_case(
        &self,
        weights: &[f64],
        damping_scale: f64,
    ) -> Result<Vec<ProjectedMode>, FeError> {
        let a = self.state_matrix(weights, damping_scale)?;
        let r = self.n_modes();
        let (s, u) = super::eigen::general_eigen(a.as_ref(), true)?;
        let scale = (0..2 * r)
            .map(|i| s[i].re.abs().max(s[i].im.abs()))
            .fold(0.0, f64::max)
            .max(1e-300);
        let mut out = Vec::with_capacity(r);
        for k in 0..2 * r {
            let Some(mode) = complex_mode(s[k].re, s[k].im, scale) else {
                continue;
            };
            let mut q: Vec<c64> = (0..r).map(|i| u[(i, k)]).collect();
            let norm = q.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt();
            let big = q
                .iter()
                .cloned()
                .max_by(|a, b| a.norm_sqr().total_cmp(&b.norm_sqr()))
                .unwrap_or(c64::new(1.0, 0.0));
            if norm > 0.0 && big.norm_sqr() > 0.0 {
                let ph = big.conj() * (1.0 / (big.norm_sqr().sqrt() * norm));
                q.iter_mut().for_each(|z| *z *= ph);
            }
            out.push(ProjectedMode { mode, q });
        }
        out.sort_by(|a, b| {
            a.mode
                .freq_hz
                .total_cmp(&b.mode.freq_hz)
                .then(a.mode.re.total_cmp(&b.mode.re))
        });
        Ok(out)
    }

    /// Kinetic-energy fractions of the physical shape Φq per DOF group (labels in order of
    /// first appearance in the `groups` given to [`Self::new`]); they sum to 1.
    pub fn participation(&self, q: &[c64]) -> Vec<(G, f64)> {
        let r = self.n_modes();
        let energy = |b: &Mat<f64>| {
            let mut e = 0.0;
            for j in 0..r.min(q.len()) {
                for i in 0..r.min(q.len()) {
                    // Re(q̄_i b_ij q_j)
                    e += b[(i, j)] * (q[i].re * q[j].re + q[i].im * q[j].im);
                }
            }
            e
        };
        let parts: Vec<(G, f64)> = self.groups.iter().map(|(g, b)| (*g, energy(b))).collect();
        let total: f64 = parts.iter().map(|p| p.1).sum();
        if total > 0.0 {
            parts.into_iter().map(|(g, e)| (g, e / total)).collect()
        } else {
            parts
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fe::assemble::{from_triplets, to_dense};
    use crate::fe::reference::{dense_symmetric, state_space_modes};
    use faer::sparse::Triplet;

    type Sp = SparseColMat<usize, f64>;

    fn sp(n: usize, t: &[(usize, usize, f64)]) -> Sp {
        let t: Vec<_> = t.iter().map(|&(i, j, v)| Triplet::new(i, j, v)).collect();
        from_triplets(n, &t).unwrap()
    }

    /// Hoffmann's 2-DOF friction model, M = I, K = [[a, b], [c, d]]: the symmetric part goes
    /// into K0 (modal basis), the skew part is the friction matrix. λ² = −μ with
    /// μ = (a+d)/2 ± √((a−d)²/4 + bc); unstable exactly when (a − d)² + 4bc < 0.
    #[test]
    fn hoffmann_two_dof_flutter_boundary_and_eigenvalues() {
        let (a, d, c) = (4.0e6, 2.5e6, 1.0e6);
        // (a−d)² + 4bc = 0 at b = −(a−d)²/(4c) = −5.625e5.
        for b in [-1.2e6, -7.0e5, -5.7e5, -5.5e5, -3.0e5, 2.0e5] {
            let s = 0.5 * (b + c);
            let h = 0.5 * (b - c);
            let k0 = sp(2, &[(0, 0, a), (0, 1, s), (1, 0, s), (1, 1, d)]);
            let m = sp(2, &[(0, 0, 1.0), (1, 1, 1.0)]);
            let kc = sp(2, &[(0, 1, h), (1, 0, -h)]);
            let modes =
                dense_symmetric(to_dense(&k0).as_ref(), to_dense(&m).as_ref(), 2, -1.0).unwrap();
            let p = Projection::new(&modes, &m, None, &[("skew".into(), kc)], &[0u8, 1]).unwrap();
            let out = p.solve_case(&[1.0], 1.0).unwrap();
            let disc = (a - d) * (a - d) + 4.0 * b * c;
            let unstable = out.iter().any(|m| m.mode.unstable);
            assert_eq!(unstable, disc < 0.0, "b = {b}: {out:?}");
            // Closed-form eigenvalues: λ = i·√μ (principal root) and its negation.
            let sq = c64::new(disc / 4.0, 0.0).sqrt();
            let mean = c64::new(0.5 * (a + d), 0.0);
            let mut want: Vec<c64> = Vec::new();
            for mu in [mean + sq, mean - sq] {
                let l = mu.sqrt() * c64::new(0.0, 1.0);
                want.push(l);
                want.push(-l);
            }
            assert_eq!(out.len(), 2);
            for md in &out {
                let l = c64::new(md.mode.re, md.mode.im);
                let err = want
                    .iter()
                    .map(|w| (*w - l).norm())
                    .fold(f64::INFINITY, f64::min);
                assert!(err < 1e-9 * l.norm(), "b = {b}: λ {l} not in {want:?}");
            }
        }
    }

    /// Two chains of `n` masses with 2 DOF each (vertical u, longitudinal v): neighbour springs,
    /// ground springs, dashpots on some DOFs; a contact on chain 0 at node `n/3` couples u to
    /// v through friction (K_c[v, u] = −μ k_N: asymmetric). Chains are uncoupled, so groups
    /// (chain id) give participation 0 or 1 per mode.
    fn chains(n: usize) -> (Sp, Sp, Sp, Sp, Vec<u8>) {
        let nd = 4 * n;
        let dof = |chain: usize, node: usize, comp: usize| chain * 2 * n + 2 * node + comp;
        let (mut k, mut m, mut c) = (Vec::new(), Vec::new(), Vec::new());
        let spring = |t: &mut Vec<(usize, usize, f64)>, i: usize, j: Option<usize>, v: f64| {
            t.push((i, i, v));
            if let Some(j) = j {
                t.push((j, j, v));
                t.push((i, j, -v));
                t.push((j, i, -v));
            }
        };
        for ch in 0..2 {
            let stiff = if ch == 0 { 1.0 } else { 1.37 };
            for node in 0..n {
                let mass = 2.0 + 0.5 * ((node * 7 % 5) as f64);
                for comp in 0..2 {
                    m.push((dof(ch, node, comp), dof(ch, node, comp), mass));
                    let kg = [3.0e5, 1.0e5][comp] * stiff;
                    spring(&mut k, dof(ch, node, comp), None, kg);
                    if node + 1 < n {
                        let kn = [4.0e7, 9.0e7][comp] * stiff;
                        spring(
                            &mut k,
                            dof(ch, node, comp),
                            Some(dof(ch, node + 1, comp)),
                            kn,
                        );
                    }
                    if node % 4 == 1 {
                        spring(&mut c, dof(ch, node, comp), None, 60.0);
                    }
                }
            }
        }
        let (kn, mu) = (2.0e7, 0.4);
        let (u, v) = (dof(0, n / 3, 0), dof(0, n / 3, 1));
        k.push((u, u, kn));
        let kc = sp(nd, &[(v, u, -mu * kn)]);
        let groups = (0..nd).map(|i| (i / (2 * n)) as u8).collect();
        (sp(nd, &k), sp(nd, &m), sp(nd, &c), kc, groups)
    }

    #[test]
    fn projection_with_full_basis_equals_full_dense_and_converges() {
        let n = 60; // 240 DOF
        let (k0, m, c, kc, groups) = chains(n);
        let nd = k0.nrows();
        let (k0d, md, cd, kcd) = (to_dense(&k0), to_dense(&m), to_dense(&c), to_dense(&kc));
        let ktot = &k0d + &kcd;
        let full = state_space_modes(md.as_ref(), Some(cd.as_ref()), ktot.as_ref(), 1e4).unwrap();
        let all = dense_symmetric(k0d.as_ref(), md.as_ref(), nd, -1.0).unwrap();
        // The band: complex modes up to half the top undamped frequency.
        let f_band = 0.5 * all.freq_hz()[nd - 1];
        let band: Vec<_> = full.iter().filter(|m| m.freq_hz < f_band).collect();
        assert!(band.len() > 50);
        let band_err = |r: usize| -> f64 {
            let modes = Modes {
                omega2: all.omega2[..r].to_vec(),
                shapes: all.shapes.get(.., ..r).to_owned(),
            };
            let p = Projection::new(&modes, &m, Some(&c), &[("kc".into(), kc.clone())], &groups)
                .unwrap();
            let red = p.solve_case(&[1.0], 1.0).unwrap();
            band.iter()
                .map(|f| {
                    let l = c64::new(f.re, f.im);
                    red.iter()
                        .map(|g| (c64::new(g.mode.re, g.mode.im) - l).norm() / l.norm())
                        .fold(f64::INFINITY, f64::min)
                })
                .fold(0.0, f64::max)
        };
        let rs = [nd / 4, nd / 2, 3 * nd / 4, nd];
        let errs: Vec<f64> = rs.iter().map(|&r| band_err(r)).collect();
        eprintln!("retained modes {rs:?} -> max relative band error {errs:?}");
        assert!(errs[3] < 1e-6, "full basis: {errs:?}");
        for w in errs.windows(2) {
            assert!(w[1] < w[0], "error must decrease with more modes: {errs:?}");
        }
        // ζ in the band agrees too (the friction makes some modes unstable or not: same flags).
        let p = Projection::new(&all, &m, Some(&c), &[("kc".into(), kc.clone())], &groups).unwrap();
        let red = p.solve_case(&[1.0], 1.0).unwrap();
        let n_unst_full = band.iter().filter(|m| m.unstable).count();
        let n_unst_red = red
            .iter()
            .filter(|m| m.mode.freq_hz < f_band && m.mode.unstable)
            .count();
        assert_eq!(n_unst_full, n_unst_red);
    }

    #[test]
    fn without_friction_stable_and_participation_sums_to_one() {
        let (k0, m, c, kc, groups) = chains(40);
        let nd = k0.nrows();
        let all = dense_symmetric(to_dense(&k0).as_ref(), to_dense(&m).as_ref(), nd, -1.0).unwrap();
        let p = Projection::new(&all, &m, Some(&c), &[("kc".into(), kc)], &groups).unwrap();
        let out = p.solve_case(&[0.0], 1.0).unwrap();
        assert_eq!(out.len(), nd);
        for md in &out {
            // C is positive semi-definite: Re λ ≤ 0 up to rounding (ε·|λ|-sized).
            assert!(md.mode.zeta >= -1e-10, "{:?}", md.mode);
            assert!(!md.mode.unstable);
            let part = p.participation(&md.q);
            let sum: f64 = part.iter().map(|x| x.1).sum();
            assert!((sum - 1.0).abs() < 1e-12);
            // Uncoupled chains: every mode lives on one chain only.
            let top = part.iter().map(|x| x.1).fold(0.0, f64::max);
            assert!(top > 1.0 - 1e-9, "{part:?}");
            for (_, f) in &part {
                assert!((-1e-12..=1.0 + 1e-12).contains(f));
            }
        }
        // Bad input: wrong number of weights, negative damping scale.
        assert!(matches!(
            p.solve_case(&[], 1.0),
            Err(FeError::Dimension { .. })
        ));
        assert!(matches!(
            p.solve_case(&[0.0], -1.0),
            Err(FeError::BadParameter { .. })
        ));
    }
}
