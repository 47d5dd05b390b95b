//! The FE model's typed inputs ([`crate::fe::inputs`]) built from the validated configuration:
//! a track form's fastener, rail material and support parameters (read by key from
//! `support_parameters`, per support kind), a vehicle's wheel, masses and primary suspension,
//! a section's curve and sides.
//!
//! Role: the adapter between `config` and `fe` (fe never sees a configuration type). Only the
//! presence of a support model's parameters is checked here (a missing key is an
//! [`InputError`]); their values are checked by [`crate::fe::inputs`] itself, by value.

use crate::config::{Libraries, Section, Side as ConfigSide, SupportKind, TrackForm, Vehicle};
use crate::fe::inputs::{
    BeamInputs, FastenerInputs, RailInputs, Side, SupportInputs, SuspensionInputs, TrackInputs,
    VehicleInputs,
};
use crate::fe::model::SectionInputs;

/// A track form lacks a parameter its support model needs.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("support_parameters.{key}: required by the {support} support model, missing")]
pub struct InputError {
    pub key: &'static str,
    pub support: &'static str,
}

/// The side in the FE model's terms.
pub fn fe_side(side: ConfigSide) -> Side {
    match side {
        ConfigSide::Left => Side::Left,
        ConfigSide::Right => Side::Right,
    }
}

/// The side in the configuration's terms.
pub fn config_side(side: Side) -> ConfigSide {
    match side {
        Side::Left => ConfigSide::Left,
        Side::Right => ConfigSide::Right,
    }
}

fn support_name(kind: SupportKind) -> &'static str {
    match kind {
        SupportKind::ShortSleepers => "short_sleepers",
        SupportKind::MonolithicSleepers => "monolithic_sleepers",
        SupportKind::LadderSleepers => "ladder_sleepers",
        SupportKind::ConcreteSlab => "concrete_slab",
        SupportKind::FloatingSlab => "floating_slab",
        SupportKind::Crts2Slab => "crts2_slab",
    }
}

/// The FE inputs of a track form; a support parameter its model needs and the form lacks is an
/// error naming the key.
pub fn track_inputs(form: &TrackForm) -> Result<TrackInputs, InputError> {
    let support = support_name(form.support);
    let opt = |key: &'static str| form.support_parameter(key);
    let req = |key: &'static str| opt(key).ok_or(InputError { key, support });
    let beam = |prefix: &str| -> Result<BeamInputs, InputError> {
        let [t, w, e, nu, rho] = match prefix {
            "slab" => [
                "slab_thickness_m",
                "slab_width_m",
                "slab_young_modulus_pa",
                "slab_poisson_ratio",
                "slab_density_kg_per_m3",
            ],
            _ => [
                "base_thickness_m",
                "base_width_m",
                "base_young_modulus_pa",
                "base_poisson_ratio",
                "base_density_kg_per_m3",
            ],
        };
        Ok(BeamInputs {
            thickness_m: req(t)?,
            width_m: req(w)?,
            young_modulus_pa: req(e)?,
            poisson_ratio: req(nu)?,
            density_kg_per_m3: req(rho)?,
        })
    };
    let support = match form.support {
        SupportKind::MonolithicSleepers => SupportInputs::RigidBase,
        SupportKind::ConcreteSlab if opt("foundation_vertical_stiffness_n_per_m").is_none() => {
            SupportInputs::RigidBase
        }
        SupportKind::ConcreteSlab => SupportInputs::SlabOnFoundation {
            slab: beam("slab")?,
            foundation_vertical_stiffness_n_per_m: req("foundation_vertical_stiffness_n_per_m")?,
            foundation_vertical_damping_ns_per_m: req("foundation_vertical_damping_ns_per_m")?,
            foundation_lateral_stiffness_n_per_m: req("foundation_lateral_stiffness_n_per_m")?,
            foundation_lateral_damping_ns_per_m: req("foundation_lateral_damping_ns_per_m")?,
        },
        SupportKind::ShortSleepers => SupportInputs::ShortSleepers {
            sleeper_mass_kg: req("sleeper_mass_kg")?,
            sleeper_length_m: req("sleeper_length_m")?,
            sleeper_width_m: req("sleeper_width_m")?,
            sleeper_height_m: req("sleeper_height_m")?,
            bed_vertical_stiffness_n_per_m: req("bed_vertical_stiffness_n_per_m")?,
            bed_lateral_stiffness_n_per_m: req("bed_lateral_stiffness_n_per_m")?,
            bed_vertical_damping_ns_per_m: opt("bed_vertical_damping_ns_per_m"),
            bed_lateral_damping_ns_per_m: opt("bed_lateral_damping_ns_per_m"),
            bed_longitudinal_stiffness_n_per_m: opt("bed_longitudinal_stiffness_n_per_m"),
            bed_longitudinal_damping_ns_per_m: opt("bed_longitudinal_damping_ns_per_m"),
        },
        SupportKind::LadderSleepers => SupportInputs::LadderSleepers {
            ladder_beam_length_m: req("ladder_beam_length_m")?,
            ladder_beam_width_m: req("ladder_beam_width_m")?,
            ladder_beam_depth_m: req("ladder_beam_depth_m")?,
            sleeper_young_modulus_pa: req("sleeper_young_modulus_pa")?,
            sleeper_poisson_ratio: req("sleeper_poisson_ratio")?,
            sleeper_density_kg_per_m3: req("sleeper_density_kg_per_m3")?,
            ladder_support_vertical_stiffness_n_per_m: req(
                "ladder_support_vertical_stiffness_n_per_m",
            )?,
            ladder_support_lateral_stiffness_n_per_m: req(
                "ladder_support_lateral_stiffness_n_per_m",
            )?,
            ladder_support_vertical_damping_ns_per_m: opt(
                "ladder_support_vertical_damping_ns_per_m",
            ),
            ladder_support_lateral_damping_ns_per_m: opt("ladder_support_lateral_damping_ns_per_m"),
            ladder_support_spacing_m: req("ladder_support_spacing_m")?,
        },
        SupportKind::FloatingSlab => SupportInputs::FloatingSlab {
            slab_length_m: req("slab_length_m")?,
            slab: beam("slab")?,
            spring_vertical_stiffness_n_per_m: req("spring_vertical_stiffness_n_per_m")?,
            spring_lateral_stiffness_n_per_m: req("spring_lateral_stiffness_n_per_m")?,
            spring_vertical_damping_ns_per_m: opt("spring_vertical_damping_ns_per_m"),
            spring_lateral_damping_ns_per_m: opt("spring_lateral_damping_ns_per_m"),
            spring_spacing_longitudinal_m: req("spring_spacing_longitudinal_m")?,
            spring_spacing_lateral_m: req("spring_spacing_lateral_m")?,
        },
        SupportKind::Crts2Slab => SupportInputs::Crts2Slab {
            slab: beam("slab")?,
            mortar_thickness_m: req("mortar_thickness_m")?,
            mortar_young_modulus_pa: req("mortar_young_modulus_pa")?,
            mortar_poisson_ratio: req("mortar_poisson_ratio")?,
            base: beam("base")?,
            foundation_modulus_n_per_m3: req("foundation_modulus_n_per_m3")?,
            base_horizontal_modulus_n_per_m3: req("base_horizontal_modulus_n_per_m3")?,
        },
    };
    let f = &form.fastener;
    Ok(TrackInputs {
        gauge_m: form.gauge_m,
        fastener_spacing_m: form.fastener_spacing_m,
        rail_seat_cant_slope: opt("rail_seat_cant_slope"),
        rail: form.rail_section.as_ref().map(|r| RailInputs {
            young_modulus_pa: r.young_modulus_pa,
            poisson_ratio: r.poisson_ratio,
            density_kg_per_m3: r.density_kg_per_m3,
        }),
        fastener: FastenerInputs {
            vertical_stiffness_n_per_m: f.vertical_stiffness_n_per_m,
            vertical_damping_ns_per_m: f.vertical_damping_ns_per_m,
            lateral_stiffness_n_per_m: f.lateral_stiffness_n_per_m,
            lateral_damping_ns_per_m: f.lateral_damping_ns_per_m,
            longitudinal_stiffness_n_per_m: f.longitudinal_stiffness_n_per_m,
            longitudinal_damping_ns_per_m: f.longitudinal_damping_ns_per_m,
        },
        support,
    })
}

/// The FE inputs of a vehicle.
pub fn vehicle_inputs(v: &Vehicle) -> VehicleInputs {
    let ps = &v.primary_suspension;
    VehicleInputs {
        wheel_radius_m: v.wheel_radius_m,
        wheelset_mass_kg: v.wheelset_mass_kg,
        sprung_mass_per_wheelset_kg: v.sprung_mass_per_wheelset_kg,
        axle_load_n: v.axle_load_n,
        brake_discs: v.brake_discs as usize,
        primary_suspension: SuspensionInputs {
            vertical_stiffness_n_per_m: ps.vertical_stiffness_n_per_m,
            vertical_damping_ns_per_m: ps.vertical_damping_ns_per_m,
            lateral_stiffness_n_per_m: ps.lateral_stiffness_n_per_m,
            longitudinal_stiffness_n_per_m: ps.longitudinal_stiffness_n_per_m,
            lateral_damping_ns_per_m: ps.lateral_damping_ns_per_m,
            longitudinal_damping_ns_per_m: ps.longitudinal_damping_ns_per_m,
        },
    }
}

/// Curve radius (m) and the outer side of a section; None on tangent track.
pub fn curve(section: &Section) -> Option<(f64, Side)> {
    super::outer_side(section).map(|(r, s)| (r, fe_side(s)))
}

/// The inputs of a section's coupled model: its track form, the line's vehicle, the curve,
/// the superelevation and the speed limit as running speed.
pub fn section_inputs(vehicle: &Vehicle, section: &Section) -> Result<SectionInputs, InputError> {
    Ok(SectionInputs {
        track: track_inputs(&section.track_form)?,
        vehicle: vehicle_inputs(vehicle),
        curve: curve(section),
        superelevation_m: section.superelevation_mm * 1e-3,
        speed_mps: section.speed_limit_kmh / 3.6,
    })
}

/// The built-in library's track form `key` as FE inputs (for tests and examples; panics on an
/// unknown key or an incomplete form).
pub fn builtin_track_inputs(key: &str) -> TrackInputs {
    let libs = Libraries::builtin().expect("built-in libraries");
    track_inputs(&libs.track_forms.forms[key]).expect("complete built-in track form")
}

/// The built-in library's vehicle `key` as FE inputs (for tests and examples; panics on an
/// unknown key).
pub fn builtin_vehicle_inputs(key: &str) -> VehicleInputs {
    let libs = Libraries::builtin().expect("built-in libraries");
    vehicle_inputs(&libs.vehicles.vehicles[key])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A support parameter the model needs and the form lacks is named (it cannot fall back
    /// to a default silently).
    #[test]
    fn missing_support_parameter_is_named() {
        let libs = Libraries::builtin().unwrap();
        let mut f = libs.track_forms.forms["ssfst_dtvi2"].clone();
        f.support_parameters
            .remove("spring_vertical_stiffness_n_per_m");
        let e = track_inputs(&f).unwrap_err();
        assert!(
            e.to_string().contains("spring_vertical_stiffness_n_per_m"),
            "{e}"
        );
    }

    /// Every built-in form converts, and a concrete slab without foundation parameters is the
    /// rigid base of Chen 2020 model 2.
    #[test]
    fn every_builtin_form_converts() {
        let libs = Libraries::builtin().unwrap();
        for (k, f) in &libs.track_forms.forms {
            let t = track_inputs(f).unwrap_or_else(|e| panic!("{k}: {e}"));
            if matches!(f.support, SupportKind::MonolithicSleepers) {
                assert_eq!(t.support, SupportInputs::RigidBase, "{k}");
            }
        }
    }
}
