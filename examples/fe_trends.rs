//! Parameter trends of the SSFST seed §5 on the Suzhou floating-slab case (R 350 m, μ 0.4,
//! damping full, creep derived): fastener vertical and lateral stiffness ×0.5 / ×2, steel-spring
//! vertical and lateral stiffness ×0.5 / ×2, μ 0.2…0.6. Prints the most unstable mode of each
//! variant. `cargo run --release --example fe_trends [coarse|default]`.
use corrmon::config::Libraries;
use corrmon::fe::contact::CreepComponent;
use corrmon::fe::inputs::Side;
use corrmon::fe::model::{build_model, Case, ModelOptions, SectionInputs, SectionSolver};

fn main() {
    let mesh = std::env::args().nth(1).unwrap_or_else(|| "coarse".into());
    let opts = if mesh == "default" {
        ModelOptions::default()
    } else {
        ModelOptions::coarse()
    };
    let libs = Libraries::builtin().expect("libraries");
    let base = libs.track_forms.forms["ssfst_dtvi2"].clone();
    let vehicle = libs.vehicles.vehicles["metro_b"].clone();
    let lat = CreepComponent::Lateral {
        outer: Side::Right,
        sign: 1.0,
    };
    let case = |mu: f64| Case {
        mu,
        saturated: vec![(Side::Left, vec![lat]), (Side::Right, vec![lat])],
        damping_scale: 1.0,
    };
    let run = |label: &str, form: &corrmon::config::TrackForm, mus: &[f64]| {
        let inputs = SectionInputs {
            track: corrmon::modes::track_inputs(form).expect("complete track form"),
            vehicle: corrmon::modes::vehicle_inputs(&vehicle),
            curve: Some((350.0, Side::Right)),
            superelevation_m: 0.12,
            speed_mps: 50.0 / 3.6,
        };
        let t = std::time::Instant::now();
        let model = build_model(&inputs, &opts).expect("model");
        let solver = SectionSolver::new(&model, &opts).expect("basis");
        for &mu in mus {
            let modes = solver.solve_case(&case(mu), (20.0, 1200.0)).expect("case");
            let worst = modes
                .iter()
                .filter(|m| m.unstable)
                .min_by(|a, b| a.damping_ratio.total_cmp(&b.damping_ratio));
            match worst {
                Some(m) => println!(
                    "{label:32} μ {mu:.1}: {:7.1} Hz ζ {:+.5} ({} unstable) [{:.0} s]",
                    m.frequency_hz,
                    m.damping_ratio,
                    modes.iter().filter(|m| m.unstable).count(),
                    t.elapsed().as_secs_f64()
                ),
                None => println!("{label:32} μ {mu:.1}: no unstable mode"),
            }
        }
    };
    run("baseline", &base, &[0.2, 0.3, 0.4, 0.5, 0.6]);
    for (label, f) in [
        ("fastener kv x0.5", (0, 0.5)),
        ("fastener kv x2", (0, 2.0)),
        ("fastener kl x0.5", (1, 0.5)),
        ("fastener kl x2", (1, 2.0)),
    ] {
        let mut form = base.clone();
        match f.0 {
            0 => form.fastener.vertical_stiffness_n_per_m *= f.1,
            _ => form.fastener.lateral_stiffness_n_per_m *= f.1,
        }
        run(label, &form, &[0.4]);
    }
    for (label, key, x) in [
        (
            "steel spring kv x0.5",
            "spring_vertical_stiffness_n_per_m",
            0.5,
        ),
        (
            "steel spring kv x2",
            "spring_vertical_stiffness_n_per_m",
            2.0,
        ),
        (
            "steel spring kl x0.5",
            "spring_lateral_stiffness_n_per_m",
            0.5,
        ),
        (
            "steel spring kl x2",
            "spring_lateral_stiffness_n_per_m",
            2.0,
        ),
    ] {
        let mut form = base.clone();
        *form.support_parameters.get_mut(key).expect("key") *= x;
        run(label, &form, &[0.4]);
    }
}
