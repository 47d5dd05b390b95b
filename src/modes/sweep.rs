//! What-if sweeps of `corrmon modes --plot DIR --sweep NAME=a:b:n`: would stiffer pads, a
//! friction modifier or a lower speed remove a section's instability?
//!
//! A parameter is swept on one section's coupled model in the first variant's friction case
//! (full damping, derived creep). How each point is computed:
//!
//! - `mu`: projected, exact — μ only weights the friction matrices of the existing basis.
//! - a stiffness that enters K linearly (fastener stiffnesses, support springs): projected on
//!   the basis of the section's own value. ΔK = K(b) − K(p₀) is taken from a second assembly;
//!   the route is used only when the assemblies show it is valid (same DOFs, M, C and friction
//!   matrices unchanged, K(a) − K(p₀) = (a − p₀)/(b − p₀)·ΔK to 1e-9), and each sweep is
//!   checked against a fresh solve (new model, new basis) at both ends.
//! - anything else (`speed_kmh`, which moves the quasi-static wheel loads and so the Hertz
//!   springs and contact; damping values, which change C): a new model and basis per point.
//!
//! Role: driver in `modes` (configuration → fe); returns values; the SVG and CSV texts are
//! rendered here, the files written by [`write_plots`].

use super::inputs::section_inputs;
use super::{section_case, Creep, Damping, ModesOptions, Variant};
use crate::config::{Line, Section};
use crate::fe::model::{build_model, CaseMode, SectionSolver};
use crate::report::plots::{self, ModePoint, SweepCurve};
use faer::sparse::{SparseColMat, Triplet};
use std::time::Instant;

/// `NAME=a:b:n`.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepSpec {
    pub name: String,
    pub from: f64,
    pub to: f64,
    pub n: usize,
}

impl std::str::FromStr for SweepSpec {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let bad =
            || format!("--sweep {s:?}: expected NAME=FROM:TO:N (e.g. fastener.kv=20e6:60e6:9)");
        let (name, range) = s.split_once('=').ok_or_else(bad)?;
        let parts: Vec<&str> = range.split(':').collect();
        let [a, b, n] = parts[..] else {
            return Err(bad());
        };
        let (from, to) = (
            a.trim().parse::<f64>().map_err(|_| bad())?,
            b.trim().parse::<f64>().map_err(|_| bad())?,
        );
        let n: usize = n.trim().parse().map_err(|_| bad())?;
        if !(from.is_finite() && to.is_finite() && (2..=200).contains(&n)) || from == to {
            return Err(format!(
                "{}: FROM and TO finite and different, 2 <= N <= 200",
                bad()
            ));
        }
        if name.trim().is_empty() {
            return Err(bad());
        }
        Ok(SweepSpec {
            name: name.trim().to_string(),
            from,
            to,
            n,
        })
    }
}

impl SweepSpec {
    pub fn values(&self) -> Vec<f64> {
        (0..self.n)
            .map(|i| self.from + (self.to - self.from) * i as f64 / (self.n - 1) as f64)
            .collect()
    }
}

/// Names of the fastener fields: short and long spellings.
const FASTENER: &[(&str, &str)] = &[
    ("kv", "vertical_stiffness_n_per_m"),
    ("cv", "vertical_damping_ns_per_m"),
    ("kl", "lateral_stiffness_n_per_m"),
    ("cl", "lateral_damping_ns_per_m"),
    ("kx", "longitudinal_stiffness_n_per_m"),
    ("cx", "longitudinal_damping_ns_per_m"),
];

/// The section with parameter `name` set to `v`, and the value it had.
pub fn with_param(s: &Section, name: &str, v: f64) -> Result<(Section, f64), String> {
    let mut s = s.clone();
    let old = match name {
        "mu" => std::mem::replace(&mut s.friction_coefficient, v),
        "speed_kmh" => std::mem::replace(&mut s.speed_limit_kmh, v),
        _ => {
            if let Some(f) = name.strip_prefix("fastener.") {
                let long = FASTENER
                    .iter()
                    .find(|(a, b)| *a == f || *b == f)
                    .map(|x| x.1)
                    .ok_or_else(|| {
                        format!(
                            "--sweep {name}: unknown fastener field; expected fastener.<{}>",
                            FASTENER
                                .iter()
                                .flat_map(|(a, b)| [*a, *b])
                                .collect::<Vec<_>>()
                                .join("|")
                        )
                    })?;
                let fa = &mut s.track_form.fastener;
                let slot = match long {
                    "vertical_stiffness_n_per_m" => &mut fa.vertical_stiffness_n_per_m,
                    "vertical_damping_ns_per_m" => &mut fa.vertical_damping_ns_per_m,
                    "lateral_stiffness_n_per_m" => &mut fa.lateral_stiffness_n_per_m,
                    "lateral_damping_ns_per_m" => &mut fa.lateral_damping_ns_per_m,
                    "longitudinal_stiffness_n_per_m" => &mut fa.longitudinal_stiffness_n_per_m,
                    _ => &mut fa.longitudinal_damping_ns_per_m,
                };
                std::mem::replace(slot, v)
            } else {
                let key = name.strip_prefix("support.").unwrap_or(name);
                let Some(old) = s.track_form.support_parameter(key) else {
                    return Err(format!(
                        "--sweep {name}: section {} (track form {}) has no such parameter; expected mu, speed_kmh, fastener.<kv|cv|kl|cl|kx|cx> or one of its support_parameters: {}",
                        s.id,
                        s.track_form_key,
                        s.track_form.support_parameters.keys().cloned().collect::<Vec<_>>().join(", ")
                    ));
                };
                s.track_form.support_parameters.insert(key.to_string(), v);
                old
            }
        }
    };
    Ok((s, old))
}

/// How the points of a sweep were computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// On the basis of the section's own value.
    Projected,
    /// A new model and basis per point.
    NewBasis,
}

impl Method {
    pub fn as_str(&self) -> &'static str {
        match self {
            Method::Projected => "projected",
            Method::NewBasis => "new_basis",
        }
    }
}

/// One point of a sweep.
#[derive(Debug, Clone)]
pub struct SweepPoint {
    pub value: f64,
    pub modes: Vec<CaseMode>,
    /// The tracked modes (indices into `modes`, one per tracked mode).
    pub tracked: Vec<Option<usize>>,
}

impl SweepPoint {
    pub fn n_unstable(&self) -> usize {
        self.modes.iter().filter(|m| m.unstable).count()
    }
    pub fn min_zeta(&self) -> f64 {
        self.modes
            .iter()
            .map(|m| m.damping_ratio)
            .fold(f64::INFINITY, f64::min)
    }
}

/// The check of a projected sweep at one end: its tracked modes against a fresh solve's
/// nearest modes.
#[derive(Debug, Clone)]
pub struct EndCheck {
    pub value: f64,
    /// Per tracked mode: (projected f, fresh f, projected ζ, fresh ζ).
    pub pairs: Vec<(f64, f64, f64, f64)>,
    pub fresh_n_unstable: usize,
}

impl EndCheck {
    pub fn max_rel_freq_diff(&self) -> f64 {
        self.pairs
            .iter()
            .map(|p| (p.0 - p.1).abs() / p.1)
            .fold(0.0, f64::max)
    }
    pub fn max_zeta_diff(&self) -> f64 {
        self.pairs
            .iter()
            .map(|p| (p.2 - p.3).abs())
            .fold(0.0, f64::max)
    }
}

/// A computed sweep of one section.
#[derive(Debug, Clone)]
pub struct Sweep {
    pub section_id: String,
    pub spec: SweepSpec,
    pub reference_value: f64,
    pub method: Method,
    /// Why the method (one sentence).
    pub why: String,
    pub points: Vec<SweepPoint>,
    pub checks: Vec<EndCheck>,
    /// Wall seconds: the reference basis, the points, the checks.
    pub basis_s: f64,
    pub points_s: f64,
    pub checks_s: f64,
}

fn variant() -> Variant {
    Variant {
        damping: Damping::Full,
        creep: Creep::Derived,
    }
}

/// Solves a section as configured with a fresh model and basis.
fn fresh(line: &Line, s: &Section, opts: &ModesOptions) -> Result<Vec<CaseMode>, String> {
    let inputs = section_inputs(&line.vehicle, s).map_err(|e| e.to_string())?;
    let model = build_model(&inputs, &opts.model).map_err(|e| e.to_string())?;
    let solver = SectionSolver::new(&model, &opts.model).map_err(|e| e.to_string())?;
    solver
        .solve_case(
            &section_case(s, variant()),
            (opts.band_hz[0], opts.band_hz[1]),
        )
        .map_err(|e| e.to_string())
}

fn triplets(a: &SparseColMat<usize, f64>, scale: f64, out: &mut Vec<Triplet<usize, usize, f64>>) {
    let (cp, ri, v) = (a.symbolic().col_ptr(), a.symbolic().row_idx(), a.val());
    for j in 0..a.ncols() {
        for p in cp[j]..cp[j + 1] {
            out.push(Triplet::new(ri[p], j, scale * v[p]));
        }
    }
}

/// a − s·b.
fn diff(
    a: &SparseColMat<usize, f64>,
    b: &SparseColMat<usize, f64>,
    s: f64,
) -> Result<SparseColMat<usize, f64>, String> {
    let mut t = Vec::new();
    triplets(a, 1.0, &mut t);
    triplets(b, -s, &mut t);
    SparseColMat::try_new_from_triplets(a.nrows(), a.ncols(), &t).map_err(|e| format!("{e:?}"))
}

fn fro(a: &SparseColMat<usize, f64>) -> f64 {
    a.val().iter().map(|v| v * v).sum::<f64>().sqrt()
}

/// ‖a − b‖ / ‖a‖ (0 for two zero matrices), ∞ when the shapes differ.
fn rel_diff(a: &SparseColMat<usize, f64>, b: &SparseColMat<usize, f64>) -> f64 {
    if a.nrows() != b.nrows() || a.ncols() != b.ncols() {
        return f64::INFINITY;
    }
    match diff(a, b, 1.0) {
        Ok(d) => fro(&d) / fro(a).max(1e-300),
        Err(_) => f64::INFINITY,
    }
}

/// Index of the mode of `modes` nearest to (f, ζ) (None when empty): relative frequency
/// distance plus the ζ distance, so that of a near-degenerate pair (the wheelset's, say) the
/// one with the same damping is taken, not the other.
fn nearest(modes: &[CaseMode], f: f64, zeta: f64) -> Option<usize> {
    let d = |m: &CaseMode| {
        (m.frequency_hz - f).abs() / f.abs().max(1e-9) + (m.damping_ratio - zeta).abs()
    };
    (0..modes.len()).min_by(|&a, &b| d(&modes[a]).total_cmp(&d(&modes[b])))
}

/// The modes followed through a sweep: the unstable ones of the reference case, else its
/// three least damped.
fn tracked_of(reference: &[CaseMode]) -> Vec<(f64, f64)> {
    let mut un: Vec<&CaseMode> = reference.iter().filter(|m| m.unstable).collect();
    if un.is_empty() {
        un = reference.iter().collect();
        un.sort_by(|a, b| a.damping_ratio.total_cmp(&b.damping_ratio));
        un.truncate(3);
    }
    un.iter()
        .map(|m| (m.frequency_hz, m.damping_ratio))
        .collect()
}

/// Follows the tracked modes from the point nearest the reference value outwards (each point
/// matched to its neighbour's match, nearest in frequency).
fn track(points: &mut [SweepPoint], reference_value: f64, start_f: &[(f64, f64)]) {
    if points.is_empty() {
        return;
    }
    let i0 = (0..points.len())
        .min_by(|&a, &b| {
            (points[a].value - reference_value)
                .abs()
                .total_cmp(&(points[b].value - reference_value).abs())
        })
        .unwrap_or(0);
    let match_from = |p: &SweepPoint, fs: &[Option<(f64, f64)>]| -> Vec<Option<usize>> {
        fs.iter()
            .map(|f| f.and_then(|(f, z)| nearest(&p.modes, f, z)))
            .collect()
    };
    let start: Vec<Option<(f64, f64)>> = start_f.iter().map(|&f| Some(f)).collect();
    points[i0].tracked = match_from(&points[i0], &start);
    let freqs = |p: &SweepPoint| -> Vec<Option<(f64, f64)>> {
        p.tracked
            .iter()
            .map(|t| t.map(|i| (p.modes[i].frequency_hz, p.modes[i].damping_ratio)))
            .collect()
    };
    for i in i0 + 1..points.len() {
        let f = freqs(&points[i - 1]);
        points[i].tracked = match_from(&points[i], &f);
    }
    for i in (0..i0).rev() {
        let f = freqs(&points[i + 1]);
        points[i].tracked = match_from(&points[i], &f);
    }
}

/// Runs one sweep on section `idx` of `line`.
pub fn run_sweep(
    line: &Line,
    idx: usize,
    spec: &SweepSpec,
    opts: &ModesOptions,
) -> Result<Sweep, String> {
    let s = &line.sections[idx];
    let band = (opts.band_hz[0], opts.band_hz[1]);
    let (_, p0) = with_param(s, &spec.name, 0.0)?;
    let values = spec.values();
    let err = |e: crate::fe::FeError| format!("section {}: {e}", s.id);
    let t0 = Instant::now();
    let inputs0 = section_inputs(&line.vehicle, s).map_err(|e| e.to_string())?;
    let mut sweep = Sweep {
        section_id: s.id.clone(),
        spec: spec.clone(),
        reference_value: p0,
        method: Method::NewBasis,
        why: String::new(),
        points: Vec::new(),
        checks: Vec::new(),
        basis_s: 0.0,
        points_s: 0.0,
        checks_s: 0.0,
    };
    let point = |value: f64, modes: Vec<CaseMode>| SweepPoint {
        value,
        modes,
        tracked: Vec::new(),
    };
    if spec.name == "mu" {
        let model = build_model(&inputs0, &opts.model).map_err(err)?;
        let solver = SectionSolver::new(&model, &opts.model).map_err(err)?;
        sweep.basis_s = t0.elapsed().as_secs_f64();
        let t1 = Instant::now();
        for &v in &values {
            let (sv, _) = with_param(s, "mu", v)?;
            let modes = solver
                .solve_case(&section_case(&sv, variant()), band)
                .map_err(err)?;
            sweep.points.push(point(v, modes));
        }
        sweep.points_s = t1.elapsed().as_secs_f64();
        sweep.method = Method::Projected;
        sweep.why =
            "μ only weights the friction matrices: every point is exact on the section's basis"
                .into();
        let reference = solver
            .solve_case(&section_case(s, variant()), band)
            .map_err(err)?;
        track(&mut sweep.points, p0, &tracked_of(&reference));
        return Ok(sweep);
    }
    // Is the parameter a linear stiffness of the same model?
    let model0 = build_model(&inputs0, &opts.model).map_err(err)?;
    let far = if (spec.to - p0).abs() >= (spec.from - p0).abs() {
        spec.to
    } else {
        spec.from
    };
    let near = if far == spec.to { spec.from } else { spec.to };
    let (s_far, _) = with_param(s, &spec.name, far)?;
    let (s_near, _) = with_param(s, &spec.name, near)?;
    let in_far = section_inputs(&line.vehicle, &s_far).map_err(|e| e.to_string())?;
    let in_near = section_inputs(&line.vehicle, &s_near).map_err(|e| e.to_string())?;
    let m_far = build_model(&in_far, &opts.model).map_err(err)?;
    let m_near = build_model(&in_near, &opts.model).map_err(err)?;
    let same_rest = |m: &crate::fe::model::Model| {
        m.n_dof == model0.n_dof
            && rel_diff(&model0.m, &m.m) < 1e-12
            && rel_diff(&model0.c, &m.c) < 1e-12
            && model0
                .friction
                .iter()
                .zip(&m.friction)
                .all(|(a, b)| rel_diff(a, b) < 1e-12)
    };
    let linear = far != p0 && same_rest(&m_far) && same_rest(&m_near) && {
        let dk = diff(&m_far.k0, &model0.k0, 1.0);
        let dn = diff(&m_near.k0, &model0.k0, 1.0);
        match (dk, dn) {
            (Ok(dk), Ok(dn)) => {
                let w = (near - p0) / (far - p0);
                fro(&dk) > 0.0
                    && diff(&dn, &dk, w)
                        .map(|r| fro(&r) <= 1e-9 * fro(&dk).max(fro(&dn)))
                        .unwrap_or(false)
            }
            _ => false,
        }
    };
    if linear {
        let dk = diff(&m_far.k0, &model0.k0, 1.0)?;
        let solver =
            SectionSolver::with_stiffness_changes(&model0, &opts.model, &[(spec.name.clone(), dk)])
                .map_err(err)?;
        sweep.basis_s = t0.elapsed().as_secs_f64();
        let case = section_case(s, variant());
        let t1 = Instant::now();
        for &v in &values {
            let w = (v - p0) / (far - p0);
            let modes = solver.solve_case_with(&case, band, &[w]).map_err(err)?;
            sweep.points.push(point(v, modes));
        }
        sweep.points_s = t1.elapsed().as_secs_f64();
        sweep.method = Method::Projected;
        sweep.why = format!(
            "{} enters K linearly (M, C and the friction matrices unchanged): ΔK projected on the basis at {} = {p0}",
            spec.name, spec.name
        );
        let reference = solver.solve_case(&case, band).map_err(err)?;
        track(&mut sweep.points, p0, &tracked_of(&reference));
        let t2 = Instant::now();
        for (end, model) in [
            (spec.from, if far == spec.from { &m_far } else { &m_near }),
            (spec.to, if far == spec.to { &m_far } else { &m_near }),
        ] {
            let (se, _) = with_param(s, &spec.name, end)?;
            let fs = SectionSolver::new(model, &opts.model).map_err(err)?;
            let fresh_modes = fs
                .solve_case(&section_case(&se, variant()), band)
                .map_err(err)?;
            let Some(p) = sweep.points.iter().find(|p| p.value == end) else {
                continue;
            };
            let pairs = p
                .tracked
                .iter()
                .flatten()
                .filter_map(|&i| {
                    let pm = &p.modes[i];
                    nearest(&fresh_modes, pm.frequency_hz, pm.damping_ratio).map(|j| {
                        let fm = &fresh_modes[j];
                        (
                            pm.frequency_hz,
                            fm.frequency_hz,
                            pm.damping_ratio,
                            fm.damping_ratio,
                        )
                    })
                })
                .collect();
            sweep.checks.push(EndCheck {
                value: end,
                pairs,
                fresh_n_unstable: fresh_modes.iter().filter(|m| m.unstable).count(),
            });
        }
        sweep.checks_s = t2.elapsed().as_secs_f64();
        return Ok(sweep);
    }
    sweep.why = format!(
        "{} changes more than a linear stiffness (the wheel loads, contact or C): a new model and basis per point",
        spec.name
    );
    let reference = fresh(line, s, opts)?;
    sweep.basis_s = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    for &v in &values {
        let (sv, _) = with_param(s, &spec.name, v)?;
        sweep.points.push(point(v, fresh(line, &sv, opts)?));
    }
    sweep.points_s = t1.elapsed().as_secs_f64();
    track(&mut sweep.points, p0, &tracked_of(&reference));
    Ok(sweep)
}

/// CSV of a sweep: one row per point and tracked mode, then the end checks.
pub fn sweep_csv(w: &Sweep) -> String {
    let mut o = String::from(
        "section_id,parameter,value,method,n_unstable,min_damping_ratio,tracked_mode,frequency_hz,damping_ratio,unstable\n",
    );
    for p in &w.points {
        for (k, t) in p.tracked.iter().enumerate() {
            let Some(i) = t else { continue };
            let m = &p.modes[*i];
            o += &format!(
                "{},{},{:?},{},{},{:?},{},{:?},{:?},{}\n",
                w.section_id,
                w.spec.name,
                p.value,
                w.method.as_str(),
                p.n_unstable(),
                p.min_zeta(),
                k,
                m.frequency_hz,
                m.damping_ratio,
                m.unstable
            );
        }
    }
    for c in &w.checks {
        for (k, pr) in c.pairs.iter().enumerate() {
            o += &format!(
                "{},{},{:?},fresh_check,{},,{},{:?},{:?},{}\n",
                w.section_id,
                w.spec.name,
                c.value,
                c.fresh_n_unstable,
                k,
                pr.1,
                pr.3,
                pr.3 < crate::fe::projection::UNSTABLE_ZETA
            );
        }
    }
    o
}

/// ζ and frequency of the tracked modes against the parameter, fresh checks as crosses.
pub fn sweep_svgs(w: &Sweep) -> (String, String) {
    let n = w.points.first().map(|p| p.tracked.len()).unwrap_or(0);
    let mut zeta = Vec::new();
    let mut freq = Vec::new();
    for k in 0..n {
        let pts = |f: &dyn Fn(&CaseMode) -> f64| -> Vec<(f64, f64)> {
            w.points
                .iter()
                .filter_map(|p| {
                    p.tracked
                        .get(k)
                        .copied()
                        .flatten()
                        .map(|i| (p.value, f(&p.modes[i])))
                })
                .collect()
        };
        let f_ref = pts(&|m| m.frequency_hz).first().map(|p| p.1).unwrap_or(0.0);
        let label = format!("mode ≈ {f_ref:.0} Hz ({})", w.method.as_str());
        zeta.push(SweepCurve {
            label: label.clone(),
            points: pts(&|m| m.damping_ratio),
            dashed: false,
        });
        freq.push(SweepCurve {
            label,
            points: pts(&|m| m.frequency_hz),
            dashed: false,
        });
    }
    zeta.push(SweepCurve {
        label: "least damped mode (min ζ)".into(),
        points: w.points.iter().map(|p| (p.value, p.min_zeta())).collect(),
        dashed: false,
    });
    if !w.checks.is_empty() {
        let z: Vec<(f64, f64)> = w
            .checks
            .iter()
            .flat_map(|c| c.pairs.iter().map(move |p| (c.value, p.3)))
            .collect();
        let f: Vec<(f64, f64)> = w
            .checks
            .iter()
            .flat_map(|c| c.pairs.iter().map(move |p| (c.value, p.1)))
            .collect();
        zeta.push(SweepCurve {
            label: "fresh solve (new basis)".into(),
            points: z,
            dashed: true,
        });
        freq.push(SweepCurve {
            label: "fresh solve (new basis)".into(),
            points: f,
            dashed: true,
        });
    }
    let title = format!("{}: {} sweep", w.section_id, w.spec.name);
    (
        plots::sweep_svg(
            &format!("{title}, damping ratio (below 0: unstable)"),
            &w.spec.name,
            "ζ",
            &zeta,
            true,
        ),
        plots::sweep_svg(
            &format!("{title}, frequency"),
            &w.spec.name,
            "frequency Hz",
            &freq,
            false,
        ),
    )
}

/// The stability diagram of a section's table.
pub fn stability_svg(t: &super::SectionModes) -> String {
    let pts: Vec<ModePoint> = t
        .modes
        .iter()
        .map(|m| {
            let get = |k: &str| m.participation.get(k).copied().unwrap_or(0.0);
            let rails: f64 = ["inner", "outer", "left", "right"]
                .iter()
                .map(|k| get(k))
                .sum();
            ModePoint {
                frequency_hz: m.frequency_hz,
                damping_ratio: m.damping_ratio,
                rails,
                wheelset: get("wheelset"),
                support: get("support"),
            }
        })
        .collect();
    let n_un = t.modes.iter().filter(|m| m.unstable).count();
    plots::stability_svg(
        &format!(
            "{}: stability diagram, {} modes, {} unstable (μ {}, damping {})",
            t.section_id,
            t.modes.len(),
            n_un,
            t.friction_coefficient,
            t.damping
        ),
        &pts,
    )
}

/// Writes `dir/stability_<section>.svg` for every table of the first variant and
/// `dir/sweep_<name>_<section>.{csv,svg}` (+ `_freq.svg`) for every sweep; returns the paths.
pub fn write_plots(
    dir: &std::path::Path,
    lm: &super::LineModes,
    sweeps: &[Sweep],
) -> Result<Vec<std::path::PathBuf>, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: cannot create: {e}", dir.display()))?;
    let mut written = Vec::new();
    let mut put = |name: String, text: String| -> Result<(), String> {
        let p = dir.join(name);
        std::fs::write(&p, text).map_err(|e| format!("{}: {e}", p.display()))?;
        written.push(p);
        Ok(())
    };
    for t in lm.tables.first().into_iter().flatten() {
        if t.error.is_none() {
            put(format!("stability_{}.svg", t.section_id), stability_svg(t))?;
        }
    }
    for w in sweeps {
        let stem = format!("sweep_{}_{}", w.spec.name, w.section_id);
        put(format!("{stem}.csv"), sweep_csv(w))?;
        let (z, f) = sweep_svgs(w);
        put(format!("{stem}.svg"), z)?;
        put(format!("{stem}_freq.svg"), f)?;
    }
    Ok(written)
}

/// The readable summary of a sweep (stdout).
pub fn summary(w: &Sweep) -> String {
    let mut o = format!(
        "sweep {} on {} ({}: {}); reference {} = {}\n",
        w.spec.name,
        w.section_id,
        w.method.as_str(),
        w.why,
        w.spec.name,
        w.reference_value
    );
    for p in &w.points {
        o += &format!(
            "  {} = {:<12} {} unstable, min ζ {:+.5}\n",
            w.spec.name,
            format!("{}", p.value),
            p.n_unstable(),
            p.min_zeta()
        );
    }
    for c in &w.checks {
        o += &format!(
            "  check at {} = {}: projected vs fresh solve: max |Δf|/f {:.2e}, max |Δζ| {:.2e} ({} unstable in the fresh solve)\n",
            w.spec.name, c.value, c.max_rel_freq_diff(), c.max_zeta_diff(), c.fresh_n_unstable
        );
    }
    o += &format!(
        "  time: basis {:.1} s, {} points {:.2} s, end checks {:.1} s\n",
        w.basis_s,
        w.points.len(),
        w.points_s,
        w.checks_s
    );
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sweep_specs_parse_or_say_why() {
        let s: SweepSpec = "fastener.kv=20e6:60e6:9".parse().unwrap();
        assert_eq!((s.from, s.to, s.n), (20e6, 60e6, 9));
        assert_eq!(s.values()[4], 40e6);
        for bad in [
            "kv",
            "mu=0.2:0.6",
            "mu=0.2:0.2:5",
            "mu=a:1:3",
            "mu=0:1:1",
            "=0:1:3",
        ] {
            assert!(bad.parse::<SweepSpec>().is_err(), "{bad}");
        }
    }
}
