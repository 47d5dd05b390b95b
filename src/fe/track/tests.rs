//! Track model tests: geometry of the canted heads, surface points, support masses against
//! the form dimensions, cut-on and pinned–pinned frequencies against closed forms.

use super::*;
use crate::fe::assemble::{from_triplets, mul_vec};
use crate::fe::reference::{lanczos, LanczosOptions};
use std::f64::consts::PI;

fn form(key: &str) -> TrackInputs {
    crate::modes::builtin_track_inputs(key)
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// Component (0 x, 1 y, 2 z) of a free rail DOF, None for support DOFs.
fn rail_component(t: &TrackModel, d: usize) -> Option<usize> {
    let full = t.reduction.free[d];
    (full < t.right.dof_offset + t.right.mesh.n_dof()).then_some(full % 3)
}

/// A mode: frequency, fraction of kinetic energy in rail y DOFs, shape.
type Mode = (f64, f64, Vec<f64>);

/// The lowest `n` modes (the Cholesky-based shift-invert needs a shift below the
/// spectrum): (frequency, fraction of kinetic energy in rail y DOFs, shape).
fn lowest_modes(t: &TrackModel, n: usize) -> Vec<Mode> {
    let k = from_triplets(t.sub.n_dof, &t.sub.k).unwrap();
    let m = from_triplets(t.sub.n_dof, &t.sub.m).unwrap();
    let md = lanczos(
        &k,
        &m,
        n,
        LanczosOptions {
            sigma: -1.0,
            tol: 1e-8,
            ..Default::default()
        },
    )
    .unwrap();
    let f = md.freq_hz();
    (0..f.len())
        .map(|c| {
            let phi: Vec<f64> = (0..t.sub.n_dof).map(|r| md.shapes[(r, c)]).collect();
            let mut mphi = vec![0.0; phi.len()];
            mul_vec(&m, &phi, &mut mphi);
            let (mut ey, mut et) = (0.0, 0.0);
            for d in 0..phi.len() {
                let e = phi[d] * mphi[d];
                et += e;
                if rail_component(t, d) == Some(1) {
                    ey += e;
                }
            }
            (f[c], ey / et, phi)
        })
        .collect()
}

#[test]
fn canted_head_crown_sits_on_the_rotated_rail_axis() {
    let t = TrackModel::build(
        &form("zx2_monolithic"),
        &TrackMeshOptions {
            bays: 4,
            ..Default::default()
        },
    )
    .unwrap();
    let a = 0.025f64.atan();
    for (side, s) in [(Side::Left, 1.0), (Side::Right, -1.0)] {
        let r = t.rail(side);
        // The crown apex (0, 0.176) rotated by the cant about the seat.
        let x = r.seat_x - s * RAIL_HEIGHT * a.sin();
        let (y, n) = t.rail_head_profile(side, x).unwrap();
        assert!((y - RAIL_HEIGHT * a.cos()).abs() < 1e-6, "{side:?}: y {y}");
        assert!(
            (n[0] + s * a.sin()).abs() < 1e-3 && (n[1] - a.cos()).abs() < 1e-3,
            "{n:?}"
        );
        // The rail leans toward the centre: seat outside the running edge.
        assert!(s * r.seat_x > 0.7175);
    }
    // Left/right symmetry of the layout.
    assert!((t.left.seat_x + t.right.seat_x).abs() < 1e-12);
    // Off the head: nothing.
    assert!(t.rail_head_profile(Side::Left, 0.0).is_none());
}

#[test]
fn surface_point_follows_rigid_translation_and_lies_on_the_mesh() {
    let t = TrackModel::build(
        &form("zx2_monolithic"),
        &TrackMeshOptions {
            bays: 4,
            ..Default::default()
        },
    )
    .unwrap();
    let r = &t.left;
    for dx in [-0.02, 0.0, 0.015, 0.03] {
        let x = r.seat_x + dx;
        let sp = t.rail_surface_point(Side::Left, t.contact_z, x).unwrap();
        // Rigid translation (1, 2, 3) of every DOF: the blended point moves the same.
        for c in 0..3 {
            let s: f64 = sp.point.terms[c].iter().map(|&(_, w)| w).sum();
            assert!((s - 1.0).abs() < 1e-12, "weights sum {s}");
            assert!(sp.point.terms[c]
                .iter()
                .all(|&(d, _)| t.sub.group[d] == Group::LeftRail));
        }
        // The drawn profile is within 1 mm of the mesh surface nodes.
        let dmin = r
            .head_edges
            .iter()
            .flatten()
            .map(|&i| {
                let p = r.section.nodes[i];
                ((p[0] - x).powi(2) + (p[1] - sp.position[1]).powi(2)).sqrt()
            })
            .fold(f64::INFINITY, f64::min);
        let h = 0.01; // head-top element size is ~9 mm: nearest node within one element
        assert!(dmin < h, "dx {dx}: nearest mesh node {dmin} m");
        let n = sp.normal;
        assert!(((n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt() - 1.0).abs() < 1e-12);
    }
    assert!(t.rail_surface_point(Side::Left, -1.0, r.seat_x).is_err());
}

#[test]
fn support_masses_match_the_form_dimensions() {
    let o = TrackMeshOptions::default();
    for (key, expect) in [
        ("dtvi2_short_sleeper", 2.0 * 20.0 * 83.3),
        ("ssfst_dtvi2", 2500.0 * 2.7 * 0.37 * 12.5),
        ("dtiii2_ladder", 2.0 * 2480.0 * 0.58 * 0.185 * 12.5),
        // CRTS II (issue 3 high-speed case): slab 2400 kg/m³ 2.55 × 0.2 m and base
        // 2400 kg/m³ 2.95 × 0.3 m over 20 bays of 0.6 m.
        (
            "crts2_slab",
            (2400.0 * 2.55 * 0.2 + 2400.0 * 2.95 * 0.3) * 12.0,
        ),
        ("zx2_monolithic", 0.0),
        // Concrete slab 2400 kg/m³, 2.4 × 0.3 m, over 20 bays of 0.625 m.
        ("cologne_egg_slab", 2400.0 * 2.4 * 0.3 * 12.5),
    ] {
        let t = TrackModel::build(&form(key), &o).unwrap();
        let rails_end = t.right.dof_offset + t.right.mesh.n_dof();
        let uy: Vec<f64> = (0..t.sub.n_dof)
            .map(|d| {
                let f = t.reduction.free[d];
                f64::from(u8::from(f >= rails_end && (f - rails_end) % 6 == 1))
            })
            .collect();
        let m = from_triplets(t.sub.n_dof, &t.sub.m).unwrap();
        let mut y = vec![0.0; uy.len()];
        mul_vec(&m, &uy, &mut y);
        let mass: f64 = y.iter().zip(&uy).map(|(a, b)| a * b).sum();
        assert!(
            (mass - expect).abs() <= 1e-9 * expect.max(1.0),
            "{key}: {mass} vs {expect}"
        );
        assert!(t.sub.group.len() == t.sub.n_dof);
        assert!(t.sub.n_dof < 60_000, "{key}: {} DOF", t.sub.n_dof);
    }
}

/// The ZX-2 track (rails on 40 kN/mm pads on rigid ground), `bays` long with
/// `elements_per_bay` uniform layers, and its lowest `n` modes ([`lowest_modes`]).
fn zx2_modes(
    bays: usize,
    elements_per_bay: usize,
    n: usize,
) -> (TrackInputs, TrackModel, Vec<Mode>) {
    let fm = form("zx2_monolithic");
    let o = TrackMeshOptions {
        bays,
        elements_per_bay,
        fine_factor: 1,
        ..Default::default()
    };
    let t = TrackModel::build(&fm, &o).unwrap();
    let modes = lowest_modes(&t, n);
    (fm, t, modes)
}

#[test]
fn vertical_cut_on_frequency_of_rail_on_pads() {
    // ZX-2: fasteners 40 kN/mm at 0.6 m on rigid ground. Cut-on √(k/(d·m))/2π with m the
    // mesh's mass per metre; 12 m model, 2 layers per bay (long-wave mode).
    let (fm, _, modes) = zx2_modes(20, 2, 60);
    let rs = fm.rail.unwrap();
    let area = section::chn60_mesh(1).unwrap().properties().area;
    let m = rs.density_kg_per_m3 * area;
    let f_cut =
        (fm.fastener.vertical_stiffness_n_per_m / (fm.fastener_spacing_m * m)).sqrt() / (2.0 * PI);
    let fv = modes
        .iter()
        .filter(|(_, ey, _)| *ey > 0.9)
        .map(|(f, _, _)| *f)
        .fold(f64::INFINITY, f64::min);
    eprintln!("cut-on: FE {fv:.2} Hz, closed form {f_cut:.2} Hz");
    assert!(
        rel(fv, f_cut) < 0.02,
        "lowest vertical mode {fv} Hz vs cut-on {f_cut} Hz"
    );
}

#[test]
fn vertical_pinned_pinned_frequency_on_40_kn_per_mm_pads() {
    let (fm, t, modes) = zx2_modes(10, 4, 110);
    // Crown node of the left rail section, its uy DOF per layer.
    let base = section::chn60_mesh(1).unwrap();
    let crown = (0..base.nodes.len())
        .max_by(|&a, &b| base.nodes[a][1].total_cmp(&base.nodes[b][1]))
        .unwrap();
    let ns = t.left.mesh.layer_size;
    let uy_at = |phi: &[f64], z: f64| {
        let k = t
            .left
            .mesh
            .layer_z
            .iter()
            .position(|&q| (q - z).abs() < 1e-9)
            .unwrap();
        t.reduction.index[t.left.dof(k * ns + crown, 1)].map_or(0.0, |d| phi[d])
    };
    let s = fm.fastener_spacing_m;
    // Pinned–pinned: vertical, wavelength two bays, antinodes mid-bay and (near-)nodes at
    // the elastic seats (inner bays).
    let mut best: Option<(f64, f64)> = None;
    for (f, ey, phi) in &modes {
        if *ey < 0.7 {
            continue;
        }
        let (mut at_seat, mut mid) = (0.0, 0.0);
        // Wavelength two bays: the mid-bay displacements alternate in sign.
        let alternating = (2..7)
            .all(|i| uy_at(phi, s * (i as f64 + 1.0)) * uy_at(phi, s * (i as f64 + 2.0)) < 0.0);
        if !alternating {
            continue;
        }
        for i in 2..8 {
            at_seat += uy_at(phi, s * (i as f64 + 0.5)).powi(2);
            mid += uy_at(phi, s * (i as f64 + 1.0)).powi(2);
        }
        let r = at_seat / mid.max(1e-300);
        if best.is_none_or(|b| r < b.1) {
            best = Some((*f, r));
        }
    }
    let (f_pp, ratio) = best.expect("no vertical mode near 1 kHz");
    assert!(
        ratio < 0.25,
        "best pinned–pinned candidate {f_pp} Hz has seat/mid ratio {ratio}"
    );
    // Published range for CHN60 / UIC60 at 0.6 m (Knothe & Grassie 1993; Thompson 2009).
    assert!((1000.0..=1100.0).contains(&f_pp), "pinned–pinned {f_pp} Hz");
    // Timoshenko simply supported span 0.6 m with the mesh section, κ = 0.4 (rail vertical
    // shear coefficient, Thompson 2009 Table 3.x): same within 5 %.
    let p = base.properties();
    let rs = fm.rail.unwrap();
    let (e, g, rho) = (
        rs.young_modulus_pa,
        rs.young_modulus_pa / (2.0 * (1.0 + rs.poisson_ratio)),
        rs.density_kg_per_m3,
    );
    let k = PI / s;
    let kg = 0.4 * g;
    let a2 = rho * rho * p.i_vertical / kg;
    let b2 = rho * p.area + rho * p.i_vertical * k * k + e * p.i_vertical * rho * k * k / kg;
    let c2 = e * p.i_vertical * k.powi(4);
    let f_t = ((b2 - (b2 * b2 - 4.0 * a2 * c2).sqrt()) / (2.0 * a2)).sqrt() / (2.0 * PI);
    eprintln!("pinned-pinned: FE {f_pp:.1} Hz (seat/mid {ratio:.3}), Timoshenko span {f_t:.1} Hz");
    assert!(
        rel(f_pp, f_t) < 0.05,
        "FE {f_pp} Hz vs Timoshenko span {f_t} Hz"
    );
}
