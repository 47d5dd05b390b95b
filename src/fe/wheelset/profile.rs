//! The LM wheel profile (TB/T 449, reconstructed from its key dimensions; see the
//! [module docs](super) for what is assumed): the solved outline of flange back, tip, flank,
//! root, tread arcs and chamfer, as height above the tape circle and slope. Units m.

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
pub(super) struct LmOutline {
    pub(super) tip_c: [f64; 2],
    pub(super) tip_r: f64,
    pub(super) t1: [f64; 2],
    pub(super) t2: [f64; 2],
    pub(super) root_c: [f64; 2],
    pub(super) s_a: f64,
    pub(super) h_a: f64,
    pub(super) c2: [f64; 2],
    pub(super) h50: f64,
    pub(super) slope50: f64,
}

impl LmOutline {
    pub(super) fn new() -> Self {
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
    pub(super) fn eval(&self, s: f64) -> Option<(f64, f64)> {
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
    pub(super) fn breaks(&self) -> Vec<f64> {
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
