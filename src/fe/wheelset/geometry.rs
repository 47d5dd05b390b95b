//! Wheel-body and axle dimensions of the wheelset (the [module docs](super) give their
//! sources) and the closed-form mass and polar inertia of the solid of revolution they
//! describe (the mesh's check). Units m, kg.

use super::profile::{lm, LmOutline};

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
    pub(super) fn hub_span(&self) -> (f64, f64) {
        let h0 = self.back_face() + self.hub_start;
        (h0, h0 + self.hub_length)
    }

    /// Journal span and the journal centre.
    pub fn journal(&self) -> (f64, f64, f64) {
        let j0 = self.hub_span().1 + self.journal_gap;
        (j0, j0 + self.journal_length, j0 + 0.5 * self.journal_length)
    }

    /// Disc centres (outward positions, both signs).
    pub(super) fn disc_centres(&self) -> Vec<f64> {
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
