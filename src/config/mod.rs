//! Configuration: the line description (contract §4), the vehicle and track-form libraries and
//! the analysis settings, each deserialized strictly (`deny_unknown_fields`) into raw structs
//! and then validated as a whole into the types the pipeline uses.
//!
//! Role: source of parameters; knows YAML, nothing about bags or DDS. Units: SI unless the
//! name says otherwise (`speed_limit_kmh`, `superelevation_mm`, `wavelength_cm`).
//!
//! The libraries and analysis settings in `config/` are compiled into the binary
//! (`include_str!`), so `corrmon` runs from any directory; `--config DIR` replaces them.

mod analysis;
mod library;
mod line;

pub use analysis::*;
pub use library::*;
pub use line::*;

use std::path::{Path, PathBuf};

/// A configuration error: names the file, the key (a YAML path like `sections[2].radius_m`)
/// and what was expected. Maps to exit code 2.
#[derive(Debug, thiserror::Error)]
#[error("{file}: {key}: {message}")]
pub struct ConfigError {
    pub file: String,
    pub key: String,
    pub message: String,
}

impl ConfigError {
    pub fn new(file: &str, key: impl Into<String>, message: impl Into<String>) -> ConfigError {
        ConfigError {
            file: file.to_string(),
            key: key.into(),
            message: message.into(),
        }
    }
}

pub type Result<T> = std::result::Result<T, ConfigError>;

pub(crate) const DEFAULT_VEHICLES: &str = include_str!("../../config/vehicles.yaml");
pub(crate) const DEFAULT_TRACK_FORMS: &str = include_str!("../../config/track_forms.yaml");
pub(crate) const DEFAULT_ANALYSIS: &str = include_str!("../../config/analysis.yaml");

/// Everything the pipeline needs besides the line: libraries and analysis settings.
#[derive(Debug, Clone)]
pub struct Libraries {
    pub vehicles: VehicleLibrary,
    pub track_forms: TrackFormLibrary,
    pub analysis: Analysis,
}

impl Libraries {
    /// The libraries compiled into the binary (copies of `config/*.yaml`).
    pub fn builtin() -> Result<Libraries> {
        Ok(Libraries {
            vehicles: VehicleLibrary::parse("config/vehicles.yaml", DEFAULT_VEHICLES)?,
            track_forms: TrackFormLibrary::parse("config/track_forms.yaml", DEFAULT_TRACK_FORMS)?,
            analysis: Analysis::parse("config/analysis.yaml", DEFAULT_ANALYSIS)?,
        })
    }

    /// Loads `vehicles.yaml`, `track_forms.yaml` and `analysis.yaml` from `dir`; a file that is
    /// absent falls back to the built-in copy.
    pub fn load_dir(dir: &Path) -> Result<Libraries> {
        let shown = dir.display().to_string();
        if !dir.is_dir() {
            return Err(ConfigError::new(
                &shown,
                "--config",
                "is not a directory (expected one holding vehicles.yaml, track_forms.yaml and/or analysis.yaml)",
            ));
        }
        if !["vehicles.yaml", "track_forms.yaml", "analysis.yaml"]
            .iter()
            .any(|f| dir.join(f).exists())
        {
            return Err(ConfigError::new(
                &shown,
                "--config",
                "holds none of vehicles.yaml, track_forms.yaml, analysis.yaml",
            ));
        }
        let builtin = Libraries::builtin()?;
        let read = |name: &str| -> Result<Option<(String, String)>> {
            let path: PathBuf = dir.join(name);
            if !path.exists() {
                return Ok(None);
            }
            let text = std::fs::read_to_string(&path).map_err(|e| {
                ConfigError::new(
                    &path.display().to_string(),
                    "(file)",
                    format!("cannot read: {e}"),
                )
            })?;
            Ok(Some((path.display().to_string(), text)))
        };
        Ok(Libraries {
            vehicles: match read("vehicles.yaml")? {
                Some((f, t)) => VehicleLibrary::parse(&f, &t)?,
                None => builtin.vehicles,
            },
            track_forms: match read("track_forms.yaml")? {
                Some((f, t)) => TrackFormLibrary::parse(&f, &t)?,
                None => builtin.track_forms,
            },
            analysis: match read("analysis.yaml")? {
                Some((f, t)) => Analysis::parse(&f, &t)?,
                None => builtin.analysis,
            },
        })
    }
}

/// Deserialises a YAML document (`crate::yaml`: a key repeated in any mapping is refused
/// with its line, hostile documents are bounded), errors naming the file and the line.
pub(crate) fn parse_yaml<T: serde::de::DeserializeOwned>(file: &str, text: &str) -> Result<T> {
    crate::yaml::from_str(text).map_err(|e| yaml_error(file, e))
}

/// Turns a YAML error into a ConfigError naming the file and the line and column.
pub(crate) fn yaml_error(file: &str, e: crate::yaml::Error) -> ConfigError {
    let (place, msg) = crate::yaml::describe(&e);
    ConfigError::new(file, place.unwrap_or_else(|| "(document)".into()), msg)
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = "line_id: t\nvehicle: metro_b\nfriction_coefficient: 0.4\nsections:\n\
  - {id: A, start_m: 0, end_m: 100, track_form: dtvi2_short_sleeper, traction: coasting, speed_limit_kmh: 60}\n\
  - {id: B, start_m: 100, end_m: 300, radius_m: 350, curve: left, superelevation_mm: 120, track_form: ssfst_dtvi2, traction: braking, speed_limit_kmh: 60}\n";

    fn libs() -> Libraries {
        Libraries::builtin().expect("built-in libraries load")
    }

    #[test]
    fn builtin_libraries_have_every_contract_key() {
        let l = libs();
        for k in [
            "dtvi2_short_sleeper",
            "cologne_egg_slab",
            "dtiii2_ladder",
            "zx2_monolithic",
            "ssfst_dtvi2",
            "crts2_slab",
        ] {
            assert!(l.track_forms.forms.contains_key(k), "track form {k}");
        }
        for k in [
            "beijing_metro_b",
            "metro_a",
            "metro_b",
            "shanghai_metro",
            "crh3",
        ] {
            assert!(l.vehicles.vehicles.contains_key(k), "vehicle {k}");
        }
    }

    #[test]
    fn good_line_loads_and_derives_rails_and_saturation() {
        let line = Line::parse("l.yaml", GOOD, &libs()).unwrap();
        assert_eq!(line.sections.len(), 2);
        let b = &line.sections[1];
        // Left-hand curve: left rail is the inner (low) rail.
        assert_eq!(b.rail_for_side(Side::Left), Rail::Inner);
        assert_eq!(b.rail_for_side(Side::Right), Rail::Outer);
        // R 350 < 450: both rails laterally saturated; braking adds nothing new.
        assert_eq!(b.saturation, vec![Rail::Inner, Rail::Outer]);
        // Tangent, coasting: none.
        assert!(line.sections[0].saturation.is_empty());
        assert_eq!(line.section_at(150.0), Some(1));
        assert_eq!(line.section_at(100.0), Some(1));
        assert_eq!(line.section_at(-1.0), None);
        assert_eq!(line.section_at(300.0), None);
    }

    #[test]
    fn coordinates_interpolate_linearly_and_cover_only_their_range() {
        let text = format!(
            "{GOOD}coordinates:\n  - {{chainage_m: 0, lon: 120.0, lat: 31.0}}\n  \
             - {{chainage_m: 100, lon: 120.001, lat: 31.0}}\n  \
             - {{chainage_m: 300, lon: 120.001, lat: 31.002}}\n"
        );
        let line = Line::parse("l.yaml", &text, &libs()).unwrap();
        assert_eq!(line.coordinates.len(), 3);
        let (lon, lat) = line.position_at(50.0).unwrap();
        assert!((lon - 120.0005).abs() < 1e-12 && (lat - 31.0).abs() < 1e-12);
        let (lon, lat) = line.position_at(250.0).unwrap();
        assert!((lon - 120.001).abs() < 1e-12 && (lat - 31.0015).abs() < 1e-12);
        assert_eq!(line.position_at(300.0), Some((120.001, 31.002)));
        assert_eq!(line.position_at(300.5), None);
        assert_eq!(line.position_at(-0.1), None);
        // Section B (100..300): its ends and the one point between them (none strictly inside).
        assert_eq!(
            line.path_between(100.0, 300.0).unwrap(),
            vec![(120.001, 31.0), (120.001, 31.002)]
        );
        assert_eq!(line.path_between(50.0, 200.0).unwrap().len(), 3);
        assert!(Line::parse("l.yaml", GOOD, &libs())
            .unwrap()
            .coordinates
            .is_empty());
    }

    #[test]
    fn bad_coordinates_name_the_point_and_the_expectation() {
        let bad = |pts: &str| {
            let text = format!("{GOOD}coordinates: {pts}\n");
            Line::parse("l.yaml", &text, &libs())
                .unwrap_err()
                .to_string()
        };
        let one = bad("[{chainage_m: 0, lon: 1, lat: 2}]");
        assert!(
            one.contains("coordinates") && one.contains("at least two"),
            "{one}"
        );
        let lat = bad("[{chainage_m: 0, lon: 1, lat: 2}, {chainage_m: 5, lon: 1, lat: 95}]");
        assert!(
            lat.contains("coordinates[1].lat") && lat.contains("-90..90"),
            "{lat}"
        );
        let order = bad("[{chainage_m: 10, lon: 1, lat: 2}, {chainage_m: 10, lon: 1, lat: 2}]");
        assert!(order.contains("coordinates[1].chainage_m"), "{order}");
        let key = bad("[{chainage_m: 0, lon: 1, lat: 2, alt: 3}, {chainage_m: 5, lon: 1, lat: 2}]");
        assert!(key.contains("alt"), "{key}");
    }

    #[test]
    fn derived_saturation_follows_the_radius_thresholds() {
        let c = |r| Geometry::Curve {
            radius_m: r,
            direction: CurveDirection::Right,
        };
        assert_eq!(
            derived_saturation(c(600.0), Traction::Coasting),
            vec![Rail::Outer]
        );
        assert_eq!(
            derived_saturation(c(900.0), Traction::Coasting),
            Vec::<Rail>::new()
        );
        assert_eq!(
            derived_saturation(Geometry::Tangent, Traction::Traction),
            vec![Rail::Left, Rail::Right]
        );
    }

    fn bad(text: &str) -> String {
        Line::parse("bad.yaml", text, &libs())
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn bad_lines_name_file_and_key() {
        let e = bad(&GOOD.replace(
            "speed_limit_kmh: 60}\n- {id: B",
            "speed_limit_kmh: 60, colour: red}\n- {id: B",
        ));
        assert!(
            e.starts_with("bad.yaml: ") && e.contains("unknown field `colour`"),
            "{e}"
        );
        let e = bad(&GOOD.replace("radius_m: 350", "radius_m: -5"));
        assert!(
            e.contains("sections[1].radius_m") && e.contains("> 0"),
            "{e}"
        );
        let e = bad(&GOOD.replace("curve: left, ", ""));
        assert!(
            e.contains("sections[1].curve") && e.contains("left | right"),
            "{e}"
        );
        let e = bad(&GOOD.replace("start_m: 100, end_m: 300", "start_m: 50, end_m: 300"));
        assert!(
            e.contains("sections[1].start_m") && e.contains("overlaps"),
            "{e}"
        );
        let e = bad(&GOOD.replace("start_m: 100, end_m: 300", "start_m: -50, end_m: -10"));
        assert!(e.contains("sorted"), "{e}");
        let e = bad(&GOOD.replace("ssfst_dtvi2", "gravel"));
        assert!(
            e.contains("sections[1].track_form") && e.contains("unknown track form `gravel`"),
            "{e}"
        );
        let e = bad(&GOOD.replace("vehicle: metro_b", "vehicle: tram"));
        assert!(
            e.contains("bad.yaml: vehicle: unknown vehicle `tram`"),
            "{e}"
        );
        let e = bad(&GOOD.replace("traction: braking", "traction: sailing"));
        assert!(e.contains("bad.yaml") && e.contains("sailing"), "{e}");
        // inner/outer do not exist on tangent track.
        let e = bad(&GOOD.replace(
            "traction: coasting,",
            "traction: coasting, saturation: [inner],",
        ));
        assert!(e.contains("sections[0].saturation"), "{e}");
        // A section without μ on a line without a default.
        let e = bad(&GOOD.replace("friction_coefficient: 0.4\n", ""));
        assert!(
            e.contains("sections[0].friction_coefficient") && e.contains("missing"),
            "{e}"
        );
        // An inline vehicle with a key missing: the error names it.
        let inline = "vehicle:\n  wheel_radius_m: 0.42\n";
        let e = bad(&GOOD.replace("vehicle: metro_b\n", inline));
        assert!(
            e.contains("inline vehicle") && e.contains("missing field"),
            "{e}"
        );
    }

    /// YAML that does not parse is refused with its line and column on one line; `.nan` and
    /// `.inf` where a finite number is meant are refused naming the key, in the line and in
    /// the libraries alike.
    #[test]
    fn unparsable_yaml_and_non_finite_numbers() {
        let e = bad(&GOOD.replace("sections:\n", "sections: [\n"));
        assert!(e.starts_with("bad.yaml: line "), "{e}");
        assert!(!e.contains('\n'), "{e}");
        let e = bad("line_id: t\n  vehicle: metro_b\n");
        assert!(e.starts_with("bad.yaml: line 2 column "), "{e}");
        let e = bad("\t- not: [valid\n");
        assert!(e.starts_with("bad.yaml: line 1 column "), "{e}");
        for (from, to, key) in [
            ("radius_m: 350", "radius_m: .nan", "sections[1].radius_m"),
            ("radius_m: 350", "radius_m: .inf", "sections[1].radius_m"),
            (
                "speed_limit_kmh: 60}",
                "speed_limit_kmh: .inf}",
                "sections[0].speed_limit_kmh",
            ),
            (
                "start_m: 100, end_m: 300",
                "start_m: 100, end_m: .inf",
                "sections[1].end_m",
            ),
            (
                "superelevation_mm: 120",
                "superelevation_mm: -.inf",
                "sections[1].superelevation_mm",
            ),
            (
                "friction_coefficient: 0.4",
                "friction_coefficient: .nan",
                "friction_coefficient",
            ),
        ] {
            let text = GOOD.replacen(from, to, 1);
            assert_ne!(text, GOOD, "{from}");
            let e = bad(&text);
            assert!(e.starts_with("bad.yaml: ") && e.contains(key), "{to}: {e}");
        }
        let nan_mass =
            DEFAULT_VEHICLES.replacen("wheelset_mass_kg: ", "wheelset_mass_kg: .nan #", 1);
        assert_ne!(nan_mass, DEFAULT_VEHICLES);
        let e = library::VehicleLibrary::parse("v.yaml", &nan_mass)
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("v.yaml: ") && e.contains("wheelset_mass_kg"),
            "{e}"
        );
        let inf_analysis = DEFAULT_ANALYSIS.replacen("min_samples: 8192", "min_samples: .inf", 1);
        assert_ne!(inf_analysis, DEFAULT_ANALYSIS);
        let e = Analysis::parse("a.yaml", &inf_analysis)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("a.yaml: line "), "{e}");
    }

    /// `--config DIR` must be a directory holding at least one library file (a mistyped path
    /// silently computing with the built-in libraries would cache tables nobody asked for).
    #[test]
    fn duplicate_keys_are_errors_naming_file_path_and_key() {
        // A repeated key in the line: serde's struct check would catch it, the map-typed
        // ones below it would not (the last value won silently).
        let e = bad(&GOOD.replace("vehicle: metro_b\n", "vehicle: metro_b\nvehicle: metro_a\n"));
        assert!(
            e.starts_with("bad.yaml: line 3 column 1: ")
                && e.contains("duplicate mapping key `vehicle`"),
            "{e}"
        );
        let forms = crate::config::DEFAULT_TRACK_FORMS;
        let first = forms
            .find("support_parameters:\n")
            .expect("a form with parameters");
        let start = first + "support_parameters:\n".len();
        let end = start + forms[start..].find('\n').unwrap() + 1;
        let entry = &forms[start..end];
        let doubled = format!("{}{entry}{}", &forms[..end], &forms[end..]);
        let e = library::TrackFormLibrary::parse("forms.yaml", &doubled)
            .unwrap_err()
            .to_string();
        let key = entry.trim().split(':').next().unwrap();
        // The repeat is the line after `end`'s.
        let line = forms[..end].lines().count() + 1;
        assert!(
            e.starts_with(&format!("forms.yaml: line {line} column "))
                && e.contains(&format!("duplicate mapping key `{key}`")),
            "{e}"
        );
        // The same text without the repeat loads.
        assert!(library::TrackFormLibrary::parse("forms.yaml", forms).is_ok());
    }

    /// The built-in copies load through the same parser as a user's file, and a key repeated
    /// in one of them would be refused.
    #[test]
    fn builtin_copies_refuse_a_repeated_key() {
        let builtin = libs();
        assert!(!builtin.vehicles.vehicles.is_empty() && !builtin.track_forms.forms.is_empty());
        // The first key with a value, repeated on the next line.
        let (i, first) = DEFAULT_ANALYSIS
            .lines()
            .enumerate()
            .find(|(_, l)| l.starts_with("  ") && l.contains(": ") && !l.trim().starts_with('#'))
            .expect("a key with a value");
        let mut lines: Vec<&str> = DEFAULT_ANALYSIS.lines().collect();
        lines.insert(i + 1, first);
        let doubled = lines.join("\n");
        let e = Analysis::parse("a", &doubled).unwrap_err().to_string();
        let key = first.trim().split(':').next().unwrap();
        let column = first.len() - first.trim_start().len() + 1;
        assert!(
            e.starts_with(&format!("a: line {} column {column}: ", i + 2))
                && e.contains(&format!("duplicate mapping key `{key}`")),
            "{e}"
        );
    }

    #[test]
    fn config_dir_must_exist_and_hold_a_library() {
        let e = Libraries::load_dir(Path::new("/nonexistent/corrmon-config"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("/nonexistent/corrmon-config") && e.contains("not a directory"),
            "{e}"
        );
        let empty = tempfile::tempdir().unwrap();
        let e = Libraries::load_dir(empty.path()).unwrap_err().to_string();
        assert!(e.contains("holds none of"), "{e}");
        std::fs::write(empty.path().join("vehicles.yaml"), DEFAULT_VEHICLES).unwrap();
        assert!(Libraries::load_dir(empty.path()).is_ok());
    }

    /// Contract §4 leniencies: physical rail names in `saturation` on a curve (left-hand
    /// curve: left = inner), no line-level μ when every section gives one, and an inline
    /// vehicle or track form without the documentation-only `description`.
    #[test]
    fn lines_written_against_the_contract_load() {
        let l = Line::parse(
            "l.yaml",
            &GOOD.replace(
                "traction: braking,",
                "traction: braking, saturation: [left],",
            ),
            &libs(),
        )
        .unwrap();
        assert_eq!(l.sections[1].saturation, vec![Rail::Inner]);
        let l = Line::parse(
            "l.yaml",
            &GOOD.replace(
                "traction: braking,",
                "traction: braking, saturation: [right, outer],",
            ),
            &libs(),
        )
        .unwrap();
        assert_eq!(l.sections[1].saturation, vec![Rail::Outer]);
        let no_default = GOOD
            .replace("friction_coefficient: 0.4\n", "")
            .replace(
                "traction: coasting,",
                "traction: coasting, friction_coefficient: 0.3,",
            )
            .replace(
                "traction: braking,",
                "traction: braking, friction_coefficient: 0.5,",
            );
        let l = Line::parse("l.yaml", &no_default, &libs()).unwrap();
        assert_eq!(l.friction_coefficient, None);
        assert_eq!(l.sections[0].friction_coefficient, 0.3);
        assert_eq!(l.sections[1].friction_coefficient, 0.5);
        // metro_b copied inline without its description.
        let lib = libs();
        let all: crate::yaml::Value = crate::yaml::from_str(DEFAULT_VEHICLES).unwrap();
        let mut v = all["metro_b"].clone();
        v.as_object_mut().unwrap().remove("description");
        let mut text = crate::yaml::to_string(&v).unwrap();
        text = text.lines().map(|l| format!("  {l}\n")).collect::<String>();
        let inline = GOOD.replace("vehicle: metro_b\n", &format!("vehicle:\n{text}"));
        let l = Line::parse("l.yaml", &inline, &lib).unwrap();
        assert_eq!(l.vehicle_key, "inline");
        assert_eq!(
            l.vehicle.wheelset_offsets_m,
            lib.vehicles.vehicles["metro_b"].wheelset_offsets_m
        );
    }
}
