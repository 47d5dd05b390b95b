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

use std::collections::HashMap;

use faer::sparse::Triplet;

use super::hex::{self, HexKind, Material};
use super::inputs::{Side, VehicleInputs};
use super::substructure::{Group, PointRef, Substructure, SurfacePoint};
use super::FeError;

/// Key dimensions of the LM profile, m.
pub mod lm {
    /// Flange height above the tape circle.
    pub const FLANGE_HEIGHT: f64 = 0.027;
    /// Flange thickness, measured [`FLANGE_GAUGE_HEIGHT`] above the tape circle.
    pub const FLANGE_THICKNESS: f64 = 0.032;
    /// Height above the tape circle where the flange thickness is measured.
    pub const FLANGE_GAUGE_HEIGHT: f64 = 0.010;
    /// Flank angle, rad (70°, assumed).
    pub const FLANK_ANGLE: f64 = 70.0 * std::f64::consts::PI / 180.0;
    /// Flange-root arc radius (assumed).
    pub const ROOT_RADIUS: f64 = 0.012;
    /// Tread arc radii and the end of each, s measured from the tape circle.
    pub const TREAD_R1: f64 = 0.500;
    pub const TREAD_S1: f64 = 0.032;
    pub const TREAD_R2: f64 = 0.220;
    pub const TREAD_S2: f64 = 0.050;
    /// Tape circle from the back face.
    pub const TAPE_FROM_BACK: f64 = 0.070;
    /// Rim width (back face to field face).
    pub const RIM_WIDTH: f64 = 0.135;
}

/// The solved LM outline: tangent points and arc centres in (s, h), m.
#[derive(Debug, Clone, Copy)]
struct LmOutline {
    tip_c: [f64; 2],
    tip_r: f64,
    t1: [f64; 2],
    t2: [f64; 2],
    root_c: [f64; 2],
    s_a: f64,
    h_a: f64,
    c2: [f64; 2],
    h50: f64,
    slope50: f64,
}

impl LmOutline {
    fn new() -> Self {
        use lm::*;
        let (sb, cb) = FLANK_ANGLE.sin_cos();
        let back = -TAPE_FROM_BACK;
        // Flank line: sb·s + cb·h = d through the thickness gauge point.
        let d = sb * (back + FLANGE_THICKNESS) + cb * FLANGE_GAUGE_HEIGHT;
        let tip_r = (d - sb * back - cb * FLANGE_HEIGHT) / (1.0 + sb - cb);
        let tip_c = [back + tip_r, FLANGE_HEIGHT - tip_r];
        let t1 = [tip_c[0] + tip_r * sb, tip_c[1] + tip_r * cb];
        // Root arc (centre above the tread's crown at s_a), tangent to the flank.
        let rr = ROOT_RADIUS;
        let mut s_a = -0.02;
        let mut h_a = 0.0;
        for _ in 0..50 {
            h_a = TREAD_R1 - (TREAD_R1 * TREAD_R1 - s_a * s_a).sqrt();
            s_a = (d + rr - cb * (h_a + rr)) / sb;
        }
        let root_c = [s_a, h_a + rr];
        let t2 = [root_c[0] - rr * sb, root_c[1] - rr * cb];
        let r1 = |s: f64| h_a - (TREAD_R1 - (TREAD_R1 * TREAD_R1 - (s - s_a).powi(2)).sqrt());
        let m1 = -(TREAD_S1 - s_a) / (TREAD_R1 * TREAD_R1 - (TREAD_S1 - s_a).powi(2)).sqrt();
        let p = [TREAD_S1, r1(TREAD_S1)];
        let nn = (1.0 + m1 * m1).sqrt();
        let c2 = [p[0] + TREAD_R2 * m1 / nn, p[1] - TREAD_R2 / nn];
        let dx = TREAD_S2 - c2[0];
        let root = (TREAD_R2 * TREAD_R2 - dx * dx).sqrt();
        LmOutline {
            tip_c,
            tip_r,
            t1,
            t2,
            root_c,
            s_a,
            h_a,
            c2,
            h50: c2[1] + root,
            slope50: -dx / root,
        }
    }

    /// (h, dh/ds) at s, or None outside the rim.
    fn eval(&self, s: f64) -> Option<(f64, f64)> {
        use lm::*;
        let back = -TAPE_FROM_BACK;
        let field = RIM_WIDTH - TAPE_FROM_BACK;
        if !(s >= back && s <= field) {
            return None;
        }
        let arc_up = |c: [f64; 2], r: f64| {
            let dx = (s - c[0]).clamp(-r, r);
            let q = (r * r - dx * dx).sqrt().max(1e-12);
            (c[1] + q, -dx / q)
        };
        let arc_down = |c: [f64; 2], r: f64| {
            let dx = (s - c[0]).clamp(-r, r);
            let q = (r * r - dx * dx).sqrt().max(1e-12);
            (c[1] - q, dx / q)
        };
        Some(if s <= self.t1[0] {
            arc_up(self.tip_c, self.tip_r)
        } else if s <= self.t2[0] {
            let (sb, cb) = FLANK_ANGLE.sin_cos();
            (self.t1[1] - (s - self.t1[0]) * sb / cb, -sb / cb)
        } else if s <= self.s_a {
            arc_down(self.root_c, ROOT_RADIUS)
        } else if s <= TREAD_S1 {
            arc_up([self.s_a, self.h_a - TREAD_R1], TREAD_R1)
        } else if s <= TREAD_S2 {
            arc_up(self.c2, TREAD_R2)
        } else {
            (self.h50 + self.slope50 * (s - TREAD_S2), self.slope50)
        })
    }

    /// Lateral positions where the outline changes piece (for the mesh columns).
    fn breaks(&self) -> Vec<f64> {
        vec![
            -lm::TAPE_FROM_BACK,
            self.tip_c[0],
            self.t1[0],
            self.t2[0],
            self.s_a,
            0.0,
            lm::TREAD_S1,
            lm::TREAD_S2,
            lm::RIM_WIDTH - lm::TAPE_FROM_BACK,
        ]
    }
}

/// LM profile height above the tape circle and its slope: `(h, dh/ds)` in m and m/m at the
/// lateral coordinate `s` (m, from the tape circle, positive toward the field face), over the
/// whole rim −0.070 ≤ s ≤ 0.065 (flange back, tip, flank, root, tread, chamfer); None outside.
pub fn lm_profile(s: f64) -> Option<(f64, f64)> {
    LmOutline::new().eval(s)
}

/// Wheel radius r(s) = r₀ + h(s) of an LM wheel with tape-circle radius `r0` (m).
pub fn lm_profile_radius(r0: f64, s: f64) -> Option<f64> {
    lm_profile(s).map(|(h, _)| r0 + h)
}

/// Wheel-body and axle dimensions (m), see the module docs for their sources.
#[derive(Debug, Clone, PartialEq)]
pub struct WheelsetGeometry {
    /// Tape-circle (nominal rolling) radius.
    pub rolling_radius: f64,
    /// Distance between the two wheels' back faces.
    pub back_to_back: f64,
    /// Rim depth below the tape circle.
    pub rim_depth: f64,
    /// Web thickness and the web centre's distance from the back face.
    pub web_thickness: f64,
    pub web_offset: f64,
    /// Hub outer radius, length, and where it starts (negative: inboard of the back face).
    pub hub_radius: f64,
    pub hub_length: f64,
    pub hub_start: f64,
    /// Wheel-seat, axle-body and journal radii.
    pub seat_radius: f64,
    pub body_radius: f64,
    pub journal_radius: f64,
    /// Journal length and the gap between hub and journal.
    pub journal_length: f64,
    pub journal_gap: f64,
    /// Brake discs on the axle: count (0 or 3 here), outer radius, thickness, spacing.
    pub brake_discs: usize,
    pub disc_radius: f64,
    pub disc_thickness: f64,
    pub disc_spacing: f64,
}

impl WheelsetGeometry {
    /// The assumed metro wheelset with tape-circle radius `r0` and `brake_discs` discs.
    pub fn with_radius(r0: f64, brake_discs: usize) -> Self {
        WheelsetGeometry {
            rolling_radius: r0,
            back_to_back: 1.353,
            rim_depth: 0.065,
            web_thickness: 0.030,
            web_offset: 0.050,
            hub_radius: 0.135,
            hub_length: 0.180,
            hub_start: -0.020,
            seat_radius: 0.0975,
            body_radius: 0.085,
            journal_radius: 0.065,
            journal_length: 0.220,
            journal_gap: 0.020,
            brake_discs,
            disc_radius: 0.320,
            disc_thickness: 0.080,
            disc_spacing: 0.350,
        }
    }

    /// Axial position (from the wheelset centre, outward) of the back face.
    pub fn back_face(&self) -> f64 {
        0.5 * self.back_to_back
    }

    /// Axial position of the tape circle.
    pub fn tape_circle(&self) -> f64 {
        self.back_face() + lm::TAPE_FROM_BACK
    }

    /// Hub span (outward positions).
    fn hub_span(&self) -> (f64, f64) {
        let h0 = self.back_face() + self.hub_start;
        (h0, h0 + self.hub_length)
    }

    /// Journal span and the journal centre.
    pub fn journal(&self) -> (f64, f64, f64) {
        let j0 = self.hub_span().1 + self.journal_gap;
        (j0, j0 + self.journal_length, j0 + 0.5 * self.journal_length)
    }

    /// Disc centres (outward positions, both signs).
    fn disc_centres(&self) -> Vec<f64> {
        match self.brake_discs {
            0 => vec![],
            1 => vec![0.0],
            2 => vec![-0.5 * self.disc_spacing, 0.5 * self.disc_spacing],
            n => {
                let h = (n - 1) as f64 / 2.0;
                (0..n).map(|i| (i as f64 - h) * self.disc_spacing).collect()
            }
        }
    }

    /// Closed-form mass (kg) and polar moment of inertia about the axle (kg·m²) of the
    /// revolved geometry (Pappus; the LM outline integrated by the trapezoid rule on a 0.1 mm
    /// grid), with the tapers between axle steps as frustums of `taper` length: the oracle of
    /// the mesh's mass. `polygon = Some(n)` replaces every circle by the inscribed regular
    /// n-gon (the mesh's chordal geometry): area × sin(2π/n)·n/2π, polar moment ×
    /// sin(2π/n)(2 + cos(2π/n))·n/(6π).
    pub fn closed_form_mass_inertia(&self, rho: f64, polygon: Option<usize>) -> (f64, f64) {
        use std::f64::consts::PI;
        let (fa, fj) = match polygon {
            Some(n) => {
                let t = 2.0 * PI / n as f64;
                (
                    t.sin() / t,
                    t.sin() * (2.0 + t.cos()) * n as f64 / (6.0 * PI),
                )
            }
            None => (1.0, 1.0),
        };
        // Annulus between radii a < b over length l.
        let ring = |a: f64, b: f64, l: f64| {
            (
                PI * (b * b - a * a) * l * fa,
                0.5 * PI * (b.powi(4) - a.powi(4)) * l * fj,
            )
        };
        let mut m = 0.0;
        let mut j = 0.0;
        let mut add = |(dm, dj): (f64, f64)| {
            m += rho * dm;
            j += rho * dj;
        };
        let (h0, h1) = self.hub_span();
        let (j0, j1, _) = self.journal();
        let taper = self.journal_gap;
        // Axle (both halves): body to h0 − taper, taper, seat, taper, journal.
        let body_end = h0 - taper;
        add(ring(0.0, self.body_radius, 2.0 * body_end));
        let frustum = |r1: f64, r2: f64, l: f64| {
            // Solid of revolution of a linear radius over l: ∫πr² dx, ∫πr⁴/2 dx (Simpson,
            // exact for the quartic of a linear r with 3 points? use 5-point composite).
            let n = 64;
            let (mut a, mut b) = (0.0, 0.0);
            for k in 0..n {
                let x0 = (k as f64 + 0.5) / n as f64;
                let r = r1 + (r2 - r1) * x0;
                a += PI * r * r * l / n as f64;
                b += 0.5 * PI * r.powi(4) * l / n as f64;
            }
            (a * fa, b * fj)
        };
        for _ in 0..2 {
            add(frustum(self.body_radius, self.seat_radius, taper));
            add(ring(0.0, self.seat_radius, h1 - h0));
            add(frustum(self.seat_radius, self.journal_radius, j0 - h1));
            add(ring(0.0, self.journal_radius, j1 - j0));
        }
        // Wheels: hub, web, rim (rim outline integrated).
        let r0 = self.rolling_radius;
        let r_in = r0 - self.rim_depth;
        for _ in 0..2 {
            add(ring(self.seat_radius, self.hub_radius, self.hub_length));
            add(ring(self.hub_radius, r_in, self.web_thickness));
            let outline = LmOutline::new();
            let n = 1350;
            let ds = lm::RIM_WIDTH / n as f64;
            for k in 0..n {
                let s = -lm::TAPE_FROM_BACK + (k as f64 + 0.5) * ds;
                let r = r0 + outline.eval(s).map(|p| p.0).unwrap_or(0.0);
                add(ring(r_in, r, ds));
            }
        }
        for _ in self.disc_centres() {
            add(ring(
                self.body_radius,
                self.disc_radius,
                self.disc_thickness,
            ));
        }
        (m, j)
    }
}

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

/// Signed Jacobian determinant at the element centre (orientation check).
fn centre_det(x: &[[f64; 3]; 8]) -> f64 {
    let s = [
        [-1.0, -1.0, -1.0],
        [1.0, -1.0, -1.0],
        [1.0, 1.0, -1.0],
        [-1.0, 1.0, -1.0],
        [-1.0, -1.0, 1.0],
        [1.0, -1.0, 1.0],
        [1.0, 1.0, 1.0],
        [-1.0, 1.0, 1.0],
    ];
    let mut j = [[0.0; 3]; 3];
    for (k, sk) in s.iter().enumerate() {
        for a in 0..3 {
            for c in 0..3 {
                j[a][c] += 0.125 * sk[a] * x[k][c];
            }
        }
    }
    j[0][0] * (j[1][1] * j[2][2] - j[1][2] * j[2][1])
        - j[0][1] * (j[1][0] * j[2][2] - j[1][2] * j[2][0])
        + j[0][2] * (j[1][0] * j[2][1] - j[1][1] * j[2][0])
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
            if centre_det(&x) < 0.0 {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fe::assemble::{from_triplets, mul_vec};
    use crate::fe::eigen::{lanczos, LanczosOptions};

    fn vehicle(key: &str) -> VehicleInputs {
        crate::modes::builtin_vehicle_inputs(key)
    }

    fn free(key: &str, n: usize) -> (VehicleInputs, WheelsetModel) {
        let v = vehicle(key);
        let opts = WheelsetMeshOptions {
            circumferential: n,
            suspension: false,
            ..WheelsetMeshOptions::for_vehicle(&v)
        };
        let pl = WheelsetPlacement {
            x: 0.003,
            y: v.wheel_radius_m,
            z: 1.5,
        };
        let w = WheelsetModel::build(&v, &opts, pl).unwrap();
        (v, w)
    }

    #[test]
    fn lm_outline_has_the_standard_key_dimensions() {
        // Tape circle at h = 0; flange height 27 mm; flange thickness 32 mm at 10 mm.
        assert!(lm_profile(0.0).unwrap().0.abs() < 1e-12);
        let top = (0..=13500)
            .map(|k| lm_profile(-0.070 + k as f64 * 1e-5).unwrap().0)
            .fold(f64::MIN, f64::max);
        assert!((top - 0.027).abs() < 1e-7, "flange height {top}");
        // Flank point at h = 10 mm by bisection between the flange top and the tape circle.
        let (mut a, mut b) = (-0.0548, 0.0);
        for _ in 0..80 {
            let c = 0.5 * (a + b);
            if lm_profile(c).unwrap().0 > 0.010 {
                a = c
            } else {
                b = c
            }
        }
        assert!(
            (a + 0.070 - 0.032).abs() < 1e-9,
            "flange thickness {}",
            a + 0.070
        );
        // Flank angle 70° at that point; radius decreases monotonically over the tread.
        let slope = lm_profile(a).unwrap().1;
        assert!((slope.abs().atan().to_degrees() - 70.0).abs() < 1e-6);
        assert!(lm_profile(-0.0701).is_none() && lm_profile(0.0651).is_none());
        let o = LmOutline::new();
        let mut prev = f64::MAX;
        for k in 0..=890 {
            let s = o.s_a + k as f64 * 1e-4;
            let h = lm_profile(s.min(0.065)).unwrap().0;
            assert!(h <= prev + 1e-15);
            prev = h;
        }
    }

    #[test]
    fn lm_slope_is_the_derivative_and_the_outline_is_tangent_continuous() {
        let o = LmOutline::new();
        let br = o.breaks();
        for k in 1..1350 {
            let s = -0.070 + k as f64 * 1e-4 + 3.7e-6;
            if br.iter().any(|b| (s - b).abs() < 2e-5) {
                continue;
            }
            let e = 1e-7;
            let fd = (lm_profile(s + e).unwrap().0 - lm_profile(s - e).unwrap().0) / (2.0 * e);
            let d = lm_profile(s).unwrap().1;
            assert!(
                (fd - d).abs() < 1e-5 * (1.0 + d.abs()),
                "s {s}: {d} vs {fd}"
            );
        }
        // Interior junctions (tip/flank, flank/root, root/tread, R500/R220, R220/chamfer):
        // value and slope continuous.
        for &b in &br[2..8] {
            let e = 1e-9;
            let (h0, d0) = lm_profile(b - e).unwrap();
            let (h1, d1) = lm_profile(b + e).unwrap();
            assert!((h0 - h1).abs() < 1e-8, "h jump at {b}");
            assert!(
                (d0 - d1).abs() < 1e-5 * (1.0 + d0.abs()),
                "slope jump at {b}: {d0} {d1}"
            );
        }
    }

    #[test]
    fn tread_height_normal_and_surface_point() {
        let (v, w) = free("beijing_metro_b", 16);
        let o = LmOutline::new();
        let r0 = v.wheel_radius_m;
        let xt = 0.003 + 0.5 * 1.353 + 0.070;
        // Tape circle: lowest point at axle height − r0 on both wheels (mirror).
        for (side, x) in [(Side::Left, xt), (Side::Right, 0.006 - xt)] {
            let (y, n) = w.tread_height(side, x).unwrap();
            assert!((y - (r0 - r0)).abs() < 1e-12);
            assert!(n[1] < -0.99 && (n[0] * n[0] + n[1] * n[1] - 1.0).abs() < 1e-12);
        }
        // Flank of the left wheel (s = −38 mm): normal 70° from the vertical, toward +x
        // (the field side, where the left rail's gauge face is); the right wheel mirrors it.
        let (_, nl) = w.tread_height(Side::Left, xt - 0.038).unwrap();
        let (_, nr) = w.tread_height(Side::Right, 0.006 - xt + 0.038).unwrap();
        assert!(nl[0] > 0.0 && (nl[0].atan2(-nl[1]).to_degrees() - 70.0).abs() < 1e-6);
        assert!((nr[0] + nl[0]).abs() < 1e-12 && (nr[1] - nl[1]).abs() < 1e-12);
        // Surface points: blend weights sum to 1 per component, the blended node positions
        // lie on the profile within the chordal error of the outline (< 0.2 mm), normal unit.
        for k in 0..=40 {
            let x = xt - 0.069 + k as f64 * 0.0033;
            let sp = w.wheel_surface_point(Side::Left, x).unwrap();
            for c in 0..3 {
                let ws: f64 = sp.point.terms[c].iter().map(|t| t.1).sum();
                assert!((ws - 1.0).abs() < 1e-12);
            }
            let p: f64 = sp.point.terms[1]
                .iter()
                .map(|&(d, wt)| wt * w.nodes[d / 3][1])
                .sum();
            // Chordal error: sagitta R(1 − cos(Δφ/2)) of the tip arc (R15.2, Δφ = 20°: 0.23 mm);
            // on the tread (R500/R220, 15 mm chords) ≈ 0.1 mm.
            // Measured along the normal (vertical error × |n_y|): near the back face the tip
            // arc's tangent turns vertical.
            let half = 0.5
                * WheelsetMeshOptions::default()
                    .flange_arc_step_deg
                    .to_radians();
            let tol = if x - xt < o.s_a {
                1.1 * o.tip_r * (1.0 - half.cos())
            } else {
                1.0e-4
            };
            let err = (p - sp.position[1]).abs() * sp.normal[1].abs();
            assert!(err < tol, "x {x}: {p} vs {} ({err})", sp.position[1]);
            assert_eq!(sp.position[2], 1.5);
        }
        assert!(w.wheel_surface_point(Side::Left, 0.0).is_err());
        assert!(w.tread_height(Side::Right, xt).is_none());
    }

    #[test]
    fn mesh_mass_and_polar_inertia_match_the_revolved_geometry() {
        for key in ["beijing_metro_b", "crh3"] {
            let (v, w) = free(key, 24);
            let (m, j) = w.geometry.closed_form_mass_inertia(7850.0, Some(24));
            let (mm, jm) = (w.solid_mass(), w.solid_polar_inertia());
            // The mesh is the polygonal (chordal) solid; what remains is the outline's
            // piecewise-linear rim top and the tapered axle steps.
            assert!((mm - m).abs() < 0.005 * m, "{key}: mass {mm} vs {m}");
            assert!((jm - j).abs() < 0.01 * j, "{key}: inertia {jm} vs {j}");
            eprintln!(
                "{key}: mesh mass {mm:.1} kg, closed form {m:.1}, library {} kg; J {jm:.2} vs {j:.2}",
                v.wheelset_mass_kg
            );
        }
    }

    #[test]
    fn suspension_loads_translations_not_spin() {
        let v = vehicle("metro_a");
        let w = WheelsetModel::build(
            &v,
            &WheelsetMeshOptions {
                circumferential: 16,
                ..Default::default()
            },
            WheelsetPlacement {
                x: 0.0,
                y: 0.42,
                z: 0.0,
            },
        )
        .unwrap();
        let s = &w.substructure;
        let nd = s.n_dof;
        assert!(s.group.iter().all(|g| *g == Group::Wheelset) && s.group.len() == nd);
        let k = from_triplets(nd, &s.k).unwrap();
        let c = from_triplets(nd, &s.c).unwrap();
        let m = from_triplets(nd, &s.m).unwrap();
        let ps = &v.primary_suspension;
        let quad = |a: &crate::fe::assemble::Sparse, u: &[f64]| {
            let mut y = vec![0.0; nd];
            mul_vec(a, u, &mut y);
            u.iter().zip(&y).map(|(a, b)| a * b).sum::<f64>()
        };
        let ns = 3 * w.nodes.len();
        // Rigid translation of the wheelset against the fixed sprung mass: two axle boxes.
        for (comp, kk, cc) in [
            (0, ps.lateral_stiffness_n_per_m, 0.0),
            (
                1,
                ps.vertical_stiffness_n_per_m,
                ps.vertical_damping_ns_per_m,
            ),
            (2, ps.longitudinal_stiffness_n_per_m, 0.0),
        ] {
            let u: Vec<f64> = (0..nd)
                .map(|d| (d < ns && d % 3 == comp) as u8 as f64)
                .collect();
            assert!((quad(&k, &u) - 2.0 * kk).abs() < 1e-6 * kk);
            assert!((quad(&c, &u) - 2.0 * cc).abs() < 1e-6 * cc.max(1.0));
            // Wheelset and sprung mass together: no spring stretches.
            let all: Vec<f64> = (0..nd).map(|d| (d % 3 == comp) as u8 as f64).collect();
            assert!(quad(&k, &all).abs() < 1e-6 * kk);
            assert!(
                (quad(&m, &all)
                    - w.solid_mass()
                    - w.lumped_mass_kg
                    - v.sprung_mass_per_wheelset_kg)
                    .abs()
                    < 1e-6
            );
            // Solid plus lumped parts give the library's wheelset mass.
            assert!((w.solid_mass() + w.lumped_mass_kg - v.wheelset_mass_kg).abs() < 1e-6);
        }
        // Spin about the axle: free (the ring blend averages the tangential motion out).
        let u: Vec<f64> = (0..nd)
            .map(|d| {
                if d >= ns {
                    return 0.0;
                }
                let p = w.nodes[d / 3];
                match d % 3 {
                    1 => -p[2],
                    2 => p[1] - 0.42,
                    _ => 0.0,
                }
            })
            .collect();
        assert!(quad(&k, &u).abs() < 1e-6 * ps.vertical_stiffness_n_per_m * 0.01);
    }

    #[test]
    fn bad_options_are_rejected() {
        let v = vehicle("metro_b");
        let pl = WheelsetPlacement::default();
        for o in [
            WheelsetMeshOptions {
                circumferential: 20,
                ..Default::default()
            },
            WheelsetMeshOptions {
                rim_layers: 0,
                ..Default::default()
            },
            WheelsetMeshOptions {
                rim_element: -1.0,
                ..Default::default()
            },
        ] {
            assert!(matches!(
                WheelsetModel::build(&v, &o, pl),
                Err(FeError::BadParameter { .. })
            ));
        }
        let mut bad_v = v;
        bad_v.sprung_mass_per_wheelset_kg = 0.0;
        assert!(WheelsetModel::build(&bad_v, &WheelsetMeshOptions::default(), pl).is_err());
    }

    /// Free–free modes: six rigid-body modes; first bending (a pair, 1 nodal diameter on the
    /// wheels, wheels tilting in opposite senses) in the published 70–110 Hz band for metro
    /// wheelsets; the 0-ND umbrella mode; the 2-ND web modes (four: two wheels × two
    /// orientations, equal by symmetry) in the 300–500 Hz band.
    #[test]
    fn free_wheelset_modes_fall_in_the_published_ranges() {
        let (_, w) = free("beijing_metro_b", 24);
        let nd = w.substructure.n_dof;
        let k = from_triplets(nd, &w.substructure.k).unwrap();
        let m = from_triplets(nd, &w.substructure.m).unwrap();
        let modes = lanczos(
            &k,
            &m,
            22,
            LanczosOptions {
                sigma: -100.0,
                ..Default::default()
            },
        )
        .unwrap();
        let f = modes.freq_hz();
        assert!(f[..6].iter().all(|&x| x < 0.5), "rigid {:?}", &f[..6]);
        assert!(f[6] > 50.0);
        let ring_l = w.tape_ring(Side::Left);
        let ring_r = w.tape_ring(Side::Right);
        let class = |i: usize| {
            let ax = |ring: &[usize]| -> Vec<f64> {
                ring.iter().map(|&q| modes.shapes[(3 * q, i)]).collect()
            };
            let (l, r) = (ax(&ring_l), ax(&ring_r));
            let amp = l.iter().map(|a| a * a).sum::<f64>().sqrt();
            let corr = l.iter().zip(&r).map(|(a, b)| a * b).sum::<f64>()
                / (amp * r.iter().map(|a| a * a).sum::<f64>().sqrt()).max(1e-300);
            (harmonic_fractions(&l), corr, amp)
        };
        let find = |nd: usize, lo: f64| {
            (6..f.len())
                .find(|&i| {
                    let (h, _, amp) = class(i);
                    f[i] >= lo && amp > 1e-6 && h[nd] > 0.9
                })
                .unwrap_or_else(|| panic!("no {nd}-ND mode in {f:?}"))
        };
        let b = find(1, 0.0);
        let (_, corr, _) = class(b);
        eprintln!("modes {f:?}");
        assert!((70.0..110.0).contains(&f[b]), "first bending {}", f[b]);
        assert!(
            corr < -0.9,
            "bending: wheels tilt in opposite senses ({corr})"
        );
        assert!((f[b + 1] - f[b]).abs() < 1e-3 * f[b], "bending pair");
        let u = find(0, 0.0);
        assert!((150.0..450.0).contains(&f[u]), "umbrella {}", f[u]);
        let n2 = find(2, 0.0);
        assert!((300.0..500.0).contains(&f[n2]), "2-ND {}", f[n2]);
        let spread = (f[n2 + 3] - f[n2]) / f[n2];
        assert!(spread < 1e-3, "2-ND quadruplet spread {spread}");
    }
}
