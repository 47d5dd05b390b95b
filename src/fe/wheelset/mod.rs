//! The wheelset substructure of the friction-coupled wheelset–track model (issue 3, "Model →
//! Wheelset"): two wheels with the LM worn-type tread as solids of revolution, the axle as a
//! solid of revolution on an O-grid (square core, no element on the axis is degenerate) tied to
//! the hubs by shared nodes, optional axle-mounted brake discs (CRH3), and the primary
//! suspension (spring–dashpots per axle box, vertical/lateral/longitudinal) to a rigid sprung
//! point mass with three translations. All DOFs belong to [`Group::Wheelset`]. Hexahedra are
//! the C3D8I-like elements of [`hex`] (`HexKind::Incompatible`).
//!
//! Units SI (m, kg, N, s). Global axes as in [`super::substructure`]: x lateral toward the left
//! rail, y up, z along the track; the axle lies along x through the placement point; the
//! circumferential angle θ is measured from the bottom of the wheel (θ = 0 is the point
//! nearest the rail, at z = placement z), nodes at θⱼ = 2πj/N.
//!
//! **LM profile** (TB/T 449-2003/2016, figure "LM"; the standard's drawing could not be
//! retrieved through the search tools, only its table of contents, so the geometry below is a
//! reconstruction from the LM profile's published key dimensions and is marked where it is an
//! assumption). Lateral coordinate s from the tape circle (nominal rolling circle), positive
//! toward the field side; the tape circle lies 70 mm from the wheel's back (inner) face (TB/T
//! 449, the same as UIC); rim width 135 mm, so the field face is at s = 65 mm. Height h(s)
//! above the tape circle (wheel radius r = r₀ + h):
//! - flange height 27 mm, flange thickness 32 mm measured 10 mm above the tape circle (LM key
//!   dimensions; UIC convention for the measuring height), flange flank angle 70° (assumed,
//!   LM flank angle as used in Chinese contact studies ≈ 68–70°);
//! - flange tip: one arc tangent to the back face and the flank (radius solved, 15.2 mm);
//! - flange root arc R12 (assumed) between flank and tread;
//! - tread arcs R500 (from the root to s = 32 mm) and R220 (to s = 50 mm), tangent-continuous
//!   (LM tread arcs), then a straight chamfer with the end slope to the field face.
//!
//! **Wheel body** (assumptions, a typical 840 mm metro wheel; no drawing was found): rim
//! depth 65 mm below the tape circle, straight radial web 30 mm thick centred 50 mm from the
//! back face, hub ø 270 mm × 180 mm starting 20 mm inboard of the back face, wheel-seat ø
//! 195 mm. Axle: body ø 170 mm, journals ø 130 mm × 220 mm beyond a 20 mm dust-guard gap
//! (journal centres 1.933 m apart), solid. Back-to-back distance 1353 mm (standard gauge,
//! TB/T 1718 / UIC 510-2: 1353 ± 2 mm for Chinese wheelsets), so the tape circles are
//! 1493 mm apart. CRH3 variant (`brake_discs = 3`): three axle-mounted discs ø 640 mm, bore on
//! the axle body, modelled as solid rings 80 mm thick (a ventilated disc's mass, ≈ 160 kg
//! with its hub, as a solid equivalent — assumption from the Velaro/ICE3 trailer-bogie layout:
//! three ø 640 mm discs per axle), at the axle centre and ±350 mm. The CRH3 axle is hollow in
//! service; the model's axle is solid (assumption). Material: steel E 2.1e11 Pa, ν 0.3,
//! ρ 7850 kg/m³ ([`Material::STEEL`]).

mod geometry;
mod profile;
#[cfg(test)]
mod tests;

pub use geometry::WheelsetGeometry;
pub use profile::{lm, lm_profile, lm_profile_radius};

use std::collections::HashMap;

use faer::sparse::Triplet;

use super::hex::{self, HexKind, Material};
use super::inputs::{Side, VehicleInputs};
use super::substructure::{Group, PointRef, Substructure, SurfacePoint};
use super::FeError;
use profile::LmOutline;

/// Mesh and model options.
#[derive(Debug, Clone, PartialEq)]
pub struct WheelsetMeshOptions {
    /// Circumferential divisions N (multiple of 8, 16…96).
    pub circumferential: usize,
    /// Largest axial element length in the rim, m.
    pub rim_element: f64,
    /// Element layers through the rim depth, the web height, the hub wall, a disc.
    pub rim_layers: usize,
    pub web_layers: usize,
    pub hub_layers: usize,
    pub disc_layers: usize,
    /// Elements across the web thickness.
    pub web_across: usize,
    /// Angular step of the rim columns over the flange-tip and root arcs, degrees.
    pub flange_arc_step_deg: f64,
    /// Largest axial element length in the hub seat and in the axle body, m.
    pub seat_element: f64,
    pub body_element: f64,
    /// Brake discs on the axle (0 metro, 3 CRH3).
    pub brake_discs: usize,
    /// Include the primary suspension and the sprung mass (false: free–free wheelset).
    pub suspension: bool,
    /// Wheel and axle material.
    pub material: Material,
}

impl Default for WheelsetMeshOptions {
    fn default() -> Self {
        WheelsetMeshOptions {
            circumferential: 24,
            rim_element: 0.015,
            rim_layers: 3,
            web_layers: 5,
            hub_layers: 2,
            disc_layers: 3,
            web_across: 2,
            flange_arc_step_deg: 20.0,
            seat_element: 0.045,
            body_element: 0.16,
            brake_discs: 0,
            suspension: true,
            material: Material::STEEL,
        }
    }
}

impl WheelsetMeshOptions {
    /// Defaults for a vehicle: its axle-mounted brake discs (`brake_discs` of the vehicle
    /// library: three for the CRH3, none for the metro cars).
    pub fn for_vehicle(v: &VehicleInputs) -> Self {
        WheelsetMeshOptions {
            brake_discs: v.brake_discs,
            ..Default::default()
        }
    }
}

/// Where the wheelset sits in global axes, m: x = lateral shift of the axle centre from the
/// track centreline, y = axle height, z = the contact cross-section.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WheelsetPlacement {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// The assembled wheelset.
#[derive(Debug, Clone)]
pub struct WheelsetModel {
    /// K, M, C triplets and groups (all `Group::Wheelset`).
    pub substructure: Substructure,
    /// Node coordinates (global), m; solid DOFs are 3·node + component.
    pub nodes: Vec<[f64; 3]>,
    /// Hexahedra.
    pub hexes: Vec<[usize; 8]>,
    /// Geometry used.
    pub geometry: WheelsetGeometry,
    /// Placement.
    pub placement: WheelsetPlacement,
    /// Circumferential divisions.
    pub circumferential: usize,
    /// Axle-box points (ring blends over the journal-centre surface nodes), [left, right].
    pub axle_boxes: [PointRef; 2],
    /// DOFs (x, y, z) of the sprung point mass, when the suspension is included.
    pub sprung_dofs: Option<[usize; 3]>,
    /// Mass lumped at the axle boxes (library wheelset mass minus the solid's), kg.
    pub lumped_mass_kg: f64,
    /// Per side [left, right]: the surface nodes of the rim outline at θ = 0 (bottom), as
    /// (global x, node), sorted by x.
    bottom_profile: [Vec<(f64, usize)>; 2],
    /// Per side: the rim outline's top nodes for every θⱼ at each column, [side][column][j].
    rim_rings: [Vec<Vec<usize>>; 2],
    outline: LmOutline,
}

/// Node store with coordinate de-duplication (shared nodes tie parts together).
struct NodeStore {
    nodes: Vec<[f64; 3]>,
    map: HashMap<[i64; 3], usize>,
}

impl NodeStore {
    fn add(&mut self, p: [f64; 3]) -> usize {
        let key = p.map(|c| (c * 1e7).round() as i64);
        *self.map.entry(key).or_insert_with(|| {
            self.nodes.push(p);
            self.nodes.len() - 1
        })
    }
}

/// Subdivides the sorted breakpoints so that no interval is longer than `h`.
fn subdivide(breaks: &[f64], h: f64) -> Vec<f64> {
    let mut b: Vec<f64> = breaks.to_vec();
    b.sort_by(f64::total_cmp);
    b.dedup_by(|a, c| (*a - *c).abs() < 1e-6);
    let mut out = vec![b[0]];
    for w in b.windows(2) {
        let n = ((w[1] - w[0]) / h).ceil().max(1.0) as usize;
        for k in 1..=n {
            out.push(w[0] + (w[1] - w[0]) * k as f64 / n as f64);
        }
    }
    out
}

impl WheelsetModel {
    /// Builds the wheelset of `vehicle` (rolling radius, suspension, sprung mass) with the
    /// mesh `opts` at `placement`.
    pub fn build(
        vehicle: &VehicleInputs,
        opts: &WheelsetMeshOptions,
        placement: WheelsetPlacement,
    ) -> Result<WheelsetModel, FeError> {
        // Every value and option checked first, by value ([`VehicleInputs::validate`]).
        vehicle.validate(opts)?;
        let n = opts.circumferential;
        let r0 = vehicle.wheel_radius_m;
        let g = WheelsetGeometry::with_radius(r0, opts.brake_discs);
        let outline = LmOutline::new();
        let theta: Vec<f64> = (0..n)
            .map(|j| 2.0 * std::f64::consts::PI * j as f64 / n as f64)
            .collect();
        let (cs, sn): (Vec<f64>, Vec<f64>) = theta.iter().map(|t| (t.cos(), t.sin())).unzip();
        let pl = placement;
        let pos = |a: f64, r: f64, j: usize| -> [f64; 3] {
            let j = j % n;
            [pl.x + a, pl.y - r * cs[j], pl.z + r * sn[j]]
        };
        let mut store = NodeStore {
            nodes: Vec::new(),
            map: HashMap::new(),
        };
        let mut hexes: Vec<[usize; 8]> = Vec::new();
        let push_hex = |store: &NodeStore, h: [usize; 8], hexes: &mut Vec<[usize; 8]>| {
            let x: [[f64; 3]; 8] = std::array::from_fn(|k| store.nodes[h[k]]);
            if hex::centre_jacobian_det(&x) < 0.0 {
                hexes.push([h[4], h[5], h[6], h[7], h[0], h[1], h[2], h[3]]);
            } else {
                hexes.push(h);
            }
        };

        // Axial stations of the axle (outward half, then mirrored).
        let (h0, h1) = g.hub_span();
        let (j0, j1, jc) = g.journal();
        let bf = g.back_face();
        let (w0, w1) = (
            bf + g.web_offset - 0.5 * g.web_thickness,
            bf + g.web_offset + 0.5 * g.web_thickness,
        );
        let web_cols: Vec<f64> = (0..=opts.web_across)
            .map(|k| w0 + (w1 - w0) * k as f64 / opts.web_across as f64)
            .collect();
        let mut hub_breaks = vec![h0, h1];
        hub_breaks.extend(&web_cols);
        let hub_cols = subdivide(&hub_breaks, opts.seat_element);
        let discs = g.disc_centres();
        let mut body_breaks = vec![0.0, h0 - g.journal_gap];
        let mut disc_cols: Vec<Vec<f64>> = Vec::new();
        for &dc in &discs {
            let lo = dc - 0.5 * g.disc_thickness;
            let hi = dc + 0.5 * g.disc_thickness;
            let cols = subdivide(&[lo, hi], opts.seat_element.min(0.5 * g.disc_thickness));
            disc_cols.push(cols.clone());
            body_breaks.extend(cols.iter().filter(|&&c| c > 0.0));
        }
        let body_half = subdivide(&body_breaks, opts.body_element);
        let journal_cols = subdivide(&[j0, jc, j1], 0.5 * g.journal_length);
        let mut half: Vec<(f64, f64)> = body_half.iter().map(|&a| (a, g.body_radius)).collect();
        half.extend(hub_cols.iter().map(|&a| (a, g.seat_radius)));
        half.extend(journal_cols.iter().map(|&a| (a, g.journal_radius)));
        let mut stations: Vec<(f64, f64)> = half.iter().rev().map(|&(a, r)| (-a, r)).collect();
        stations.extend(half.iter().skip(1).copied());
        stations.dedup_by(|a, b| (a.0 - b.0).abs() < 1e-9);

        // O-grid template of the unit disc: square core (m × m) and one ring to the circle.
        let m = n / 4;
        let c = 0.5;
        let mut tpl: Vec<[f64; 2]> = Vec::new();
        let mut tq: Vec<[usize; 4]> = Vec::new();
        let core = |i: usize, k: usize| i * (m + 1) + k;
        for i in 0..=m {
            for k in 0..=m {
                tpl.push([
                    -c + 2.0 * c * i as f64 / m as f64,
                    -c + 2.0 * c * k as f64 / m as f64,
                ]);
            }
        }
        for i in 0..m {
            for k in 0..m {
                tq.push([
                    core(i, k),
                    core(i + 1, k),
                    core(i + 1, k + 1),
                    core(i, k + 1),
                ]);
            }
        }
        // Square perimeter node matching circle node j.
        let perim = |j: usize| -> usize {
            let q = (j + n / 8) % n;
            let (side, t) = (q / m, q % m);
            match side {
                0 => core(m, t),
                1 => core(m - t, m),
                2 => core(0, m - t),
                _ => core(t, 0),
            }
        };
        let ring0 = tpl.len();
        for j in 0..n {
            tpl.push([cs[j], sn[j]]);
        }
        for j in 0..n {
            let j1 = (j + 1) % n;
            tq.push([perim(j), perim(j1), ring0 + j1, ring0 + j]);
        }
        // Axle nodes per station; outer ring via `pos` so hubs share them exactly.
        let mut st_nodes: Vec<Vec<usize>> = Vec::with_capacity(stations.len());
        for &(a, r) in &stations {
            let ids: Vec<usize> = tpl
                .iter()
                .enumerate()
                .map(|(i, p)| {
                    if i >= ring0 {
                        store.add(pos(a, r, i - ring0))
                    } else {
                        store.add([pl.x + a, pl.y - r * p[0], pl.z + r * p[1]])
                    }
                })
                .collect();
            st_nodes.push(ids);
        }
        for k in 0..stations.len() - 1 {
            for q in &tq {
                let (s0, s1) = (&st_nodes[k], &st_nodes[k + 1]);
                let h = [
                    s0[q[0]], s0[q[1]], s0[q[2]], s0[q[3]], s1[q[0]], s1[q[1]], s1[q[2]], s1[q[3]],
                ];
                push_hex(&store, h, &mut hexes);
            }
        }

        // Revolved meridian blocks: columns (outward a) × radial levels.
        let revolve = |store: &mut NodeStore,
                       hexes: &mut Vec<[usize; 8]>,
                       sign: f64,
                       cols: &[f64],
                       r_lo: &dyn Fn(f64) -> f64,
                       r_hi: &dyn Fn(f64) -> f64,
                       layers: usize|
         -> Vec<Vec<usize>> {
            // returns the top node of each column for every j: [col][j]
            let mut top = vec![vec![0usize; n]; cols.len()];
            let rr = |i: usize, l: usize| {
                let (a, b) = (r_lo(cols[i]), r_hi(cols[i]));
                a + (b - a) * l as f64 / layers as f64
            };
            for i in 0..cols.len() {
                for (j, t) in top[i].iter_mut().enumerate() {
                    *t = store.add(pos(sign * cols[i], rr(i, layers), j));
                }
            }
            for i in 0..cols.len() - 1 {
                for l in 0..layers {
                    let q = [(i, l), (i + 1, l), (i + 1, l + 1), (i, l + 1)];
                    for j in 0..n {
                        let mut h = [0usize; 8];
                        for (k, &(ii, ll)) in q.iter().enumerate() {
                            h[k] = store.add(pos(sign * cols[ii], rr(ii, ll), j));
                            h[k + 4] = store.add(pos(sign * cols[ii], rr(ii, ll), j + 1));
                        }
                        push_hex(store, h, hexes);
                    }
                }
            }
            top
        };
        let r_in = r0 - g.rim_depth;
        let tape = g.tape_circle();
        let mut rim_breaks: Vec<f64> = outline.breaks().iter().map(|s| s + tape).collect();
        rim_breaks.extend(&web_cols);
        // Columns uniform in angle (≤ 15°) over the flange-tip arc (from the back face, where
        // its tangent is vertical, to the flank), so that the chords follow the arc.
        let phi_end = (90.0 - lm::FLANK_ANGLE.to_degrees()).to_radians();
        let n_tip = ((std::f64::consts::PI - phi_end) / opts.flange_arc_step_deg.to_radians())
            .ceil() as usize;
        rim_breaks.extend((0..n_tip).map(|k| {
            let phi =
                std::f64::consts::PI - (std::f64::consts::PI - phi_end) * k as f64 / n_tip as f64;
            tape + outline.tip_c[0] + outline.tip_r * phi.cos()
        }));
        // Likewise over the flange-root arc (from the flank, polar angle 270° − β... 270°).
        let n_root = (lm::FLANK_ANGLE / opts.flange_arc_step_deg.to_radians()).ceil() as usize;
        rim_breaks.extend((1..n_root).map(|k| {
            let phi = 1.5 * std::f64::consts::PI - lm::FLANK_ANGLE * k as f64 / n_root as f64;
            tape + outline.root_c[0] + lm::ROOT_RADIUS * phi.cos()
        }));
        let rim_cols = subdivide(&rim_breaks, opts.rim_element);
        let mut bottom_profile: [Vec<(f64, usize)>; 2] = [Vec::new(), Vec::new()];
        let mut rim_rings: [Vec<Vec<usize>>; 2] = [Vec::new(), Vec::new()];
        for (side, sign) in [(0usize, 1.0f64), (1, -1.0)] {
            let seat = g.seat_radius;
            let hub_r = g.hub_radius;
            revolve(
                &mut store,
                &mut hexes,
                sign,
                &hub_cols,
                &|_| seat,
                &|_| hub_r,
                opts.hub_layers,
            );
            revolve(
                &mut store,
                &mut hexes,
                sign,
                &web_cols,
                &|_| hub_r,
                &|_| r_in,
                opts.web_layers,
            );
            let prof = |a: f64| {
                let s = (a - tape).clamp(-lm::TAPE_FROM_BACK, lm::RIM_WIDTH - lm::TAPE_FROM_BACK);
                r0 + outline.eval(s).map(|p| p.0).unwrap_or(0.0)
            };
            let top = revolve(
                &mut store,
                &mut hexes,
                sign,
                &rim_cols,
                &|_| r_in,
                &prof,
                opts.rim_layers,
            );
            let mut bp: Vec<(f64, usize)> = rim_cols
                .iter()
                .zip(&top)
                .map(|(&a, t)| (pl.x + sign * a, t[0]))
                .collect();
            bp.sort_by(|a, b| a.0.total_cmp(&b.0));
            bottom_profile[side] = bp;
            rim_rings[side] = top;
        }
        for cols in &disc_cols {
            let (body, rd) = (g.body_radius, g.disc_radius);
            revolve(
                &mut store,
                &mut hexes,
                1.0,
                cols,
                &|_| body,
                &|_| rd,
                opts.disc_layers,
            );
        }

        // Assembly.
        let nodes = store.nodes;
        let n_solid = 3 * nodes.len();
        let mut k_t: Vec<Triplet<usize, usize, f64>> = Vec::with_capacity(hexes.len() * 576);
        let mut m_t: Vec<Triplet<usize, usize, f64>> = Vec::with_capacity(hexes.len() * 300);
        for (e, h) in hexes.iter().enumerate() {
            let x: [[f64; 3]; 8] = std::array::from_fn(|k| nodes[h[k]]);
            let relabel = |err: FeError| match err {
                FeError::BadJacobian { det_j, .. } => FeError::BadJacobian { element: e, det_j },
                other => other,
            };
            let ke = hex::stiffness(&x, &opts.material, HexKind::Incompatible).map_err(relabel)?;
            let me = hex::mass(&x, opts.material.rho).map_err(relabel)?;
            for a in 0..24 {
                let ga = 3 * h[a / 3] + a % 3;
                for b in 0..24 {
                    let gb = 3 * h[b / 3] + b % 3;
                    let kv = 0.5 * (ke[a][b] + ke[b][a]);
                    if kv != 0.0 {
                        k_t.push(Triplet::new(ga, gb, kv));
                    }
                    if me[a][b] != 0.0 {
                        m_t.push(Triplet::new(ga, gb, me[a][b]));
                    }
                }
            }
        }
        let mut sub = Substructure {
            n_dof: n_solid,
            k: k_t,
            m: m_t,
            c: Vec::new(),
            group: vec![Group::Wheelset; n_solid],
        };

        // Axle boxes: blends over the journal-centre surface ring.
        let axle_box = |a: f64| -> PointRef {
            let w = 1.0 / n as f64;
            let parts: Vec<PointRef> = (0..n)
                .map(|j| {
                    let p = pos(a, g.journal_radius, j);
                    let key = p.map(|c| (c * 1e7).round() as i64);
                    let id = store.map[&key];
                    PointRef::node([3 * id, 3 * id + 1, 3 * id + 2])
                })
                .collect();
            let refs: Vec<(f64, &PointRef)> = parts.iter().map(|p| (w, p)).collect();
            PointRef::blend(&refs)
        };
        let axle_boxes = [axle_box(jc), axle_box(-jc)];
        // With the vehicle attached: what the solid leaves out of the library's wheelset
        // mass (axle boxes and bearings, gear wheel and gearbox share, earthing and brake
        // parts) is lumped, in translation only, at the two axle boxes, half each. Not done
        // when the solid is already heavier.
        let mut lumped_mass_kg = 0.0;
        if opts.suspension {
            let total: f64 = sub
                .m
                .iter()
                .filter(|t| t.row % 3 == 0 && t.col % 3 == 0)
                .map(|t| t.val)
                .sum();
            lumped_mass_kg = (vehicle.wheelset_mass_kg - total).max(0.0);
            for ab in &axle_boxes {
                for c in 0..3 {
                    for &(i, wi) in &ab.terms[c] {
                        for &(j, wj) in &ab.terms[c] {
                            sub.m
                                .push(Triplet::new(i, j, 0.5 * lumped_mass_kg * wi * wj));
                        }
                    }
                }
            }
        }
        let mut sprung_dofs = None;
        if opts.suspension {
            let ms = vehicle.sprung_mass_per_wheelset_kg;
            let ps = &vehicle.primary_suspension;
            let d = [n_solid, n_solid + 1, n_solid + 2];
            sub.n_dof += 3;
            sub.group.extend([Group::Wheelset; 3]);
            for &i in &d {
                sub.m.push(Triplet::new(i, i, ms));
            }
            let body = PointRef::node(d);
            for ab in &axle_boxes {
                sub.add_spring(
                    ab,
                    Some(&body),
                    [1.0, 0.0, 0.0],
                    ps.lateral_stiffness_n_per_m,
                    ps.lateral_damping_ns_per_m.unwrap_or(0.0),
                );
                sub.add_spring(
                    ab,
                    Some(&body),
                    [0.0, 1.0, 0.0],
                    ps.vertical_stiffness_n_per_m,
                    ps.vertical_damping_ns_per_m,
                );
                sub.add_spring(
                    ab,
                    Some(&body),
                    [0.0, 0.0, 1.0],
                    ps.longitudinal_stiffness_n_per_m,
                    ps.longitudinal_damping_ns_per_m.unwrap_or(0.0),
                );
            }
            sprung_dofs = Some(d);
        }
        Ok(WheelsetModel {
            substructure: sub,
            nodes,
            hexes,
            geometry: g,
            placement,
            circumferential: n,
            axle_boxes,
            sprung_dofs,
            lumped_mass_kg,
            bottom_profile,
            rim_rings,
            outline,
        })
    }

    fn side_index(side: Side) -> (usize, f64) {
        match side {
            Side::Left => (0, 1.0),
            Side::Right => (1, -1.0),
        }
    }

    /// Undeformed height of the wheel surface's lowest point at global lateral position `x`
    /// on wheel `side` (axle height − r), and the unit outward normal of the wheel surface
    /// there (down and, on the flange, toward the field side); None off the rim.
    pub fn tread_height(&self, side: Side, x: f64) -> Option<(f64, [f64; 3])> {
        let (_, sign) = Self::side_index(side);
        let s = sign * (x - self.placement.x) - self.geometry.tape_circle();
        let (h, dh) = self.outline.eval(s)?;
        let r = self.geometry.rolling_radius + h;
        // r(x) = r0 + h(sign·(x − xc) − tape): dr/dx = sign·h'. Outward: (−dr/dx, −1, 0).
        let drdx = sign * dh;
        let nrm = (1.0 + drdx * drdx).sqrt();
        Some((self.placement.y - r, [-drdx / nrm, -1.0 / nrm, 0.0]))
    }

    /// The material point of the wheel surface at global lateral position `x` on wheel
    /// `side`, at the bottom of the wheel (z = placement z): linear interpolation between the
    /// two bracketing rim-outline nodes at θ = 0, with the profile's position and normal.
    pub fn wheel_surface_point(&self, side: Side, x: f64) -> Result<SurfacePoint, FeError> {
        let (si, _) = Self::side_index(side);
        let (y, normal) = self.tread_height(side, x).ok_or(FeError::BadParameter {
            place: "wheelset::wheel_surface_point",
            name: "x",
            value: x,
            allowed: "on the rim of that wheel (tape circle -0.070..+0.065 m)",
        })?;
        let bp = &self.bottom_profile[si];
        let k = bp
            .windows(2)
            .position(|w| x >= w[0].0 && x <= w[1].0)
            .ok_or(FeError::BadParameter {
                place: "wheelset::wheel_surface_point",
                name: "x",
                value: x,
                allowed: "within the rim's outline nodes",
            })?;
        let ((xa, na), (xb, nb)) = (bp[k], bp[k + 1]);
        let t = if xb > xa { (x - xa) / (xb - xa) } else { 0.0 };
        let pa = PointRef::node([3 * na, 3 * na + 1, 3 * na + 2]);
        let pb = PointRef::node([3 * nb, 3 * nb + 1, 3 * nb + 2]);
        Ok(SurfacePoint {
            position: [x, y, self.placement.z],
            normal,
            point: PointRef::blend(&[(1.0 - t, &pa), (t, &pb)]),
        })
    }

    /// Nodes of the rim outline on wheel `side` at the column nearest the tape circle, for
    /// every θⱼ (for nodal-diameter analysis of mode shapes).
    pub fn tape_ring(&self, side: Side) -> Vec<usize> {
        let (si, sign) = Self::side_index(side);
        let target = self.placement.x + sign * self.geometry.tape_circle();
        let col = self.rim_rings[si]
            .iter()
            .enumerate()
            .min_by(|a, b| {
                let d = |i: &Vec<usize>| (self.nodes[i[0]][0] - target).abs();
                d(a.1).total_cmp(&d(b.1))
            })
            .map(|(i, _)| i)
            .unwrap_or(0);
        self.rim_rings[si][col].clone()
    }

    /// Total translational mass of the solid mesh, kg (1ᵀM1 over the x DOFs).
    pub fn solid_mass(&self) -> f64 {
        let n_solid = 3 * self.nodes.len();
        self.substructure
            .m
            .iter()
            .filter(|t| t.row < n_solid && t.col < n_solid && t.row % 3 == 0 && t.col % 3 == 0)
            .map(|t| t.val)
            .sum::<f64>()
            - self.lumped_mass_kg
    }

    /// Polar moment of inertia of the solid mesh about the axle axis, kg·m² (uᵀMu for the
    /// rigid rotation u = e_x × (p − c)).
    pub fn solid_polar_inertia(&self) -> f64 {
        let n_solid = 3 * self.nodes.len();
        let u = |d: usize| -> f64 {
            let p = self.nodes[d / 3];
            let (y, z) = (p[1] - self.placement.y, p[2] - self.placement.z);
            match d % 3 {
                1 => -z,
                2 => y,
                _ => 0.0,
            }
        };
        self.substructure
            .m
            .iter()
            .filter(|t| t.row < n_solid && t.col < n_solid)
            .map(|t| u(t.row) * t.val * u(t.col))
            .sum()
    }
}

/// Circumferential harmonic content of a displacement component over a ring of nodes at
/// θⱼ = 2πj/N: energy fraction per harmonic 0..=N/2.
pub fn harmonic_fractions(values: &[f64]) -> Vec<f64> {
    let n = values.len();
    let mut e: Vec<f64> = (0..=n / 2)
        .map(|k| {
            let (mut a, mut b) = (0.0, 0.0);
            for (j, v) in values.iter().enumerate() {
                let t = 2.0 * std::f64::consts::PI * (k * j) as f64 / n as f64;
                a += v * t.cos();
                b += v * t.sin();
            }
            a * a + b * b
        })
        .collect();
    let tot: f64 = e.iter().sum::<f64>().max(f64::MIN_POSITIVE);
    e.iter_mut().for_each(|x| *x /= tot);
    e
}
