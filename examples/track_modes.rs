//! Track-model sizes, build and eigen timings, and a mesh/length convergence check of the
//! lowest modes (issue 3 "Validation"; too slow for a unit test).
//!
//! `cargo run --release --example track_modes -- sizes`
//! `cargo run --release --example track_modes -- modes <form> <n_modes>`
//! `cargo run --release --example track_modes -- converge <form> <n_modes>`

use corrmon::config::Libraries;
use corrmon::fe::assemble::from_triplets;
use corrmon::fe::reference::{lanczos, LanczosOptions};
use corrmon::fe::track::{TrackMeshOptions, TrackModel};
use corrmon::modes::track_inputs;
use std::time::Instant;

fn modes(t: &TrackModel, n: usize) -> (Vec<f64>, f64) {
    let k = from_triplets(t.sub.n_dof, &t.sub.k).unwrap();
    let m = from_triplets(t.sub.n_dof, &t.sub.m).unwrap();
    let t0 = Instant::now();
    let md = lanczos(&k, &m, n, LanczosOptions::default()).unwrap();
    (md.freq_hz(), t0.elapsed().as_secs_f64())
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let lib = Libraries::builtin().unwrap();
    let forms = &lib.track_forms.forms;
    match args.get(1).map(String::as_str) {
        Some("sizes") => {
            for (key, f) in forms {
                let t0 = Instant::now();
                let t = TrackModel::build(&track_inputs(f).unwrap(), &TrackMeshOptions::default())
                    .unwrap();
                let dt = t0.elapsed().as_secs_f64();
                let rails = t.rail_dofs(corrmon::fe::inputs::Side::Left).len()
                    + t.rail_dofs(corrmon::fe::inputs::Side::Right).len();
                println!(
                    "{key:22} {:6} free DOF (rails {rails}, support {}), length {:.2} m, build {dt:.2} s",
                    t.sub.n_dof,
                    t.sub.n_dof - rails,
                    t.length
                );
            }
        }
        Some("modes") => {
            let key = &args[2];
            let n: usize = args[3].parse().unwrap();
            let t0 = Instant::now();
            let t = TrackModel::build(
                &track_inputs(&forms[key]).unwrap(),
                &TrackMeshOptions::default(),
            )
            .unwrap();
            let tb = t0.elapsed().as_secs_f64();
            let (f, te) = modes(&t, n);
            println!(
                "{key}: {} DOF, build {tb:.2} s, {n} modes in {te:.1} s, f1 {:.1} Hz, f{n} {:.1} Hz",
                t.sub.n_dof,
                f[0],
                f[n - 1]
            );
        }
        Some("converge") => {
            let key = &args[2];
            let n: usize = args[3].parse().unwrap();
            let base = TrackMeshOptions::default();
            let cases = [
                ("default", base),
                (
                    "finer layers (6/bay, fine x2)",
                    TrackMeshOptions {
                        elements_per_bay: 6,
                        ..base
                    },
                ),
                ("more bays (28)", TrackMeshOptions { bays: 28, ..base }),
            ];
            let mut reference: Option<Vec<f64>> = None;
            for (name, o) in cases {
                let t = TrackModel::build(&track_inputs(&forms[key]).unwrap(), &o).unwrap();
                let (f, te) = modes(&t, n);
                let band: Vec<f64> = f.iter().copied().filter(|&x| x <= 1200.0).collect();
                match &reference {
                    None => {
                        println!(
                            "{key} {name}: {} DOF, {} modes <= 1.2 kHz of {n} ({te:.1} s)",
                            t.sub.n_dof,
                            band.len()
                        );
                        println!(
                            "  first 12: {:?}",
                            band.iter()
                                .take(12)
                                .map(|x| (x * 10.0).round() / 10.0)
                                .collect::<Vec<_>>()
                        );
                        reference = Some(band);
                    }
                    Some(r) => {
                        let m = r.len().min(band.len());
                        let ch: Vec<f64> = (0..m).map(|i| (band[i] - r[i]).abs() / r[i]).collect();
                        let worst = ch.iter().copied().fold(0.0, f64::max);
                        let iw = ch.iter().position(|&c| c == worst).unwrap_or(0);
                        let below1 = ch.iter().take_while(|&&c| c < 0.01).count();
                        println!(
                            "  worst at mode {iw} ({:.1} -> {:.1} Hz); modes before the first >= 1 % change: {below1}; first 12 changes %: {:?}",
                            r[iw],
                            band[iw],
                            ch.iter().take(12).map(|c| (c * 1e4).round() / 100.0).collect::<Vec<_>>()
                        );
                        println!(
                            "{key} {name}: {} DOF, {} modes <= 1.2 kHz, max relative change of the first {m}: {:.3} % ({te:.1} s)",
                            t.sub.n_dof,
                            band.len(),
                            100.0 * worst
                        );
                    }
                }
            }
        }
        _ => eprintln!("usage: track_modes sizes | modes <form> <n> | converge <form> <n>"),
    }
}
