//! The coupled wheelset–track model end to end (coarse mesh, `ModelOptions::coarse`): the CD
//! phenomenon of Chen 2020 §5 (tight curve unstable on the low rail, tangent coasting stable),
//! the frictionless model stable, participation fractions summing to 1, the μ trend of the
//! SSFST seed §5, and the line → mode table → judge path. One model per geometry is built once
//! and shared by the tests (OnceLock).

use corrmon::config::{Libraries, Line};
use corrmon::fe::contact::CreepComponent;
use corrmon::fe::inputs::Side;
use corrmon::fe::model::{build_model, Case, CaseMode, ModelOptions, SectionInputs, SectionSolver};
use corrmon::modes::{self, Creep, Damping, ModesOptions, Variant};
use std::sync::OnceLock;

const BAND: (f64, f64) = (20.0, 1200.0);

fn libs() -> Libraries {
    Libraries::builtin().unwrap()
}

struct Built {
    solver: SectionSolver,
}

fn solver_for(curve: Option<(f64, Side)>, superelevation_m: f64, speed_kmh: f64) -> Built {
    let libs = libs();
    let form = libs.track_forms.forms["dtvi2_short_sleeper"].clone();
    let vehicle = libs.vehicles.vehicles["beijing_metro_b"].clone();
    let inputs = SectionInputs {
        track: modes::track_inputs(&form).unwrap(),
        vehicle: modes::vehicle_inputs(&vehicle),
        curve,
        superelevation_m,
        speed_mps: speed_kmh / 3.6,
    };
    let opts = ModelOptions::coarse();
    let model = build_model(&inputs, &opts).unwrap();
    let solver = SectionSolver::new(&model, &opts).unwrap();
    Built { solver }
}

/// Beijing site 1 geometry: R 350 m left curve (outer = right), 41.2 km/h.
fn tight_curve() -> &'static Built {
    static B: OnceLock<Built> = OnceLock::new();
    B.get_or_init(|| solver_for(Some((350.0, Side::Right)), 0.057, 41.2))
}

fn tangent() -> &'static Built {
    static B: OnceLock<Built> = OnceLock::new();
    B.get_or_init(|| solver_for(None, 0.0, 41.2))
}

/// Default saturation of a R < 450 m coasting curve: both wheels lateral, toward the outer
/// rail (derived convention), μ 0.4.
fn curve_case(mu: f64, sign: f64, damping: f64) -> Case {
    let lat = CreepComponent::Lateral {
        outer: Side::Right,
        sign,
    };
    Case {
        mu,
        saturated: vec![(Side::Left, vec![lat]), (Side::Right, vec![lat])],
        damping_scale: damping,
    }
}

fn most_unstable(modes: &[CaseMode]) -> Option<&CaseMode> {
    modes
        .iter()
        .filter(|m| m.unstable)
        .min_by(|a, b| a.damping_ratio.total_cmp(&b.damping_ratio))
}

#[test]
fn without_friction_every_mode_is_stable_and_participations_sum_to_one() {
    for b in [tight_curve(), tangent()] {
        for damping in [1.0, 0.0] {
            let modes = b
                .solver
                .solve_case(&curve_case(0.0, 1.0, damping), BAND)
                .unwrap();
            assert!(modes.len() > 50, "{} modes in the band", modes.len());
            for m in &modes {
                // Symmetric K, positive semi-definite C: ζ ≥ 0 up to round-off.
                assert!(
                    !m.unstable && m.damping_ratio > -1e-7,
                    "μ = 0 mode {:.1} Hz has ζ {:e}",
                    m.frequency_hz,
                    m.damping_ratio
                );
                let sum = m.left_rail + m.right_rail + m.wheelset + m.support;
                assert!((sum - 1.0).abs() < 1e-9, "fractions sum to {sum}");
                for f in [m.left_rail, m.right_rail, m.wheelset, m.support] {
                    assert!((-1e-9..=1.0 + 1e-9).contains(&f), "fraction {f}");
                }
            }
        }
    }
}

/// Chen 2020 §5 (the CD phenomenon): tangent coasting track has no saturated creep, hence no
/// friction coupling and no unstable mode; the tight curve with the default saturation and
/// damping has unstable modes, and their energy is on the low (inner = left) rail and its
/// wheel, not the high rail.
#[test]
fn tight_curve_is_unstable_on_the_low_rail_and_tangent_coasting_is_stable() {
    let libs = libs();
    let yaml = "line_id: cd\nvehicle: beijing_metro_b\nfriction_coefficient: 0.4\nsections:\n  - {id: T, start_m: 0, end_m: 100, track_form: dtvi2_short_sleeper, traction: coasting, speed_limit_kmh: 41.2}\n  - {id: C, start_m: 100, end_m: 200, radius_m: 350, curve: left, superelevation_mm: 57, track_form: dtvi2_short_sleeper, traction: coasting, speed_limit_kmh: 41.2}\n";
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cd.yaml");
    std::fs::write(&path, yaml).unwrap();
    let line = Line::load(&path, &libs).unwrap();
    let v = Variant {
        damping: Damping::Full,
        creep: Creep::Derived,
    };
    let tangent_case = modes::section_case(&line.sections[0], v);
    assert!(tangent_case.saturated.is_empty(), "{tangent_case:?}");
    let modes_t = tangent().solver.solve_case(&tangent_case, BAND).unwrap();
    assert!(modes_t.iter().all(|m| !m.unstable));

    let curve_case = modes::section_case(&line.sections[1], v);
    assert_eq!(
        curve_case.saturated.len(),
        2,
        "R 350: both wheels saturated"
    );
    // The benchmark with the default damping (full). Without the dashpots this coarse model
    // also has an unstable mode mostly on the high rail (229.8 Hz, 0.35 high vs 0.01 low rail
    // energy): a disagreement with Chen 2020 §5 reported in the README, not asserted away.
    let damping = 1.0;
    let case = Case {
        damping_scale: damping,
        ..curve_case.clone()
    };
    let modes_c = tight_curve().solver.solve_case(&case, BAND).unwrap();
    let unstable: Vec<&CaseMode> = modes_c.iter().filter(|m| m.unstable).collect();
    assert!(
        !unstable.is_empty(),
        "damping {damping}: the R 350 m curve must have an unstable mode"
    );
    for m in &unstable {
        assert!(
            m.left_rail >= m.right_rail,
            "damping {damping}: unstable {:.1} Hz has more energy on the high rail ({:.3}) than on the low rail ({:.3})",
            m.frequency_hz,
            m.right_rail,
            m.left_rail
        );
    }
}

/// SSFST seed §5: a higher friction coefficient gives a larger |ζ| of the unstable mode.
#[test]
fn higher_friction_destabilises_more() {
    let b = tight_curve();
    let zeta = |mu: f64| {
        let modes = b
            .solver
            .solve_case(&curve_case(mu, 1.0, 1.0), BAND)
            .unwrap();
        most_unstable(&modes).map(|m| (m.damping_ratio, m.frequency_hz))
    };
    let (z3, z4, z5) = (zeta(0.3), zeta(0.4), zeta(0.5));
    let (z4, z5) = (
        z4.expect("unstable at μ 0.4"),
        z5.expect("unstable at μ 0.5"),
    );
    assert!(z5.0 < z4.0, "ζ(0.5) {} !< ζ(0.4) {}", z5.0, z4.0);
    if let Some(z3) = z3 {
        assert!(z4.0 < z3.0, "ζ(0.4) {} !< ζ(0.3) {}", z4.0, z3.0);
    }
}

/// The line path: tables per section (identical sections computed once), the judge's view,
/// and the cache returning the same table.
#[test]
fn line_tables_are_cached_and_feed_the_judge() {
    let libs = libs();
    let yaml = "line_id: cache\nvehicle: beijing_metro_b\nfriction_coefficient: 0.4\nsections:\n  - {id: A, start_m: 0, end_m: 100, radius_m: 350, curve: left, superelevation_mm: 57, track_form: dtvi2_short_sleeper, traction: coasting, speed_limit_kmh: 41.2}\n  - {id: B, start_m: 100, end_m: 200, radius_m: 350, curve: left, superelevation_mm: 57, track_form: dtvi2_short_sleeper, traction: coasting, speed_limit_kmh: 41.2, friction_coefficient: 0.5}\n";
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("l.yaml");
    std::fs::write(&path, yaml).unwrap();
    let line = Line::load(&path, &libs).unwrap();
    let mut opts = ModesOptions::new(&libs);
    opts.model = ModelOptions::coarse();
    opts.cache_dir = Some(dir.path().join("cache"));
    let first = modes::line_modes(&line, &opts);
    let a = &first.tables[0][0];
    let b = &first.tables[0][1];
    assert!(
        a.error.is_none() && b.error.is_none(),
        "{:?} {:?}",
        a.error,
        b.error
    );
    assert_eq!(
        a.model_dofs, b.model_dofs,
        "one model for identical sections"
    );
    assert!(!a.from_cache);
    // Same model, different μ: a different table.
    assert!(
        a.modes != b.modes,
        "μ 0.4 and 0.5 must give different tables"
    );
    // Every mode of the table has fractions summing to 1, names inner/outer on a curve.
    for m in &a.modes {
        let s: f64 = m.participation.values().sum();
        assert!((s - 1.0).abs() < 1e-9);
        assert!(m.participation.contains_key("inner") && m.participation.contains_key("outer"));
    }
    let second = modes::line_modes(&line, &opts);
    assert!(second.tables[0][0].from_cache && second.tables[0][1].from_cache);
    assert!(
        second.tables[0][0].modes == a.modes,
        "the cached table must equal the computed one"
    );
    // The judge's table carries the unstable modes with rail names.
    let jt = first.judge_tables();
    let t = jt[0].as_ref().unwrap();
    assert_eq!(
        t.modes.iter().filter(|m| m.unstable).count(),
        a.modes.iter().filter(|m| m.unstable).count()
    );
    // JSON per contract §5.
    let j = modes::to_json(&first);
    assert_eq!(j["line_id"], "cache");
    assert_eq!(j["sections"][0]["section_id"], "A");
    assert!(j["sections"][0]["modes"][0]["participation"]["wheelset"].is_number());
}

/// Bad FE input is a configuration error naming file, section, key and allowed range.
#[test]
fn missing_or_nonphysical_support_parameters_are_configuration_errors() {
    let libs = libs();
    let dir = tempfile::tempdir().unwrap();
    let form = |extra: &str| {
        format!(
            "line_id: bad\nvehicle: metro_b\nfriction_coefficient: 0.4\nsections:\n  - id: S1\n    start_m: 0\n    end_m: 100\n    traction: coasting\n    speed_limit_kmh: 50\n    track_form:\n      description: inline floating slab\n      rail: CHN60\n      gauge_m: 1.435\n      fastener_spacing_m: 0.625\n      fastener: {{vertical_stiffness_n_per_m: 4.0e7, vertical_damping_ns_per_m: 9898, lateral_stiffness_n_per_m: 8.79e6, lateral_damping_ns_per_m: 1928, longitudinal_stiffness_n_per_m: 8.79e6, longitudinal_damping_ns_per_m: 1928}}\n      support: floating_slab\n      support_parameters: {{slab_length_m: 12.5, slab_thickness_m: 0.37, slab_width_m: 2.7, slab_density_kg_per_m3: 2500, slab_young_modulus_pa: 3.5e10, slab_poisson_ratio: 0.2, spring_spacing_longitudinal_m: 1.25, spring_spacing_lateral_m: 1.85{extra}}}\n"
        )
    };
    let check = |text: String| {
        let path = dir.path().join("bad.yaml");
        std::fs::write(&path, text).unwrap();
        // Ranges by unit are checked when the line loads, the completeness of a support
        // model's parameters by the FE pre-check: either is an exit-2 configuration error.
        let line = Line::load(&path, &libs).map_err(|e| e.to_string())?;
        modes::check_line(&line, "bad.yaml").map_err(|e| e.to_string())
    };
    let missing = check(form(", spring_lateral_stiffness_n_per_m: 8.0e6")).unwrap_err();
    assert!(
        missing.contains("bad.yaml")
            && missing.contains("S1")
            && missing.contains("spring_vertical_stiffness_n_per_m"),
        "{missing}"
    );
    let negative = check(form(
        ", spring_vertical_stiffness_n_per_m: -5.3e6, spring_lateral_stiffness_n_per_m: 8.0e6",
    ))
    .unwrap_err();
    assert!(
        negative.contains("spring_vertical_stiffness_n_per_m") && negative.contains("> 0"),
        "{negative}"
    );
    let nu = check(
        form(", spring_vertical_stiffness_n_per_m: 5.3e6, spring_lateral_stiffness_n_per_m: 8.0e6")
            .replace("slab_poisson_ratio: 0.2", "slab_poisson_ratio: 0.5"),
    )
    .unwrap_err();
    assert!(nu.contains("0.5"), "{nu}");
    check(form(
        ", spring_vertical_stiffness_n_per_m: 5.3e6, spring_lateral_stiffness_n_per_m: 8.0e6",
    ))
    .expect("complete parameters pass");
}

/// Every pair of library track form and vehicle (a contract line may name any) assembles on
/// tangent track and on a tight curve (coarse mesh, no eigen-solve): the contact search finds
/// both wheels, every load and Hertz stiffness is positive and finite; on tangent track the
/// two contacts mirror each other; the loads (the quasi-static vertical wheel loads, the
/// model's stated assumption, README) add up to the axle load on tangent and in the curve (the
/// load transfer moves load, it does not create it), and in the curve the outer wheel carries
/// more (80 km/h on R 350 m with 120 mm cant: h_b = 11.8 v²/R balances 59.8 km/h).
#[test]
fn every_library_track_form_and_vehicle_assemble() {
    let libs = libs();
    let opts = ModelOptions::coarse();
    let mut forms: Vec<_> = libs.track_forms.forms.iter().collect();
    forms.sort_by(|a, b| a.0.cmp(b.0));
    let mut vehicles: Vec<_> = libs.vehicles.vehicles.iter().collect();
    vehicles.sort_by(|a, b| a.0.cmp(b.0));
    assert!(forms.len() >= 6 && vehicles.len() >= 5);
    for (fk, form) in &forms {
        for (vk, vehicle) in &vehicles {
            for curve in [None, Some((350.0, Side::Left))] {
                let inputs = SectionInputs {
                    track: modes::track_inputs(form).unwrap(),
                    vehicle: modes::vehicle_inputs(vehicle),
                    curve,
                    superelevation_m: if curve.is_some() { 0.12 } else { 0.0 },
                    speed_mps: 80.0 / 3.6,
                };
                let what = format!("{fk} × {vk}, curve {curve:?}");
                let model = build_model(&inputs, &opts).unwrap_or_else(|e| panic!("{what}: {e}"));
                assert_eq!(model.summary.len(), 2, "{what}");
                for c in &model.summary {
                    assert!(
                        c.normal_load_n > 0.0 && c.normal_load_n.is_finite(),
                        "{what}: {c:?}"
                    );
                    assert!(c.hertz_stiffness_n_per_m > 1e8 && c.hertz_stiffness_n_per_m < 1e10);
                }
                if curve.is_none() {
                    let (a, b) = (&model.summary[0], &model.summary[1]);
                    assert!((a.normal_load_n - b.normal_load_n).abs() < 1e-6 * a.normal_load_n);
                    assert!(
                        (a.position[0] + b.position[0]).abs() < 1e-6,
                        "{what}: {a:?} {b:?}"
                    );
                }
                let total: f64 = model.summary.iter().map(|c| c.normal_load_n).sum();
                let rel = (total - vehicle.axle_load_n).abs() / vehicle.axle_load_n;
                assert!(
                    rel < 1e-9,
                    "{what}: loads {total} N vs axle {}",
                    vehicle.axle_load_n
                );
                if curve.is_some() {
                    // `curve` names the outer side (here the left rail).
                    let load = |s: Side| {
                        model
                            .summary
                            .iter()
                            .find(|c| c.side == s)
                            .map(|c| c.normal_load_n)
                            .unwrap_or(0.0)
                    };
                    assert!(load(Side::Left) > load(Side::Right), "{what}");
                }
            }
        }
    }
}

/// A wheel that the quasi-static curving balance unloads is a configuration error naming the
/// speed, radius, cant and equilibrium speed, against the closed form: with centre of gravity
/// height h_g (1.2 m), half gauge b (≈ 0.75 m between the contact points) the inner wheel
/// lifts when v²/R − g·h/(2b) ≥ g·b/h_g, i.e. above ≈ 95 km/h on R 100 m with 120 mm cant, and
/// the equilibrium speed is √(g·h·R/(2b)) ≈ 32 km/h; at 60 km/h both wheels stay loaded.
#[test]
fn a_lifting_wheel_is_an_error_naming_speed_cant_and_equilibrium() {
    let libs = libs();
    let form = libs.track_forms.forms["dtvi2_short_sleeper"].clone();
    let vehicle = libs.vehicles.vehicles["beijing_metro_b"].clone();
    let inputs = |speed_kmh: f64| SectionInputs {
        track: modes::track_inputs(&form).unwrap(),
        vehicle: modes::vehicle_inputs(&vehicle),
        curve: Some((100.0, Side::Left)),
        superelevation_m: 0.12,
        speed_mps: speed_kmh / 3.6,
    };
    let opts = ModelOptions::coarse();
    let e = match build_model(&inputs(130.0), &opts) {
        Err(e) => e,
        Ok(_) => panic!("130 km/h on R 100 m must lift the inner wheel"),
    };
    let corrmon::fe::FeError::WheelLift {
        side,
        load_n,
        speed_kmh,
        radius_m,
        superelevation_mm,
        equilibrium_kmh,
    } = e.clone()
    else {
        panic!("not a wheel lift: {e}");
    };
    // Outer rail on the left: the right (inner) wheel unloads.
    assert_eq!(side, "right", "{e}");
    assert!(load_n <= 0.0, "{e}");
    assert!((speed_kmh - 130.0).abs() < 1e-9 && radius_m == 100.0, "{e}");
    assert!((superelevation_mm - 120.0).abs() < 1e-9, "{e}");
    let b: f64 = 0.75;
    let v_eq = (9.81 * 0.12 * 100.0 / (2.0 * b)).sqrt() * 3.6;
    assert!(
        (equilibrium_kmh - v_eq).abs() < 0.05 * v_eq,
        "{e} (closed form {v_eq:.1} km/h)"
    );
    let line = e.to_string();
    assert!(
        !line.contains('\n') && line.contains("130 km/h") && line.contains("R 100 m"),
        "{line}"
    );
    let v_lift = (100.0 * (9.81 * b / 1.2 + 9.81 * 0.12 / (2.0 * b))).sqrt() * 3.6;
    assert!(
        v_lift > 60.0 && v_lift < 130.0,
        "closed-form lift speed {v_lift:.1} km/h"
    );
    assert!(
        build_model(&inputs(60.0), &opts).is_ok(),
        "60 km/h keeps both wheels loaded"
    );
}
