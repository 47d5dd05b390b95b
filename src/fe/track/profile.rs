//! The CHN60 rail-head running surface: the drawn profile (crown arcs R300, R80, R13 and the
//! 1:20 head side) in section coordinates, placed with the cant, its height and normal at a
//! lateral position, and the gauge-side running edge. Units m.

use super::GAUGE_DEPTH;

/// Right half of the CHN60 head running surface in section coordinates (m, y from the foot
/// underside): points from the crown (x = 0) over R300, R80, R13 and 40 mm down the 1:20 side,
/// with unit outward normals.
pub(super) fn head_profile_half() -> Vec<([f64; 2], [f64; 2])> {
    let (r1, r2, r3): (f64, f64, f64) = (300.0, 80.0, 13.0);
    let x1: f64 = 20.456 / 2.0;
    let half = 35.4;
    let phi3 = 1.0f64.atan2(1.0 / 20.0);
    let c1 = [0.0, 176.0 - r1];
    let f1 = (x1 / r1).asin();
    let c2 = [c1[0] + (r1 - r2) * f1.sin(), c1[1] + (r1 - r2) * f1.cos()];
    // R13 end at φ3 must sit at x = half: x(φ2) = c2x + (r2 − r3) sin φ2 + r3 sin φ3; bisection.
    let xend = |f2: f64| c2[0] + (r2 - r3) * f2.sin() + r3 * phi3.sin();
    let (mut lo, mut hi) = (f1, phi3);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if xend(mid) < half {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let f2 = 0.5 * (lo + hi);
    let c3 = [c2[0] + (r2 - r3) * f2.sin(), c2[1] + (r2 - r3) * f2.cos()];
    let mut out = Vec::new();
    let arc = |c: [f64; 2], r: f64, a: f64, b: f64, out: &mut Vec<([f64; 2], [f64; 2])>| {
        let n = ((b - a) * r / 0.05).ceil().max(2.0) as usize;
        for k in 0..n {
            let t = a + (b - a) * k as f64 / n as f64;
            out.push((
                [(c[0] + r * t.sin()) * 1e-3, (c[1] + r * t.cos()) * 1e-3],
                [t.sin(), t.cos()],
            ));
        }
    };
    arc(c1, r1, 0.0, f1, &mut out);
    arc(c2, r2, f1, f2, &mut out);
    arc(c3, r3, f2, phi3, &mut out);
    let p0 = [c3[0] + r3 * phi3.sin(), c3[1] + r3 * phi3.cos()];
    let nrm = [phi3.sin(), phi3.cos()];
    for k in 0..=40 {
        let d = k as f64;
        out.push(([(p0[0] + d / 20.0) * 1e-3, (p0[1] - d) * 1e-3], nrm));
    }
    out
}

pub(super) fn rot2(p: [f64; 2], a: f64) -> [f64; 2] {
    let (s, c) = a.sin_cos();
    [c * p[0] - s * p[1], s * p[0] + c * p[1]]
}

/// Full head profile (−x side reversed, then +x side), rotated by `a`, shifted by `dx`.
pub(super) fn placed_profile(a: f64, dx: f64) -> Vec<([f64; 2], [f64; 2])> {
    let half = head_profile_half();
    let mut full: Vec<([f64; 2], [f64; 2])> = half
        .iter()
        .rev()
        .map(|(p, n)| ([-p[0], p[1]], [-n[0], n[1]]))
        .collect();
    full.extend(half.iter().skip(1).copied());
    full.iter()
        .map(|(p, n)| {
            let q = rot2(*p, a);
            ([q[0] + dx, q[1]], rot2(*n, a))
        })
        .collect()
}

/// Highest intersection of the vertical line at `x` with an upward-facing part of `profile`.
pub(super) fn profile_at(profile: &[([f64; 2], [f64; 2])], x: f64) -> Option<(f64, [f64; 2])> {
    let mut best: Option<(f64, [f64; 2])> = None;
    for w in profile.windows(2) {
        let ((p, n), (q, m)) = (w[0], w[1]);
        let (lo, hi) = (p[0].min(q[0]), p[0].max(q[0]));
        if x < lo || x > hi || hi - lo <= 0.0 {
            continue;
        }
        let t = (x - p[0]) / (q[0] - p[0]);
        let y = p[1] + t * (q[1] - p[1]);
        let nn = [n[0] + t * (m[0] - n[0]), n[1] + t * (m[1] - n[1])];
        let l = (nn[0] * nn[0] + nn[1] * nn[1]).sqrt();
        let nn = [nn[0] / l, nn[1] / l];
        if nn[1] <= 0.0 {
            continue;
        }
        if best.is_none_or(|b| y > b.0) {
            best = Some((y, nn));
        }
    }
    best
}

/// x of the gauge-side (toward x = 0 when `inner_negative`) running edge of a placed profile.
pub(super) fn running_edge(profile: &[([f64; 2], [f64; 2])], inner_negative: bool) -> Option<f64> {
    let ytop = profile.iter().map(|(p, _)| p[1]).fold(f64::MIN, f64::max);
    let yg = ytop - GAUGE_DEPTH;
    let mut xs = Vec::new();
    for w in profile.windows(2) {
        let (p, q) = (w[0].0, w[1].0);
        if (p[1] - yg) * (q[1] - yg) <= 0.0 && p[1] != q[1] {
            let t = (yg - p[1]) / (q[1] - p[1]);
            xs.push(p[0] + t * (q[0] - p[0]));
        }
    }
    if inner_negative {
        xs.into_iter().reduce(f64::min)
    } else {
        xs.into_iter().reduce(f64::max)
    }
}
