//! Three-dimensional two-node Timoshenko beam element (12 DOF: u, v, w, θx, θy, θz per node)
//! for the supports of the track model (ladder beams, slabs, bases). Bending in both planes
//! with shear deformation (shear coefficients κy, κz) through the exact "interdependent"
//! Timoshenko interpolation (cubic deflection, quadratic rotation, Φ = 12EI/(κGAL²)); the
//! consistent mass is integrated from the same shape functions and includes rotary inertia
//! (ρI θ²); axial and torsion are linear with consistent mass. Sources: Przemieniecki, *Theory
//! of Matrix Structural Analysis* (1968) §5 (element stiffness with shear), Friedman & Kosmatka,
//! Comput. Struct. 47 (1993) 473 (interdependent shape functions and their consistent mass).
//!
//! SI units (m, N, kg, rad). Local axes: x' from node a to node b, y' the component of the
//! reference vector `up` normal to x', z' = x' × y'. Local DOF order per node
//! [u, v, w, θx, θy, θz]; bending in x'y' couples v with θz (v' = θz in the slender limit),
//! bending in x'z' couples w with θy (w' = −θy). Global element matrices are Tᵀ K T with
//! T = diag(R, R, R, R), R rows = local unit axes in global components.

// Dense element kernels read most clearly with explicit indices.
#![allow(clippy::needless_range_loop)]

use super::FeError;
use faer::sparse::Triplet;

/// 12 × 12 element matrix.
pub type Mat12 = [[f64; 12]; 12];

/// Cross-section and material of a beam.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeamSection {
    /// Young's modulus, Pa.
    pub e: f64,
    /// Shear modulus, Pa.
    pub g: f64,
    /// Density, kg/m³.
    pub rho: f64,
    /// Area, m².
    pub area: f64,
    /// Second moment about local y' (bending in the x'z' plane), m⁴.
    pub iy: f64,
    /// Second moment about local z' (bending in the x'y' plane), m⁴.
    pub iz: f64,
    /// Saint-Venant torsion constant, m⁴.
    pub j: f64,
    /// Shear coefficient for shear along y' (bending in x'y').
    pub kappa_y: f64,
    /// Shear coefficient for shear along z' (bending in x'z').
    pub kappa_z: f64,
}

impl BeamSection {
    /// Solid rectangle: `b` along local z', `h` along local y' (so `iz` = b h³/12 is bending
    /// in the x'y' plane), κ = 10(1+ν)/(12+11ν) (Cowper 1966), J by the Saint-Venant series
    /// approximation J = a b³ [1/3 − 0.21 (b/a)(1 − (b/a)⁴/12)] with a ≥ b (Roark).
    pub fn rectangle(e: f64, nu: f64, rho: f64, b: f64, h: f64) -> Result<Self, FeError> {
        for (name, v, allowed) in [
            ("E", e, "> 0 Pa"),
            ("rho", rho, "> 0 kg/m3"),
            ("width", b, "> 0 m"),
            ("height", h, "> 0 m"),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(FeError::BadParameter {
                    place: "beam::BeamSection::rectangle",
                    name,
                    value: v,
                    allowed,
                });
            }
        }
        if !(nu > -1.0 && nu < 0.5) {
            return Err(FeError::BadParameter {
                place: "beam::BeamSection::rectangle",
                name: "nu",
                value: nu,
                allowed: "(-1, 0.5)",
            });
        }
        let (a, c) = if b >= h { (b, h) } else { (h, b) };
        let r = c / a;
        let j = a * c.powi(3) * (1.0 / 3.0 - 0.21 * r * (1.0 - r.powi(4) / 12.0));
        let kappa = 10.0 * (1.0 + nu) / (12.0 + 11.0 * nu);
        Ok(BeamSection {
            e,
            g: e / (2.0 * (1.0 + nu)),
            rho,
            area: b * h,
            iy: h * b.powi(3) / 12.0,
            iz: b * h.powi(3) / 12.0,
            j,
            kappa_y: kappa,
            kappa_z: kappa,
        })
    }

    fn validate(&self) -> Result<(), FeError> {
        for (name, v) in [
            ("E", self.e),
            ("G", self.g),
            ("rho", self.rho),
            ("area", self.area),
            ("iy", self.iy),
            ("iz", self.iz),
            ("j", self.j),
            ("kappa_y", self.kappa_y),
            ("kappa_z", self.kappa_z),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(FeError::BadParameter {
                    place: "beam::BeamSection",
                    name,
                    value: v,
                    allowed: "> 0 (finite)",
                });
            }
        }
        Ok(())
    }
}

/// Interdependent Timoshenko shape functions at ξ ∈ [0, 1] for one bending plane with the
/// slender-limit convention w' = θ: returns (N_w, N_w', N_θ, N_θ') over [w1, θ1, w2, θ2].
fn shapes(xi: f64, l: f64, phi: f64) -> ([f64; 4], [f64; 4], [f64; 4], [f64; 4]) {
    let d = 1.0 / (1.0 + phi);
    let (x, x2, x3) = (xi, xi * xi, xi * xi * xi);
    let nw = [
        d * (2.0 * x3 - 3.0 * x2 - phi * x + 1.0 + phi),
        d * l * (x3 - (2.0 + phi / 2.0) * x2 + (1.0 + phi / 2.0) * x),
        -d * (2.0 * x3 - 3.0 * x2 - phi * x),
        d * l * (x3 - (1.0 - phi / 2.0) * x2 - (phi / 2.0) * x),
    ];
    // d/dx = (1/L) d/dξ
    let dnw = [
        d * (6.0 * x2 - 6.0 * x - phi) / l,
        d * (3.0 * x2 - (4.0 + phi) * x + 1.0 + phi / 2.0),
        -d * (6.0 * x2 - 6.0 * x - phi) / l,
        d * (3.0 * x2 - (2.0 - phi) * x - phi / 2.0),
    ];
    let nt = [
        6.0 * d / l * (x2 - x),
        d * (3.0 * x2 - (4.0 + phi) * x + 1.0 + phi),
        -6.0 * d / l * (x2 - x),
        d * (3.0 * x2 - (2.0 - phi) * x),
    ];
    let dnt = [
        6.0 * d / (l * l) * (2.0 * x - 1.0),
        d * (6.0 * x - (4.0 + phi)) / l,
        -6.0 * d / (l * l) * (2.0 * x - 1.0),
        d * (6.0 * x - (2.0 - phi)) / l,
    ];
    (nw, dnw, nt, dnt)
}

/// 4 × 4 bending stiffness and mass of one plane (DOFs [w1, θ1, w2, θ2], w' = θ convention),
/// by 5-point Gauss–Legendre quadrature (exact for these degree ≤ 6 integrands).
fn bending_plane(
    l: f64,
    ei: f64,
    kga: f64,
    rho_a: f64,
    rho_i: f64,
) -> ([[f64; 4]; 4], [[f64; 4]; 4]) {
    const GP: [(f64, f64); 5] = [
        (0.0, 0.568_888_888_888_888_9),
        (-0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
        (0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
        (-0.906_179_845_938_664, 0.236_926_885_056_189_1),
        (0.906_179_845_938_664, 0.236_926_885_056_189_1),
    ];
    let phi = 12.0 * ei / (kga * l * l);
    let mut k = [[0.0; 4]; 4];
    let mut m = [[0.0; 4]; 4];
    for &(s, w) in &GP {
        let xi = 0.5 * (s + 1.0);
        let jw = 0.5 * w * l;
        let (nw, dnw, nt, dnt) = shapes(xi, l, phi);
        let gam: [f64; 4] = std::array::from_fn(|i| dnw[i] - nt[i]);
        for i in 0..4 {
            for j in 0..4 {
                k[i][j] += jw * (ei * dnt[i] * dnt[j] + kga * gam[i] * gam[j]);
                m[i][j] += jw * (rho_a * nw[i] * nw[j] + rho_i * nt[i] * nt[j]);
            }
        }
    }
    (k, m)
}

/// Local-axes stiffness and consistent mass of an element of length `l`.
pub fn local_matrices(sec: &BeamSection, l: f64) -> Result<(Box<Mat12>, Box<Mat12>), FeError> {
    sec.validate()?;
    if !(l > 0.0 && l.is_finite()) {
        return Err(FeError::BadParameter {
            place: "beam::local_matrices",
            name: "length",
            value: l,
            allowed: "> 0 m",
        });
    }
    let mut k = Box::new([[0.0; 12]; 12]);
    let mut m = Box::new([[0.0; 12]; 12]);
    let lin = |a: usize, b: usize, kk: f64, mm: f64, k: &mut Mat12, m: &mut Mat12| {
        k[a][a] += kk;
        k[b][b] += kk;
        k[a][b] -= kk;
        k[b][a] -= kk;
        m[a][a] += mm / 3.0;
        m[b][b] += mm / 3.0;
        m[a][b] += mm / 6.0;
        m[b][a] += mm / 6.0;
    };
    // Axial (u) and torsion (θx).
    lin(
        0,
        6,
        sec.e * sec.area / l,
        sec.rho * sec.area * l,
        &mut k,
        &mut m,
    );
    lin(
        3,
        9,
        sec.g * sec.j / l,
        sec.rho * (sec.iy + sec.iz) * l,
        &mut k,
        &mut m,
    );
    // Plane x'y': v with θz (v' = θz): signs +1.
    let (kb, mb) = bending_plane(
        l,
        sec.e * sec.iz,
        sec.kappa_y * sec.g * sec.area,
        sec.rho * sec.area,
        sec.rho * sec.iz,
    );
    let map_y = [(1usize, 1.0), (5, 1.0), (7, 1.0), (11, 1.0)];
    // Plane x'z': w with θy, w' = −θy: the rotation DOFs enter with sign −1.
    let (kc, mc) = bending_plane(
        l,
        sec.e * sec.iy,
        sec.kappa_z * sec.g * sec.area,
        sec.rho * sec.area,
        sec.rho * sec.iy,
    );
    let map_z = [(2usize, 1.0), (4, -1.0), (8, 1.0), (10, -1.0)];
    for (map, kp, mp) in [(map_y, &kb, &mb), (map_z, &kc, &mc)] {
        for i in 0..4 {
            for j in 0..4 {
                let (a, sa) = map[i];
                let (b, sb) = map[j];
                k[a][b] += sa * sb * kp[i][j];
                m[a][b] += sa * sb * mp[i][j];
            }
        }
    }
    Ok((k, m))
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Rotation matrix (rows: local x', y', z' in global components) of an element from `a` to
/// `b` with reference vector `up` (must not be parallel to the axis).
pub fn local_axes(a: [f64; 3], b: [f64; 3], up: [f64; 3]) -> Result<[[f64; 3]; 3], FeError> {
    let d = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let l = norm(d);
    if !(l > 0.0 && l.is_finite()) {
        return Err(FeError::BadParameter {
            place: "beam::local_axes",
            name: "element length",
            value: l,
            allowed: "> 0 m",
        });
    }
    let ex = [d[0] / l, d[1] / l, d[2] / l];
    let dot = up[0] * ex[0] + up[1] * ex[1] + up[2] * ex[2];
    let yv = [
        up[0] - dot * ex[0],
        up[1] - dot * ex[1],
        up[2] - dot * ex[2],
    ];
    let ny = norm(yv);
    if ny.is_nan() || ny <= 1e-9 * norm(up).max(f64::MIN_POSITIVE) {
        return Err(FeError::BadParameter {
            place: "beam::local_axes",
            name: "|up x axis|",
            value: ny,
            allowed: "> 0 (reference vector not parallel to the beam)",
        });
    }
    let ey = [yv[0] / ny, yv[1] / ny, yv[2] / ny];
    Ok([ex, ey, cross(ex, ey)])
}

/// Global-axes stiffness and mass of the element from `a` to `b` (reference vector `up`).
pub fn global_matrices(
    sec: &BeamSection,
    a: [f64; 3],
    b: [f64; 3],
    up: [f64; 3],
) -> Result<(Box<Mat12>, Box<Mat12>), FeError> {
    let r = local_axes(a, b, up)?;
    let l = norm([b[0] - a[0], b[1] - a[1], b[2] - a[2]]);
    let (kl, ml) = local_matrices(sec, l)?;
    // T[3p + i][3p + j] = r[i][j]; K_g = Tᵀ K_l T.
    let t = |i: usize, j: usize| -> f64 {
        if i / 3 == j / 3 {
            r[i % 3][j % 3]
        } else {
            0.0
        }
    };
    let rot = |x: &Mat12| -> Box<Mat12> {
        let mut tmp = [[0.0; 12]; 12];
        for i in 0..12 {
            for j in 0..12 {
                let blk = j / 3;
                tmp[i][j] = (0..3).map(|q| x[i][3 * blk + q] * t(3 * blk + q, j)).sum();
            }
        }
        let mut out = Box::new([[0.0; 12]; 12]);
        for i in 0..12 {
            let blk = i / 3;
            for j in 0..12 {
                out[i][j] = (0..3)
                    .map(|q| t(3 * blk + q, i) * tmp[3 * blk + q][j])
                    .sum();
            }
        }
        out
    };
    Ok((rot(&kl), rot(&ml)))
}

/// A straight beam laid out as a chain of elements: node positions and each node's six DOF
/// indices [ux, uy, uz, θx, θy, θz] (global axes).
#[derive(Debug, Clone)]
pub struct BeamLine {
    /// Node positions, m.
    pub nodes: Vec<[f64; 3]>,
    /// DOF indices of each node.
    pub dofs: Vec<[usize; 6]>,
}

impl BeamLine {
    /// Straight line through the given node positions (at least two, distinct consecutive),
    /// DOFs numbered consecutively from `first_dof` (6 per node).
    pub fn new(nodes: Vec<[f64; 3]>, first_dof: usize) -> Result<Self, FeError> {
        if nodes.len() < 2 {
            return Err(FeError::Dimension {
                place: "beam::BeamLine::new",
                what: "node list",
                got: nodes.len(),
                expected: 2,
            });
        }
        let dofs = (0..nodes.len())
            .map(|i| std::array::from_fn(|c| first_dof + 6 * i + c))
            .collect();
        Ok(BeamLine { nodes, dofs })
    }

    /// Beam along the global axis `axis` (0 x, 1 y, 2 z) through the coordinates `s`
    /// (strictly increasing) at the fixed other coordinates of `origin`.
    pub fn along_axis(
        axis: usize,
        origin: [f64; 3],
        s: &[f64],
        first_dof: usize,
    ) -> Result<Self, FeError> {
        if axis > 2 {
            return Err(FeError::BadParameter {
                place: "beam::BeamLine::along_axis",
                name: "axis",
                value: axis as f64,
                allowed: "0, 1 or 2",
            });
        }
        for w in s.windows(2) {
            if w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater) {
                return Err(FeError::BadParameter {
                    place: "beam::BeamLine::along_axis",
                    name: "node spacing",
                    value: w[1] - w[0],
                    allowed: "> 0 m (coordinates strictly increasing)",
                });
            }
        }
        let nodes = s
            .iter()
            .map(|&v| {
                let mut p = origin;
                p[axis] = v;
                p
            })
            .collect();
        Self::new(nodes, first_dof)
    }

    /// Number of DOFs of the line (6 per node).
    pub fn n_dof(&self) -> usize {
        6 * self.nodes.len()
    }

    /// Appends the stiffness and mass triplets of every element (both triangles).
    pub fn assemble(
        &self,
        sec: &BeamSection,
        up: [f64; 3],
        k: &mut Vec<Triplet<usize, usize, f64>>,
        m: &mut Vec<Triplet<usize, usize, f64>>,
    ) -> Result<(), FeError> {
        for e in 0..self.nodes.len() - 1 {
            let (ke, me) = global_matrices(sec, self.nodes[e], self.nodes[e + 1], up)?;
            let g: [usize; 12] = std::array::from_fn(|i| {
                if i < 6 {
                    self.dofs[e][i]
                } else {
                    self.dofs[e + 1][i - 6]
                }
            });
            for i in 0..12 {
                for j in 0..12 {
                    let kv = 0.5 * (ke[i][j] + ke[j][i]);
                    if kv != 0.0 {
                        k.push(Triplet::new(g[i], g[j], kv));
                    }
                    let mv = 0.5 * (me[i][j] + me[j][i]);
                    if mv != 0.0 {
                        m.push(Triplet::new(g[i], g[j], mv));
                    }
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fe::assemble::{from_triplets, to_dense, Reduction};
    use crate::fe::reference::dense_symmetric;
    use std::f64::consts::PI;

    /// Modes (Hz) of a beam along z with `n` elements, DOFs `fixed` removed.
    fn modes(
        sec: &BeamSection,
        l: f64,
        n: usize,
        fixed: &dyn Fn(usize, usize) -> bool,
    ) -> Vec<f64> {
        let s: Vec<f64> = (0..=n).map(|i| l * i as f64 / n as f64).collect();
        let line = BeamLine::along_axis(2, [0.0; 3], &s, 0).unwrap();
        let (mut k, mut m) = (Vec::new(), Vec::new());
        line.assemble(sec, [0.0, 1.0, 0.0], &mut k, &mut m).unwrap();
        let nd = line.n_dof();
        let fx: Vec<usize> = (0..nd).filter(|&d| fixed(d / 6, d % 6)).collect();
        let red = Reduction::new(nd, &fx).unwrap();
        let kr = red.reduce(&from_triplets(nd, &k).unwrap()).unwrap();
        let mr = red.reduce(&from_triplets(nd, &m).unwrap()).unwrap();
        let md = dense_symmetric(to_dense(&kr).as_ref(), to_dense(&mr).as_ref(), 12, -1.0).unwrap();
        md.freq_hz()
    }

    /// Timoshenko simply supported beam, mode n: smallest root of
    /// (ρ²I/κG) ω⁴ − (ρA + ρI k² + EIρk²/κG) ω² + EI k⁴ = 0, k = nπ/L.
    fn timoshenko_ss(s: &BeamSection, i: f64, kappa: f64, l: f64, n: usize) -> f64 {
        let k = n as f64 * PI / l;
        let kg = kappa * s.g;
        let a = s.rho * s.rho * i / kg;
        let b = s.rho * s.area + s.rho * i * k * k + s.e * i * s.rho * k * k / kg;
        let c = s.e * i * k.powi(4);
        let w2 = (b - (b * b - 4.0 * a * c).sqrt()) / (2.0 * a);
        w2.sqrt() / (2.0 * PI)
    }

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs()
    }

    #[test]
    fn simply_supported_thick_beam_matches_timoshenko_closed_form() {
        // Deep concrete beam, L/h = 4: shear and rotary inertia lower f1 by ~8 % against
        // Euler–Bernoulli (closed form), so the test discriminates.
        let sec = BeamSection::rectangle(3.5e10, 0.2, 2500.0, 0.3, 0.5).unwrap();
        let l = 2.0;
        // Planar x'y' = global y–z plane: keep uy and θx only (θx is the rotation of the
        // x'y' plane for a beam along z with up = y: local z' = global −x... check below).
        // Local axes: x' = z, y' = y, z' = x' × y' = z × y = −x. Bending in x'y' uses v = uy
        // and θz' = −θx_global.
        let fixed = |node: usize, c: usize| {
            let ends = node == 0 || node == 40;
            !(c == 1 || c == 3) || (ends && c == 1)
        };
        let f = modes(&sec, l, 40, &fixed);
        let eb1 = (PI / (l * l)) / 2.0 * (sec.e * sec.iz / (sec.rho * sec.area)).sqrt() * 1.0;
        for n in 1..=3 {
            let t = timoshenko_ss(&sec, sec.iz, sec.kappa_y, l, n);
            assert!(rel(f[n - 1], t) < 0.01, "mode {n}: {} vs {t} Hz", f[n - 1]);
        }
        assert!(
            f[0] < 0.95 * eb1,
            "shear must lower f1: {} vs EB {eb1}",
            f[0]
        );
    }

    #[test]
    fn free_free_slender_beam_matches_closed_form() {
        // Slender steel bar L/h = 100: Timoshenko correction < 0.1 %; free–free β₁L = 4.7300.
        let sec = BeamSection::rectangle(2.1e11, 0.3, 7850.0, 0.02, 0.01).unwrap();
        let l = 1.0;
        let f = modes(&sec, l, 30, &|_, _| false);
        // 6 rigid-body modes, then bending about the weak axis (iz: h = 0.01 along y').
        assert!(
            f[5] < 1e-2 * f[6],
            "six rigid-body modes expected, f6 = {}",
            f[5]
        );
        let bl = 4.730_040_7_f64;
        let f_weak = bl * bl / (2.0 * PI * l * l) * (sec.e * sec.iz / (sec.rho * sec.area)).sqrt();
        let f_strong =
            bl * bl / (2.0 * PI * l * l) * (sec.e * sec.iy / (sec.rho * sec.area)).sqrt();
        assert!(rel(f[6], f_weak) < 0.01, "{} vs {f_weak}", f[6]);
        assert!(
            f.iter().any(|&x| rel(x, f_strong) < 0.01),
            "strong-axis bending {f_strong} Hz not found in {f:?}"
        );
    }

    #[test]
    fn axial_and_torsion_of_a_clamped_free_bar_match_the_wave_solutions() {
        // Clamped–free rod: f_n = (2n − 1) c / 4L with c = √(E/ρ) (axial), √(GJ/ρIp) (torsion).
        // Square section: J/Ip = 0.1406·a⁴/(a⁴/6) = 0.8436 (Saint-Venant), so torsion ≠ shear wave.
        let sec = BeamSection::rectangle(2.1e11, 0.3, 7850.0, 0.05, 0.05).unwrap();
        let l = 2.0;
        let n = 60;
        let only = |c0: usize| move |node: usize, c: usize| node == 0 || c != c0;
        let fa = modes(&sec, l, n, &only(2));
        let ft = modes(&sec, l, n, &only(5));
        let ca = (sec.e / sec.rho).sqrt();
        let ct = (sec.g * sec.j / (sec.rho * (sec.iy + sec.iz))).sqrt();
        for k in 1..=2 {
            let ea = (2 * k - 1) as f64 * ca / (4.0 * l);
            let et = (2 * k - 1) as f64 * ct / (4.0 * l);
            assert!(
                rel(fa[k - 1], ea) < 0.01,
                "axial {k}: {} vs {ea}",
                fa[k - 1]
            );
            assert!(
                rel(ft[k - 1], et) < 0.01,
                "torsion {k}: {} vs {et}",
                ft[k - 1]
            );
        }
        // Rectangle J against the Saint-Venant series value for a square, 0.1406 a⁴.
        assert!(
            rel(sec.j, 0.1406 * 0.05f64.powi(4)) < 0.005,
            "J = {}",
            sec.j
        );
    }

    #[test]
    fn rotated_element_keeps_rigid_body_modes_and_rejects_parallel_up() {
        let sec = BeamSection::rectangle(3e10, 0.2, 2400.0, 0.3, 0.2).unwrap();
        let (k, _) =
            global_matrices(&sec, [0.1, 0.2, 0.3], [0.9, -0.4, 1.5], [0.0, 1.0, 0.0]).unwrap();
        // Rigid rotation about global y through the origin: u = θ × r.
        let (a, b) = ([0.1, 0.2, 0.3], [0.9, -0.4, 1.5]);
        let th = [0.0, 1.0, 0.0];
        let mut u = [0.0; 12];
        for (p, r) in [a, b].iter().enumerate() {
            let t = cross(th, *r);
            u[6 * p..6 * p + 3].copy_from_slice(&t);
            u[6 * p + 3..6 * p + 6].copy_from_slice(&th);
        }
        let f: Vec<f64> = (0..12)
            .map(|i| (0..12).map(|j| k[i][j] * u[j]).sum())
            .collect();
        let scale = k.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(f.iter().all(|v| v.abs() < 1e-9 * scale), "{f:?}");
        assert!(global_matrices(&sec, [0.0; 3], [0.0, 1.0, 0.0], [0.0, 2.0, 0.0]).is_err());
    }
}
