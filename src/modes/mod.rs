//! Mode tables of a line: the FE model per section ([`crate::fe::model`]) turned into the
//! unstable-mode tables the judge matches against, with a disk cache and the outputs of
//! `corrmon modes` (readable table, contract §5 JSON, Matrix Market export).
//!
//! Role: driver around the pure FE layer (file I/O for the cache lives here, not in `fe`).
//! Sections whose model inputs are identical (track form, vehicle, curve, superelevation,
//! speed, mesh options) share one model and one modal basis; their cases (μ, saturated wheels,
//! creep directions, damping scale) are projections on it. Each section's table is cached on
//! disk under a SHA-256 of everything it depends on (model inputs, case, band, the model
//! version), so a line is computed once.
//!
//! Cases from the line (convention in [`crate::fe::contact`]): each saturated rail's wheel gets
//! a lateral creep component in a curve — toward the outer rail (`derived`) or the inner rail
//! (`opposite`, the sensitivity) — where the rail is saturated laterally (the given list, or
//! the derived rule R < 450 m inner, R < 800 m outer), and a longitudinal one when the section
//! brakes or drives. A wheel saturated on coasting tangent track (only possible when the line
//! says so) is given the retarding longitudinal direction (assumption: no curving creep there).

pub mod inputs;
pub mod mtx;
pub mod sweep;

pub use inputs::{
    builtin_track_inputs, builtin_vehicle_inputs, config_side, fe_side, section_inputs,
    track_inputs, vehicle_inputs, InputError,
};

use crate::config::{ConfigError, Geometry, Libraries, Line, Rail, Section, Side, Traction};
use crate::fe::contact::CreepComponent;
use crate::fe::model::{self, Case, CaseMode, ModelOptions, SectionInputs, SectionSolver};
use crate::judge::{Mode, ModeTable, Participation};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Bumped whenever the model or its defaults change: invalidates cached tables.
pub const MODEL_VERSION: &str = "corrmon-fe-2";

/// The FE sources and the table-making code (paths from `src/`), compiled in: their hash is
/// part of every cache key, so a table cached by an older build (another solver, another
/// rounding) is never served by a newer one, even where MODEL_VERSION was not bumped. A unit
/// test checks that every file under `src/fe/` and `src/modes/` is listed.
const MODEL_SOURCES: &[(&str, &str)] = &[
    ("fe/assemble.rs", include_str!("../fe/assemble.rs")),
    ("fe/beam.rs", include_str!("../fe/beam.rs")),
    ("fe/contact.rs", include_str!("../fe/contact.rs")),
    ("fe/eigen/dense.rs", include_str!("../fe/eigen/dense.rs")),
    ("fe/eigen/krylov.rs", include_str!("../fe/eigen/krylov.rs")),
    ("fe/eigen/mod.rs", include_str!("../fe/eigen/mod.rs")),
    ("fe/eigen/pencil.rs", include_str!("../fe/eigen/pencil.rs")),
    (
        "fe/eigen/slicing.rs",
        include_str!("../fe/eigen/slicing.rs"),
    ),
    ("fe/eigen/tests.rs", include_str!("../fe/eigen/tests.rs")),
    ("fe/hex.rs", include_str!("../fe/hex.rs")),
    ("fe/inputs.rs", include_str!("../fe/inputs.rs")),
    ("fe/mod.rs", include_str!("../fe/mod.rs")),
    ("fe/model.rs", include_str!("../fe/model.rs")),
    ("fe/projection.rs", include_str!("../fe/projection.rs")),
    ("fe/reference.rs", include_str!("../fe/reference.rs")),
    ("fe/section.rs", include_str!("../fe/section.rs")),
    ("fe/substructure.rs", include_str!("../fe/substructure.rs")),
    ("fe/track/mod.rs", include_str!("../fe/track/mod.rs")),
    (
        "fe/track/profile.rs",
        include_str!("../fe/track/profile.rs"),
    ),
    (
        "fe/track/supports.rs",
        include_str!("../fe/track/supports.rs"),
    ),
    ("fe/track/tests.rs", include_str!("../fe/track/tests.rs")),
    (
        "fe/wheelset/geometry.rs",
        include_str!("../fe/wheelset/geometry.rs"),
    ),
    ("fe/wheelset/mod.rs", include_str!("../fe/wheelset/mod.rs")),
    (
        "fe/wheelset/profile.rs",
        include_str!("../fe/wheelset/profile.rs"),
    ),
    (
        "fe/wheelset/tests.rs",
        include_str!("../fe/wheelset/tests.rs"),
    ),
    ("modes/inputs.rs", include_str!("../modes/inputs.rs")),
    ("modes/mod.rs", include_str!("../modes/mod.rs")),
    ("modes/mtx.rs", include_str!("../modes/mtx.rs")),
    ("modes/sweep.rs", include_str!("../modes/sweep.rs")),
];

/// MODEL_VERSION and the hash of [`MODEL_SOURCES`] (computed once).
pub fn model_version() -> &'static str {
    static V: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    V.get_or_init(|| {
        let mut h = Sha256::new();
        for (_, s) in MODEL_SOURCES {
            h.update(s.as_bytes());
        }
        let d = h.finalize();
        let hex: String = d.iter().take(6).map(|b| format!("{b:02x}")).collect();
        format!("{MODEL_VERSION}+{hex}")
    })
}

/// Damping input of a run (`--damping full | none | scale=<factor>`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Damping {
    Full,
    None,
    Scale(f64),
}

impl Damping {
    pub fn factor(&self) -> f64 {
        match *self {
            Damping::Full => 1.0,
            Damping::None => 0.0,
            Damping::Scale(s) => s,
        }
    }
    pub fn label(&self) -> String {
        match *self {
            Damping::Full => "full".into(),
            Damping::None => "none".into(),
            Damping::Scale(s) => format!("scale={s}"),
        }
    }
}

impl std::str::FromStr for Damping {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "full" => Ok(Damping::Full),
            "none" => Ok(Damping::None),
            _ => {
                let v = s
                    .strip_prefix("scale=")
                    .and_then(|v| v.parse::<f64>().ok())
                    .filter(|v| v.is_finite() && *v >= 0.0)
                    .ok_or_else(|| {
                        format!("damping: expected full | none | scale=<factor >= 0>, got {s:?}")
                    })?;
                Ok(Damping::Scale(v))
            }
        }
    }
}

/// Sign convention of the lateral creep direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Creep {
    /// Toward the outer rail (derived from the curving kinematics).
    Derived,
    /// Toward the inner rail (sensitivity).
    Opposite,
}

impl Creep {
    pub fn label(&self) -> &'static str {
        match self {
            Creep::Derived => "derived",
            Creep::Opposite => "opposite",
        }
    }
}

impl std::str::FromStr for Creep {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "derived" => Ok(Creep::Derived),
            "opposite" => Ok(Creep::Opposite),
            _ => Err(format!("creep: expected derived | opposite, got {s:?}")),
        }
    }
}

/// One (damping, creep) variant of the tables.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Variant {
    pub damping: Damping,
    pub creep: Creep,
}

/// Options of a mode-table computation.
#[derive(Debug, Clone)]
pub struct ModesOptions {
    /// Variants computed per section (the first is the one the judge uses).
    pub variants: Vec<Variant>,
    /// Cache directory (None: no cache).
    pub cache_dir: Option<PathBuf>,
    /// Show a progress bar on stderr.
    pub progress: bool,
    /// Write the matrices of each distinct model here (Matrix Market).
    pub export_dir: Option<PathBuf>,
    pub model: ModelOptions,
    /// Modes reported in this band, Hz.
    pub band_hz: [f64; 2],
}

impl ModesOptions {
    pub fn new(libs: &Libraries) -> Self {
        ModesOptions {
            variants: vec![Variant {
                damping: Damping::Full,
                creep: Creep::Derived,
            }],
            cache_dir: default_cache_dir(),
            progress: false,
            export_dir: None,
            model: ModelOptions::default(),
            band_hz: libs.analysis.spectra.band_hz,
        }
    }
}

/// `$CORRMON_CACHE`, else `$XDG_CACHE_HOME/corrmon/modes`, else `~/.cache/corrmon/modes`.
pub fn default_cache_dir() -> Option<PathBuf> {
    if let Some(d) = std::env::var_os("CORRMON_CACHE") {
        return Some(PathBuf::from(d));
    }
    if let Some(d) = std::env::var_os("XDG_CACHE_HOME") {
        return Some(PathBuf::from(d).join("corrmon/modes"));
    }
    std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache/corrmon/modes"))
}

/// Damping ratios below this in magnitude are rounding, not damping: modes that get no
/// stiffness or damping from the contact and the dashpots (axle spin, some torsion modes) come
/// out of the dense step with ζ of order 1e-15. Written as 0, so that a reader taking the
/// contract's "ζ < 0 unstable" literally sees no spurious sign; the `unstable` flag keeps the
/// threshold ζ < −1e-5 (README).
pub const ZETA_ROUNDING: f64 = 1e-9;

/// ζ, or 0 when |ζ| < [`ZETA_ROUNDING`].
pub fn snap_zeta(zeta: f64) -> f64 {
    if zeta.abs() < ZETA_ROUNDING {
        0.0
    } else {
        zeta
    }
}

/// A mode as written to JSON (contract §5) and the cache.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModeRecord {
    pub frequency_hz: f64,
    /// 0 when |ζ| < [`ZETA_ROUNDING`] (see [`snap_zeta`]; applied when the record is made, so
    /// a cached table equals a computed one).
    pub damping_ratio: f64,
    pub unstable: bool,
    /// Rail names (inner/outer or left/right), "wheelset", "support" -> fraction.
    pub participation: BTreeMap<String, f64>,
}

/// Contact geometry of a section's model, for the report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContactRecord {
    pub rail: String,
    pub lateral_m: f64,
    pub contact_angle_deg: f64,
    pub rolling_radius_m: f64,
    pub normal_load_n: f64,
    pub hertz_stiffness_n_per_m: f64,
    pub creep_direction: Option<[f64; 3]>,
}

/// The table of one section and variant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SectionModes {
    pub section_id: String,
    pub saturated: Vec<String>,
    pub friction_coefficient: f64,
    pub damping: String,
    pub creep: String,
    pub modes: Vec<ModeRecord>,
    pub contacts: Vec<ContactRecord>,
    pub model_dofs: usize,
    pub basis_modes: usize,
    /// Wall-clock seconds of model build, basis, and this case, as measured when the table was
    /// computed (a cached table keeps them; `from_cache` tells).
    pub timings_s: BTreeMap<String, f64>,
    pub from_cache: bool,
    /// Set when this section's model failed; `modes` is then empty.
    pub error: Option<String>,
}

impl SectionModes {
    /// The judge's view of the table.
    pub fn mode_table(&self) -> ModeTable {
        ModeTable {
            modes: self
                .modes
                .iter()
                .map(|m| Mode {
                    frequency_hz: m.frequency_hz,
                    damping_ratio: m.damping_ratio,
                    unstable: m.unstable,
                    participation: Participation {
                        rails: m
                            .participation
                            .iter()
                            .filter_map(|(k, v)| rail_from_name(k).map(|r| (r, *v)))
                            .collect(),
                        wheelset: m.participation.get("wheelset").copied().unwrap_or(0.0),
                        support: m.participation.get("support").copied().unwrap_or(0.0),
                    },
                })
                .collect(),
        }
    }
}

fn rail_from_name(s: &str) -> Option<Rail> {
    match s {
        "inner" => Some(Rail::Inner),
        "outer" => Some(Rail::Outer),
        "left" => Some(Rail::Left),
        "right" => Some(Rail::Right),
        _ => None,
    }
}

/// Mode tables of a whole line, per variant.
#[derive(Debug, Clone, Serialize)]
pub struct LineModes {
    pub line_id: String,
    /// `tables[v][s]`: variant v, section s (line order).
    pub tables: Vec<Vec<SectionModes>>,
    pub variants: Vec<(String, String)>,
}

impl LineModes {
    /// The judge's tables (first variant), per section index; None where the model failed.
    pub fn judge_tables(&self) -> Vec<Option<ModeTable>> {
        self.tables
            .first()
            .map(|t| {
                t.iter()
                    .map(|s| s.error.is_none().then(|| s.mode_table()))
                    .collect()
            })
            .unwrap_or_default()
    }
}

fn outer_side(section: &Section) -> Option<(f64, Side)> {
    match section.geometry {
        Geometry::Tangent => None,
        Geometry::Curve { radius_m, .. } => {
            let outer = if section.rail_for_side(Side::Left) == Rail::Outer {
                Side::Left
            } else {
                Side::Right
            };
            Some((radius_m, outer))
        }
    }
}

fn side_of(section: &Section, rail: Rail) -> Side {
    if section.rail_for_side(Side::Left) == rail {
        Side::Left
    } else {
        Side::Right
    }
}

/// The friction case of a section for a variant (see the module docs).
pub fn section_case(section: &Section, v: Variant) -> Case {
    let curve = outer_side(section);
    let lateral_rule = |rail: Rail| match (section.geometry, rail) {
        (Geometry::Curve { radius_m, .. }, Rail::Inner) => radius_m < 450.0,
        (Geometry::Curve { radius_m, .. }, Rail::Outer) => radius_m < 800.0,
        _ => false,
    };
    let mut saturated = Vec::new();
    for &rail in &section.saturation {
        let side = side_of(section, rail);
        let mut comps = Vec::new();
        if let Some((_, outer)) = curve {
            if section.saturation_given || lateral_rule(rail) {
                comps.push(CreepComponent::Lateral {
                    outer: fe_side(outer),
                    sign: match v.creep {
                        Creep::Derived => 1.0,
                        Creep::Opposite => -1.0,
                    },
                });
            }
        }
        match section.traction {
            Traction::Braking => comps.push(CreepComponent::Longitudinal { braking: true }),
            Traction::Traction => comps.push(CreepComponent::Longitudinal { braking: false }),
            Traction::Coasting if comps.is_empty() => {
                comps.push(CreepComponent::Longitudinal { braking: true })
            }
            Traction::Coasting => {}
        }
        saturated.push((fe_side(side), comps));
    }
    Case {
        mu: section.friction_coefficient,
        saturated,
        damping_scale: v.damping.factor(),
    }
}

fn sha(s: &str) -> String {
    let d = Sha256::digest(s.as_bytes());
    d.iter().take(16).map(|b| format!("{b:02x}")).collect()
}

/// Key of a section's model: everything the basis depends on — the model's typed inputs
/// (track form, vehicle, curve, superelevation, speed: the values the builders read, not the
/// libraries' descriptions or citations), the mesh and basis options and the FE code version.
fn model_key(inputs: &SectionInputs, opts: &ModesOptions) -> String {
    sha(&format!(
        "{}|{:?}|{:?}",
        model_version(),
        inputs,
        opts.model
    ))
}

fn case_key(model_key: &str, case: &Case, band: [f64; 2], v: Variant) -> String {
    sha(&format!("{model_key}|{case:?}|{band:?}|{v:?}"))
}

fn read_cache(dir: &Path, key: &str) -> Option<SectionModes> {
    let text = std::fs::read_to_string(dir.join(format!("{key}.json"))).ok()?;
    serde_json::from_str(&text).ok()
}

fn write_cache(dir: &Path, key: &str, t: &SectionModes) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let path = dir.join(format!("{key}.json"));
    let tmp = dir.join(format!("{key}.json.tmp"));
    let text = serde_json::to_string(t).map_err(|e| e.to_string())?;
    std::fs::write(&tmp, text).map_err(|e| format!("{}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, &path).map_err(|e| format!("{}: {e}", path.display()))
}

fn rail_name(section: &Section, side: Side) -> String {
    section.rail_for_side(side).as_str().to_string()
}

fn records(section: &Section, modes: &[CaseMode]) -> Vec<ModeRecord> {
    modes
        .iter()
        .map(|m| {
            let mut p = BTreeMap::new();
            p.insert(rail_name(section, Side::Left), m.left_rail);
            p.insert(rail_name(section, Side::Right), m.right_rail);
            p.insert("wheelset".to_string(), m.wheelset);
            p.insert("support".to_string(), m.support);
            ModeRecord {
                frequency_hz: m.frequency_hz,
                damping_ratio: snap_zeta(m.damping_ratio),
                unstable: m.unstable,
                participation: p,
            }
        })
        .collect()
}

/// Checks the FE inputs of every section before any long computation, by value: each distinct
/// track form and the vehicle are turned into the model's typed inputs ([`inputs`]) and
/// checked against the coarse mesh's options as the builders check them first
/// ([`crate::fe::inputs::TrackInputs::validate`], [`crate::fe::inputs::VehicleInputs::validate`];
/// the default mesh has the same bays and valid layer counts, so the verdict is the same), so
/// a missing support parameter or a non-physical value (negative stiffness, ν ≥ 0.5, zero
/// mass) is a configuration error naming the line file, the section, the library key and the
/// allowed range (exit 2), not a failed table. Nothing is meshed or assembled: a replay whose
/// tables are all cached pays microseconds for this.
pub fn check_line(line: &Line, line_file: &str) -> Result<(), ConfigError> {
    let coarse = ModelOptions::coarse();
    let mut seen: Vec<&crate::config::TrackForm> = Vec::new();
    for (i, s) in line.sections.iter().enumerate() {
        if seen.contains(&&s.track_form) {
            continue;
        }
        seen.push(&s.track_form);
        let at = || format!("sections[{i}] ({}): track_form {}", s.id, s.track_form_key);
        let track = track_inputs(&s.track_form)
            .map_err(|e| ConfigError::new(line_file, at(), e.to_string()))?;
        track
            .validate(&coarse.track)
            .map_err(|e| ConfigError::new(line_file, at(), e.to_string()))?;
    }
    let vehicle = vehicle_inputs(&line.vehicle);
    let ws = crate::fe::wheelset::WheelsetMeshOptions {
        circumferential: coarse.wheel_divisions,
        ..crate::fe::wheelset::WheelsetMeshOptions::for_vehicle(&vehicle)
    };
    vehicle.validate(&ws).map_err(|e| {
        ConfigError::new(
            line_file,
            format!("vehicle {}", line.vehicle_key),
            e.to_string(),
        )
    })
}

/// The table of a section whose model failed (`error` set, no modes).
fn failed_table(s: &Section, v: Variant, msg: &str) -> SectionModes {
    SectionModes {
        section_id: s.id.clone(),
        saturated: s.saturation.iter().map(|r| r.as_str().into()).collect(),
        friction_coefficient: s.friction_coefficient,
        damping: v.damping.label(),
        creep: v.creep.label().to_string(),
        modes: vec![],
        contacts: vec![],
        model_dofs: 0,
        basis_modes: 0,
        timings_s: BTreeMap::new(),
        from_cache: false,
        error: Some(msg.to_string()),
    }
}

/// Computes (or loads from the cache) the tables of every section of `line`. Failing sections
/// get `error` set and an empty table; the others are unaffected. Warnings go to stderr.
pub fn line_modes(line: &Line, opts: &ModesOptions) -> LineModes {
    let nv = opts.variants.len();
    let mut tables: Vec<Vec<Option<SectionModes>>> = vec![vec![None; line.sections.len()]; nv];
    // Group sections by model key; look up the cache first. The keys come from the inputs
    // alone: a cache hit costs a file read, no model is built for it.
    let mut groups: BTreeMap<String, (SectionInputs, Vec<usize>)> = BTreeMap::new();
    let mut keys: Vec<Vec<String>> = Vec::new();
    for (i, s) in line.sections.iter().enumerate() {
        let inputs = match section_inputs(&line.vehicle, s) {
            Ok(x) => x,
            Err(e) => {
                // Only without `check_line` (which refuses such a line): no model, no cache.
                let msg = e.to_string();
                eprintln!(
                    "corrmon: section {}: FE model failed: {msg}; its table is empty, the other sections are unaffected",
                    s.id
                );
                for (vi, &v) in opts.variants.iter().enumerate() {
                    tables[vi][i] = Some(failed_table(s, v, &msg));
                }
                keys.push(Vec::new());
                continue;
            }
        };
        let mk = model_key(&inputs, opts);
        let cks: Vec<String> = opts
            .variants
            .iter()
            .map(|&v| case_key(&mk, &section_case(s, v), opts.band_hz, v))
            .collect();
        let mut all = true;
        for (vi, ck) in cks.iter().enumerate() {
            match opts.cache_dir.as_deref().and_then(|d| read_cache(d, ck)) {
                Some(mut t) if opts.export_dir.is_none() => {
                    t.section_id = s.id.clone();
                    t.from_cache = true;
                    tables[vi][i] = Some(t);
                }
                _ => all = false,
            }
        }
        if !all {
            groups.entry(mk).or_insert((inputs, Vec::new())).1.push(i);
        }
        keys.push(cks);
    }
    if opts.progress && !groups.is_empty() {
        // One line up front: a first replay of a line spends minutes here, the replay itself
        // seconds (README; measured 47–84 s per model on a 2-core machine).
        eprintln!(
            "corrmon: computing FE mode tables for {} section model(s) not in the cache \
             (20–60 s each on one core, cached afterwards; --modes off skips them)",
            groups.len()
        );
    }
    let bar = if opts.progress && !groups.is_empty() {
        let b = indicatif::ProgressBar::new(groups.len() as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "FE models {bar:30} {pos}/{len} {msg} [{elapsed_precise}]",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        Some(b)
    } else {
        None
    };
    // Distinct models in parallel (one thread per core; each model is single-threaded: faer's
    // dense kernels would otherwise fan out on rayon as well).
    faer::set_global_parallelism(faer::Par::Seq);
    let jobs: Vec<&(SectionInputs, Vec<usize>)> = groups.values().collect();
    let n_threads = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
        .clamp(1, jobs.len().max(1));
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results: std::sync::Mutex<Vec<(usize, Vec<Vec<SectionModes>>)>> =
        std::sync::Mutex::new(Vec::new());
    std::thread::scope(|scope| {
        for _ in 0..n_threads {
            scope.spawn(|| loop {
                let j = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                let Some((inputs, members)) = jobs.get(j).copied() else {
                    break;
                };
                let first = &line.sections[members[0]];
                if let Some(b) = &bar {
                    b.set_message(format!("{} ({})", first.id, first.track_form_key));
                }
                let r = solve_group(line, inputs, members, opts);
                if let Some(b) = &bar {
                    b.inc(1);
                }
                results.lock().expect("results lock").push((j, r));
            });
        }
    });
    for (j, result) in results.into_inner().expect("results lock") {
        let members = &jobs[j].1;
        for (vi, per_section) in result.into_iter().enumerate() {
            for (k, t) in per_section.into_iter().enumerate() {
                let i = members[k];
                if t.error.is_none() {
                    if let Some(d) = &opts.cache_dir {
                        if let Err(e) = write_cache(d, &keys[i][vi], &t) {
                            eprintln!("corrmon: mode cache not written ({e}); continuing");
                        }
                    }
                } else if vi == 0 {
                    eprintln!(
                        "corrmon: section {}: FE model failed: {}; its table is empty, the other sections are unaffected",
                        line.sections[i].id,
                        t.error.as_deref().unwrap_or("")
                    );
                }
                tables[vi][i] = Some(t);
            }
        }
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    LineModes {
        line_id: line.line_id.clone(),
        tables: tables
            .into_iter()
            .map(|v| {
                v.into_iter()
                    .map(|t| t.expect("every section filled"))
                    .collect()
            })
            .collect(),
        variants: opts
            .variants
            .iter()
            .map(|v| (v.damping.label(), v.creep.label().to_string()))
            .collect(),
    }
}

/// One model and basis for the sections `members` (identical model inputs `inputs`); per
/// variant and member, the table.
fn solve_group(
    line: &Line,
    inputs: &SectionInputs,
    members: &[usize],
    opts: &ModesOptions,
) -> Vec<Vec<SectionModes>> {
    let first = &line.sections[members[0]];
    let failed = |msg: String| -> Vec<Vec<SectionModes>> {
        opts.variants
            .iter()
            .map(|&v| {
                members
                    .iter()
                    .map(|&i| failed_table(&line.sections[i], v, &msg))
                    .collect()
            })
            .collect()
    };
    let t0 = Instant::now();
    let model = match model::build_model(inputs, &opts.model) {
        Ok(m) => m,
        Err(e) => return failed(e.to_string()),
    };
    let t_build = t0.elapsed().as_secs_f64();
    let solver = match SectionSolver::new(&model, &opts.model) {
        Ok(s) => s,
        Err(e) => return failed(e.to_string()),
    };
    if let Some(dir) = &opts.export_dir {
        let sub = dir.join(&first.id);
        let case = section_case(first, opts.variants[0]);
        if let Err(e) = mtx::export(&solver, &model, &sub, &case) {
            eprintln!("corrmon: matrices of {} not exported: {e}", first.id);
        }
    }
    opts.variants
        .iter()
        .map(|&v| {
            members
                .iter()
                .map(|&i| {
                    let s = &line.sections[i];
                    let case = section_case(s, v);
                    let t2 = Instant::now();
                    let modes = solver.solve_case(&case, (opts.band_hz[0], opts.band_hz[1]));
                    let mut timings = BTreeMap::new();
                    // Wall seconds: model assembly; the symmetric basis (its LDLᵀ
                    // factorisations listed apart as well); the projection onto it; this case
                    // (projected matrices, dense state-matrix eigen, participations).
                    timings.insert("build".to_string(), t_build);
                    timings.insert("factorisations".to_string(), solver.factorisation_s);
                    timings.insert("basis".to_string(), solver.basis_s);
                    timings.insert("projection".to_string(), solver.projection_s);
                    timings.insert("case".to_string(), t2.elapsed().as_secs_f64());
                    let contacts = model
                        .summary
                        .iter()
                        .map(|c| ContactRecord {
                            rail: rail_name(s, config_side(c.side)),
                            lateral_m: c.position[0],
                            contact_angle_deg: c.contact_angle_deg,
                            rolling_radius_m: c.rolling_radius_m,
                            normal_load_n: c.normal_load_n,
                            hertz_stiffness_n_per_m: c.hertz_stiffness_n_per_m,
                            creep_direction: case
                                .saturated
                                .iter()
                                .find(|(side, _)| *side == c.side)
                                .and_then(|(_, comps)| {
                                    crate::fe::contact::creep_direction(comps, c.normal)
                                }),
                        })
                        .collect();
                    let (modes, error) = match modes {
                        Ok(m) => (records(s, &m), None),
                        Err(e) => (vec![], Some(e.to_string())),
                    };
                    SectionModes {
                        section_id: s.id.clone(),
                        saturated: s.saturation.iter().map(|r| r.as_str().into()).collect(),
                        friction_coefficient: s.friction_coefficient,
                        damping: v.damping.label(),
                        creep: v.creep.label().to_string(),
                        modes,
                        contacts,
                        model_dofs: model.n_dof,
                        basis_modes: solver.n_modes(),
                        timings_s: timings,
                        from_cache: false,
                        error,
                    }
                })
                .collect()
        })
        .collect()
}

/// Contract §5 JSON of the first variant (other variants under `"variants"`).
pub fn to_json(lm: &LineModes) -> serde_json::Value {
    let sections = |t: &Vec<SectionModes>| -> Vec<serde_json::Value> {
        t.iter()
            .map(|s| serde_json::to_value(s).unwrap_or(serde_json::Value::Null))
            .collect()
    };
    let mut root = serde_json::json!({
        "line_id": lm.line_id,
        "model_version": model_version(),
        "damping": lm.variants.first().map(|v| v.0.clone()),
        "creep": lm.variants.first().map(|v| v.1.clone()),
        "sections": lm.tables.first().map(sections).unwrap_or_default(),
    });
    if lm.tables.len() > 1 {
        root["variants"] = lm
            .tables
            .iter()
            .zip(&lm.variants)
            .map(
                |(t, v)| serde_json::json!({"damping": v.0, "creep": v.1, "sections": sections(t)}),
            )
            .collect();
    }
    root
}

/// Readable table: per variant and section, the modes in the band (unstable ones marked).
pub fn to_table(lm: &LineModes, all_modes: bool) -> String {
    let mut out = String::new();
    for (t, v) in lm.tables.iter().zip(&lm.variants) {
        out.push_str(&format!(
            "line {} — damping {}, creep direction {}\n",
            lm.line_id, v.0, v.1
        ));
        for s in t {
            let sat = if s.saturated.is_empty() {
                "none".to_string()
            } else {
                s.saturated.join(", ")
            };
            out.push_str(&format!(
                "\n{}: saturated {sat}, μ {:.2}, {} DOF, {} basis modes{}\n",
                s.section_id,
                s.friction_coefficient,
                s.model_dofs,
                s.basis_modes,
                if s.from_cache { " (cached)" } else { "" }
            ));
            if let Some(e) = &s.error {
                out.push_str(&format!("  model failed: {e}\n"));
                continue;
            }
            for c in &s.contacts {
                out.push_str(&format!(
                    "  contact {}: x {:+.1} mm, angle {:.1}°, r {:.1} mm, N {:.1} kN, k_H {:.3e} N/m\n",
                    c.rail,
                    c.lateral_m * 1e3,
                    c.contact_angle_deg,
                    c.rolling_radius_m * 1e3,
                    c.normal_load_n * 1e-3,
                    c.hertz_stiffness_n_per_m
                ));
            }
            let shown: Vec<&ModeRecord> =
                s.modes.iter().filter(|m| all_modes || m.unstable).collect();
            if shown.is_empty() {
                out.push_str(&format!(
                    "  no unstable mode in the band ({} modes)\n",
                    s.modes.len()
                ));
            }
            for m in shown {
                let part: Vec<String> = m
                    .participation
                    .iter()
                    .map(|(k, f)| format!("{k} {:.2}", f))
                    .collect();
                out.push_str(&format!(
                    "  {:8.1} Hz  ζ {:+.5}  {}  {}\n",
                    m.frequency_hz,
                    m.damping_ratio,
                    if m.unstable { "UNSTABLE" } else { "stable  " },
                    part.join(", ")
                ));
            }
        }
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cache-key hash covers every FE source file and the table-making code (a new file in
    /// src/fe/ or src/modes/ must be listed in MODEL_SOURCES, else edits to it would be served
    /// stale tables).
    #[test]
    fn model_sources_list_every_fe_file() {
        fn walk(dir: &std::path::Path, out: &mut Vec<String>) {
            for e in std::fs::read_dir(dir).unwrap() {
                let p = e.unwrap().path();
                if p.is_dir() {
                    walk(&p, out);
                } else if p.extension().is_some_and(|x| x == "rs") {
                    out.push(p.to_string_lossy().into_owned());
                }
            }
        }
        let src = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
        let mut files = Vec::new();
        walk(&src.join("fe"), &mut files);
        walk(&src.join("modes"), &mut files);
        let mut files: Vec<String> = files
            .iter()
            .map(|f| f[src.to_string_lossy().len() + 1..].to_string())
            .collect();
        files.sort();
        let mut listed: Vec<String> = MODEL_SOURCES.iter().map(|(p, _)| p.to_string()).collect();
        listed.sort();
        assert_eq!(listed, files, "MODEL_SOURCES against src/fe and src/modes");
        for (p, text) in MODEL_SOURCES {
            assert_eq!(*text, std::fs::read_to_string(src.join(p)).unwrap(), "{p}");
        }
        assert!(model_version().starts_with("corrmon-fe-2+"));
    }

    /// ζ of rounding size is 0 in the records (no spurious negative sign for a reader of
    /// contract §5); a real damping ratio is kept as computed.
    #[test]
    fn rounding_size_damping_ratios_are_written_as_zero() {
        assert_eq!(snap_zeta(-4.7e-15), 0.0);
        assert_eq!(snap_zeta(2.3e-16), 0.0);
        assert_eq!(snap_zeta(-0.0115), -0.0115);
        assert_eq!(snap_zeta(-2e-6), -2e-6);
        let section = Line::parse(
            "l.yaml",
            "line_id: t\nvehicle: metro_b\nfriction_coefficient: 0.4\nsections:\n  - {id: A, start_m: 0, end_m: 100, radius_m: 350, curve: left, track_form: dtvi2_short_sleeper, traction: coasting, speed_limit_kmh: 60}\n",
            &crate::config::Libraries::builtin().unwrap(),
        )
        .unwrap()
        .sections
        .remove(0);
        let mode = |z: f64| CaseMode {
            frequency_hz: 444.2,
            damping_ratio: z,
            unstable: z < -1e-5,
            left_rail: 0.1,
            right_rail: 0.0,
            wheelset: 0.9,
            support: 0.0,
        };
        let recs = records(&section, &[mode(-4.7e-15), mode(-0.0115)]);
        assert_eq!(recs[0].damping_ratio, 0.0);
        assert_eq!(recs[1].damping_ratio, -0.0115);
        let json = serde_json::to_value(&recs[0]).unwrap();
        assert_eq!(json["damping_ratio"].as_f64(), Some(0.0));
    }
}
