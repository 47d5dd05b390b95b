//! Spectrum slicing: all modes below a frequency ([`modes_below`]): Sturm counts cut the
//! interval into slices, each solved by shift-invert block Krylov at its centre and restarted
//! with deflation until its count is met.

use super::krylov::{si_block_krylov, Columns, KrylovWork};
use super::pencil::ShiftedPencil;
use super::{FeError, Modes};
use faer::sparse::SparseColMat;
use faer::Mat;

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
    /// Block size of the shift-invert Krylov iteration (≥ 1; the single-vector Lanczos
    /// reference is [`crate::fe::reference::modes_below_with`]).
    pub block: usize,
    /// Deflate the previous slice's modes in every run of a slice: the modes just below the
    /// slice, whose shift-inverted eigenvalues are nearly as large as those of the slice's
    /// lowest modes and slow their convergence, are then projected out.
    pub deflate_previous: bool,
}

/// The solver run in each slice.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Block Krylov ([`si_block_krylov`]) with blocks of `SliceOptions::block` vectors; with
    /// `always_twice` the full Gram–Schmidt pass always runs twice (classical CGS2, the
    /// reference of the selective second pass).
    BlockKrylov { always_twice: bool },
    /// Single-vector shift-invert Lanczos (the reference of the block size).
    Lanczos,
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
/// block Krylov (blocks of `block` vectors) at its centre, restarted with deflation
/// until the slice's count is met (repeated eigenvalues of symmetric models need that).
/// With `deflate_previous` (default) every run of a slice also deflates the previous slice's
/// modes, which would otherwise compete with the slice's lowest modes (1.07× on the default
/// Suzhou model, 1.16× on the coarse one, eigenvalues within 1e-12: `basis_bench -- default
/// 8:120:1e-10:0 8:120`). Shapes are M-orthonormal, ω² ascending. Defaults: block 12 and
/// slices ≤ 200 modes; one run, CPU seconds, eigenvalues within 2e-7 of the (2π·1 Hz)² floor
/// across all runs (`basis_bench -- default 12:200 8:200 12:200:1e-10:1:1 16:200 12:160`,
/// `basis_bench -- tangent 12:200 8:200 12:200:1e-10:1:1`):
///
/// | model                         | 12:200 | 8:200 | 16:200 | 12:160 | 12:200 always twice¹ |
/// |-------------------------------|--------|-------|--------|--------|---------------------|
/// | Suzhou default, 513 modes     | 27.5   | 29.1  | 31.0   | 30.9   | 38.0                |
/// | demo tangent S01, 617 modes   | 37.1   | 36.5  |        |        | 49.7                |
///
/// ¹ [`crate::fe::reference::modes_below_with`]. (Single-vector Lanczos per slice, the same
/// reference, slices ≤ 60 on the coarse Suzhou-like model: 1.8× slower than block 8.)
pub fn modes_below(
    k: &SparseColMat<usize, f64>,
    m: &SparseColMat<usize, f64>,
    f_max_hz: f64,
    opt: SliceOptions,
) -> Result<(Modes, SliceStats), FeError> {
    slice_modes(
        k,
        m,
        f_max_hz,
        opt,
        Method::BlockKrylov {
            always_twice: false,
        },
    )
}

/// [`modes_below`] with the solver `method` in every slice.
pub fn slice_modes(
    k: &SparseColMat<usize, f64>,
    m: &SparseColMat<usize, f64>,
    f_max_hz: f64,
    opt: SliceOptions,
    method: Method,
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
        let t = if tries.is_multiple_of(3) {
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
            let (ev, vecs) = match method {
                Method::Lanczos => {
                    let (ev, v) = crate::fe::reference::si_lanczos(
                        m,
                        &f,
                        count - w2.len(),
                        locked,
                        opt.tol,
                        seed,
                    )?;
                    lanczos_vecs = v;
                    (ev, lanczos_vecs.as_ref())
                }
                Method::BlockKrylov { always_twice } => {
                    let ev = si_block_krylov(
                        m,
                        &f,
                        count - w2.len(),
                        locked,
                        (opt.tol, opt.block, always_twice),
                        seed,
                        &mut work,
                    )?;
                    let k = ev.len();
                    (ev, work.ritz.view(n, k))
                }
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
