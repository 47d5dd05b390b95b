//! Wheelset tests: the LM outline against its key dimensions, tread geometry and surface
//! points, mesh mass and inertia against the revolved geometry, the suspension, option
//! checks, free–free modes against published ranges.

use super::*;
use crate::fe::assemble::{from_triplets, mul_vec};
use crate::fe::reference::{lanczos, LanczosOptions};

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
            (quad(&m, &all) - w.solid_mass() - w.lumped_mass_kg - v.sprung_mass_per_wheelset_kg)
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
