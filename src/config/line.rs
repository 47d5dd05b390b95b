//! The line description (contract §4): sections with chainage, curvature, track form, traction.
//!
//! Raw serde structs are checked as a whole into [`Line`]: unknown keys, unsorted or
//! overlapping sections, non-positive radius, a curve without direction, unknown library keys
//! are errors naming the file and the key.

use super::{parse_yaml, ConfigError, Libraries, Result, TrackForm, Vehicle};
use serde::Deserialize;

/// Curve direction, seen in the direction of increasing chainage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CurveDirection {
    Left,
    Right,
}

/// Traction state of the train in a section.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Traction {
    Coasting,
    Braking,
    Traction,
}

/// Physical side in the direction of increasing chainage (AccelChunk.side).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Side {
    Left,
    Right,
}

impl Side {
    pub fn from_msg(side: u8) -> Option<Side> {
        match side {
            0 => Some(Side::Left),
            1 => Some(Side::Right),
            _ => None,
        }
    }
}

/// A rail as named in outputs: inner/outer on curves, left/right on tangent track.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Deserialize, serde::Serialize,
)]
#[serde(rename_all = "snake_case")]
pub enum Rail {
    Inner,
    Outer,
    Left,
    Right,
}

impl Rail {
    pub fn as_str(&self) -> &'static str {
        match self {
            Rail::Inner => "inner",
            Rail::Outer => "outer",
            Rail::Left => "left",
            Rail::Right => "right",
        }
    }
}

impl std::fmt::Display for Rail {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Plan geometry of a section.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Geometry {
    Tangent,
    Curve {
        radius_m: f64,
        direction: CurveDirection,
    },
}

/// A library key or an inline definition (contract §4). Deserialised by hand rather than as
/// an untagged enum, so that a wrong inline definition is reported with serde's own message
/// (the missing or unknown field) instead of "did not match any variant".
#[derive(Debug)]
enum VehicleRef {
    Key(String),
    Inline(Box<Vehicle>),
}

#[derive(Debug)]
enum TrackFormRef {
    Key(String),
    Inline(Box<TrackForm>),
}

/// `Ok(Err(key))` for a string, `Ok(Ok(definition))` for a mapping.
fn key_or_inline<'de, D, T>(
    d: D,
    what: &str,
) -> std::result::Result<std::result::Result<T, String>, D::Error>
where
    D: serde::Deserializer<'de>,
    T: serde::de::DeserializeOwned,
{
    use crate::yaml::Value;
    use serde::de::Error;
    match Value::deserialize(d)? {
        Value::String(k) => Ok(Err(k)),
        v @ Value::Object(_) => serde_json::from_value::<T>(v)
            .map(Ok)
            .map_err(|e| D::Error::custom(format!("inline {what}: {e}"))),
        other => Err(D::Error::custom(format!(
            "{what}: expected a library key or an inline {what} mapping, got `{other}`"
        ))),
    }
}

impl<'de> Deserialize<'de> for VehicleRef {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        Ok(match key_or_inline::<D, Vehicle>(d, "vehicle")? {
            Err(k) => VehicleRef::Key(k),
            Ok(v) => VehicleRef::Inline(Box::new(v)),
        })
    }
}

impl<'de> Deserialize<'de> for TrackFormRef {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        Ok(match key_or_inline::<D, TrackForm>(d, "track form")? {
            Err(k) => TrackFormRef::Key(k),
            Ok(t) => TrackFormRef::Inline(Box::new(t)),
        })
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLine {
    line_id: String,
    vehicle: VehicleRef,
    /// Default μ of the sections (contract §4); may be left out when every section gives its own.
    #[serde(default)]
    friction_coefficient: Option<f64>,
    sections: Vec<RawSection>,
    /// Optional plan position of the line (contract §4), for map outputs.
    #[serde(default)]
    coordinates: Option<Vec<RawCoordinate>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCoordinate {
    chainage_m: f64,
    lon: f64,
    lat: f64,
}

/// A point of the line's plan position: WGS84 longitude and latitude (degrees) at a chainage.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coordinate {
    pub chainage_m: f64,
    pub lon: f64,
    pub lat: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSection {
    id: String,
    start_m: f64,
    end_m: f64,
    #[serde(default)]
    radius_m: Option<f64>,
    #[serde(default)]
    curve: Option<CurveDirection>,
    #[serde(default)]
    superelevation_mm: Option<f64>,
    track_form: TrackFormRef,
    traction: Traction,
    speed_limit_kmh: f64,
    #[serde(default)]
    friction_coefficient: Option<f64>,
    #[serde(default)]
    saturation: Option<Vec<Rail>>,
}

/// A validated track section.
#[derive(Debug, Clone, PartialEq)]
pub struct Section {
    pub id: String,
    pub start_m: f64,
    pub end_m: f64,
    pub geometry: Geometry,
    pub superelevation_mm: f64,
    /// Library key of the track form, or `inline` when the line gave it inline.
    pub track_form_key: String,
    pub track_form: TrackForm,
    pub traction: Traction,
    pub speed_limit_kmh: f64,
    /// The section's friction coefficient (its own, else the line's).
    pub friction_coefficient: f64,
    /// Rails whose creep force is saturated: given, or derived from radius and traction.
    pub saturation: Vec<Rail>,
    /// True when `saturation` was given in the line rather than derived.
    pub saturation_given: bool,
}

impl Section {
    /// The rail a wheel or rail sensor on `side` runs on, named as in outputs.
    pub fn rail_for_side(&self, side: Side) -> Rail {
        match (self.geometry, side) {
            (Geometry::Tangent, Side::Left) => Rail::Left,
            (Geometry::Tangent, Side::Right) => Rail::Right,
            (
                Geometry::Curve {
                    direction: CurveDirection::Left,
                    ..
                },
                Side::Left,
            ) => Rail::Inner,
            (
                Geometry::Curve {
                    direction: CurveDirection::Left,
                    ..
                },
                Side::Right,
            ) => Rail::Outer,
            (
                Geometry::Curve {
                    direction: CurveDirection::Right,
                    ..
                },
                Side::Left,
            ) => Rail::Outer,
            (
                Geometry::Curve {
                    direction: CurveDirection::Right,
                    ..
                },
                Side::Right,
            ) => Rail::Inner,
        }
    }

    /// The two rail names of this section (left side first).
    pub fn rails(&self) -> [Rail; 2] {
        [
            self.rail_for_side(Side::Left),
            self.rail_for_side(Side::Right),
        ]
    }

    pub fn length_m(&self) -> f64 {
        self.end_m - self.start_m
    }

    pub fn contains(&self, chainage_m: f64) -> bool {
        chainage_m >= self.start_m && chainage_m < self.end_m
    }

    pub fn radius_m(&self) -> Option<f64> {
        match self.geometry {
            Geometry::Tangent => None,
            Geometry::Curve { radius_m, .. } => Some(radius_m),
        }
    }
}

/// Default saturation (seed Tianjin; DEVELOPERS.md): outer rail lateral creep saturated for
/// R < 800 m, inner for R < 450 m; braking or traction saturates both rails longitudinally;
/// otherwise none.
pub fn derived_saturation(geometry: Geometry, traction: Traction) -> Vec<Rail> {
    let mut rails = Vec::new();
    let names = match geometry {
        Geometry::Tangent => [Rail::Left, Rail::Right],
        Geometry::Curve { .. } => [Rail::Inner, Rail::Outer],
    };
    if let Geometry::Curve { radius_m, .. } = geometry {
        if radius_m < 450.0 {
            rails.push(Rail::Inner);
        }
        if radius_m < 800.0 {
            rails.push(Rail::Outer);
        }
    }
    if traction != Traction::Coasting {
        for r in names {
            if !rails.contains(&r) {
                rails.push(r);
            }
        }
    }
    rails.sort();
    rails
}

/// A validated line description.
#[derive(Debug, Clone)]
pub struct Line {
    pub line_id: String,
    pub vehicle_key: String,
    pub vehicle: Vehicle,
    /// The line's default μ, when it gives one (each section carries its effective μ).
    pub friction_coefficient: Option<f64>,
    /// Sorted by chainage, non-overlapping.
    pub sections: Vec<Section>,
    /// The line's plan position (`coordinates:`), strictly increasing in chainage; empty when
    /// the file gives none (map outputs then fall back to a linear reference by chainage).
    pub coordinates: Vec<Coordinate>,
}

impl Line {
    /// Reads and validates a line file against the libraries.
    pub fn load(path: &std::path::Path, libs: &Libraries) -> Result<Line> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| ConfigError::new(&file, "(file)", format!("cannot read: {e}")))?;
        Line::parse(&file, &text, libs)
    }

    /// Parses and validates line YAML text; `file` names it in errors.
    pub fn parse(file: &str, text: &str, libs: &Libraries) -> Result<Line> {
        let raw: RawLine = parse_yaml(file, text)?;
        let err = |k: String, m: String| Err(ConfigError::new(file, k, m));
        if raw.line_id.trim().is_empty() {
            return err("line_id".into(), "must be a non-empty string".into());
        }
        let (vehicle_key, vehicle) = match raw.vehicle {
            VehicleRef::Key(k) => match libs.vehicles.vehicles.get(&k) {
                Some(v) => (k, v.clone()),
                None => {
                    let known: Vec<&str> =
                        libs.vehicles.vehicles.keys().map(|s| s.as_str()).collect();
                    return err(
                        "vehicle".into(),
                        format!(
                            "unknown vehicle `{k}`; the library has {}",
                            known.join(", ")
                        ),
                    );
                }
            },
            VehicleRef::Inline(v) => {
                v.validate(file, "vehicle")?;
                ("inline".to_string(), *v)
            }
        };
        if let Some(mu) = raw.friction_coefficient {
            check_friction(file, "friction_coefficient", mu)?;
        }
        if raw.sections.is_empty() {
            return err("sections".into(), "must list at least one section".into());
        }
        let mut sections: Vec<Section> = Vec::with_capacity(raw.sections.len());
        for (i, s) in raw.sections.into_iter().enumerate() {
            let key = |k: &str| format!("sections[{i}].{k}");
            if s.id.trim().is_empty() {
                return err(key("id"), "must be a non-empty string".into());
            }
            if sections.iter().any(|p| p.id == s.id) {
                return err(key("id"), format!("duplicate section id `{}`", s.id));
            }
            if !(s.start_m.is_finite() && s.end_m.is_finite() && s.end_m > s.start_m) {
                return err(
                    key("end_m"),
                    format!(
                        "must be greater than start_m ({} .. {})",
                        s.start_m, s.end_m
                    ),
                );
            }
            if let Some(prev) = sections.last() {
                if s.start_m < prev.start_m {
                    return err(
                        key("start_m"),
                        format!(
                            "sections must be sorted by chainage: {} < {} of `{}`",
                            s.start_m, prev.start_m, prev.id
                        ),
                    );
                }
                if s.start_m < prev.end_m {
                    return err(
                        key("start_m"),
                        format!(
                            "overlaps section `{}` which ends at {}",
                            prev.id, prev.end_m
                        ),
                    );
                }
            }
            let geometry = match (s.radius_m, s.curve) {
                (None, None) => Geometry::Tangent,
                (None, Some(_)) => {
                    return err(key("curve"), "a curve direction needs radius_m".into())
                }
                (Some(r), _) if !(r.is_finite() && r > 0.0) => {
                    return err(
                        key("radius_m"),
                        format!("must be > 0 m (omit or null for tangent track), got {r}"),
                    )
                }
                (Some(_), None) => {
                    return err(
                        key("curve"),
                        "missing on a curve: expected left | right".into(),
                    )
                }
                (Some(r), Some(d)) => Geometry::Curve {
                    radius_m: r,
                    direction: d,
                },
            };
            let superelevation_mm = s.superelevation_mm.unwrap_or(0.0);
            if !(superelevation_mm.is_finite() && (0.0..=200.0).contains(&superelevation_mm)) {
                return err(
                    key("superelevation_mm"),
                    format!("must be in 0..200 mm, got {superelevation_mm}"),
                );
            }
            let (track_form_key, track_form) = match s.track_form {
                TrackFormRef::Key(k) => match libs.track_forms.forms.get(&k) {
                    Some(t) => (k, t.clone()),
                    None => {
                        let known: Vec<&str> =
                            libs.track_forms.forms.keys().map(|s| s.as_str()).collect();
                        return err(
                            key("track_form"),
                            format!(
                                "unknown track form `{k}`; the library has {}",
                                known.join(", ")
                            ),
                        );
                    }
                },
                TrackFormRef::Inline(t) => {
                    t.validate(file, &key("track_form"))?;
                    ("inline".to_string(), *t)
                }
            };
            if !(s.speed_limit_kmh.is_finite()
                && s.speed_limit_kmh > 0.0
                && s.speed_limit_kmh <= 400.0)
            {
                return err(
                    key("speed_limit_kmh"),
                    format!("must be in (0, 400] km/h, got {}", s.speed_limit_kmh),
                );
            }
            let friction_coefficient =
                match s.friction_coefficient {
                    Some(mu) => {
                        check_friction(file, &key("friction_coefficient"), mu)?;
                        mu
                    }
                    None => match raw.friction_coefficient {
                        Some(mu) => mu,
                        None => return err(
                            key("friction_coefficient"),
                            "missing: give it here or as the line's default friction_coefficient"
                                .into(),
                        ),
                    },
                };
            let allowed = match geometry {
                Geometry::Tangent => [Rail::Left, Rail::Right],
                Geometry::Curve { .. } => [Rail::Inner, Rail::Outer],
            };
            let (saturation, saturation_given) = match s.saturation {
                Some(rails) => {
                    // On a curve the physical names say which rail is meant too (contract §4:
                    // on a left-hand curve the left rail is the inner rail).
                    let mut rails: Vec<Rail> = rails
                        .into_iter()
                        .map(|r| match (geometry, r) {
                            (Geometry::Curve { direction, .. }, Rail::Left | Rail::Right) => {
                                let left_inner = direction == CurveDirection::Left;
                                if (r == Rail::Left) == left_inner {
                                    Rail::Inner
                                } else {
                                    Rail::Outer
                                }
                            }
                            _ => r,
                        })
                        .collect();
                    for r in &rails {
                        if !allowed.contains(r) {
                            return err(
                                key("saturation"),
                                format!(
                                    "rail `{r}` does not exist here: expected {} or {}",
                                    allowed[0], allowed[1]
                                ),
                            );
                        }
                    }
                    rails.sort();
                    rails.dedup();
                    (rails, true)
                }
                None => (derived_saturation(geometry, s.traction), false),
            };
            sections.push(Section {
                id: s.id,
                start_m: s.start_m,
                end_m: s.end_m,
                geometry,
                superelevation_mm,
                track_form_key,
                track_form,
                traction: s.traction,
                speed_limit_kmh: s.speed_limit_kmh,
                friction_coefficient,
                saturation,
                saturation_given,
            });
        }
        let coordinates = match raw.coordinates {
            None => Vec::new(),
            Some(points) => check_coordinates(file, points)?,
        };
        Ok(Line {
            line_id: raw.line_id,
            vehicle_key,
            vehicle,
            friction_coefficient: raw.friction_coefficient,
            sections,
            coordinates,
        })
    }

    /// (lon, lat) at `chainage_m`, linearly interpolated between the neighbouring points of
    /// `coordinates` (points a few hundred metres apart make the error of interpolating in
    /// degrees negligible beside a GNSS fix); `None` without coordinates or outside their range.
    pub fn position_at(&self, chainage_m: f64) -> Option<(f64, f64)> {
        let c = &self.coordinates;
        let (first, last) = (c.first()?, c.last()?);
        if !(first.chainage_m..=last.chainage_m).contains(&chainage_m) {
            return None;
        }
        let i = c
            .partition_point(|p| p.chainage_m <= chainage_m)
            .clamp(1, c.len() - 1);
        let (a, b) = (c[i - 1], c[i]);
        let t = (chainage_m - a.chainage_m) / (b.chainage_m - a.chainage_m);
        Some((a.lon + t * (b.lon - a.lon), a.lat + t * (b.lat - a.lat)))
    }

    /// The plan path from `start_m` to `end_m` (e.g. a section): the interpolated end points and
    /// every coordinate point between them, as (lon, lat); `None` unless both ends lie within
    /// the coordinates' range.
    pub fn path_between(&self, start_m: f64, end_m: f64) -> Option<Vec<(f64, f64)>> {
        let a = self.position_at(start_m)?;
        let b = self.position_at(end_m)?;
        let mut path = vec![a];
        path.extend(
            self.coordinates
                .iter()
                .filter(|p| p.chainage_m > start_m && p.chainage_m < end_m)
                .map(|p| (p.lon, p.lat)),
        );
        path.push(b);
        Some(path)
    }

    /// The section containing `chainage_m`, by binary search.
    pub fn section_at(&self, chainage_m: f64) -> Option<usize> {
        let i = self.sections.partition_point(|s| s.start_m <= chainage_m);
        if i == 0 {
            return None;
        }
        let s = &self.sections[i - 1];
        s.contains(chainage_m).then_some(i - 1)
    }
}

fn check_coordinates(file: &str, points: Vec<RawCoordinate>) -> Result<Vec<Coordinate>> {
    if points.len() < 2 {
        return Err(ConfigError::new(
            file,
            "coordinates",
            format!("must list at least two points, got {}", points.len()),
        ));
    }
    let mut out: Vec<Coordinate> = Vec::with_capacity(points.len());
    for (i, p) in points.into_iter().enumerate() {
        let key = |k: &str| format!("coordinates[{i}].{k}");
        if !(p.lon.is_finite() && (-180.0..=180.0).contains(&p.lon)) {
            let m = format!(
                "must be a WGS84 longitude in -180..180 degrees, got {}",
                p.lon
            );
            return Err(ConfigError::new(file, key("lon"), m));
        }
        if !(p.lat.is_finite() && (-90.0..=90.0).contains(&p.lat)) {
            let m = format!("must be a WGS84 latitude in -90..90 degrees, got {}", p.lat);
            return Err(ConfigError::new(file, key("lat"), m));
        }
        let prev = out.last().map_or(f64::NEG_INFINITY, |q| q.chainage_m);
        if !(p.chainage_m.is_finite() && p.chainage_m > prev) {
            let m = format!(
                "must be finite and greater than the previous point's ({prev} m), got {}",
                p.chainage_m
            );
            return Err(ConfigError::new(file, key("chainage_m"), m));
        }
        out.push(Coordinate {
            chainage_m: p.chainage_m,
            lon: p.lon,
            lat: p.lat,
        });
    }
    Ok(out)
}

fn check_friction(file: &str, key: &str, mu: f64) -> Result<()> {
    if mu.is_finite() && mu > 0.0 && mu <= 1.0 {
        Ok(())
    } else {
        Err(ConfigError::new(
            file,
            key,
            format!("must be in (0, 1], got {mu}"),
        ))
    }
}
