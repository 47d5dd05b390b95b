//! Wheel–rail contact of the coupled model: where the wheels touch the rails, how stiff the
//! contact is, and the friction coupling where the creep force is saturated. Pure geometry and
//! mechanics over profile curves and [`PointRef`]s; knows nothing of meshes.
//!
//! **Contact points** ([`rigid_contact`]): both wheels of a rigid wheelset are laid on the two
//! rail heads for a given lateral displacement y_w of the wheelset (toward the left rail
//! positive, global axes of [`super::substructure`]); the vertical position and the roll angle
//! are solved so that both wheels touch, and each contact point is the minimum of the vertical
//! gap between the wheel profile and the rail head profile. The contact normal `n` is the rail
//! head's outward normal there (the direction of the normal force on the wheel, rail → wheel).
//! Where the lateral position comes from: [`curving_lateral_shift`] — the pure-rolling
//! displacement y = r₀·b₀ / (R·λ) of a wheelset in a curve of radius R (b₀ half the distance of
//! the rolling circles, λ the equivalent conicity measured on the profiles themselves), capped
//! at the flange contact: a tight curve puts the outer wheel on its flange root, a wide one
//! keeps both wheels on the tread (after Chen 2010 and Cui 2015, who place the leading
//! wheelset's outer wheel at the flange root in tight curves).
//!
//! **Normal stiffness** ([`hertz_stiffness`]): the linearised Hertz spring
//! k_H = 1.5·N₀^(1/3) / G with G = 4.57·R^(−0.149)·10⁻⁸ m/N^(2/3) (worn tread, R the wheel
//! radius in m; Chen 2010 after Johnson).
//!
//! **Friction coupling** ([`ContactPair::friction_triplets`]): with the normal force on the
//! wheel N·n and the saturated creep force μ·N·s (s a unit tangent), a change of penetration
//! δ = nᵀ(u_rail − u_wheel) gives δN = k_N·δ and δf_wheel = δN·(n + μ·s) = −δf_rail. With the
//! points' displacement maps u_w = W·q and u_r = R·q and b = (R − W)ᵀ·n, e = (R − W)ᵀ·s, the
//! stiffness is K = k_N·b·bᵀ (symmetric, the Hertz spring) + μ·k_N·e·bᵀ (asymmetric, the
//! friction coupling). This is K_c = k_N·d·dᵀ − μ·k_N·[s; −s]·dᵀ with d = [−n; n] of the issue.
//!
//! **Creep direction** ([`creep_direction`], convention): s is the direction of the saturated
//! creep force **on the wheel**. Lateral: a leading wheelset in a curve runs under-radial, its
//! wheels' rolling direction points toward the outer rail by the angle of attack; the wheelset
//! is forced along the track, so the wheels slip toward the inner rail relative to their free
//! rolling and the creep force on both wheels points toward the **outer** (high) rail (the
//! rails receive the reaction toward the curve centre: the gauge-spreading force on the inner
//! rail). Longitudinal: braking → opposite to the travel direction (+z), traction → along it.
//! The opposite lateral sign is reported as a sensitivity (fe-spikes: the sign decides
//! stability). Travel is toward increasing chainage.
//!
//! Units: m, N, N/m, rad.

use super::inputs::Side;
use super::substructure::PointRef;
use super::FeError;
use faer::sparse::Triplet;

/// Linearised Hertz contact stiffness k_H = 1.5·N₀^(1/3)/G, N/m, for a static normal load
/// `normal_load_n` (N) and wheel radius `wheel_radius_m` (m), G = 4.57·R^(−0.149)·1e−8.
pub fn hertz_stiffness(normal_load_n: f64, wheel_radius_m: f64) -> Result<f64, FeError> {
    if !(normal_load_n.is_finite() && normal_load_n > 0.0) {
        return Err(FeError::BadParameter {
            place: "contact::hertz_stiffness",
            name: "normal load (N)",
            value: normal_load_n,
            allowed: "> 0",
        });
    }
    if !(wheel_radius_m > 0.1 && wheel_radius_m < 1.0) {
        return Err(FeError::BadParameter {
            place: "contact::hertz_stiffness",
            name: "wheel radius (m)",
            value: wheel_radius_m,
            allowed: "0.1..1.0",
        });
    }
    let g = 4.57 * wheel_radius_m.powf(-0.149) * 1e-8;
    Ok(1.5 * normal_load_n.cbrt() / g)
}

/// A profile curve in the (x, y) plane of a cross-section, as sampled points ordered by x.
#[derive(Debug, Clone)]
pub struct ProfileCurve {
    /// (x, y) points, m, x increasing.
    pub points: Vec<[f64; 2]>,
}

impl ProfileCurve {
    /// Samples `f(x)` (None outside the profile) on [x0, x1] with step `dx`.
    pub fn sample(f: impl Fn(f64) -> Option<f64>, x0: f64, x1: f64, dx: f64) -> Self {
        let n = ((x1 - x0) / dx).ceil().max(1.0) as usize;
        let points = (0..=n)
            .filter_map(|i| {
                let x = x0 + (x1 - x0) * i as f64 / n as f64;
                f(x).map(|y| [x, y])
            })
            .collect();
        ProfileCurve { points }
    }

    /// Linear interpolation of y at x (None outside).
    pub fn y_at(&self, x: f64) -> Option<f64> {
        let p = &self.points;
        if p.len() < 2 || x < p[0][0] || x > p[p.len() - 1][0] {
            return None;
        }
        let i = p.partition_point(|q| q[0] <= x).clamp(1, p.len() - 1);
        let (a, b) = (p[i - 1], p[i]);
        let t = if b[0] > a[0] {
            (x - a[0]) / (b[0] - a[0])
        } else {
            0.0
        };
        Some(a[1] + t * (b[1] - a[1]))
    }
}

/// Profiles of one wheel and the rail under it: the wheel's lowest surface line in the axle
/// frame (x lateral relative to the axle centre, y relative to the axle centre, negative) and
/// the rail head's top surface in track axes.
#[derive(Debug, Clone)]
pub struct WheelRailProfiles {
    pub wheel: ProfileCurve,
    pub rail: ProfileCurve,
}

/// Result of the rigid contact search for one wheel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactPoint {
    /// Global lateral position of the contact point, m.
    pub x: f64,
    /// Global height of the contact point on the rail, m.
    pub y: f64,
    /// Wheel radius at the contact point (rolling radius), m.
    pub rolling_radius: f64,
}

/// The rigid wheelset laid on the rails.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidContact {
    /// Lateral displacement of the wheelset, m.
    pub lateral_shift: f64,
    /// Height of the axle centre, m.
    pub axle_height: f64,
    /// Roll angle about the z axis (positive raises the right wheel... see transform), rad.
    pub roll: f64,
    /// Left and right contact points.
    pub left: ContactPoint,
    pub right: ContactPoint,
}

/// Minimum vertical gap between a wheel (axle-frame curve, moved by shift, height, roll) and
/// its rail, and where it occurs: (gap, x, y_rail, wheel radius there).
fn min_gap(
    p: &WheelRailProfiles,
    shift: f64,
    height: f64,
    roll: f64,
) -> Option<(f64, f64, f64, f64)> {
    let (s, c) = roll.sin_cos();
    let mut best: Option<(f64, f64, f64, f64)> = None;
    for w in &p.wheel.points {
        // Rotate by roll about the axle centre (counter-clockwise in x–y), then translate.
        let gx = c * w[0] - s * w[1] + shift;
        let gy = s * w[0] + c * w[1] + height;
        if let Some(ry) = p.rail.y_at(gx) {
            let gap = gy - ry;
            if best.is_none_or(|b| gap < b.0) {
                best = Some((gap, gx, ry, -w[1]));
            }
        }
    }
    best
}

/// Lays the rigid wheelset on the rails at lateral shift `shift`: solves axle height and roll
/// so that both minimum gaps vanish (Newton on the two gaps with finite differences, then
/// polished). `h0` is a starting axle height.
pub fn rigid_contact(
    left: &WheelRailProfiles,
    right: &WheelRailProfiles,
    shift: f64,
    h0: f64,
) -> Result<RigidContact, FeError> {
    let gaps = |h: f64, r: f64| -> Result<(f64, f64), FeError> {
        let l = min_gap(left, shift, h, r);
        let rr = min_gap(right, shift, h, r);
        match (l, rr) {
            (Some(l), Some(rr)) => Ok((l.0, rr.0)),
            _ => Err(FeError::NoConvergence {
                place: "contact::rigid_contact",
                why: format!(
                    "the wheel profile leaves the rail head at lateral shift {:.1} mm",
                    shift * 1e3
                ),
            }),
        }
    };
    let (mut h, mut r) = (h0, 0.0);
    for _ in 0..60 {
        let (gl, gr) = gaps(h, r)?;
        if gl.abs() < 1e-9 && gr.abs() < 1e-9 {
            break;
        }
        let e = 1e-6;
        let (glh, grh) = gaps(h + e, r)?;
        let (glr, grr) = gaps(h, r + e)?;
        let (a, b, cc, d) = (
            (glh - gl) / e,
            (glr - gl) / e,
            (grh - gr) / e,
            (grr - gr) / e,
        );
        let det = a * d - b * cc;
        if det.abs() < 1e-12 {
            return Err(FeError::NoConvergence {
                place: "contact::rigid_contact",
                why: "singular contact Jacobian".into(),
            });
        }
        let dh = (d * gl - b * gr) / det;
        let dr = (a * gr - cc * gl) / det;
        // Damped step: the gap is only piecewise smooth (contact jumps).
        let scale = (1e-3 / dh.abs().max(1e-3)).min(1.0);
        h -= dh * scale;
        r -= dr * scale;
    }
    let (gl, gr) = gaps(h, r)?;
    if gl.abs() > 1e-6 || gr.abs() > 1e-6 {
        return Err(FeError::NoConvergence {
            place: "contact::rigid_contact",
            why: format!("gaps {gl:.2e} / {gr:.2e} m after 60 iterations"),
        });
    }
    let point = |p: &WheelRailProfiles| {
        let (_, x, y, rad) = min_gap(p, shift, h, r).expect("checked above");
        ContactPoint {
            x,
            y,
            rolling_radius: rad,
        }
    };
    Ok(RigidContact {
        lateral_shift: shift,
        axle_height: h,
        roll: r,
        left: point(left),
        right: point(right),
    })
}

/// Lateral displacement of a wheelset curving in pure rolling, capped at flange contact:
/// solves Δr(y) = r_L − r_R = ±2·b₀·r₀/R on the profiles (Δr measured by [`rigid_contact`]),
/// where b₀ is half the distance between the nominal rolling circles and the sign puts the
/// wheelset toward the outer rail. `outer` is the outer side, `radius` the curve radius (m).
/// Returns the contact state. When the tread cannot provide the rolling-radius difference,
/// the outer wheel ends on its flange root (the first shift past the contact jump).
pub fn curving_lateral_shift(
    left: &WheelRailProfiles,
    right: &WheelRailProfiles,
    radius: Option<(f64, Side)>,
    h0: f64,
) -> Result<RigidContact, FeError> {
    let centred = rigid_contact(left, right, 0.0, h0)?;
    let Some((radius, outer)) = radius else {
        return Ok(centred);
    };
    let b0 = 0.5 * (centred.left.x - centred.right.x);
    let r0 = 0.5 * (centred.left.rolling_radius + centred.right.rolling_radius);
    let need = 2.0 * b0 * r0 / radius; // |Δr| for pure rolling
    let dir = match outer {
        Side::Left => 1.0,
        Side::Right => -1.0,
    };
    // Δr toward the outer side grows with the shift; walk out in 0.1 mm steps until pure
    // rolling is met. Where the tread cannot give it, the outer contact jumps onto the flange
    // root (Δr grows abruptly) and the first state past the jump is taken: flange-root
    // contact, the usual state of a leading wheelset in a tight curve.
    let mut last = centred;
    let mut h = h0;
    for i in 1..=300 {
        let y = dir * 1e-4 * i as f64;
        let c = match rigid_contact(left, right, y, h) {
            Ok(c) => c,
            Err(_) => break,
        };
        h = c.axle_height;
        let dr = match outer {
            Side::Left => c.left.rolling_radius - c.right.rolling_radius,
            Side::Right => c.right.rolling_radius - c.left.rolling_radius,
        };
        last = c;
        if dr >= need {
            break;
        }
    }
    Ok(last)
}

/// Components of the saturated creep force direction on one wheel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CreepComponent {
    /// Lateral creep toward the outer rail (`sign` +1, the derived convention) or toward the
    /// inner rail (−1, the sensitivity case); `outer` is the outer side.
    Lateral { outer: Side, sign: f64 },
    /// Longitudinal: braking (force on the wheel toward −z) or traction (+z).
    Longitudinal { braking: bool },
}

/// Unit creep direction on the wheel: the sum of the components, projected onto the contact
/// tangent plane (⊥ n) and normalised. None when nothing is left (e.g. no components).
pub fn creep_direction(components: &[CreepComponent], n: [f64; 3]) -> Option<[f64; 3]> {
    let mut s = [0.0; 3];
    for c in components {
        match *c {
            CreepComponent::Lateral { outer, sign } => {
                let x = match outer {
                    Side::Left => 1.0,
                    Side::Right => -1.0,
                };
                s[0] += sign * x;
            }
            CreepComponent::Longitudinal { braking } => {
                s[2] += if braking { -1.0 } else { 1.0 };
            }
        }
    }
    let dot = s[0] * n[0] + s[1] * n[1] + s[2] * n[2];
    let t = [s[0] - dot * n[0], s[1] - dot * n[1], s[2] - dot * n[2]];
    let norm = (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt();
    (norm > 1e-9).then(|| [t[0] / norm, t[1] / norm, t[2] / norm])
}

/// One wheel–rail contact of the coupled model (DOF indices already global).
#[derive(Debug, Clone)]
pub struct ContactPair {
    pub side: Side,
    /// Contact position (global, undeformed), m.
    pub position: [f64; 3],
    /// Unit normal, rail → wheel (direction of the normal force on the wheel).
    pub normal: [f64; 3],
    /// The wheel's material point.
    pub wheel: PointRef,
    /// The rail's material point.
    pub rail: PointRef,
    /// Static normal load, N.
    pub normal_load_n: f64,
    /// Hertz stiffness, N/m.
    pub k_n: f64,
}

impl ContactPair {
    /// Coefficients of v·(u_rail − u_wheel) over the global DOFs for a direction v.
    fn relative(&self, v: [f64; 3]) -> Vec<(usize, f64)> {
        let mut out: Vec<(usize, f64)> = Vec::new();
        for (c, &vc) in v.iter().enumerate() {
            if vc == 0.0 {
                continue;
            }
            out.extend(self.rail.terms[c].iter().map(|&(d, w)| (d, vc * w)));
            out.extend(self.wheel.terms[c].iter().map(|&(d, w)| (d, -vc * w)));
        }
        merge(out)
    }

    /// The symmetric Hertz normal spring k_N·b·bᵀ.
    pub fn normal_triplets(&self) -> Vec<Triplet<usize, usize, f64>> {
        let b = self.relative(self.normal);
        outer(&b, &b, self.k_n)
    }

    /// The friction coupling per unit μ along the creep direction `s`: k_N·e·bᵀ (multiply by
    /// μ when assembling; asymmetric).
    pub fn friction_triplets(&self, s: [f64; 3]) -> Vec<Triplet<usize, usize, f64>> {
        let b = self.relative(self.normal);
        let e = self.relative(s);
        outer(&e, &b, self.k_n)
    }
}

fn merge(mut v: Vec<(usize, f64)>) -> Vec<(usize, f64)> {
    v.sort_by_key(|p| p.0);
    let mut out: Vec<(usize, f64)> = Vec::with_capacity(v.len());
    for (d, w) in v {
        match out.last_mut() {
            Some(l) if l.0 == d => l.1 += w,
            _ => out.push((d, w)),
        }
    }
    out.retain(|p| p.1 != 0.0);
    out
}

fn outer(a: &[(usize, f64)], b: &[(usize, f64)], scale: f64) -> Vec<Triplet<usize, usize, f64>> {
    let mut t = Vec::with_capacity(a.len() * b.len());
    for &(i, wi) in a {
        for &(j, wj) in b {
            t.push(Triplet::new(i, j, scale * wi * wj));
        }
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hertz_matches_the_spike_springs() {
        // fe-spikes.md: 1.03e9 N/m (inner, 46 kN) and 1.06e9 N/m (outer, 50 kN), R 0.42 m.
        let ki = hertz_stiffness(46e3, 0.42).unwrap();
        let ko = hertz_stiffness(50e3, 0.42).unwrap();
        assert!((ki / 1.03e9 - 1.0).abs() < 0.01, "{ki:e}");
        assert!((ko / 1.06e9 - 1.0).abs() < 0.01, "{ko:e}");
        assert!(hertz_stiffness(-1.0, 0.42).is_err());
    }

    /// Two point masses (wheel, rail) in 3-D: the kernel equals the closed form
    /// K = k [n+μs; −(n+μs)] [−n; n]ᵀ·(−1).
    #[test]
    fn friction_kernel_is_the_closed_form() {
        let n = [0.0, 1.0, 0.0];
        let s = [-1.0, 0.0, 0.0];
        let pair = ContactPair {
            side: Side::Left,
            position: [0.0; 3],
            normal: n,
            wheel: PointRef::node([0, 1, 2]),
            rail: PointRef::node([3, 4, 5]),
            normal_load_n: 1.0,
            k_n: 2.0,
        };
        let mu = 0.3;
        let mut k = [[0.0; 6]; 6];
        for t in pair.normal_triplets() {
            k[t.row][t.col] += t.val;
        }
        for t in pair.friction_triplets(s) {
            k[t.row][t.col] += mu * t.val;
        }
        let d = [-n[0], -n[1], -n[2], n[0], n[1], n[2]];
        let f = [
            n[0] + mu * s[0],
            n[1] + mu * s[1],
            n[2] + mu * s[2],
            -(n[0] + mu * s[0]),
            -(n[1] + mu * s[1]),
            -(n[2] + mu * s[2]),
        ];
        // Force on the DOFs F = f·δN = f·k·dᵀu  =>  K = −k·f·dᵀ.
        for i in 0..6 {
            for j in 0..6 {
                let expect = -2.0 * f[i] * d[j];
                assert!((k[i][j] - expect).abs() < 1e-12, "K[{i}][{j}] {}", k[i][j]);
            }
        }
    }

    #[test]
    fn creep_direction_is_tangent_and_follows_the_convention() {
        // Contact normal tilted 30° toward the left (a flange-root contact on the left rail).
        let a = 30f64.to_radians();
        let n = [-a.sin(), a.cos(), 0.0];
        let s = creep_direction(
            &[CreepComponent::Lateral {
                outer: Side::Left,
                sign: 1.0,
            }],
            n,
        )
        .unwrap();
        let dot: f64 = (0..3).map(|i| s[i] * n[i]).sum();
        assert!(dot.abs() < 1e-12);
        assert!(s[0] > 0.0, "toward the outer (left) rail: {s:?}");
        let b = creep_direction(&[CreepComponent::Longitudinal { braking: true }], n).unwrap();
        assert_eq!(b, [0.0, 0.0, -1.0]);
        assert!(creep_direction(&[], n).is_none());
    }

    /// Coned wheels (conicity λ) on crowned rail heads (R 0.3 m): contact position and axle
    /// height in closed form; Δr grows as 2λy.
    #[test]
    fn rigid_contact_on_coned_wheels() {
        let lambda = 0.05;
        let (r0, b0) = (0.42, 0.75);
        // Left wheel: axle-frame x in [b0-0.05, b0+0.05], radius r0 - λ(x - b0) (smaller
        // outward), y = -radius. Rail: a gently crowned head y = -(x-b0)²/(2·0.3) (R 300).
        let mk = |sgn: f64| WheelRailProfiles {
            wheel: ProfileCurve::sample(
                |x| Some(-(r0 - lambda * (sgn * x - b0))),
                sgn * b0 - 0.05,
                sgn * b0 + 0.05,
                1e-5,
            ),
            rail: ProfileCurve::sample(
                |x| Some(-(x - sgn * b0).powi(2) / 0.6),
                sgn * b0 - 0.035,
                sgn * b0 + 0.035,
                1e-5,
            ),
        };
        let (l, r) = (mk(1.0), mk(-1.0));
        // x-sorted for the right side.
        // Centred: the contact sits where the rail slope equals the cone slope λ, at
        // x − b0 = −0.3·λ (crown radius 0.3 m), and the axle stands 0.15·λ² above r0.
        let c = rigid_contact(&l, &r, 0.0, r0).unwrap();
        assert!(
            (c.axle_height - (r0 + 0.15 * lambda * lambda)).abs() < 1e-6,
            "{c:?}"
        );
        assert!((c.left.x - (b0 - 0.3 * lambda)).abs() < 2e-5, "{c:?}");
        assert!((c.right.x + (b0 - 0.3 * lambda)).abs() < 2e-5, "{c:?}");
        assert!(c.roll.abs() < 1e-9);
        let y = 0.003;
        let c = rigid_contact(&l, &r, y, r0).unwrap();
        let dr = c.left.rolling_radius - c.right.rolling_radius;
        // Shifting left by y moves the left contact toward the wheel's larger (inner) radii
        // and the right one toward smaller: Δr ≈ 2λy (the classic coned-wheelset result).
        assert!(
            (dr - 2.0 * lambda * y).abs() < 0.1 * 2.0 * lambda * y,
            "Δr {dr}"
        );
    }
}
