//! Mesh convergence of the unstable modes on the Suzhou floating-slab case (SSFST, R 350 m,
//! 50 km/h, μ 0.4, damping full, creep derived; the case of the README field table): the
//! default mesh against one refinement at a time — wheels 24 → 32 circumferential divisions,
//! rail layers per bay 4 → 6 — and the coarse mesh, three models at a time.
//! `cargo run --release --example fe_convergence`.
use corrmon::fe::contact::CreepComponent;
use corrmon::fe::inputs::Side;
use corrmon::fe::model::{build_model, Case, ModelOptions, SectionSolver};

mod common;

fn main() {
    let (form, vehicle) = common::suzhou_parts();
    let lat = CreepComponent::Lateral {
        outer: Side::Right,
        sign: 1.0,
    };
    let case = Case {
        mu: 0.4,
        saturated: vec![(Side::Left, vec![lat]), (Side::Right, vec![lat])],
        damping_scale: 1.0,
    };
    let mut variants: Vec<(&str, ModelOptions)> = vec![("default", ModelOptions::default())];
    let w32 = ModelOptions {
        wheel_divisions: 32,
        ..Default::default()
    };
    variants.push(("wheel divisions 32", w32));
    let mut l6 = ModelOptions::default();
    l6.track.elements_per_bay = 6;
    variants.push(("rail layers/bay 6", l6));
    variants.push(("coarse", ModelOptions::coarse()));
    let run = |label: &str, opts: &ModelOptions| -> String {
        let inputs = common::suzhou_inputs(&form, &vehicle);
        let t = std::time::Instant::now();
        let model = match build_model(&inputs, opts) {
            Ok(m) => m,
            Err(e) => return format!("{label}: {e}"),
        };
        let solver = match SectionSolver::new(&model, opts) {
            Ok(s) => s,
            Err(e) => return format!("{label}: {e}"),
        };
        let modes = match solver.solve_case(&case, (20.0, 1200.0)) {
            Ok(m) => m,
            Err(e) => return format!("{label}: {e}"),
        };
        let unstable: Vec<String> = modes
            .iter()
            .filter(|m| m.unstable)
            .map(|m| format!("{:.1} Hz ζ {:.5}", m.frequency_hz, m.damping_ratio))
            .collect();
        format!(
            "{label:20} {:6} DOF {:4} basis modes {:5.0} s: unstable {}",
            model.n_dof,
            solver.n_modes(),
            t.elapsed().as_secs_f64(),
            unstable.join(", ")
        )
    };
    let lines: Vec<String> = std::thread::scope(|s| {
        let hs: Vec<_> = variants
            .iter()
            .map(|(l, o)| s.spawn(move || run(l, o)))
            .collect();
        hs.into_iter()
            .map(|h| h.join().unwrap_or_default())
            .collect()
    });
    for l in lines {
        println!("{l}");
    }
}
