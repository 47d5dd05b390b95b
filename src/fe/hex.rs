//! 8-node hexahedron for isotropic linear elasticity, with the Wilson–Taylor incompatible
//! (bubble) modes as in ABAQUS C3D8I: three modes (1 − ξᵢ²) per displacement component, their
//! gradients taken with the centre Jacobian and scaled by det J₀ / det J (Taylor, Beresford &
//! Wilson 1976) so that the patch test is passed on distorted meshes; the nine internal
//! parameters are removed by static condensation. 2×2×2 Gauss quadrature; consistent mass.
//! Node order: ζ = −1 face (ξ,η) = (−,−), (+,−), (+,+), (−,+), then the ζ = +1 face likewise.
//! Units: coordinates m, E Pa, ρ kg/m³; stiffness N/m, mass kg; DOF order (node, x/y/z).

// Dense element and small-matrix kernels read most clearly with explicit indices.
#![allow(clippy::needless_range_loop)]

use super::FeError;

/// A 24 × 24 element matrix (row-major).
pub type Mat24 = [[f64; 24]; 24];

/// Isotropic linear-elastic material.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Material {
    /// Young's modulus, Pa.
    pub e: f64,
    /// Poisson's ratio.
    pub nu: f64,
    /// Density, kg/m³.
    pub rho: f64,
}

impl Material {
    /// Rail steel: E 2.1e11 Pa, ν 0.3, ρ 7850 kg/m³.
    pub const STEEL: Material = Material {
        e: 2.1e11,
        nu: 0.3,
        rho: 7850.0,
    };

    /// Checks E > 0, −1 < ν < 0.5, ρ > 0.
    pub fn validate(&self) -> Result<(), FeError> {
        if !(self.e > 0.0 && self.e.is_finite()) {
            return Err(FeError::BadParameter {
                place: "hex::Material",
                name: "E",
                value: self.e,
                allowed: "> 0 Pa",
            });
        }
        if !(self.nu > -1.0 && self.nu < 0.5) {
            return Err(FeError::BadParameter {
                place: "hex::Material",
                name: "nu",
                value: self.nu,
                allowed: "(-1, 0.5)",
            });
        }
        if !(self.rho > 0.0 && self.rho.is_finite()) {
            return Err(FeError::BadParameter {
                place: "hex::Material",
                name: "rho",
                value: self.rho,
                allowed: "> 0 kg/m3",
            });
        }
        Ok(())
    }

    /// Shear modulus, Pa.
    pub fn g(&self) -> f64 {
        self.e / (2.0 * (1.0 + self.nu))
    }

    /// Elasticity matrix for strains [εxx, εyy, εzz, γxy, γyz, γzx].
    pub fn d_matrix(&self) -> [[f64; 6]; 6] {
        let l = self.e * self.nu / ((1.0 + self.nu) * (1.0 - 2.0 * self.nu));
        let g = self.g();
        let mut d = [[0.0; 6]; 6];
        for i in 0..3 {
            for j in 0..3 {
                d[i][j] = l;
            }
            d[i][i] = l + 2.0 * g;
            d[i + 3][i + 3] = g;
        }
        d
    }
}

/// Element formulation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HexKind {
    /// Plain trilinear displacement element (locks in bending).
    Standard,
    /// With Wilson–Taylor incompatible modes (C3D8I-like).
    Incompatible,
}

const SIGNS: [[f64; 3]; 8] = [
    [-1.0, -1.0, -1.0],
    [1.0, -1.0, -1.0],
    [1.0, 1.0, -1.0],
    [-1.0, 1.0, -1.0],
    [-1.0, -1.0, 1.0],
    [1.0, -1.0, 1.0],
    [1.0, 1.0, 1.0],
    [-1.0, 1.0, 1.0],
];
const G2: f64 = 0.577_350_269_189_625_8;

/// Signed Jacobian determinant of the trilinear map at the element centre (orientation check
/// of a hexahedron's node order: positive for the node order of [`SIGNS`]).
pub(crate) fn centre_jacobian_det(x: &[[f64; 3]; 8]) -> f64 {
    let mut j = [[0.0; 3]; 3];
    for (k, sk) in SIGNS.iter().enumerate() {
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

fn shape(p: [f64; 3]) -> ([f64; 8], [[f64; 8]; 3]) {
    let mut n = [0.0; 8];
    let mut d = [[0.0; 8]; 3];
    for (k, s) in SIGNS.iter().enumerate() {
        let f = [1.0 + s[0] * p[0], 1.0 + s[1] * p[1], 1.0 + s[2] * p[2]];
        n[k] = 0.125 * f[0] * f[1] * f[2];
        d[0][k] = 0.125 * s[0] * f[1] * f[2];
        d[1][k] = 0.125 * s[1] * f[0] * f[2];
        d[2][k] = 0.125 * s[2] * f[0] * f[1];
    }
    (n, d)
}

/// Jacobian J[r][c] = ∂x_c/∂ξ_r, its determinant and inverse.
fn jacobian(x: &[[f64; 3]; 8], d: &[[f64; 8]; 3]) -> ([[f64; 3]; 3], f64, [[f64; 3]; 3]) {
    let mut j = [[0.0; 3]; 3];
    for r in 0..3 {
        for (k, xk) in x.iter().enumerate() {
            for c in 0..3 {
                j[r][c] += d[r][k] * xk[c];
            }
        }
    }
    let det = j[0][0] * (j[1][1] * j[2][2] - j[1][2] * j[2][1])
        - j[0][1] * (j[1][0] * j[2][2] - j[1][2] * j[2][0])
        + j[0][2] * (j[1][0] * j[2][1] - j[1][1] * j[2][0]);
    let mut inv = [[0.0; 3]; 3];
    for r in 0..3 {
        for c in 0..3 {
            let (r1, r2) = ((c + 1) % 3, (c + 2) % 3);
            let (c1, c2) = ((r + 1) % 3, (r + 2) % 3);
            inv[r][c] = (j[r1][c1] * j[r2][c2] - j[r1][c2] * j[r2][c1]) / det;
        }
    }
    (j, det, inv)
}

/// Strain rows for one "node" with gradient g = ∂N/∂x: returns the 6 × 3 block.
fn b_block(g: [f64; 3]) -> [[f64; 3]; 6] {
    [
        [g[0], 0.0, 0.0],
        [0.0, g[1], 0.0],
        [0.0, 0.0, g[2]],
        [g[1], g[0], 0.0],
        [0.0, g[2], g[1]],
        [g[2], 0.0, g[0]],
    ]
}

fn gauss_points() -> impl Iterator<Item = [f64; 3]> {
    (0..8).map(|k| [SIGNS[k][0] * G2, SIGNS[k][1] * G2, SIGNS[k][2] * G2])
}

/// Element stiffness (N/m) of a hexahedron with corner coordinates `x` (m).
pub fn stiffness(x: &[[f64; 3]; 8], mat: &Material, kind: HexKind) -> Result<Box<Mat24>, FeError> {
    mat.validate()?;
    let dm = mat.d_matrix();
    let (_, d0) = shape([0.0; 3]);
    let (_, det0, inv0) = jacobian(x, &d0);
    let mut kcc = Box::new([[0.0; 24]; 24]);
    let mut kci = [[0.0; 9]; 24];
    let mut kii = [[0.0; 9]; 9];
    for p in gauss_points() {
        let (_, d) = shape(p);
        let (_, det, inv) = jacobian(x, &d);
        if det <= 0.0 || !det.is_finite() {
            return Err(FeError::BadJacobian {
                element: 0,
                det_j: det,
            });
        }
        // B: 6 × 24 compatible, G: 6 × 9 incompatible.
        let mut b = [[0.0; 24]; 6];
        for k in 0..8 {
            let g = [
                inv[0][0] * d[0][k] + inv[0][1] * d[1][k] + inv[0][2] * d[2][k],
                inv[1][0] * d[0][k] + inv[1][1] * d[1][k] + inv[1][2] * d[2][k],
                inv[2][0] * d[0][k] + inv[2][1] * d[1][k] + inv[2][2] * d[2][k],
            ];
            let blk = b_block(g);
            for r in 0..6 {
                for c in 0..3 {
                    b[r][3 * k + c] = blk[r][c];
                }
            }
        }
        let mut gi = [[0.0; 9]; 6];
        for m in 0..3 {
            // ∂(1 − ξ_m²)/∂x_c = inv0[c][m]·(−2ξ_m), scaled by det0/det.
            let s = -2.0 * p[m] * det0 / det;
            let g = [inv0[0][m] * s, inv0[1][m] * s, inv0[2][m] * s];
            let blk = b_block(g);
            for r in 0..6 {
                for c in 0..3 {
                    gi[r][3 * m + c] = blk[r][c];
                }
            }
        }
        let w = det;
        // DB and DG
        let mut db = [[0.0; 24]; 6];
        let mut dg = [[0.0; 9]; 6];
        for r in 0..6 {
            for s in 0..6 {
                if dm[r][s] == 0.0 {
                    continue;
                }
                for c in 0..24 {
                    db[r][c] += dm[r][s] * b[s][c];
                }
                for c in 0..9 {
                    dg[r][c] += dm[r][s] * gi[s][c];
                }
            }
        }
        for a in 0..24 {
            for r in 0..6 {
                let bra = b[r][a] * w;
                if bra == 0.0 {
                    continue;
                }
                for c in 0..24 {
                    kcc[a][c] += bra * db[r][c];
                }
                for c in 0..9 {
                    kci[a][c] += bra * dg[r][c];
                }
            }
        }
        for a in 0..9 {
            for r in 0..6 {
                let gra = gi[r][a] * w;
                for c in 0..9 {
                    kii[a][c] += gra * dg[r][c];
                }
            }
        }
    }
    if kind == HexKind::Standard {
        return Ok(kcc);
    }
    // K = Kcc − Kci Kii⁻¹ Kic via Cholesky of Kii.
    let l = cholesky9(&kii).ok_or(FeError::NotPositiveDefinite {
        place: "hex::stiffness",
        what: "incompatible-mode block",
    })?;
    // Y = L⁻¹ Kicᵀ rows: for each compatible dof a, y_a = L⁻¹ kci[a].
    let mut y = [[0.0; 9]; 24];
    for a in 0..24 {
        for i in 0..9 {
            let mut s = kci[a][i];
            for k in 0..i {
                s -= l[i][k] * y[a][k];
            }
            y[a][i] = s / l[i][i];
        }
    }
    for a in 0..24 {
        for c in 0..24 {
            let mut s = 0.0;
            for i in 0..9 {
                s += y[a][i] * y[c][i];
            }
            kcc[a][c] -= s;
        }
    }
    Ok(kcc)
}

fn cholesky9(a: &[[f64; 9]; 9]) -> Option<[[f64; 9]; 9]> {
    let mut l = [[0.0; 9]; 9];
    for i in 0..9 {
        for j in 0..=i {
            let mut s = a[i][j];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            if i == j {
                if s <= 0.0 {
                    return None;
                }
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    Some(l)
}

/// Consistent element mass (kg) of a hexahedron of density `rho`.
pub fn mass(x: &[[f64; 3]; 8], rho: f64) -> Result<Box<Mat24>, FeError> {
    if !(rho > 0.0 && rho.is_finite()) {
        return Err(FeError::BadParameter {
            place: "hex::mass",
            name: "rho",
            value: rho,
            allowed: "> 0 kg/m3",
        });
    }
    let mut m = Box::new([[0.0; 24]; 24]);
    for p in gauss_points() {
        let (n, d) = shape(p);
        let (_, det, _) = jacobian(x, &d);
        if det <= 0.0 || !det.is_finite() {
            return Err(FeError::BadJacobian {
                element: 0,
                det_j: det,
            });
        }
        for a in 0..8 {
            for b in 0..8 {
                let v = rho * n[a] * n[b] * det;
                for c in 0..3 {
                    m[3 * a + c][3 * b + c] += v;
                }
            }
        }
    }
    Ok(m)
}

/// Element volume, m³.
pub fn volume(x: &[[f64; 3]; 8]) -> f64 {
    gauss_points()
        .map(|p| {
            let (_, d) = shape(p);
            jacobian(x, &d).1
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_cube() -> [[f64; 3]; 8] {
        let mut x = [[0.0; 3]; 8];
        for k in 0..8 {
            for c in 0..3 {
                x[k][c] = 0.5 * (SIGNS[k][c] + 1.0);
            }
        }
        x
    }

    #[test]
    fn mass_sums_to_rho_times_volume() {
        let mut x = unit_cube();
        x[6] = [1.2, 1.1, 1.3];
        let m = mass(&x, 7850.0).unwrap();
        let total: f64 = (0..24)
            .step_by(3)
            .flat_map(|a| (0..24).step_by(3).map(move |b| (a, b)))
            .map(|(a, b)| m[a][b])
            .sum();
        assert!((total - 7850.0 * volume(&x)).abs() < 1e-9 * total);
    }

    #[test]
    fn inverted_element_is_rejected() {
        let mut x = unit_cube();
        x.swap(0, 4);
        x.swap(1, 5);
        x.swap(2, 6);
        x.swap(3, 7);
        assert!(matches!(
            stiffness(&x, &Material::STEEL, HexKind::Incompatible),
            Err(FeError::BadJacobian { .. })
        ));
    }
}
