//! Vehicle and track-form libraries (`config/vehicles.yaml`, `config/track_forms.yaml`).
//!
//! Role: source of physical parameters for the FE model, the simulator and the judge; knows
//! YAML, nothing else. Every number in the built-in libraries carries its source in the YAML
//! (a `sources` map, dotted key -> citation: which seed paper and table, or which standard, or
//! "assumed" with the reason), so a reader can check where a parameter came from; a unit test
//! enforces that. Units are SI and named in the keys (`_m`, `_kg`, `_n_per_m`, `_ns_per_m`,
//! `_pa`, `_kg_per_m3`, `_m4`); fastener and primary-suspension values are per rail seat and
//! per axle box respectively.

use super::{parse_yaml, ConfigError, Result};
use serde::Deserialize;
use std::collections::BTreeMap;

/// Primary suspension of one axle box (per wheel).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PrimarySuspension {
    pub vertical_stiffness_n_per_m: f64,
    pub vertical_damping_ns_per_m: f64,
    pub lateral_stiffness_n_per_m: f64,
    pub longitudinal_stiffness_n_per_m: f64,
    /// Lateral and longitudinal dashpots, where the source gives them (else none).
    #[serde(default)]
    pub lateral_damping_ns_per_m: Option<f64>,
    #[serde(default)]
    pub longitudinal_damping_ns_per_m: Option<f64>,
}

/// A rail vehicle: geometry (where its wheelsets are), wheels and masses.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Vehicle {
    /// Free text (documentation only; may be left out of an inline vehicle).
    #[serde(default)]
    pub description: String,
    /// Distance of each wheelset behind the leading wheelset along the track, m; the first is 0
    /// and the list is increasing. Wheelset k (1-based, as in AccelChunk.wheelset) is entry k-1.
    pub wheelset_offsets_m: Vec<f64>,
    /// Nominal rolling radius of a new wheel, m.
    pub wheel_radius_m: f64,
    /// Teeth of the gear wheel on a motored axle; `null` for a trailer car.
    pub gear_teeth: Option<u32>,
    /// Name of the wheel profile (e.g. "LM").
    pub wheel_profile: String,
    pub wheelset_mass_kg: f64,
    /// Sprung mass carried by the primary suspension of one wheelset, kg.
    pub sprung_mass_per_wheelset_kg: f64,
    /// Static axle load, N.
    pub axle_load_n: f64,
    /// Car-body mass of the tare car, kg, where the source gives it.
    #[serde(default)]
    pub car_body_mass_kg: Option<f64>,
    /// Mass of one bogie (frame and what it carries, without wheelsets), kg, where given.
    #[serde(default)]
    pub bogie_mass_kg: Option<f64>,
    pub primary_suspension: PrimarySuspension,
    /// Brake discs mounted on the axle (0–3; the FE wheelset carries them as rigid annuli).
    #[serde(default)]
    pub brake_discs: u32,
    /// Citation for each number above (key -> source).
    #[serde(default)]
    pub sources: BTreeMap<String, String>,
}

impl Vehicle {
    /// Wheel circumference 2πR, m: the wavelength of a once-per-revolution wheel defect.
    pub fn wheel_circumference_m(&self) -> f64 {
        2.0 * std::f64::consts::PI * self.wheel_radius_m
    }

    /// Smallest distance between two of the vehicle's wheelsets, m (the bogie wheelbase; None
    /// with fewer than two wheelsets).
    pub fn min_wheelset_spacing_m(&self) -> Option<f64> {
        let mut x = self.wheelset_offsets_m.clone();
        x.sort_by(f64::total_cmp);
        x.windows(2)
            .map(|w| w[1] - w[0])
            .filter(|d| *d > 0.0)
            .min_by(f64::total_cmp)
    }

    /// Wavelength of the gear-mesh excitation, m (None for a trailer).
    pub fn gear_mesh_wavelength_m(&self) -> Option<f64> {
        self.gear_teeth
            .filter(|&t| t > 0)
            .map(|t| self.wheel_circumference_m() / t as f64)
    }

    /// Static vertical load of one wheel on tangent track, N (half the axle load).
    pub fn static_wheel_load_n(&self) -> f64 {
        0.5 * self.axle_load_n
    }

    /// Sprung mass per wheelset of the tare car, kg: (car body + bogies) / wheelsets, with one
    /// bogie per two wheelsets. None unless both masses are given.
    pub fn tare_sprung_mass_per_wheelset_kg(&self) -> Option<f64> {
        let n = self.wheelset_offsets_m.len() as f64;
        match (self.car_body_mass_kg, self.bogie_mass_kg) {
            (Some(body), Some(bogie)) if n > 0.0 => Some((body + bogie * n / 2.0) / n),
            _ => None,
        }
    }

    pub(crate) fn validate(&self, file: &str, key: &str) -> Result<()> {
        let err = |k: &str, m: String| Err(ConfigError::new(file, format!("{key}.{k}"), m));
        if self.wheelset_offsets_m.is_empty() {
            return err(
                "wheelset_offsets_m",
                "must list at least one wheelset".into(),
            );
        }
        if self.wheelset_offsets_m[0] != 0.0 {
            return err(
                "wheelset_offsets_m",
                "the first (leading) offset must be 0".into(),
            );
        }
        if self.wheelset_offsets_m.iter().any(|x| !x.is_finite())
            || self.wheelset_offsets_m.windows(2).any(|w| w[1] <= w[0])
        {
            return err("wheelset_offsets_m", "must be strictly increasing".into());
        }
        if !(self.wheel_radius_m > 0.2 && self.wheel_radius_m < 0.8) {
            return err(
                "wheel_radius_m",
                format!("must be in (0.2, 0.8) m, got {}", self.wheel_radius_m),
            );
        }
        for (k, v) in [
            ("wheelset_mass_kg", self.wheelset_mass_kg),
            (
                "sprung_mass_per_wheelset_kg",
                self.sprung_mass_per_wheelset_kg,
            ),
            ("axle_load_n", self.axle_load_n),
            (
                "primary_suspension.vertical_stiffness_n_per_m",
                self.primary_suspension.vertical_stiffness_n_per_m,
            ),
            (
                "primary_suspension.lateral_stiffness_n_per_m",
                self.primary_suspension.lateral_stiffness_n_per_m,
            ),
            (
                "primary_suspension.longitudinal_stiffness_n_per_m",
                self.primary_suspension.longitudinal_stiffness_n_per_m,
            ),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return err(k, format!("must be a positive number, got {v}"));
            }
        }
        for (k, v) in [
            ("car_body_mass_kg", self.car_body_mass_kg),
            ("bogie_mass_kg", self.bogie_mass_kg),
        ] {
            if let Some(v) = v {
                if !(v.is_finite() && v > 0.0) {
                    return err(k, format!("must be a positive number when given, got {v}"));
                }
            }
        }
        let ps = &self.primary_suspension;
        for (k, c) in [
            (
                "primary_suspension.vertical_damping_ns_per_m",
                Some(ps.vertical_damping_ns_per_m),
            ),
            (
                "primary_suspension.lateral_damping_ns_per_m",
                ps.lateral_damping_ns_per_m,
            ),
            (
                "primary_suspension.longitudinal_damping_ns_per_m",
                ps.longitudinal_damping_ns_per_m,
            ),
        ] {
            if let Some(c) = c {
                if !(c.is_finite() && c >= 0.0) {
                    return err(k, format!("must be >= 0, got {c}"));
                }
            }
        }
        if self.brake_discs > 3 {
            return err(
                "brake_discs",
                format!("must be in 0..=3, got {}", self.brake_discs),
            );
        }
        Ok(())
    }
}

/// Rail fastener (per rail seat): springs and dashpots in three directions.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Fastener {
    pub vertical_stiffness_n_per_m: f64,
    pub vertical_damping_ns_per_m: f64,
    pub lateral_stiffness_n_per_m: f64,
    pub lateral_damping_ns_per_m: f64,
    pub longitudinal_stiffness_n_per_m: f64,
    pub longitudinal_damping_ns_per_m: f64,
}

/// Kind of support under the fasteners.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum SupportKind {
    /// Short (twin-block) sleepers embedded in a monolithic concrete bed.
    ShortSleepers,
    /// Long sleepers embedded in a monolithic slab.
    MonolithicSleepers,
    /// Ladder sleepers: longitudinal concrete beams on elastic pads.
    LadderSleepers,
    /// Concrete slab on a (stiff) foundation.
    ConcreteSlab,
    /// Steel-spring floating slab.
    FloatingSlab,
    /// CRTS II ballastless slab on CA mortar and a concrete base.
    Crts2Slab,
}

/// Cross-section and material of a rail (e.g. CHN60), for the FE rail model.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RailSection {
    pub mass_kg_per_m: f64,
    pub area_m2: f64,
    /// Second moment of area for vertical bending (about the horizontal axis), m⁴.
    pub second_moment_vertical_m4: f64,
    /// Second moment of area for lateral bending (about the vertical axis), m⁴.
    pub second_moment_lateral_m4: f64,
    /// Saint-Venant torsion constant, m⁴.
    pub torsion_constant_m4: f64,
    pub height_m: f64,
    pub head_width_m: f64,
    pub foot_width_m: f64,
    pub density_kg_per_m3: f64,
    pub young_modulus_pa: f64,
    pub poisson_ratio: f64,
}

impl RailSection {
    fn validate(&self, file: &str, key: &str) -> Result<()> {
        let err =
            |k: &str, m: String| Err(ConfigError::new(file, format!("{key}.rail_section.{k}"), m));
        for (k, v) in [
            ("mass_kg_per_m", self.mass_kg_per_m),
            ("area_m2", self.area_m2),
            ("second_moment_vertical_m4", self.second_moment_vertical_m4),
            ("second_moment_lateral_m4", self.second_moment_lateral_m4),
            ("torsion_constant_m4", self.torsion_constant_m4),
            ("height_m", self.height_m),
            ("head_width_m", self.head_width_m),
            ("foot_width_m", self.foot_width_m),
            ("density_kg_per_m3", self.density_kg_per_m3),
            ("young_modulus_pa", self.young_modulus_pa),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return err(k, format!("must be a positive number, got {v}"));
            }
        }
        if !(self.poisson_ratio > 0.0 && self.poisson_ratio < 0.5) {
            return err(
                "poisson_ratio",
                format!("must be in (0, 0.5), got {}", self.poisson_ratio),
            );
        }
        Ok(())
    }
}

/// A track form: rail, fasteners and the support below them.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TrackForm {
    /// Free text (documentation only; may be left out of an inline track form).
    #[serde(default)]
    pub description: String,
    /// Rail profile name (e.g. "CHN60").
    pub rail: String,
    /// Section and material of that rail; every built-in form gives it, an inline form may not.
    #[serde(default)]
    pub rail_section: Option<RailSection>,
    pub gauge_m: f64,
    pub fastener_spacing_m: f64,
    pub fastener: Fastener,
    pub support: SupportKind,
    /// Support parameters (masses, dimensions, stiffnesses, damping) by name, SI units in the key.
    #[serde(default)]
    pub support_parameters: BTreeMap<String, f64>,
    /// Citation for each number above (key -> source).
    #[serde(default)]
    pub sources: BTreeMap<String, String>,
}

impl TrackForm {
    /// A support parameter by name (`support_parameters` key), None when absent.
    pub fn support_parameter(&self, name: &str) -> Option<f64> {
        self.support_parameters.get(name).copied()
    }

    pub(crate) fn validate(&self, file: &str, key: &str) -> Result<()> {
        let err = |k: &str, m: String| Err(ConfigError::new(file, format!("{key}.{k}"), m));
        if !(self.fastener_spacing_m > 0.2 && self.fastener_spacing_m < 2.0) {
            return err(
                "fastener_spacing_m",
                format!("must be in (0.2, 2.0) m, got {}", self.fastener_spacing_m),
            );
        }
        if !(self.gauge_m > 0.9 && self.gauge_m < 1.8) {
            return err(
                "gauge_m",
                format!("must be in (0.9, 1.8) m, got {}", self.gauge_m),
            );
        }
        // The fastener's ranges (stiffnesses > 0, dashpots >= 0) are checked where they are
        // used, by the FE model's inputs (`fe::inputs::FastenerInputs::validate`, run by
        // `modes::check_line` before any computation: exit 2 naming the line file, the section,
        // the form and the key); nothing else reads them.
        if let Some(r) = &self.rail_section {
            r.validate(file, key)?;
        }
        for (k, &v) in &self.support_parameters {
            let name = format!("support_parameters.{k}");
            if !KNOWN_SUPPORT_PARAMETERS.contains(&k.as_str()) {
                return err(
                    &name,
                    format!(
                        "unknown support parameter (a typo would silently give the default); \
                         expected one of {}",
                        KNOWN_SUPPORT_PARAMETERS.join(", ")
                    ),
                );
            }
            if let Some(why) = support_parameter_range(k, v) {
                return err(&name, format!("{why}, got {v}"));
            }
        }
        Ok(())
    }
}

/// Every `support_parameters` key the FE track model reads or the library documents (SI unit
/// in the name). Unknown keys are errors (contract §4): a misspelt optional key would otherwise
/// fall back to its default silently (e.g. no bed damping).
pub const KNOWN_SUPPORT_PARAMETERS: &[&str] = &[
    "base_density_kg_per_m3",
    "base_horizontal_modulus_n_per_m3",
    "base_poisson_ratio",
    "base_thickness_m",
    "base_width_m",
    "base_young_modulus_pa",
    "bed_lateral_damping_ns_per_m",
    "bed_lateral_stiffness_n_per_m",
    "bed_longitudinal_damping_ns_per_m",
    "bed_longitudinal_stiffness_n_per_m",
    "bed_vertical_damping_ns_per_m",
    "bed_vertical_stiffness_n_per_m",
    "foundation_lateral_damping_ns_per_m",
    "foundation_lateral_stiffness_n_per_m",
    "foundation_modulus_n_per_m3",
    "foundation_vertical_damping_ns_per_m",
    "foundation_vertical_stiffness_n_per_m",
    "ladder_beam_depth_m",
    "ladder_beam_length_m",
    "ladder_beam_mass_kg",
    "ladder_beam_width_m",
    "ladder_support_lateral_damping_ns_per_m",
    "ladder_support_lateral_stiffness_n_per_m",
    "ladder_support_spacing_m",
    "ladder_support_vertical_damping_ns_per_m",
    "ladder_support_vertical_stiffness_n_per_m",
    "model_rail_length_m",
    "mortar_density_kg_per_m3",
    "mortar_poisson_ratio",
    "mortar_thickness_m",
    "mortar_young_modulus_pa",
    "rail_seat_cant_slope",
    "railpad_density_kg_per_m3",
    "railpad_poisson_ratio",
    "railpad_thickness_m",
    "railpad_young_modulus_pa",
    "slab_density_kg_per_m3",
    "slab_length_m",
    "slab_mass_kg",
    "slab_poisson_ratio",
    "slab_thickness_m",
    "slab_width_m",
    "slab_young_modulus_pa",
    "sleeper_density_kg_per_m3",
    "sleeper_height_m",
    "sleeper_length_m",
    "sleeper_mass_kg",
    "sleeper_poisson_ratio",
    "sleeper_width_m",
    "sleeper_young_modulus_pa",
    "spring_lateral_damping_ns_per_m",
    "spring_lateral_stiffness_n_per_m",
    "spring_spacing_lateral_m",
    "spring_spacing_longitudinal_m",
    "spring_vertical_damping_ns_per_m",
    "spring_vertical_stiffness_n_per_m",
    "springs_per_slab",
];

/// The physical range of a support parameter by the unit in its name; `None` when `v` is in
/// it, else what is expected.
pub fn support_parameter_range(key: &str, v: f64) -> Option<&'static str> {
    let ok = |c: bool, why| (!c).then_some(why);
    if !v.is_finite() {
        return Some("must be a finite number");
    }
    if key.ends_with("_poisson_ratio") {
        ok(v > 0.0 && v < 0.5, "a Poisson ratio must be in (0, 0.5)")
    } else if key.ends_with("_ns_per_m") {
        ok(v >= 0.0, "a damping must be >= 0 N·s/m")
    } else if key == "rail_seat_cant_slope" {
        ok(
            (0.0..=0.1).contains(&v),
            "a rail seat cant slope must be in 0..0.1",
        )
    } else {
        // Moduli, densities, masses, lengths, stiffnesses, counts.
        ok(v > 0.0, "must be > 0")
    }
}

/// The vehicle library: key -> vehicle.
#[derive(Debug, Clone)]
pub struct VehicleLibrary {
    pub vehicles: BTreeMap<String, Vehicle>,
}

impl VehicleLibrary {
    pub fn parse(file: &str, text: &str) -> Result<VehicleLibrary> {
        let vehicles: BTreeMap<String, Vehicle> = parse_yaml(file, text)?;
        for (k, v) in &vehicles {
            v.validate(file, k)?;
        }
        Ok(VehicleLibrary { vehicles })
    }
}

/// The track-form library: key -> track form.
#[derive(Debug, Clone)]
pub struct TrackFormLibrary {
    pub forms: BTreeMap<String, TrackForm>,
}

impl TrackFormLibrary {
    pub fn parse(file: &str, text: &str) -> Result<TrackFormLibrary> {
        let forms: BTreeMap<String, TrackForm> = parse_yaml(file, text)?;
        for (k, v) in &forms {
            v.validate(file, k)?;
        }
        Ok(TrackFormLibrary { forms })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{DEFAULT_TRACK_FORMS, DEFAULT_VEHICLES};
    use crate::yaml::Value;
    use std::collections::BTreeSet;
    use std::f64::consts::PI;

    const G: f64 = 9.80665;

    fn vehicles() -> VehicleLibrary {
        VehicleLibrary::parse("config/vehicles.yaml", DEFAULT_VEHICLES).unwrap()
    }

    fn forms() -> TrackFormLibrary {
        TrackFormLibrary::parse("config/track_forms.yaml", DEFAULT_TRACK_FORMS).unwrap()
    }

    /// Walks one library entry (as YAML) and collects its dotted key paths: `numeric` gets the
    /// paths whose value is a number or a list of numbers, `all` every leaf path.
    fn collect_paths(
        prefix: &str,
        v: &Value,
        numeric: &mut BTreeSet<String>,
        all: &mut BTreeSet<String>,
    ) {
        match v {
            Value::Object(m) => {
                for (k, v) in m {
                    let k = k.as_str();
                    if prefix.is_empty() && k == "sources" {
                        continue;
                    }
                    let path = if prefix.is_empty() {
                        k.to_string()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    collect_paths(&path, v, numeric, all);
                }
            }
            Value::Number(_) => {
                numeric.insert(prefix.to_string());
                all.insert(prefix.to_string());
            }
            Value::Array(s) => {
                assert!(
                    s.iter().all(|x| matches!(x, Value::Number(_))),
                    "{prefix}: only lists of numbers are expected"
                );
                numeric.insert(prefix.to_string());
                all.insert(prefix.to_string());
            }
            _ => {
                all.insert(prefix.to_string());
            }
        }
    }

    /// For every entry of a library file: each number has a non-empty source, and each source
    /// names a key that exists (no stale or misspelt citations).
    fn check_sources(file: &str, text: &str) -> usize {
        let doc: Value = crate::yaml::from_str(text).unwrap();
        let entries = doc.as_object().unwrap();
        let mut n_cited = 0;
        for (name, entry) in entries {
            let name = name.as_str();
            let (mut numeric, mut all) = (BTreeSet::new(), BTreeSet::new());
            collect_paths("", entry, &mut numeric, &mut all);
            let sources = entry
                .get("sources")
                .and_then(Value::as_object)
                .unwrap_or_else(|| panic!("{file}: {name} has no sources"));
            let cited: BTreeMap<String, String> = sources
                .iter()
                .map(|(k, v)| (k.to_string(), v.as_str().unwrap_or("").to_string()))
                .collect();
            for key in &numeric {
                let c = cited.get(key);
                assert!(
                    c.is_some_and(|c| c.trim().len() > 10),
                    "{file}: {name}.{key} has no (meaningful) source"
                );
            }
            for key in cited.keys() {
                assert!(
                    all.contains(key),
                    "{file}: {name}.sources.{key} cites a key that does not exist"
                );
            }
            n_cited += numeric.len();
        }
        n_cited
    }

    #[test]
    fn every_library_number_has_a_source() {
        let nv = check_sources("config/vehicles.yaml", DEFAULT_VEHICLES);
        let nt = check_sources("config/track_forms.yaml", DEFAULT_TRACK_FORMS);
        // 5 vehicles x at least 10 numbers; 6 track forms x at least 20 numbers.
        assert!(nv >= 50, "only {nv} vehicle numbers found");
        assert!(nt >= 120, "only {nt} track-form numbers found");
    }

    #[test]
    fn every_number_source_check_catches_a_missing_citation() {
        // The checker itself must fail when a number loses its source.
        let broken = DEFAULT_VEHICLES.replacen(
            "    wheelset_mass_kg: \"Chen2020 Table 2",
            "    wheelset_mass_kgX: \"Chen2020 Table 2",
            1,
        );
        assert_ne!(broken, DEFAULT_VEHICLES);
        let r = std::panic::catch_unwind(|| check_sources("v", &broken));
        assert!(r.is_err());
    }

    #[test]
    fn axle_load_equals_sprung_plus_unsprung_weight() {
        // Static equilibrium on tangent track: axle load = (wheelset + sprung per wheelset)·g.
        // Tolerance 0.1 %: the derived entries are rounded to the kg or the N.
        for (k, v) in &vehicles().vehicles {
            let w = (v.wheelset_mass_kg + v.sprung_mass_per_wheelset_kg) * G;
            let rel = (w - v.axle_load_n).abs() / v.axle_load_n;
            assert!(
                rel < 1e-3,
                "{k}: (m_w + m_s)·g = {w:.0} N vs axle load {} N",
                v.axle_load_n
            );
        }
    }

    #[test]
    fn masses_agree_with_car_data_and_design_axle_loads() {
        let lib = vehicles();
        let v = |k: &str| &lib.vehicles[k];
        // Tianjin Table 1: (26040 + 2·4420)/4 = 8720 kg, the same number the contract gives
        // for the Shanghai type-A car.
        let tare_a = v("metro_a").tare_sprung_mass_per_wheelset_kg().unwrap();
        assert!((tare_a - 8720.0).abs() < 0.5, "{tare_a}");
        assert!((v("metro_a").sprung_mass_per_wheelset_kg - tare_a).abs() < 0.5);
        assert_eq!(v("shanghai_metro").sprung_mass_per_wheelset_kg, tare_a);
        // Chen 2020 Table 2: tare (25020 + 2·2028)/4 = 7269 kg; the Simpack axle-box load
        // (47 kN) implies a loaded car, so sprung must exceed tare by a passenger load of
        // less than a crush-laden B car (6 passengers/m² on about 50 m² ≈ 300 × 60 kg = 18 t).
        let bj = v("beijing_metro_b");
        let tare_b = bj.tare_sprung_mass_per_wheelset_kg().unwrap();
        assert!((tare_b - 7269.0).abs() < 0.5, "{tare_b}");
        let passengers_kg = 4.0 * (bj.sprung_mass_per_wheelset_kg - tare_b);
        assert!(
            passengers_kg > 0.0 && passengers_kg < 18_000.0,
            "{passengers_kg}"
        );
        // Design axle loads (GB 50157): type B <= 14 t, type A <= 16 t; Chinese HSR <= 17 t.
        for (k, limit_t) in [
            ("beijing_metro_b", 14.0),
            ("metro_b", 14.0),
            ("metro_a", 16.0),
            ("shanghai_metro", 16.0),
            ("crh3", 17.0),
        ] {
            let t = v(k).axle_load_n / G / 1000.0;
            assert!(t <= limit_t && t > 0.5 * limit_t, "{k}: {t:.2} t");
        }
        // Reading the SSFST "7000 kg on each single-stage suspension" per axle box instead of
        // per wheelset would break the B-type limit: (2·7000 + 1420) kg > 14 t.
        assert!(2.0 * 7000.0 + v("metro_b").wheelset_mass_kg > 14_000.0);
    }

    #[test]
    fn geometry_matches_the_car_types() {
        let lib = vehicles();
        // (wheelbase, bogie centres): Chen2020 Table 2 / GB 50157 type B, Tianjin Table 1
        // type A, published CRH3.
        for (k, wb, bc) in [
            ("beijing_metro_b", 2.3, 12.6),
            ("metro_b", 2.2, 12.6),
            ("metro_a", 2.5, 15.7),
            ("shanghai_metro", 2.5, 15.7),
            ("crh3", 2.5, 17.375),
        ] {
            let o = &lib.vehicles[k].wheelset_offsets_m;
            assert_eq!(o.len(), 4, "{k}");
            assert!((o[1] - o[0] - wb).abs() < 1e-9, "{k} leading bogie");
            assert!((o[3] - o[2] - wb).abs() < 1e-9, "{k} trailing bogie");
            let centres = 0.5 * (o[2] + o[3]) - 0.5 * (o[0] + o[1]);
            assert!((centres - bc).abs() < 1e-9, "{k} bogie centres {centres}");
        }
    }

    #[test]
    fn wheel_and_gear_wavelengths_from_closed_form() {
        let lib = vehicles();
        let crh3 = &lib.vehicles["crh3"];
        // 860 mm wheel: circumference π·0.86 = 2.7018 m; 81 axle-gear teeth: 33.36 mm.
        assert!((crh3.wheel_circumference_m() - PI * 0.86).abs() < 1e-12);
        let lam = crh3.gear_mesh_wavelength_m().unwrap();
        assert!((lam - PI * 0.86 / 81.0).abs() < 1e-12 && (lam - 0.033356).abs() < 1e-5);
        // Gear ratio 81/29 = 2.793 ≈ the published 2.79.
        assert!((81.0_f64 / 29.0 - 2.79).abs() < 0.01);
        for (k, v) in &lib.vehicles {
            assert!(
                (0.40..=0.46).contains(&v.wheel_radius_m),
                "{k}: {}",
                v.wheel_radius_m
            );
        }
    }

    fn kn_per_mm(n_per_m: f64) -> f64 {
        n_per_m / 1e6
    }

    #[test]
    fn fastener_stiffness_in_the_ranges_the_seeds_report() {
        let lib = forms();
        // SSFST §5.1: metro fastener vertical stiffness 20–60 kN/mm, lateral 5–10 kN/mm.
        for k in ["dtvi2_short_sleeper", "zx2_monolithic", "ssfst_dtvi2"] {
            let f = &lib.forms[k].fastener;
            let kv = kn_per_mm(f.vertical_stiffness_n_per_m);
            assert!((20.0..=60.0).contains(&kv), "{k}: kv {kv} kN/mm");
        }
        // Damping fasteners (Chen2020 §2.3): softer than DTVI2 and below the ordinary range.
        let dtvi2 = lib.forms["dtvi2_short_sleeper"]
            .fastener
            .vertical_stiffness_n_per_m;
        for k in ["cologne_egg_slab", "dtiii2_ladder"] {
            let kv = lib.forms[k].fastener.vertical_stiffness_n_per_m;
            assert!(kn_per_mm(kv) < 20.0 && kv < 0.5 * dtvi2, "{k}: {kv}");
        }
        for k in [
            "dtvi2_short_sleeper",
            "cologne_egg_slab",
            "dtiii2_ladder",
            "zx2_monolithic",
            "ssfst_dtvi2",
        ] {
            let f = &lib.forms[k].fastener;
            let kl = kn_per_mm(f.lateral_stiffness_n_per_m);
            assert!((5.0..=10.0).contains(&kl), "{k}: kl {kl} kN/mm");
            // Pads are stiffer in compression than in shear: every seed fastener has kv > kl
            // (with the lateral range this bounds the damping fasteners from below).
            assert!(
                kn_per_mm(f.vertical_stiffness_n_per_m) > kl,
                "{k}: kv <= kl"
            );
            // Lab and model damping of metro fasteners: 0.5–15 kN·s/m (Chen2020 §2.3,
            // Tianjin §2.1); a kN·s/m <-> N·s/m slip would land far outside.
            for c in [f.vertical_damping_ns_per_m, f.lateral_damping_ns_per_m] {
                assert!((500.0..=15_000.0).contains(&c), "{k}: c {c} N·s/m");
            }
        }
        // The two DTVI2 entries differ only by the seeds' rounding (40.73 vs 40 kN/mm).
        let ss = lib.forms["ssfst_dtvi2"].fastener.vertical_stiffness_n_per_m;
        assert!(((dtvi2 - ss) / dtvi2).abs() < 0.02);
    }

    #[test]
    fn floating_slab_mass_spring_frequency() {
        let f = &forms().forms["ssfst_dtvi2"];
        let p = |n: &str| f.support_parameter(n).unwrap();
        let (l, t, w) = (p("slab_length_m"), p("slab_thickness_m"), p("slab_width_m"));
        let m = p("slab_density_kg_per_m3") * l * t * w;
        assert!((m - 31_218.75).abs() < 0.01 && (m - p("slab_mass_kg")).abs() < 0.01);
        // Spring layout: rows along the slab at 1.25 m, lines across at 1.85 m within 2.7 m.
        let rows = (l / p("spring_spacing_longitudinal_m")).round();
        let lines = (w / p("spring_spacing_lateral_m")).floor() + 1.0;
        assert_eq!(rows * lines, p("springs_per_slab"));
        // Springs sit under every second fastener (1.25 = 2 × 0.625 m).
        assert!((p("spring_spacing_longitudinal_m") - 2.0 * f.fastener_spacing_m).abs() < 1e-12);
        // Slab bounce on its springs: f0 = sqrt(kv / (M / n)) / 2π = 9.27 Hz.
        let kv = p("spring_vertical_stiffness_n_per_m");
        let f0 = (kv / (m / p("springs_per_slab"))).sqrt() / (2.0 * PI);
        assert!((f0 - 9.274).abs() < 0.01, "f0 = {f0} Hz");
        // The seed reports no slab frequency; what it does report: the lowest dominant
        // frequency of the rail vibration on this slab is 76 Hz (SSFST §4.1), which must lie in
        // the isolation region f > √2·f0 of a working floating slab; and steel-spring metro
        // slabs are designed for f0 of about 5–15 Hz.
        assert!((5.0..=15.0).contains(&f0));
        assert!(76.0 > 2f64.sqrt() * f0);
        // With the stiffer common spring of SSFST §5.2 (6.6 kN/mm) f0 scales as sqrt(k).
        let f1 = f0 * (6.6e6_f64 / kv).sqrt();
        assert!((f1 - 10.35).abs() < 0.01 && f1 < 15.0, "{f1}");
    }

    #[test]
    fn derived_support_masses_are_density_times_volume() {
        let lib = forms();
        for (k, mass, dens, dims) in [
            (
                "dtvi2_short_sleeper",
                "sleeper_mass_kg",
                "sleeper_density_kg_per_m3",
                ["sleeper_length_m", "sleeper_width_m", "sleeper_height_m"],
            ),
            (
                "dtiii2_ladder",
                "ladder_beam_mass_kg",
                "sleeper_density_kg_per_m3",
                [
                    "ladder_beam_length_m",
                    "ladder_beam_width_m",
                    "ladder_beam_depth_m",
                ],
            ),
            (
                "crts2_slab",
                "slab_mass_kg",
                "slab_density_kg_per_m3",
                ["slab_length_m", "slab_width_m", "slab_thickness_m"],
            ),
        ] {
            let f = &lib.forms[k];
            let p = |n: &str| f.support_parameter(n).unwrap_or_else(|| panic!("{k}.{n}"));
            let m = p(dens) * dims.iter().map(|d| p(d)).product::<f64>();
            assert!((m - p(mass)).abs() / m < 1e-3, "{k}: {m} vs {}", p(mass));
        }
    }

    #[test]
    fn rail_mass_is_density_times_area() {
        // GB/T 2585: 60.64 kg/m over 77.45 cm² is 7830 kg/m³; the seeds' 7790–7800 kg/m³
        // must reproduce the mass per metre within 1 %.
        for (k, f) in &forms().forms {
            let r = f.rail_section.as_ref().unwrap_or_else(|| panic!("{k}"));
            let m = r.density_kg_per_m3 * r.area_m2;
            assert!(
                (m - r.mass_kg_per_m).abs() / r.mass_kg_per_m < 0.01,
                "{k}: {m}"
            );
            // Vertical bending is the stiff direction of a flat-bottom rail (3217 vs 524 cm⁴).
            assert!(r.second_moment_vertical_m4 > 5.0 * r.second_moment_lateral_m4);
            assert_eq!(f.rail, "CHN60");
        }
    }

    #[test]
    fn support_parameter_names_carry_their_units() {
        const SUFFIXES: [&str; 10] = [
            "_m",
            "_kg",
            "_pa",
            "_ratio",
            "_slope",
            "_n_per_m",
            "_ns_per_m",
            "_n_per_m3",
            "_kg_per_m3",
            "_per_slab",
        ];
        for (k, f) in &forms().forms {
            for name in f.support_parameters.keys() {
                assert!(
                    SUFFIXES.iter().any(|s| name.ends_with(s)),
                    "{k}.support_parameters.{name}: no unit suffix"
                );
            }
        }
    }

    const FORM: &str = "t:\n  description: d\n  rail: CHN60\n  gauge_m: 1.435\n  \
fastener_spacing_m: 0.6\n  fastener: {vertical_stiffness_n_per_m: 4.0e7, vertical_damping_ns_per_m: 1.0e4, \
lateral_stiffness_n_per_m: 9.0e6, lateral_damping_ns_per_m: 2.0e3, longitudinal_stiffness_n_per_m: 9.0e6, \
longitudinal_damping_ns_per_m: 2.0e3}\n  support: concrete_slab\n";

    const SECTION: &str = "  rail_section: {mass_kg_per_m: 60.64, area_m2: 7.745e-3, \
second_moment_vertical_m4: 3.217e-5, second_moment_lateral_m4: 5.24e-6, torsion_constant_m4: 2.27e-6, \
height_m: 0.176, head_width_m: 0.073, foot_width_m: 0.15, density_kg_per_m3: 7800, \
young_modulus_pa: 2.1e11, poisson_ratio: 0.3}\n";

    #[test]
    fn inline_form_without_rail_section_loads() {
        let l = TrackFormLibrary::parse("f.yaml", FORM).unwrap();
        assert!(l.forms["t"].rail_section.is_none());
        let l = TrackFormLibrary::parse("f.yaml", &format!("{FORM}{SECTION}")).unwrap();
        assert_eq!(
            l.forms["t"].rail_section.as_ref().unwrap().area_m2,
            7.745e-3
        );
    }

    #[test]
    fn bad_rail_section_and_masses_name_file_and_key() {
        let e = TrackFormLibrary::parse(
            "f.yaml",
            &format!(
                "{FORM}{}",
                SECTION.replace("poisson_ratio: 0.3", "poisson_ratio: 0.7")
            ),
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.starts_with("f.yaml: t.rail_section.poisson_ratio:") && e.contains("(0, 0.5)"),
            "{e}"
        );
        let e = TrackFormLibrary::parse(
            "f.yaml",
            &format!(
                "{FORM}{}",
                SECTION.replace("area_m2: 7.745e-3", "area_m2: -1")
            ),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("t.rail_section.area_m2"), "{e}");
        let e = TrackFormLibrary::parse(
            "f.yaml",
            &format!("{FORM}{}", SECTION.replace("height_m", "heigth_m")),
        )
        .unwrap_err()
        .to_string();
        assert!(e.starts_with("f.yaml") && e.contains("heigth_m"), "{e}");
        let bad = DEFAULT_VEHICLES.replacen("car_body_mass_kg: 25020", "car_body_mass_kg: -1", 1);
        let e = VehicleLibrary::parse("v.yaml", &bad)
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("v.yaml: beijing_metro_b.car_body_mass_kg:"),
            "{e}"
        );
    }

    /// Every support parameter the FE track model reads (a quoted key with a unit suffix in
    /// src/modes/inputs.rs, where the FE inputs are read from the track form) is a known key,
    /// so a known key can never be refused and a typo never falls back to a default silently.
    #[test]
    fn known_support_parameters_cover_what_the_track_model_reads() {
        let src = include_str!("../modes/inputs.rs");
        let suffixes = [
            "_pa",
            "_m",
            "_kg",
            "_kg_per_m3",
            "_n_per_m",
            "_ns_per_m",
            "_n_per_m3",
            "_ratio",
            "_slope",
        ];
        let mut read = BTreeSet::new();
        for piece in src.split('"').skip(1).step_by(2) {
            let is_key = !piece.is_empty()
                && piece
                    .chars()
                    .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
                && suffixes.iter().any(|s| piece.ends_with(s));
            if is_key && piece != "gauge_m" && piece != "fastener_spacing_m" {
                read.insert(piece.to_string());
            }
        }
        assert!(read.len() > 20, "{read:?}");
        for k in &read {
            assert!(
                KNOWN_SUPPORT_PARAMETERS.contains(&k.as_str()),
                "modes/inputs.rs reads unknown key {k}"
            );
        }
        for f in forms().forms.values() {
            for k in f.support_parameters.keys() {
                assert!(KNOWN_SUPPORT_PARAMETERS.contains(&k.as_str()), "{k}");
            }
        }
    }

    /// A misspelt support parameter, a Poisson ratio ≥ 0.5, a negative dashpot and a vehicle's
    /// negative optional damping or too many brake discs are errors naming file and key.
    #[test]
    fn non_physical_or_unknown_parameters_are_errors() {
        let form = |from: &str, to: &str| {
            assert!(DEFAULT_TRACK_FORMS.contains(from), "{from}");
            TrackFormLibrary::parse("f.yaml", &DEFAULT_TRACK_FORMS.replacen(from, to, 1))
                .unwrap_err()
                .to_string()
        };
        let e = form(
            "    bed_vertical_damping_ns_per_m:",
            "    bed_vertical_dampng_ns_per_m:",
        );
        assert!(
            e.contains("support_parameters.bed_vertical_dampng_ns_per_m") && e.contains("unknown"),
            "{e}"
        );
        let e = form(
            "    mortar_poisson_ratio: 0.2",
            "    mortar_poisson_ratio: 0.6",
        );
        assert!(
            e.contains("crts2_slab.support_parameters.mortar_poisson_ratio")
                && e.contains("(0, 0.5)"),
            "{e}"
        );
        let e = form(
            "    bed_vertical_damping_ns_per_m:",
            "    bed_vertical_damping_ns_per_m: -1 #",
        );
        assert!(e.contains("must be >= 0"), "{e}");
        let veh = |from: &str, to: &str| {
            assert!(DEFAULT_VEHICLES.contains(from), "{from}");
            VehicleLibrary::parse("v.yaml", &DEFAULT_VEHICLES.replacen(from, to, 1))
                .unwrap_err()
                .to_string()
        };
        let e = veh("  brake_discs: 3", "  brake_discs: 4");
        assert!(e.contains("crh3.brake_discs") && e.contains("0..=3"), "{e}");
        let e = veh(
            "    lateral_damping_ns_per_m: ",
            "    lateral_damping_ns_per_m: -",
        );
        assert!(
            e.contains("primary_suspension.lateral_damping_ns_per_m") && e.contains(">= 0"),
            "{e}"
        );
        assert_eq!(vehicles().vehicles["crh3"].brake_discs, 3);
        assert_eq!(vehicles().vehicles["metro_b"].brake_discs, 0);
    }
}
