//! Free–free modes of the FE wheelset (issue 3): DOF count, timings, mass against the vehicle
//! library, and the mode table with the nodal-diameter content of the left wheel's rim and the
//! share of kinetic energy in the wheel webs/rims; circumferential-division convergence.
//! Run: `cargo run --release --example wheelset_modes [vehicle] [N...]`.

use corrmon::config::Libraries;
use corrmon::fe::assemble::{from_triplets, mul_vec};
use corrmon::fe::inputs::Side;
use corrmon::fe::reference::{lanczos, LanczosOptions};
use corrmon::fe::wheelset::{
    harmonic_fractions, WheelsetMeshOptions, WheelsetModel, WheelsetPlacement,
};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let key = args
        .get(1)
        .cloned()
        .unwrap_or_else(|| "beijing_metro_b".into());
    let ns: Vec<usize> = if args.len() > 2 {
        args[2..].iter().map(|a| a.parse().unwrap()).collect()
    } else {
        vec![24]
    };
    let lib = Libraries::builtin()?;
    let v = &corrmon::modes::vehicle_inputs(&lib.vehicles.vehicles[&key]);
    for &n in &ns {
        let opts = WheelsetMeshOptions {
            circumferential: n,
            suspension: false,
            ..WheelsetMeshOptions::for_vehicle(v)
        };
        let t0 = Instant::now();
        let w = WheelsetModel::build(
            v,
            &opts,
            WheelsetPlacement {
                x: 0.0,
                y: v.wheel_radius_m,
                z: 0.0,
            },
        )?;
        let t_build = t0.elapsed().as_secs_f64();
        let nd = w.substructure.n_dof;
        let k = from_triplets(nd, &w.substructure.k)?;
        let m = from_triplets(nd, &w.substructure.m)?;
        let mass = w.solid_mass();
        let (cm, cj) = w
            .geometry
            .closed_form_mass_inertia(opts.material.rho, Some(n));
        let (cm0, cj0) = w.geometry.closed_form_mass_inertia(opts.material.rho, None);
        println!(
            "{key} N={n}: {} nodes, {} hexes, {nd} DOF; build {t_build:.2} s",
            w.nodes.len(),
            w.hexes.len()
        );
        println!(
            "  mass {mass:.1} kg (closed form, polygonal {cm:.1}, exact circles {cm0:.1}; library wheelset_mass_kg {} -> {:+.1} %)",
            v.wheelset_mass_kg,
            100.0 * (mass - v.wheelset_mass_kg) / v.wheelset_mass_kg
        );
        println!(
            "  polar inertia {:.2} kg m^2 (closed form polygonal {cj:.2}, exact {cj0:.2})",
            w.solid_polar_inertia()
        );
        let t1 = Instant::now();
        let nm = 36;
        let modes = lanczos(
            &k,
            &m,
            nm,
            LanczosOptions {
                sigma: -100.0,
                ..Default::default()
            },
        )?;
        println!("  lanczos {nm} modes {:.2} s", t1.elapsed().as_secs_f64());
        let ring = w.tape_ring(Side::Left);
        let ring_r = w.tape_ring(Side::Right);
        let hub = w.geometry.hub_radius + 1e-4;
        let f = modes.freq_hz();
        println!("  mode   f/Hz  | axial ND fractions n=0..3 (left) | radial n=0..3 | wheel KE | L/R axial phase");
        let mut mu = vec![0.0; nd];
        for (i, fi) in f.iter().enumerate() {
            let phi: Vec<f64> = (0..nd).map(|r| modes.shapes[(r, i)]).collect();
            mul_vec(&m, &phi, &mut mu);
            let (mut ew, mut et) = (0.0, 0.0);
            for node in 0..w.nodes.len() {
                let p = w.nodes[node];
                let rr = (p[1] - v.wheel_radius_m).hypot(p[2]);
                let e: f64 = (0..3).map(|c| phi[3 * node + c] * mu[3 * node + c]).sum();
                et += e;
                if rr > hub {
                    ew += e;
                }
            }
            let ax: Vec<f64> = ring.iter().map(|&q| phi[3 * q]).collect();
            let axr: Vec<f64> = ring_r.iter().map(|&q| phi[3 * q]).collect();
            let rad: Vec<f64> = ring
                .iter()
                .map(|&q| {
                    let p = w.nodes[q];
                    let (dy, dz) = (p[1] - v.wheel_radius_m, p[2]);
                    let r = dy.hypot(dz);
                    (phi[3 * q + 1] * dy + phi[3 * q + 2] * dz) / r
                })
                .collect();
            let ha = harmonic_fractions(&ax);
            let hr = harmonic_fractions(&rad);
            let corr: f64 = ax.iter().zip(&axr).map(|(a, b)| a * b).sum::<f64>()
                / (ax.iter().map(|a| a * a).sum::<f64>().sqrt()
                    * axr.iter().map(|a| a * a).sum::<f64>().sqrt())
                .max(1e-300);
            println!(
                "  {i:>3} {fi:>8.1} | {:.2} {:.2} {:.2} {:.2} | {:.2} {:.2} {:.2} {:.2} | {:.2} | {:+.2}",
                ha[0], ha[1], ha[2], ha[3], hr[0], hr[1], hr[2], hr[3], ew / et, corr
            );
        }
    }
    Ok(())
}
