//! The track substructure of the wheelset–track model (issue 3, "Model"): two solid CHN60
//! rails, discrete fasteners, and the support of the track form, assembled into a
//! [`Substructure`] over the free DOFs (rail end faces eliminated), plus the rail-head
//! geometry the wheel–rail coupler needs.
//!
//! Geometry (SI units, global axes of [`crate::fe::substructure`]): x lateral, positive toward
//! the left rail ([`Side::Left`] is x > 0), y up, z along the track. Before cant each rail's
//! foot underside is at y = 0 at its rail seat and the top of rail at y = 0.176 m. Each rail is
//! tilted toward the track centre by the rail-seat cant ([`TrackInputs::rail_seat_cant_slope`],
//! default 1:40 = 0.025, the Chinese standard inclination) about the centre of its foot
//! underside. The gauge ([`TrackInputs::gauge_m`]) is measured between the running edges, the gauge-side
//! points of the canted heads 16 mm below the top of rail (EN 13848-1 / GB/T definition);
//! the rail offsets are solved from it.
//!
//! Rails: the [`section::chn60_mesh`] quad mesh extruded into C3D8I-like hexahedra
//! ([`HexKind::Incompatible`]), `bays` fastener bays long, seats at the bay centres
//! (z = (i + ½)·spacing), ends z = 0 and z = L fixed by elimination; the contact section
//! `contact_z` = L/2 is mid-span between two seats (even `bays`) and the layers are refined
//! there in two levels (factor `fine_factor` in the two bays next to it, half of it in the
//! next two). Rail material from [`TrackInputs::rail`] (E, ν, ρ), else steel 2.1e11 Pa, 0.3,
//! 7850 kg/m³.
//!
//! Fasteners: per rail seat the form's vertical, lateral and longitudinal spring–dashpots act
//! in the canted seat frame and are split over the rail-foot underside nodes of the seat layer
//! in proportion to their tributary widths (so a uniform pad's roll stiffness k_v·W²/12
//! appears), each from the foot node to the support point below it (lever arm) or to ground.
//!
//! Supports ([`SupportInputs`](super::inputs::SupportInputs), typed per kind; every value is
//! checked by [`TrackInputs::validate`] before meshing, a bad one is a
//! [`FeError::BadParameter`] naming its library key):
//! - short sleepers: one rigid block (6 DOF, mass and rotary inertia of the
//!   length × height × width box) per rail seat, top at y = 0, on four corner bed springs
//!   (vertical, lateral; longitudinal uses `bed_longitudinal_*` when given, else the lateral
//!   bed values — an assumption stated here because Chen2020 gives no longitudinal bed data);
//! - monolithic sleepers (ZX-2) and the concrete slab of Chen2020 model 2: the long sleepers
//!   are embedded in the monolithic bed, so they are taken as rigid ground, as the Tianjin
//!   §3.4 and Chen2020 model 2 FE models do (fasteners grounded);
//! - ladder sleepers: one longitudinal concrete Timoshenko beam per rail (the ladder
//!   beam's length tiles the model, centred on the contact), on discrete resilient supports
//!   (`ladder_support_*` at `ladder_support_spacing_m`; vertical split at ±w/(2√3) across the
//!   beam width, lateral stiffness also used longitudinally); the steel cross ties are
//!   omitted;
//! - floating slab: each slab is a Timoshenko beam on the track centreline (slab roll =
//!   beam torsion, vertical and lateral bending) with rigid lateral arms to the rail seats and
//!   the steel springs at their positions (1.25 m × 1.85 m grid, first row half a spacing from
//!   the slab end); slabs tile the model with one slab centred on the contact; the springs'
//!   lateral stiffness is used in both horizontal directions (coil springs), no spring
//!   damping is given by the seed (`spring_*_damping_ns_per_m` used when present);
//! - CRTS II: the longitudinally connected slab and the concrete base as two continuous
//!   Timoshenko beams; the CA mortar is a distributed spring layer, vertical E·w/t and
//!   horizontal G·w/t per metre, the subgrade a Winkler layer of modulus
//!   `foundation_modulus_n_per_m3` over the base width (horizontal `base_horizontal_modulus_n_per_m3`);
//!   each layer's vertical stiffness is split into two springs at ±w/(2√3) so the layer's roll
//!   stiffness E·w³/(12t) is exact; the mortar mass is neglected (≈ 12 % of the slab's).
//!
//! Rail head running surface: the CHN60 crown arcs R300, R80, R13 and the 1:20 head side (GB/T
//! 2585 drawing radii; the arcs' breakpoints are not in the drawing summary we have, so the R300
//! breakpoint is taken from the UIC60 construction, ±10.228 mm (gensys "create_UIC60"
//! documentation), and the R80/R13 breakpoint is solved so that the R13 arc meets the 1:20 side
//! tangentially at the head half-width 35.4 mm). The solid mesh's head top
//! ([`section::chn60_outline`]) uses two R300 chords and the R13 corners without the R80 arc,
//! up to ≈ 0.5 mm away from this profile; contact positions and normals come from the drawn
//! profile, the material point from the nearest mesh face.

mod profile;
mod supports;
#[cfg(test)]
mod tests;

use super::assemble::{self, dof, Reduction, SolidMesh};
use super::beam::BeamLine;
use super::hex::HexKind;
use super::inputs::{CheckedTrack, Side, Support, TrackInputs};
use super::section::{self, SectionMesh};
use super::substructure::{Group, PointRef, Substructure, SurfacePoint};
use super::FeError;
use faer::sparse::Triplet;
use profile::{placed_profile, profile_at, rot2, running_edge};
use supports::{beam_point, beam_points, nearest, tiles, tributary, Builder};

/// Rail height of CHN60, m (GB/T 2585).
pub const RAIL_HEIGHT: f64 = 0.176;
/// Depth below the top of rail at which the gauge is measured, m.
pub const GAUGE_DEPTH: f64 = 0.016;

/// Mesh options of the track model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackMeshOptions {
    /// Number of fastener bays (model length = bays × spacing); even, ≥ 4.
    pub bays: usize,
    /// Section refinement of [`section::chn60_mesh`] (1: 64 quads).
    pub section_refine: usize,
    /// Rail element layers per bay away from the contact; even (a layer at each seat).
    pub elements_per_bay: usize,
    /// Refinement factor of the two bays next to the contact (half of it in the next two).
    pub fine_factor: usize,
    /// Beam elements per bay of ladder beams, slabs and bases; even.
    pub support_elements_per_bay: usize,
}

impl Default for TrackMeshOptions {
    fn default() -> Self {
        TrackMeshOptions {
            bays: 20,
            section_refine: 1,
            elements_per_bay: 4,
            fine_factor: 2,
            support_elements_per_bay: 2,
        }
    }
}

/// One rail of the model.
#[derive(Debug, Clone)]
pub struct RailPart {
    /// The solid mesh in global coordinates.
    pub mesh: SolidMesh,
    /// Full-model DOF of the mesh's DOF 0.
    pub dof_offset: usize,
    /// Lateral position of the rail seat (foot underside centre), m.
    pub seat_x: f64,
    /// Cant rotation angle about z (rad, positive counter-clockwise seen along +z).
    pub angle: f64,
    /// Head running surface in global (x, y) with outward normals, dense polyline.
    profile: Vec<([f64; 2], [f64; 2])>,
    /// Section boundary edges on the head top (section node pairs).
    head_edges: Vec<[usize; 2]>,
    /// The transformed section mesh (global x, y).
    section: SectionMesh,
}

/// The assembled track and what the coupler needs.
#[derive(Debug, Clone)]
pub struct TrackModel {
    /// Matrices over the free DOFs.
    pub sub: Substructure,
    /// Full ↔ free DOF map (rail end faces fixed).
    pub reduction: Reduction,
    /// Left (x > 0) and right rails.
    pub left: RailPart,
    pub right: RailPart,
    /// z of the contact cross-section, m (mid-span between two seats at mid-length).
    pub contact_z: f64,
    /// Model length, m.
    pub length: f64,
    /// Rail seat positions z, m.
    pub seat_z: Vec<f64>,
    /// Number of DOFs before the end constraints.
    pub n_full: usize,
}

fn bad(name: &'static str, value: f64, allowed: &'static str) -> FeError {
    FeError::BadParameter {
        place: "track::TrackModel::build",
        name,
        value,
        allowed,
    }
}

/// Layer positions of a rail with `bays` bays, refined near the middle.
fn rail_layers(spacing: f64, o: &TrackMeshOptions) -> Vec<f64> {
    let mid = o.bays / 2;
    let mut z = vec![0.0];
    for b in 0..o.bays {
        // Bay distance from the contact (between bays mid−1 and mid).
        let d = if b < mid { mid - 1 - b } else { b - mid };
        let f = match d {
            0 => o.fine_factor,
            1 => (o.fine_factor / 2).max(1),
            _ => 1,
        };
        let n = o.elements_per_bay * f;
        for k in 1..=n {
            z.push(spacing * (b as f64 + k as f64 / n as f64));
        }
    }
    z
}

impl RailPart {
    fn new(
        base: &SectionMesh,
        side: Side,
        cant: f64,
        gauge: f64,
        layers: &[f64],
        dof_offset: usize,
    ) -> Result<Self, FeError> {
        let s = match side {
            Side::Left => 1.0,
            Side::Right => -1.0,
        };
        let angle = s * cant.atan();
        let prof0 = placed_profile(angle, 0.0);
        let edge = running_edge(&prof0, s > 0.0).ok_or(bad(
            "rail_seat_cant_slope",
            cant,
            "a cant that keeps the running edge on the head",
        ))?;
        let seat_x = s * gauge / 2.0 - edge;
        let profile = placed_profile(angle, seat_x);
        let mut section = base.clone();
        for p in section.nodes.iter_mut() {
            let q = rot2(*p, angle);
            *p = [q[0] + seat_x, q[1]];
        }
        // Head-top boundary edges (used once, both nodes above the head side start).
        let mut count = std::collections::HashMap::new();
        for q in &base.quads {
            for k in 0..4 {
                let (a, b) = (q[k], q[(k + 1) % 4]);
                *count.entry((a.min(b), a.max(b))).or_insert(0) += 1;
            }
        }
        let head_edges: Vec<[usize; 2]> = count
            .into_iter()
            .filter(|&((a, b), c)| c == 1 && base.nodes[a][1] > 0.15 && base.nodes[b][1] > 0.15)
            .map(|((a, b), _)| [a, b])
            .collect();
        let mesh = assemble::extrude(&section, layers)?;
        Ok(RailPart {
            mesh,
            dof_offset,
            seat_x,
            angle,
            profile,
            head_edges,
            section,
        })
    }

    /// Full-model DOF of `component` of mesh node `node`.
    fn dof(&self, node: usize, component: usize) -> usize {
        self.dof_offset + dof(node, component)
    }
}

impl TrackModel {
    /// Builds the track model of `inputs` with mesh options `opts`.
    pub fn build(inputs: &TrackInputs, opts: &TrackMeshOptions) -> Result<TrackModel, FeError> {
        // Every value checked first, by value ([`TrackInputs::validate`]), then meshed.
        let CheckedTrack {
            spacing,
            gauge,
            cant,
            material: mat,
            fastener: f,
            support: support_inputs,
        } = inputs.checked(opts)?;
        let f = &f;

        let length = spacing * opts.bays as f64;
        let contact_z = length / 2.0;
        let seat_z: Vec<f64> = (0..opts.bays).map(|i| spacing * (i as f64 + 0.5)).collect();
        let layers = rail_layers(spacing, opts);
        let base = section::chn60_mesh(opts.section_refine)?;
        // Right rail: the mirrored section needs its quads re-oriented counter-clockwise.
        let left = RailPart::new(&base, Side::Left, cant, gauge, &layers, 0)?;
        let mut mirrored = base.clone();
        for p in mirrored.nodes.iter_mut() {
            p[0] = -p[0];
        }
        for q in mirrored.quads.iter_mut() {
            *q = [q[0], q[3], q[2], q[1]];
        }
        let right = RailPart::new(
            &mirrored,
            Side::Right,
            cant,
            gauge,
            &layers,
            left.mesh.n_dof(),
        )?;

        let mut b = Builder {
            sub: Substructure::default(),
        };
        for (rail, g) in [(&left, Group::LeftRail), (&right, Group::RightRail)] {
            let o = b.grow(rail.mesh.n_dof(), g);
            let (k, m) = assemble::assemble(&rail.mesh, &mat, HexKind::Incompatible)?;
            for (mat_, out) in [(&k, &mut b.sub.k), (&m, &mut b.sub.m)] {
                let (cp, ri, val) = (
                    mat_.symbolic().col_ptr(),
                    mat_.symbolic().row_idx(),
                    mat_.val(),
                );
                for j in 0..mat_.ncols() {
                    for p in cp[j]..cp[j + 1] {
                        out.push(Triplet::new(o + ri[p], o + j, val[p]));
                    }
                }
            }
        }

        // Support point provider: for a rail seat (side, seat index) and a global point p,
        // the support's material point (None: ground).
        type SupportFn = Box<dyn Fn(usize, usize, [f64; 3]) -> Option<PointRef>>;
        let seat_xs = [left.seat_x, right.seat_x];
        let support: SupportFn = match support_inputs {
            // A concrete slab with slab and foundation parameters: a continuous Timoshenko beam
            // (slab_width_m × slab_thickness_m) on discrete foundation springs and dashpots
            // under each rail seat; without them, a rigid base (Chen 2020 model 2).
            Support::SlabOnFoundation {
                t,
                sec,
                kv,
                cv,
                kl,
                cl,
            } => {
                let pts = beam_points(0.0, length, spacing, opts.support_elements_per_bay, &seat_z);
                let line = b.beam(&pts, 0.0, -t / 2.0, &sec)?;
                for &z in &seat_z {
                    let n = nearest(&line, z);
                    for x in seat_xs {
                        let p = beam_point(&line, n, [x, -t, z]);
                        b.sub.add_spring(&p, None, [0.0, 1.0, 0.0], kv, cv);
                        b.sub.add_spring(&p, None, [1.0, 0.0, 0.0], kl, cl);
                        b.sub.add_spring(&p, None, [0.0, 0.0, 1.0], kl, cl);
                    }
                }
                Box::new(move |_, _, p| Some(beam_point(&line, nearest(&line, p[2]), p)))
            }
            Support::RigidBase => Box::new(|_, _, _| None),
            Support::ShortSleepers {
                mass,
                size: [ls, ws, hs],
                kv,
                kl,
                cv,
                cl,
                klong,
                clong,
            } => {
                let inertia = [
                    mass * (hs * hs + ws * ws) / 12.0,
                    mass * (ls * ls + ws * ws) / 12.0,
                    mass * (ls * ls + hs * hs) / 12.0,
                ];
                let mut blocks: Vec<Vec<BeamLine>> = vec![Vec::new(), Vec::new()];
                for (s, &sx) in seat_xs.iter().enumerate() {
                    for &z in &seat_z {
                        let o = b.grow(6, Group::Support);
                        let c = [sx, -hs / 2.0, z];
                        for (d, &id) in inertia.iter().enumerate() {
                            b.sub.m.push(Triplet::new(o + d, o + d, mass));
                            b.sub.m.push(Triplet::new(o + 3 + d, o + 3 + d, id));
                        }
                        let line = BeamLine {
                            nodes: vec![c],
                            dofs: vec![std::array::from_fn(|d| o + d)],
                        };
                        for (dx, dz) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
                            let p =
                                beam_point(&line, 0, [sx + dx * ls / 2.0, -hs, z + dz * ws / 2.0]);
                            b.sub
                                .add_spring(&p, None, [0.0, 1.0, 0.0], kv / 4.0, cv / 4.0);
                            b.sub
                                .add_spring(&p, None, [1.0, 0.0, 0.0], kl / 4.0, cl / 4.0);
                            b.sub
                                .add_spring(&p, None, [0.0, 0.0, 1.0], klong / 4.0, clong / 4.0);
                        }
                        blocks[s].push(line);
                    }
                }
                Box::new(move |s, i, p| Some(beam_point(&blocks[s][i], 0, p)))
            }
            Support::LadderSleepers {
                lb,
                wb,
                hb,
                sec,
                kv,
                kl,
                cv,
                cl,
                spacing: sp,
            } => {
                let mut beams: Vec<Vec<BeamLine>> = vec![Vec::new(), Vec::new()];
                for (s, &sx) in seat_xs.iter().enumerate() {
                    for (z0, z1) in tiles(length, lb, contact_z) {
                        let nominal = if (z1 - z0 - lb).abs() < 1e-6 || z0 > 0.0 {
                            z0
                        } else {
                            z1 - lb
                        };
                        let sup: Vec<f64> = (0..)
                            .map(|k| nominal + sp * (k as f64 + 0.5))
                            .take_while(|&z| z < nominal + lb)
                            .filter(|&z| z > z0 && z < z1)
                            .collect();
                        let mut extra = seat_z.clone();
                        extra.extend(&sup);
                        let pts =
                            beam_points(z0, z1, spacing, opts.support_elements_per_bay, &extra);
                        let line = b.beam(&pts, sx, -hb / 2.0, &sec)?;
                        let a = wb / (2.0 * 3f64.sqrt());
                        for &z in &sup {
                            let n = nearest(&line, z);
                            for sgn in [-1.0, 1.0] {
                                let p = beam_point(&line, n, [sx + sgn * a, -hb, z]);
                                b.sub
                                    .add_spring(&p, None, [0.0, 1.0, 0.0], kv / 2.0, cv / 2.0);
                            }
                            let p = beam_point(&line, n, [sx, -hb, z]);
                            b.sub.add_spring(&p, None, [1.0, 0.0, 0.0], kl, cl);
                            b.sub.add_spring(&p, None, [0.0, 0.0, 1.0], kl, cl);
                        }
                        beams[s].push(line);
                    }
                }
                Box::new(move |s, _, p| {
                    let line = beams[s]
                        .iter()
                        .find(|l| p[2] >= l.nodes[0][2] && p[2] <= l.nodes[l.nodes.len() - 1][2])?;
                    Some(beam_point(line, nearest(line, p[2]), p))
                })
            }
            Support::FloatingSlab {
                ls,
                t,
                sec,
                kv,
                kl,
                cv,
                cl,
                sz,
                sx,
            } => {
                let mut slabs = Vec::new();
                for (z0, z1) in tiles(length, ls, contact_z) {
                    // Spring rows of the (possibly cut) slab, counted from its nominal start.
                    let nominal = if (z1 - z0 - ls).abs() < 1e-6 || z0 > 0.0 {
                        z0
                    } else {
                        z1 - ls
                    };
                    let rows: Vec<f64> = (0..)
                        .map(|k| nominal + sz * (k as f64 + 0.5))
                        .take_while(|&z| z < nominal + ls)
                        .filter(|&z| z > z0 && z < z1)
                        .collect();
                    let mut extra = seat_z.clone();
                    extra.extend(&rows);
                    let pts = beam_points(z0, z1, spacing, opts.support_elements_per_bay, &extra);
                    let line = b.beam(&pts, 0.0, -t / 2.0, &sec)?;
                    for &z in &rows {
                        let n = nearest(&line, z);
                        for s in [-1.0, 1.0] {
                            let p = beam_point(&line, n, [s * sx / 2.0, -t, z]);
                            b.sub.add_spring(&p, None, [0.0, 1.0, 0.0], kv, cv);
                            b.sub.add_spring(&p, None, [1.0, 0.0, 0.0], kl, cl);
                            b.sub.add_spring(&p, None, [0.0, 0.0, 1.0], kl, cl);
                        }
                    }
                    slabs.push(line);
                }
                Box::new(move |_, _, p| {
                    let line = slabs
                        .iter()
                        .find(|l| p[2] >= l.nodes[0][2] && p[2] <= l.nodes[l.nodes.len() - 1][2])?;
                    Some(beam_point(line, nearest(line, p[2]), p))
                })
            }
            Support::Crts2Slab {
                ts,
                ws,
                slab,
                tm,
                em,
                num,
                tb,
                wb,
                base: basec,
                kf,
                kfh,
            } => {
                let pts = beam_points(0.0, length, spacing, opts.support_elements_per_bay, &seat_z);
                let top = b.beam(&pts, 0.0, -ts / 2.0, &slab)?;
                let yb = -ts - tm - tb / 2.0;
                let bot = b.beam(&pts, 0.0, yb, &basec)?;
                let gm = em / (2.0 * (1.0 + num));
                b.layer(
                    &top,
                    -ts,
                    Some((&bot, yb)),
                    ws,
                    em * ws / tm,
                    [gm * ws / tm; 2],
                    0.0,
                    [0.0; 2],
                );
                b.layer(
                    &bot,
                    yb - tb / 2.0,
                    None,
                    wb,
                    kf * wb,
                    [kfh * wb; 2],
                    0.0,
                    [0.0; 2],
                );
                Box::new(move |_, _, p| Some(beam_point(&top, nearest(&top, p[2]), p)))
            }
        };

        // Fasteners.
        for (s, rail) in [&left, &right].into_iter().enumerate() {
            let foot: Vec<usize> = (0..base.nodes.len())
                .filter(|&i| base.nodes[i][1].abs() < 1e-9)
                .collect();
            let mut fx: Vec<(f64, usize)> = foot
                .iter()
                .map(|&i| (base.nodes[i][0] * if s == 0 { 1.0 } else { -1.0 }, i))
                .collect();
            fx.sort_by(|a, b| a.0.total_cmp(&b.0));
            let xs: Vec<f64> = fx.iter().map(|p| p.0).collect();
            let trib = tributary(&xs);
            let wsum: f64 = trib.iter().sum();
            let (sa, ca) = rail.angle.sin_cos();
            let dirs = [
                (
                    [-sa, ca, 0.0],
                    f.vertical_stiffness_n_per_m,
                    f.vertical_damping_ns_per_m,
                ),
                (
                    [ca, sa, 0.0],
                    f.lateral_stiffness_n_per_m,
                    f.lateral_damping_ns_per_m,
                ),
                (
                    [0.0, 0.0, 1.0],
                    f.longitudinal_stiffness_n_per_m,
                    f.longitudinal_damping_ns_per_m,
                ),
            ];
            for (iseat, &zs) in seat_z.iter().enumerate() {
                let layer = rail
                    .mesh
                    .layer_z
                    .iter()
                    .position(|&z| (z - zs).abs() < 1e-9)
                    .ok_or(bad(
                        "elements_per_bay",
                        opts.elements_per_bay as f64,
                        "a rail layer at every seat",
                    ))?;
                for (j, &(_, node)) in fx.iter().enumerate() {
                    let n = layer * rail.mesh.layer_size + node;
                    let pos = rail.mesh.nodes[n];
                    let a = PointRef::node([rail.dof(n, 0), rail.dof(n, 1), rail.dof(n, 2)]);
                    let below = support(s, iseat, pos);
                    let share = trib[j] / wsum;
                    for (d, k, c) in dirs {
                        b.sub
                            .add_spring(&a, below.as_ref(), d, k * share, c * share);
                    }
                }
            }
        }

        // End faces of both rails fixed.
        let mut fixed = Vec::new();
        for rail in [&left, &right] {
            let nl = rail.mesh.layer_z.len();
            for layer in [0, nl - 1] {
                for n in rail.mesh.layer_nodes(layer) {
                    for c in 0..3 {
                        fixed.push(rail.dof(n, c));
                    }
                }
            }
        }
        let n_full = b.sub.n_dof;
        let reduction = Reduction::new(n_full, &fixed)?;
        let map = |t: &[Triplet<usize, usize, f64>]| -> Vec<Triplet<usize, usize, f64>> {
            t.iter()
                .filter_map(|x| {
                    Some(Triplet::new(
                        reduction.index[x.row]?,
                        reduction.index[x.col]?,
                        x.val,
                    ))
                })
                .collect()
        };
        let sub = Substructure {
            n_dof: reduction.n_free(),
            k: map(&b.sub.k),
            m: map(&b.sub.m),
            c: map(&b.sub.c),
            group: reduction.free.iter().map(|&d| b.sub.group[d]).collect(),
        };
        Ok(TrackModel {
            sub,
            reduction,
            left,
            right,
            contact_z,
            length,
            seat_z,
            n_full,
        })
    }

    /// The rail on `side`.
    pub fn rail(&self, side: Side) -> &RailPart {
        match side {
            Side::Left => &self.left,
            Side::Right => &self.right,
        }
    }

    /// A full-model point reference mapped to the free DOFs (terms on fixed DOFs dropped).
    pub fn reduce_point(&self, p: &PointRef) -> PointRef {
        PointRef {
            terms: std::array::from_fn(|c| {
                p.terms[c]
                    .iter()
                    .filter_map(|&(d, w)| Some((self.reduction.index[d]?, w)))
                    .collect()
            }),
        }
    }

    /// Free-DOF indices of the rail on `side`.
    pub fn rail_dofs(&self, side: Side) -> Vec<usize> {
        let g = match side {
            Side::Left => Group::LeftRail,
            Side::Right => Group::RightRail,
        };
        (0..self.sub.n_dof)
            .filter(|&d| self.sub.group[d] == g)
            .collect()
    }

    /// Undeformed running-surface height y (m) and unit outward normal of the canted rail
    /// head at global lateral position x (m); None off the head's upward-facing surface.
    pub fn rail_head_profile(&self, side: Side, x: f64) -> Option<(f64, [f64; 3])> {
        let (y, n) = profile_at(&self.rail(side).profile, x)?;
        Some((y, [n[0], n[1], 0.0]))
    }

    /// The material point of the rail-head surface at lateral x and chainage z: position and
    /// normal from the drawn head profile, displacement as the bilinear blend of the four nodes
    /// of the nearest head-surface face of the mesh (free DOFs).
    pub fn rail_surface_point(&self, side: Side, z: f64, x: f64) -> Result<SurfacePoint, FeError> {
        let rail = self.rail(side);
        let (y, n) = profile_at(&rail.profile, x).ok_or(FeError::BadParameter {
            place: "track::rail_surface_point",
            name: "x",
            value: x,
            allowed: "on the upward-facing rail-head surface",
        })?;
        let lz = &rail.mesh.layer_z;
        if !(z >= lz[0] && z <= lz[lz.len() - 1]) {
            return Err(FeError::BadParameter {
                place: "track::rail_surface_point",
                name: "z",
                value: z,
                allowed: "within the model length",
            });
        }
        let k = lz
            .windows(2)
            .position(|w| z >= w[0] && z <= w[1])
            .unwrap_or(0);
        let sz = (z - lz[k]) / (lz[k + 1] - lz[k]);
        // Nearest head-top edge of the section (global x, y).
        let nodes = &rail.section.nodes;
        let mut best = (f64::INFINITY, 0usize, 0.0);
        for (e, &[a, b]) in rail.head_edges.iter().enumerate() {
            let (pa, pb) = (nodes[a], nodes[b]);
            let d = [pb[0] - pa[0], pb[1] - pa[1]];
            let t = (((x - pa[0]) * d[0] + (y - pa[1]) * d[1]) / (d[0] * d[0] + d[1] * d[1]))
                .clamp(0.0, 1.0);
            let q = [pa[0] + t * d[0], pa[1] + t * d[1]];
            let dist = ((q[0] - x).powi(2) + (q[1] - y).powi(2)).sqrt();
            if dist < best.0 {
                best = (dist, e, t);
            }
        }
        let [a, b] = rail.head_edges[best.1];
        let t = best.2;
        let ns = rail.mesh.layer_size;
        let pt = |node: usize, layer: usize| {
            let g = layer * ns + node;
            PointRef::node([rail.dof(g, 0), rail.dof(g, 1), rail.dof(g, 2)])
        };
        let (p0, p1, p2, p3) = (pt(a, k), pt(b, k), pt(a, k + 1), pt(b, k + 1));
        let full = PointRef::blend(&[
            ((1.0 - t) * (1.0 - sz), &p0),
            (t * (1.0 - sz), &p1),
            ((1.0 - t) * sz, &p2),
            (t * sz, &p3),
        ]);
        Ok(SurfacePoint {
            position: [x, y, z],
            normal: [n[0], n[1], 0.0],
            point: self.reduce_point(&full),
        })
    }
}
