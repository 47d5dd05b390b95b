//! fe: CHN60 section properties against the published 60 kg/m figures; the hexahedron's rigid
//! modes, patch test and pure bending; symmetric eigen-solvers against each other and against
//! Timoshenko / Saint-Venant closed forms for prismatic bars; the state-space solver against
//! the Hoffmann 2-DOF friction model's closed form.

use corrmon::fe::assemble::{
    assemble, dof, extrude, to_dense, uniform_layers, Reduction, SolidMesh,
};
use corrmon::fe::eigen::Modes;
use corrmon::fe::hex::{self, HexKind, Material};
use corrmon::fe::reference::{dense_symmetric, lanczos, state_space_modes, LanczosOptions};
use corrmon::fe::section::{chn60_mesh, rectangle_mesh, Region, SectionMesh, SectionProperties};
use faer::linalg::solvers::Solve;
use faer::{Mat, Side};
use std::f64::consts::PI;

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

// ---------------------------------------------------------------- section

#[test]
fn chn60_section_properties_match_published_values() {
    // Published (GB/T 2585 table): 60.64 kg/m, A 77.45 cm², I 3217 / 524 cm⁴, centroid 81 mm.
    for r in [1, 2] {
        let m = chn60_mesh(r).unwrap();
        let p = m.properties();
        eprintln!(
            "CHN60 refine {r}: {} quads {} nodes, A {:.2} cm2 ({:.2} kg/m), yc {:.2} mm, Iv {:.1} cm4, Il {:.1} cm4",
            m.quads.len(),
            m.nodes.len(),
            p.area * 1e4,
            p.mass_per_metre(7850.0),
            p.centroid[1] * 1e3,
            p.i_vertical * 1e8,
            p.i_lateral * 1e8
        );
        assert!(rel(p.mass_per_metre(7850.0), 60.64) < 0.02);
        assert!(rel(p.area, 77.45e-4) < 0.02);
        assert!(rel(p.i_vertical, 3217e-8) < 0.02);
        assert!(rel(p.i_lateral, 524e-8) < 0.02);
        assert!(rel(p.centroid[1], 0.081) < 0.02);
        assert!(
            p.centroid[0].abs() < 1e-12 && p.i_xy.abs() < 1e-15,
            "section must be symmetric"
        );
        for reg in [Region::Head, Region::Web, Region::Foot] {
            assert!(m.region.contains(&reg));
        }
    }
}

#[test]
fn prandtl_torsion_constant_converges_to_saint_venant_for_a_rectangle() {
    let (a, b) = (0.06, 0.04);
    let exact = saint_venant_j(a, b);
    let mut last = 0.0;
    for n in [4, 8, 16] {
        let j = rectangle_mesh(b, a, 2 * n, 3 * n)
            .unwrap()
            .torsion_constant()
            .unwrap();
        assert!(
            j < exact && j > last,
            "FE Prandtl J must rise monotonically toward the exact value"
        );
        last = j;
    }
    assert!(rel(last, exact) < 0.005, "{last} vs {exact}");
}

#[test]
fn chn60_torsion_constant_in_published_range() {
    let j2 = chn60_mesh(2).unwrap().torsion_constant().unwrap();
    let j3 = chn60_mesh(3).unwrap().torsion_constant().unwrap();
    eprintln!(
        "CHN60 J: refine 2 {:.1} cm4, refine 3 {:.1} cm4",
        j2 * 1e8,
        j3 * 1e8
    );
    assert!(j3 > j2);
    assert!((215e-8..=230e-8).contains(&j3), "J = {} cm4", j3 * 1e8);
}

/// Saint-Venant torsion constant of an a × b rectangle (a ≥ b), series solution.
fn saint_venant_j(a: f64, b: f64) -> f64 {
    let s: f64 = (0..200)
        .map(|k| (2 * k + 1) as f64)
        .map(|n| (n * PI * a / (2.0 * b)).tanh() / n.powi(5))
        .sum();
    a * b.powi(3) * (1.0 / 3.0 - 64.0 / PI.powi(5) * (b / a) * s)
}

// ---------------------------------------------------------------- element

fn distorted_hex() -> [[f64; 3]; 8] {
    [
        [0.0, 0.0, 0.0],
        [1.1, 0.1, -0.05],
        [1.2, 0.9, 0.1],
        [-0.1, 1.0, 0.0],
        [0.05, -0.1, 1.0],
        [1.0, 0.0, 1.2],
        [1.3, 1.1, 0.9],
        [0.1, 0.95, 1.1],
    ]
}

#[test]
fn element_stiffness_has_exactly_six_rigid_body_modes() {
    for kind in [HexKind::Incompatible, HexKind::Standard] {
        let k = hex::stiffness(&distorted_hex(), &Material::STEEL, kind).unwrap();
        let km = Mat::<f64>::from_fn(24, 24, |i, j| k[i][j]);
        let asym = (0..24)
            .flat_map(|i| (0..24).map(move |j| (i, j)))
            .map(|(i, j)| (k[i][j] - k[j][i]).abs())
            .fold(0.0, f64::max);
        let ev = km.self_adjoint_eigenvalues(Side::Lower).unwrap();
        let max = ev[23];
        assert!(asym < 1e-9 * max);
        for (i, e) in ev.iter().enumerate() {
            if i < 6 {
                assert!(e.abs() < 1e-10 * max, "mode {i}: {e}");
            } else {
                assert!(*e > 1e-4 * max, "spurious zero-energy mode {i}: {e}");
            }
        }
    }
}

/// A 3 × 3 × 3 block of hexahedra on the unit cube with its interior nodes moved (fixed seed).
fn distorted_block() -> SolidMesh {
    let n = 3;
    let id = |i: usize, j: usize, k: usize| (k * (n + 1) + j) * (n + 1) + i;
    let mut nodes = vec![[0.0; 3]; (n + 1).pow(3)];
    let mut s: u64 = 12345;
    let mut rnd = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    for k in 0..=n {
        for j in 0..=n {
            for i in 0..=n {
                let mut p = [
                    i as f64 / n as f64,
                    j as f64 / n as f64,
                    k as f64 / n as f64,
                ];
                if (1..n).contains(&i) && (1..n).contains(&j) && (1..n).contains(&k) {
                    for c in p.iter_mut() {
                        *c += 0.25 / n as f64 * rnd();
                    }
                }
                nodes[id(i, j, k)] = p;
            }
        }
    }
    let mut hexes = Vec::new();
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                hexes.push([
                    id(i, j, k),
                    id(i + 1, j, k),
                    id(i + 1, j + 1, k),
                    id(i, j + 1, k),
                    id(i, j, k + 1),
                    id(i + 1, j, k + 1),
                    id(i + 1, j + 1, k + 1),
                    id(i, j + 1, k + 1),
                ]);
            }
        }
    }
    let region = vec![Region::Solid; hexes.len()];
    SolidMesh {
        nodes,
        hexes,
        region,
        layer_size: 0,
        layer_z: vec![],
        extruded_quads: None,
    }
}

/// Solves K u = f with u prescribed on `fixed` (values `u_fixed`), dense; returns full u.
fn solve_prescribed(k: &Mat<f64>, f: &[f64], fixed: &[usize], u_fixed: &[f64]) -> Vec<f64> {
    let n = k.nrows();
    let red = Reduction::new(n, fixed).unwrap();
    let mut u = vec![0.0; n];
    for (&d, &v) in fixed.iter().zip(u_fixed) {
        u[d] = v;
    }
    let nf = red.n_free();
    let kff = Mat::<f64>::from_fn(nf, nf, |i, j| k[(red.free[i], red.free[j])]);
    let rhs = Mat::<f64>::from_fn(nf, 1, |i, _| {
        let r = red.free[i];
        f[r] - fixed.iter().map(|&c| k[(r, c)] * u[c]).sum::<f64>()
    });
    let x = kff.llt(Side::Lower).unwrap().solve(&rhs);
    for i in 0..nf {
        u[red.free[i]] = x[(i, 0)];
    }
    u
}

#[test]
fn patch_test_reproduces_a_constant_strain_field_on_a_distorted_mesh() {
    let mesh = distorted_block();
    let (ks, _) = assemble(&mesh, &Material::STEEL, HexKind::Incompatible).unwrap();
    let k = to_dense(&ks);
    // u = A x + c, a general linear field (all six strain components non-zero).
    let a = [
        [1e-3, 2e-4, -3e-4],
        [5e-4, -7e-4, 1e-4],
        [-2e-4, 3e-4, 4e-4],
    ];
    let c = [1e-3, -2e-3, 5e-4];
    let exact = |p: [f64; 3], comp: usize| c[comp] + (0..3).map(|j| a[comp][j] * p[j]).sum::<f64>();
    let on_boundary = |p: [f64; 3]| {
        p.iter()
            .any(|&x| x.abs() < 1e-12 || (x - 1.0).abs() < 1e-12)
    };
    let (mut fixed, mut vals) = (Vec::new(), Vec::new());
    let mut interior = 0;
    for (i, p) in mesh.nodes.iter().enumerate() {
        if on_boundary(*p) {
            for comp in 0..3 {
                fixed.push(dof(i, comp));
                vals.push(exact(*p, comp));
            }
        } else {
            interior += 1;
        }
    }
    assert_eq!(interior, 8);
    let u = solve_prescribed(&k, &vec![0.0; mesh.n_dof()], &fixed, &vals);
    let mut worst: f64 = 0.0;
    for (i, p) in mesh.nodes.iter().enumerate() {
        for comp in 0..3 {
            worst = worst.max((u[dof(i, comp)] - exact(*p, comp)).abs());
        }
    }
    assert!(
        worst < 1e-12,
        "patch test error {worst:e} m (field amplitude ~1e-3 m)"
    );
}

/// Bar of b × h, length l along z with ne elements, 1 element through the depth and width;
/// pure moment by consistent end loads; root prescribed to the exact 3-D solution.
fn pure_bending_error(kind: HexKind) -> (f64, f64) {
    let (b, h, l, ne) = (0.05, 0.1, 1.0, 10);
    let mat = Material::STEEL;
    let sec = rectangle_mesh(b, h, 1, 1).unwrap();
    let mesh = extrude(&sec, &uniform_layers(l, ne).unwrap()).unwrap();
    let (ks, _) = assemble(&mesh, &mat, kind).unwrap();
    let k = to_dense(&ks);
    let i = b * h.powi(3) / 12.0;
    let mm = 1.0e4; // N·m, bending about x: σzz = −M y / I
    let ei = mat.e * i;
    // Exact: w = −M z y/(EI), v = M/(2EI)(z² + ν(y² − x²)), u = ν M x y/(EI).
    let exact = |p: [f64; 3]| {
        let (x, y, z) = (p[0], p[1], p[2]);
        [
            mat.nu * mm * x * y / ei,
            mm / (2.0 * ei) * (z * z + mat.nu * (y * y - x * x)),
            -mm * z * y / ei,
        ]
    };
    let mut f = vec![0.0; mesh.n_dof()];
    let sigma0 = mm * (h / 2.0) / i; // |σzz| at y = ±h/2
    for nd in mesh.layer_nodes(ne) {
        let y = mesh.nodes[nd][1];
        // consistent load of the linear traction over a bilinear face: ±σ0·b·h/12 per node
        f[dof(nd, 2)] = -y.signum() * sigma0 * b * h / 12.0;
    }
    let (mut fixed, mut vals) = (Vec::new(), Vec::new());
    for nd in mesh.layer_nodes(0) {
        for (c, v) in exact(mesh.nodes[nd]).into_iter().enumerate() {
            fixed.push(dof(nd, c));
            vals.push(v);
        }
    }
    let u = solve_prescribed(&k, &f, &fixed, &vals);
    let tip = mm * l * l / (2.0 * ei);
    let mut worst: f64 = 0.0;
    for (nd, p) in mesh.nodes.iter().enumerate() {
        let e = exact(*p);
        for c in 0..3 {
            worst = worst.max((u[dof(nd, c)] - e[c]).abs());
        }
    }
    let tip_fe = mesh.layer_nodes(ne).map(|nd| u[dof(nd, 1)]).sum::<f64>() / 4.0
        - mat.nu * mm / (2.0 * ei) * (h * h - b * b) / 4.0;
    (worst / tip, tip_fe / tip)
}

#[test]
fn incompatible_modes_are_exact_in_pure_bending_with_one_element_through_the_depth() {
    let (err, ratio) = pure_bending_error(HexKind::Incompatible);
    eprintln!("pure bending, incompatible: max nodal error / tip deflection {err:.2e}, tip ratio {ratio:.12}");
    assert!(err < 1e-8);
    // The plain trilinear element locks: far too stiff on the same mesh.
    let (_, ratio_std) = pure_bending_error(HexKind::Standard);
    eprintln!("pure bending, standard trilinear: tip ratio {ratio_std:.4}");
    assert!(ratio_std < 0.9);
}

// ---------------------------------------------------------------- eigen-solvers

/// Fork supports at both ends (u_x = u_y = 0 on the end faces) plus u_z = 0 at one node.
fn fork_supported(mesh: &SolidMesh) -> Vec<usize> {
    let last = mesh.layer_z.len() - 1;
    let mut fixed = Vec::new();
    for layer in [0, last] {
        for nd in mesh.layer_nodes(layer) {
            fixed.push(dof(nd, 0));
            fixed.push(dof(nd, 1));
        }
    }
    fixed.push(dof(mesh.layer_nodes(last / 2).start, 2));
    fixed
}

/// Effective-mass fractions of each mode for x translation, y translation and rotation about z
/// through (xc, yc); returns per mode [fx, fy, frot].
fn participation(
    mesh: &SolidMesh,
    m: &faer::sparse::SparseColMat<usize, f64>,
    red: &Reduction,
    modes: &Modes,
    c: [f64; 2],
) -> Vec<[f64; 3]> {
    let n = mesh.n_dof();
    let mut r = vec![vec![0.0; n]; 3];
    for (i, p) in mesh.nodes.iter().enumerate() {
        r[0][dof(i, 0)] = 1.0;
        r[1][dof(i, 1)] = 1.0;
        r[2][dof(i, 0)] = -(p[1] - c[1]);
        r[2][dof(i, 1)] = p[0] - c[0];
    }
    let mr: Vec<Vec<f64>> = r
        .iter()
        .map(|v| {
            let mut y = vec![0.0; n];
            corrmon::fe::assemble::mul_vec(m, v, &mut y);
            y
        })
        .collect();
    let norms: Vec<f64> = (0..3)
        .map(|d| r[d].iter().zip(&mr[d]).map(|(a, b)| a * b).sum::<f64>())
        .collect();
    (0..modes.omega2.len())
        .map(|k| {
            let phi = red.expand(
                &(0..red.n_free())
                    .map(|i| modes.shapes[(i, k)])
                    .collect::<Vec<_>>(),
            );
            std::array::from_fn(|d| {
                phi.iter()
                    .zip(&mr[d])
                    .map(|(a, b)| a * b)
                    .sum::<f64>()
                    .powi(2)
                    / norms[d]
            })
        })
        .collect()
}

/// Lowest frequency among modes whose dominant participation is `d` (0 x, 1 y, 2 rotation).
fn first_with(part: &[[f64; 3]], f: &[f64], d: usize) -> f64 {
    part.iter()
        .zip(f)
        .find(|(p, _)| p[d] > 0.3 && (0..3).all(|e| p[d] >= p[e]))
        .map(|(_, f)| *f)
        .unwrap_or(f64::NAN)
}

/// First simply supported Timoshenko bending frequency (Hz).
fn timoshenko_ss(mat: &Material, a: f64, i: f64, kappa: f64, l: f64) -> f64 {
    let k = PI / l;
    let (ra, ri, kga, ei) = (mat.rho * a, mat.rho * i, kappa * mat.g() * a, mat.e * i);
    let a2 = ra * ri;
    let a1 = -(ra * (ei * k * k + kga) + ri * kga * k * k);
    let a0 = kga * ei * k.powi(4);
    let x = (-a1 - (a1 * a1 - 4.0 * a2 * a0).sqrt()) / (2.0 * a2);
    x.sqrt() / (2.0 * PI)
}

#[test]
fn lanczos_matches_dense_generalized_solver() {
    let sec = rectangle_mesh(0.04, 0.06, 2, 3).unwrap();
    let mesh = extrude(&sec, &uniform_layers(0.6, 6).unwrap()).unwrap();
    let (k, m) = assemble(&mesh, &Material::STEEL, HexKind::Incompatible).unwrap();
    let red = Reduction::new(mesh.n_dof(), &fork_supported(&mesh)).unwrap();
    let (kr, mr) = (red.reduce(&k).unwrap(), red.reduce(&m).unwrap());
    let dense = dense_symmetric(to_dense(&kr).as_ref(), to_dense(&mr).as_ref(), 10, -1.0).unwrap();
    let sparse = lanczos(&kr, &mr, 10, LanczosOptions::default()).unwrap();
    let worst = dense
        .omega2
        .iter()
        .zip(&sparse.omega2)
        .map(|(a, b)| rel(*b, *a))
        .fold(0.0, f64::max);
    eprintln!(
        "dense vs Lanczos, 10 modes of {} DOF: worst relative difference {worst:e}",
        kr.nrows()
    );
    for (a, b) in dense.omega2.iter().zip(&sparse.omega2) {
        assert!(rel(*b, *a) < 1e-9, "{b} vs {a}");
    }
    // M-orthonormal shapes and K φ = ω² M φ.
    let md = to_dense(&mr);
    let kd = to_dense(&kr);
    for (j, md_) in (0..10).flat_map(|j| [(j, &dense), (j, &sparse)]) {
        let phi = md_.shapes.col(j);
        let mphi = &md * phi;
        let kphi = &kd * phi;
        let norm: f64 = (0..phi.nrows()).map(|i| phi[i] * mphi[i]).sum();
        assert!((norm - 1.0).abs() < 1e-9);
        let res: f64 = (0..phi.nrows())
            .map(|i| (kphi[i] - sparse.omega2[j] * mphi[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        let scale: f64 = (0..phi.nrows())
            .map(|i| kphi[i].powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(res < 1e-7 * scale, "mode {j}: residual {res:e}");
    }
}

fn solve_bar(
    sec: &SectionMesh,
    l: f64,
    ne: usize,
    n_modes: usize,
) -> (Vec<f64>, Vec<[f64; 3]>, SectionProperties) {
    let props = sec.properties();
    let t0 = std::time::Instant::now();
    let mesh = extrude(sec, &uniform_layers(l, ne).unwrap()).unwrap();
    let (k, m) = assemble(&mesh, &Material::STEEL, HexKind::Incompatible).unwrap();
    let red = Reduction::new(mesh.n_dof(), &fork_supported(&mesh)).unwrap();
    let (kr, mr) = (red.reduce(&k).unwrap(), red.reduce(&m).unwrap());
    let t1 = std::time::Instant::now();
    let modes = lanczos(&kr, &mr, n_modes, LanczosOptions::default()).unwrap();
    let t2 = std::time::Instant::now();
    eprintln!(
        "bar: {} free DOF, assembly {:.2} s, Lanczos {} modes {:.2} s",
        red.n_free(),
        (t1 - t0).as_secs_f64(),
        n_modes,
        (t2 - t1).as_secs_f64()
    );
    let part = participation(&mesh, &m, &red, &modes, props.centroid);
    (modes.freq_hz(), part, props)
}

#[test]
fn solid_rectangular_bar_matches_timoshenko_and_saint_venant() {
    let (b, h, l) = (0.04, 0.06, 1.0);
    let mat = Material::STEEL;
    let sec = rectangle_mesh(b, h, 8, 12).unwrap();
    let (f, part, p) = solve_bar(&sec, l, 20, 12);
    let kappa = 10.0 * (1.0 + mat.nu) / (12.0 + 11.0 * mat.nu); // Cowper, rectangle
    let fv = timoshenko_ss(&mat, p.area, p.i_vertical, kappa, l);
    let fl = timoshenko_ss(&mat, p.area, p.i_lateral, kappa, l);
    let ft = 1.0 / (2.0 * l) * (mat.g() * saint_venant_j(h, b) / (mat.rho * p.i_polar())).sqrt();
    let (gv, gl, gt) = (
        first_with(&part, &f, 1),
        first_with(&part, &f, 0),
        first_with(&part, &f, 2),
    );
    eprintln!("rect bar: vertical {gv:.2} vs {fv:.2} Hz, lateral {gl:.2} vs {fl:.2} Hz, torsion {gt:.2} vs {ft:.2} Hz");
    eprintln!("rect bar modes: {f:?}");
    assert!(rel(gv, fv) < 0.01);
    assert!(rel(gl, fl) < 0.01);
    assert!(rel(gt, ft) < 0.01);
}

#[test]
fn chn60_bar_simply_supported_matches_timoshenko() {
    let mat = Material::STEEL;
    let l = 2.5;
    let sec = chn60_mesh(1).unwrap();
    let (f, part, p) = solve_bar(&sec, l, 25, 6);
    let fv = timoshenko_ss(&mat, p.area, p.i_vertical, 0.4, l);
    let fl = timoshenko_ss(&mat, p.area, p.i_lateral, 0.5, l);
    let (gv, gl) = (first_with(&part, &f, 1), first_with(&part, &f, 0));
    eprintln!("CHN60 2.5 m: vertical {gv:.2} vs Timoshenko {fv:.2} Hz, lateral {gl:.2} vs {fl:.2} Hz; modes {f:?}");
    eprintln!("participations {part:?}");
    assert!(rel(gv, fv) < 0.01);
    assert!(rel(gl, fl) < 0.01);
}

#[test]
fn hoffmann_two_dof_friction_model_matches_closed_form() {
    // M = I, C = 0, K = [[a, b], [c, d]]: λ² = −μ with μ the eigenvalues of K,
    // μ = (a + d)/2 ± √((a − d)²/4 + bc); unstable exactly when (a − d)² + 4bc < 0.
    let cases = [
        (4.0e6, 1.0e6, 0.5e6, 2.0e6),
        (4.0e6, 1.0e6, -0.5e6, 2.0e6),
        (4.0e6, 1.0e6, -1.5e6, 2.0e6),
        (3.0e6, 2.0e6, -2.0e6, 3.0e6),
        (3.0e6, 1.0e6, -2.0e6, 1.0e6),
    ];
    let id = Mat::<f64>::identity(2, 2);
    for (a, b, c, d) in cases {
        let k = Mat::<f64>::from_fn(2, 2, |i, j| [[a, b], [c, d]][i][j]);
        let modes = state_space_modes(id.as_ref(), None, k.as_ref(), a.sqrt()).unwrap();
        let disc = (a - d).powi(2) + 4.0 * b * c;
        let unstable = disc < 0.0;
        // closed form: λ = ±i√μ with μ complex in general
        let mut expect: Vec<(f64, f64)> = Vec::new();
        for s in [1.0, -1.0] {
            let (mr, mi) = if disc >= 0.0 {
                ((a + d) / 2.0 + s * disc.sqrt() / 2.0, 0.0)
            } else {
                ((a + d) / 2.0, s * (-disc).sqrt() / 2.0)
            };
            // √(−μ) = i√μ; principal root of μ = mr + i mi
            let r = (mr * mr + mi * mi).sqrt();
            let (sr, si) = (
                ((r + mr) / 2.0).sqrt(),
                mi.signum() * ((r - mr) / 2.0).sqrt(),
            );
            for sign in [1.0, -1.0] {
                let (lr, li) = (-si * sign, sr * sign); // i·(sr + i si)
                if li > 0.0 {
                    expect.push((lr, li));
                }
            }
        }
        assert_eq!(modes.len(), 2, "case {a} {b} {c} {d}");
        assert_eq!(expect.len(), 2);
        for (er, ei) in &expect {
            let scale = (er * er + ei * ei).sqrt();
            let hit = modes
                .iter()
                .any(|md| (md.re - er).abs() < 1e-9 * scale && (md.im - ei).abs() < 1e-9 * scale);
            assert!(hit, "closed form {er} + {ei}i not among {modes:?}");
        }
        assert_eq!(
            modes.iter().any(|m| m.unstable),
            unstable,
            "case {a} {b} {c} {d}: disc {disc}"
        );
        if !unstable {
            assert!(modes.iter().all(|m| m.zeta.abs() < 1e-9));
        }
    }
}
