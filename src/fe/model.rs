//! The coupled wheelset–track model of one section and its friction what-ifs.
//!
//! Role: transform. [`build_model`] places the track substructure ([`super::track`]: two solid
//! rails, fasteners, supports) and the leading wheelset ([`super::wheelset`]: solid wheels and
//! axle, primary suspension, sprung mass) side by side, lays the rigid wheelset on the rails to
//! find the contact points for the curving lateral position ([`super::contact`]), and joins the
//! two through one Hertz normal spring per wheel. The symmetric K₀ (with the Hertz springs),
//! M and C are sparse. The friction coupling is kept apart as six matrices — per wheel and per
//! global axis of the creep direction, K_f(s) = Σ_c s_c·K_f(e_c) because the kernel is linear
//! in s — so any case (μ, creep direction and sign, which wheels are saturated, damping scale)
//! is a set of weights on one modal basis ([`SectionSolver::solve_case`]), not a new
//! eigen-solve.
//!
//! Units SI; frequencies in Hz; axes as in [`super::substructure`].

use super::contact::{
    self, ContactPair, CreepComponent, ProfileCurve, RigidContact, WheelRailProfiles,
};
use super::eigen::{modes_below, SliceOptions};
use super::inputs::{Side, TrackInputs, VehicleInputs};
use super::projection::Projection;
use super::substructure::Group;
use super::track::{TrackMeshOptions, TrackModel};
use super::wheelset::{WheelsetMeshOptions, WheelsetModel, WheelsetPlacement};
use super::FeError;
use faer::sparse::{SparseColMat, Triplet};

/// g, m/s².
const G: f64 = 9.80665;

/// Mesh and basis options of the coupled model.
#[derive(Debug, Clone)]
pub struct ModelOptions {
    pub track: TrackMeshOptions,
    /// Circumferential divisions of the wheels (the rest of the wheelset mesh is the
    /// vehicle's default, [`WheelsetMeshOptions::for_vehicle`]).
    pub wheel_divisions: usize,
    /// Undamped modes are retained up to this frequency, Hz (about twice the band top).
    pub basis_max_hz: f64,
    /// Height of the vehicle's centre of gravity above the rail for the quasi-static load
    /// transfer in curves, m (assumption: 1.2 m, a typical metro car; not in the seeds).
    pub cg_height_m: f64,
}

impl Default for ModelOptions {
    fn default() -> Self {
        ModelOptions {
            track: TrackMeshOptions::default(),
            wheel_divisions: 24,
            basis_max_hz: 2500.0,
            cg_height_m: 1.2,
        }
    }
}

impl ModelOptions {
    /// A coarse model for tests and quick looks (20 bays — one floating slab long — with 2
    /// rail layers per bay, ×2 at the contact; 16 circumferential wheel divisions; basis to
    /// 2 kHz): about half the DOFs of the default. Qualitative results (which rail, stable or not, trends) only; the field
    /// table uses the default.
    pub fn coarse() -> Self {
        ModelOptions {
            track: TrackMeshOptions {
                bays: 20,
                section_refine: 1,
                elements_per_bay: 2,
                fine_factor: 2,
                support_elements_per_bay: 2,
            },
            wheel_divisions: 16,
            basis_max_hz: 2000.0,
            cg_height_m: 1.2,
        }
    }
}

/// What the coupled model of a section is built from (the driver's typed values,
/// [`super::inputs`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SectionInputs {
    pub track: TrackInputs,
    pub vehicle: VehicleInputs,
    /// Curve radius (m) and the outer side; None on tangent track.
    pub curve: Option<(f64, Side)>,
    /// Superelevation, m.
    pub superelevation_m: f64,
    /// Running speed, m/s.
    pub speed_mps: f64,
}

/// One friction case on a built model.
#[derive(Debug, Clone, PartialEq)]
pub struct Case {
    /// Friction coefficient μ.
    pub mu: f64,
    /// Saturated wheels and the components of their creep direction.
    pub saturated: Vec<(Side, Vec<CreepComponent>)>,
    /// Factor on the physical dashpots (1 full, 0 none).
    pub damping_scale: f64,
}

/// One complex mode of a case.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseMode {
    pub frequency_hz: f64,
    /// Effective damping ratio ζ = −2·Re(λ)/|Im(λ)|.
    pub damping_ratio: f64,
    pub unstable: bool,
    /// Kinetic-energy fractions: left rail, right rail, wheelset, support (sum 1).
    pub left_rail: f64,
    pub right_rail: f64,
    pub wheelset: f64,
    pub support: f64,
}

/// Where and how the wheels touch.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactSummary {
    pub side: Side,
    /// Contact point, global m.
    pub position: [f64; 3],
    /// Contact normal (rail → wheel).
    pub normal: [f64; 3],
    /// Contact angle from the vertical, degrees (positive toward the track centre).
    pub contact_angle_deg: f64,
    pub rolling_radius_m: f64,
    pub normal_load_n: f64,
    pub hertz_stiffness_n_per_m: f64,
}

/// The assembled coupled model.
pub struct Model {
    pub n_dof: usize,
    /// Symmetric stiffness with the Hertz springs, N/m.
    pub k0: SparseColMat<usize, f64>,
    pub m: SparseColMat<usize, f64>,
    pub c: SparseColMat<usize, f64>,
    /// Friction matrices per unit μ: index 3·wheel + axis (wheel 0 left, 1 right; axis x, y, z).
    pub friction: Vec<SparseColMat<usize, f64>>,
    pub groups: Vec<Group>,
    pub contacts: Vec<ContactPair>,
    pub rigid: RigidContact,
    pub summary: Vec<ContactSummary>,
}

fn sparse(n: usize, t: &[Triplet<usize, usize, f64>]) -> Result<SparseColMat<usize, f64>, FeError> {
    super::assemble::from_triplets(n, t)
}

fn shifted(
    t: &[Triplet<usize, usize, f64>],
    off: usize,
) -> impl Iterator<Item = Triplet<usize, usize, f64>> + '_ {
    t.iter()
        .map(move |x| Triplet::new(x.row + off, x.col + off, x.val))
}

/// Quasi-static wheel loads (left, right), N: half the axle load each, plus the load transfer
/// to the outer wheel from the unbalanced lateral acceleration a = v²/R − g·h/(2b₀) of a body
/// whose centre of gravity stands `cg` above the rail: ΔQ = (Q/g)·a·cg/(2b₀).
pub fn wheel_loads(axle_load: f64, inputs: &SectionInputs, cg: f64, half_gauge: f64) -> (f64, f64) {
    let q = 0.5 * axle_load;
    let Some((radius, outer)) = inputs.curve else {
        return (q, q);
    };
    let a = inputs.speed_mps.powi(2) / radius - G * inputs.superelevation_m / (2.0 * half_gauge);
    let dq = axle_load / G * a * cg / (2.0 * half_gauge);
    match outer {
        Side::Left => (q + dq, q - dq),
        Side::Right => (q - dq, q + dq),
    }
}

/// Builds the coupled model of a section.
pub fn build_model(inputs: &SectionInputs, opts: &ModelOptions) -> Result<Model, FeError> {
    let track = TrackModel::build(&inputs.track, &opts.track)?;
    let ws_opts = WheelsetMeshOptions {
        circumferential: opts.wheel_divisions,
        ..WheelsetMeshOptions::for_vehicle(&inputs.vehicle)
    };
    let z_c = track.contact_z;
    let r0 = inputs.vehicle.wheel_radius_m;
    // Profiles: the rail heads in track axes, the wheels in the axle frame (from a wheelset
    // placed centred with its axle at the origin height r0 above y = 0).
    let probe = WheelsetModel::build(
        &inputs.vehicle,
        &ws_opts,
        WheelsetPlacement {
            x: 0.0,
            y: 0.0,
            z: z_c,
        },
    )?;
    let profiles = |side: Side| -> WheelRailProfiles {
        let sgn = match side {
            Side::Left => 1.0,
            Side::Right => -1.0,
        };
        let (lo, hi) = if sgn > 0.0 { (0.5, 1.0) } else { (-1.0, -0.5) };
        WheelRailProfiles {
            wheel: ProfileCurve::sample(|x| probe.tread_height(side, x).map(|p| p.0), lo, hi, 5e-5),
            rail: ProfileCurve::sample(
                |x| track.rail_head_profile(side, x).map(|p| p.0),
                lo,
                hi,
                5e-5,
            ),
        }
    };
    let (pl, pr) = (profiles(Side::Left), profiles(Side::Right));
    if pl.wheel.points.len() < 10
        || pl.rail.points.len() < 10
        || pr.wheel.points.len() < 10
        || pr.rail.points.len() < 10
    {
        return Err(FeError::NoConvergence {
            place: "model::build_model",
            why: "wheel or rail profile not found around |x| 0.5..1.0 m".into(),
        });
    }
    let top = pl.rail.points.iter().map(|p| p[1]).fold(f64::MIN, f64::max);
    let rigid = contact::curving_lateral_shift(&pl, &pr, inputs.curve, top + r0)?;
    let ws = WheelsetModel::build(
        &inputs.vehicle,
        &ws_opts,
        WheelsetPlacement {
            x: rigid.lateral_shift,
            y: rigid.axle_height,
            z: z_c,
        },
    )?;
    let half_gauge = 0.5 * (rigid.left.x - rigid.right.x);
    let (nl, nr) = wheel_loads(
        inputs.vehicle.axle_load_n,
        inputs,
        opts.cg_height_m,
        half_gauge,
    );
    for (side, n) in [("left", nl), ("right", nr)] {
        if n <= 0.0 {
            // Only in a curve (tangent loads are half the axle load each).
            let radius_m = inputs.curve.map_or(f64::INFINITY, |(r, _)| r);
            let equilibrium_mps = (G * inputs.superelevation_m * radius_m / (2.0 * half_gauge))
                .max(0.0)
                .sqrt();
            return Err(FeError::WheelLift {
                side,
                load_n: n,
                speed_kmh: inputs.speed_mps * 3.6,
                radius_m,
                superelevation_mm: inputs.superelevation_m * 1e3,
                equilibrium_kmh: equilibrium_mps * 3.6,
            });
        }
    }
    let off = track.sub.n_dof;
    let n = off + ws.substructure.n_dof;
    let mut contacts = Vec::new();
    let mut summary = Vec::new();
    for (side, cp, load) in [(Side::Left, rigid.left, nl), (Side::Right, rigid.right, nr)] {
        let rail_pt = track.rail_surface_point(side, z_c, cp.x)?;
        let wheel_pt = ws.wheel_surface_point(side, cp.x)?;
        let (_, normal) = track
            .rail_head_profile(side, cp.x)
            .ok_or(FeError::NoConvergence {
                place: "model::build_model",
                why: format!("no rail head at the contact x = {:.4} m", cp.x),
            })?;
        let k_n = contact::hertz_stiffness(load, cp.rolling_radius)?;
        let inward = match side {
            Side::Left => -normal[0],
            Side::Right => normal[0],
        };
        summary.push(ContactSummary {
            side,
            position: [cp.x, cp.y, z_c],
            normal,
            contact_angle_deg: inward.atan2(normal[1]).to_degrees(),
            rolling_radius_m: cp.rolling_radius,
            normal_load_n: load,
            hertz_stiffness_n_per_m: k_n,
        });
        contacts.push(ContactPair {
            side,
            position: [cp.x, cp.y, z_c],
            normal,
            wheel: wheel_pt.point.shifted(off),
            rail: rail_pt.point,
            normal_load_n: load,
            k_n,
        });
    }
    let join = |a: &[Triplet<usize, usize, f64>], b: &[Triplet<usize, usize, f64>]| {
        a.iter().copied().chain(shifted(b, off)).collect::<Vec<_>>()
    };
    let mut kt = join(&track.sub.k, &ws.substructure.k);
    for c in &contacts {
        kt.extend(c.normal_triplets());
    }
    let mt = join(&track.sub.m, &ws.substructure.m);
    let ct = join(&track.sub.c, &ws.substructure.c);
    let mut friction = Vec::new();
    for c in &contacts {
        for axis in 0..3 {
            let mut e = [0.0; 3];
            e[axis] = 1.0;
            friction.push(sparse(n, &c.friction_triplets(e))?);
        }
    }
    let mut groups = track.sub.group.clone();
    groups.extend(ws.substructure.group.iter().copied());
    Ok(Model {
        n_dof: n,
        k0: sparse(n, &kt)?,
        m: sparse(n, &mt)?,
        c: sparse(n, &ct)?,
        friction,
        groups,
        contacts,
        rigid,
        summary,
    })
}

/// Symmetric basis and projections of a model: cases cost a small dense eigen-solve each.
pub struct SectionSolver {
    pub projection: Projection<Group>,
    /// Undamped natural frequencies of the basis, Hz.
    pub basis_hz: Vec<f64>,
    contact_normals: Vec<[f64; 3]>,
    pub n_dof: usize,
    /// Wall seconds of the construction: LDLᵀ factorisations (within the basis), the
    /// symmetric basis (spectrum slicing, factorisations included), the projection.
    pub factorisation_s: f64,
    pub basis_s: f64,
    pub projection_s: f64,
}

impl SectionSolver {
    /// Computes all undamped modes below `opts.basis_max_hz` (spectrum slicing) and projects
    /// C and the six friction matrices on them.
    pub fn new(model: &Model, opts: &ModelOptions) -> Result<Self, FeError> {
        Self::with_stiffness_changes(model, opts, &[])
    }

    /// As [`SectionSolver::new`], with further stiffness changes ΔK (n × n, named) projected on
    /// the same basis: a case of [`SectionSolver::solve_case_with`] adds Σ wⱼ·ΦᵀΔKⱼΦ to the
    /// reduced stiffness (a what-if of a parameter that enters K linearly, such as a fastener
    /// stiffness, without a new basis; exact on the span of Φ, a Rayleigh–Ritz approximation
    /// otherwise).
    pub fn with_stiffness_changes(
        model: &Model,
        opts: &ModelOptions,
        changes: &[(String, SparseColMat<usize, f64>)],
    ) -> Result<Self, FeError> {
        let t0 = std::time::Instant::now();
        let (modes, stats) = modes_below(
            &model.k0,
            &model.m,
            opts.basis_max_hz,
            SliceOptions::default(),
        )?;
        let basis_s = t0.elapsed().as_secs_f64();
        let t1 = std::time::Instant::now();
        let mut names: Vec<(String, SparseColMat<usize, f64>)> = model
            .friction
            .iter()
            .enumerate()
            .map(|(i, k)| (format!("wheel{}_axis{}", i / 3, i % 3), k.clone()))
            .collect();
        names.extend(changes.iter().cloned());
        let projection = Projection::new(&modes, &model.m, Some(&model.c), &names, &model.groups)?;
        Ok(SectionSolver {
            projection,
            basis_hz: modes.freq_hz(),
            contact_normals: model.contacts.iter().map(|c| c.normal).collect(),
            n_dof: model.n_dof,
            factorisation_s: stats.factorisation_s,
            basis_s,
            projection_s: t1.elapsed().as_secs_f64(),
        })
    }

    /// Number of retained modes.
    pub fn n_modes(&self) -> usize {
        self.projection.n_modes()
    }

    /// Friction weights of a case: μ·s_c per wheel (0 left, 1 right) and global axis c.
    pub fn weights(&self, case: &Case) -> Vec<f64> {
        let mut w = vec![0.0; 6];
        for (side, comps) in &case.saturated {
            let i = match side {
                Side::Left => 0,
                Side::Right => 1,
            };
            if let Some(s) = contact::creep_direction(comps, self.contact_normals[i]) {
                for c in 0..3 {
                    w[3 * i + c] += case.mu * s[c];
                }
            }
        }
        w
    }

    /// Modes of one case with frequencies in [f_lo, f_hi], sorted by frequency.
    pub fn solve_case(&self, case: &Case, band: (f64, f64)) -> Result<Vec<CaseMode>, FeError> {
        self.solve_case_with(case, band, &[])
    }

    /// As [`SectionSolver::solve_case`], with the weights of the stiffness changes given to
    /// [`SectionSolver::with_stiffness_changes`] (in their order; missing ones are 0).
    pub fn solve_case_with(
        &self,
        case: &Case,
        band: (f64, f64),
        change_weights: &[f64],
    ) -> Result<Vec<CaseMode>, FeError> {
        if !(case.mu.is_finite() && case.mu >= 0.0 && case.mu < 2.0) {
            return Err(FeError::BadParameter {
                place: "model::solve_case",
                name: "friction coefficient",
                value: case.mu,
                allowed: "0..2",
            });
        }
        let mut w = self.weights(case);
        let n_changes = self
            .projection
            .friction_names()
            .len()
            .saturating_sub(w.len());
        w.extend((0..n_changes).map(|j| change_weights.get(j).copied().unwrap_or(0.0)));
        let modes = self.projection.solve_case(&w, case.damping_scale)?;
        Ok(modes
            .into_iter()
            .filter(|m| m.mode.im > 0.0 && m.mode.freq_hz >= band.0 && m.mode.freq_hz <= band.1)
            .map(|m| {
                let p = self.projection.participation(&m.q);
                let get = |g: Group| p.iter().find(|x| x.0 == g).map(|x| x.1).unwrap_or(0.0);
                CaseMode {
                    frequency_hz: m.mode.freq_hz,
                    damping_ratio: m.mode.zeta,
                    unstable: m.mode.unstable,
                    left_rail: get(Group::LeftRail),
                    right_rail: get(Group::RightRail),
                    wheelset: get(Group::Wheelset),
                    support: get(Group::Support),
                }
            })
            .collect())
    }
}
