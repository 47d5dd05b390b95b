//! Benchmark of the symmetric basis step (`fe::eigen::modes_below`) on a coupled section model
//! (Suzhou-like SSFST floating slab, R 350 m, coarse or default mesh; or `tangent`, the demo
//! line's tangent short-sleeper section S01 at the default mesh): single-vector shift-invert
//! Lanczos (block 1) against block Krylov, block sizes, slice sizes, selective against
//! always-twice Gram–Schmidt, same run, CPU seconds; the eigenvalues of every run are compared
//! with the first. `cargo run --release --example basis_bench -- [coarse|default|tangent]
//! [BLOCK[:PER_SLICE[:TOL[:DEFLATE[:TWICE]]]] ...]`.
use corrmon::fe::eigen::SliceOptions;
use corrmon::fe::model::{build_model, ModelOptions};

mod common;
use common::cpu;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mesh = args.first().cloned().unwrap_or_else(|| "coarse".into());
    // Each run "BLOCK[:PER_SLICE[:TOL[:DEFLATE[:TWICE]]]]" (block size, largest slice, residual
    // tolerance, 1/0: deflate the previous slice's modes, 1/0: always two full Gram–Schmidt
    // passes).
    let specs: Vec<String> = if args.len() > 1 {
        args[1..].to_vec()
    } else {
        vec!["1:60".into(), "8:120".into()]
    };
    let runs: Vec<(usize, usize, f64, bool, bool)> = specs
        .iter()
        .map(|a| {
            let p: Vec<&str> = a.split(':').collect();
            (
                p[0].parse().expect("block"),
                p.get(1).map_or(120, |x| x.parse().expect("per slice")),
                p.get(2).map_or(1e-10, |x| x.parse().expect("tolerance")),
                p.get(3).is_none_or(|x| *x != "0"),
                p.get(4).is_some_and(|x| *x == "1"),
            )
        })
        .collect();
    faer::set_global_parallelism(faer::Par::Seq);
    let opts = if mesh == "coarse" {
        ModelOptions::coarse()
    } else {
        ModelOptions::default()
    };
    let (form, vehicle) = common::suzhou_parts();
    let model = if mesh == "tangent" {
        // The demo line's S01 (benches/tangent_line.yaml): tangent short-sleeper track, 80 km/h.
        let libs = corrmon::config::Libraries::builtin().expect("built-in libraries");
        let form = &libs.track_forms.forms["dtvi2_short_sleeper"];
        let inputs = corrmon::fe::model::SectionInputs {
            track: corrmon::modes::track_inputs(form).expect("complete track form"),
            vehicle: corrmon::modes::vehicle_inputs(&vehicle),
            curve: None,
            superelevation_m: 0.0,
            speed_mps: 80.0 / 3.6,
        };
        build_model(&inputs, &opts).expect("model")
    } else {
        build_model(&common::suzhou_inputs(&form, &vehicle), &opts).expect("model")
    };
    println!(
        "{mesh} mesh: {} DOF, modes below {} Hz",
        model.n_dof, opts.basis_max_hz
    );
    // Relative to max(ω², (2π·1 Hz)²): the zero-energy modes have ω² at round-off level.
    const FLOOR: f64 = std::f64::consts::TAU * std::f64::consts::TAU;
    let mut first: Option<Vec<f64>> = None;
    let mut t1 = None;
    for (b, per, tol, deflate, twice) in runs {
        let o = SliceOptions {
            block: b,
            max_per_slice: per,
            tol,
            deflate_previous: deflate,
            ..Default::default()
        };
        // Block 1 is the single-vector Lanczos reference, `twice` the always-twice one.
        use corrmon::fe::reference::{modes_below_with, SliceMethod};
        let method = if b <= 1 {
            SliceMethod::Lanczos
        } else {
            SliceMethod::BlockKrylov {
                always_twice: twice,
            }
        };
        let t = cpu();
        let (modes, stats) =
            modes_below_with(&model.k0, &model.m, opts.basis_max_hz, o, method).expect("basis");
        let dt = cpu() - t;
        let base = *t1.get_or_insert(dt);
        let (dev, worst_hz) = first.as_ref().map_or((0.0, 0.0), |f: &Vec<f64>| {
            f.iter()
                .zip(&modes.omega2)
                .map(|(a, b)| {
                    (
                        ((a - b) / a.abs().max(FLOOR)).abs(),
                        a.max(0.0).sqrt() / std::f64::consts::TAU,
                    )
                })
                .fold((0.0, 0.0), |x, y| if y.0 > x.0 { y } else { x })
        });
        println!(
            "block {b:2}, slices <= {per:3}, tol {tol:.0e}, deflate previous {deflate}, always twice {twice}: {:7.1} s CPU ({:.2}x the first run), {} modes, {} factorisations, {} Krylov runs, second Gram–Schmidt pass in {} of {} blocks, slices {:?}, max ω² deviation {dev:.1e} relative (floor (2π·1 Hz)²; at {worst_hz:.1} Hz)",
            dt,
            base / dt,
            modes.omega2.len(),
            stats.factorisations,
            stats.lanczos_runs,
            stats.second_passes,
            stats.block_steps,
            stats.slices.iter().map(|s| s.2).collect::<Vec<_>>()
        );
        first.get_or_insert(modes.omega2.clone());
    }
}
