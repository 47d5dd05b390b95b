//! The typed inputs of the FE model: what a track form, a vehicle and a section's geometry give
//! the builders ([`super::track`], [`super::wheelset`], [`super::model`]), as plain values with
//! named fields (SI units in the names), and their checks by value.
//!
//! Role: the boundary of `fe`. `fe` knows nothing of the configuration files: the driver
//! ([`crate::modes`]) builds these values from the validated line and libraries (a support's
//! parameters by kind, with the library's keys as field names) and may check them with
//! [`TrackInputs::validate`] and [`VehicleInputs::validate`] before any long computation; the
//! builders run the same checks first, so a bad value is the same [`FeError::BadParameter`]
//! (named by its library key) whether it is found up front or at build time. The checks are
//! pure arithmetic on the values and the mesh options: nothing is meshed or assembled.

use super::beam::BeamSection;
use super::hex::Material;
use super::track::TrackMeshOptions;
use super::wheelset::WheelsetMeshOptions;
use super::FeError;

/// Physical side in the direction of increasing chainage; the left rail is at x > 0.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Side {
    Left,
    Right,
}

/// Rail material (the solid CHN60 rails); None in [`TrackInputs::rail`] is steel
/// ([`Material::STEEL`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RailInputs {
    pub young_modulus_pa: f64,
    pub poisson_ratio: f64,
    pub density_kg_per_m3: f64,
}

/// Rail fastener per rail seat: springs and dashpots in the canted seat frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FastenerInputs {
    pub vertical_stiffness_n_per_m: f64,
    pub vertical_damping_ns_per_m: f64,
    pub lateral_stiffness_n_per_m: f64,
    pub lateral_damping_ns_per_m: f64,
    pub longitudinal_stiffness_n_per_m: f64,
    pub longitudinal_damping_ns_per_m: f64,
}

/// A rectangular concrete beam (slab, base): cross-section and material.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeamInputs {
    pub thickness_m: f64,
    pub width_m: f64,
    pub young_modulus_pa: f64,
    pub poisson_ratio: f64,
    pub density_kg_per_m3: f64,
}

/// The support under the fasteners, per kind (the model of each: [`super::track`]). Field names
/// are the library's `support_parameters` keys without the kind's prefix where the variant
/// names it; optional dashpots are None where the library gives none.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SupportInputs {
    /// Fasteners on rigid ground: monolithic sleepers, or a concrete slab without foundation
    /// parameters (Chen 2020 model 2).
    RigidBase,
    /// A concrete slab as one continuous beam on discrete foundation springs under each seat.
    SlabOnFoundation {
        slab: BeamInputs,
        foundation_vertical_stiffness_n_per_m: f64,
        foundation_vertical_damping_ns_per_m: f64,
        foundation_lateral_stiffness_n_per_m: f64,
        foundation_lateral_damping_ns_per_m: f64,
    },
    /// One rigid block per rail seat on four corner bed springs.
    ShortSleepers {
        sleeper_mass_kg: f64,
        sleeper_length_m: f64,
        sleeper_width_m: f64,
        sleeper_height_m: f64,
        bed_vertical_stiffness_n_per_m: f64,
        bed_lateral_stiffness_n_per_m: f64,
        /// None: no dashpot.
        bed_vertical_damping_ns_per_m: Option<f64>,
        bed_lateral_damping_ns_per_m: Option<f64>,
        /// None: the lateral bed values.
        bed_longitudinal_stiffness_n_per_m: Option<f64>,
        bed_longitudinal_damping_ns_per_m: Option<f64>,
    },
    /// One longitudinal beam per rail on discrete resilient supports.
    LadderSleepers {
        ladder_beam_length_m: f64,
        ladder_beam_width_m: f64,
        ladder_beam_depth_m: f64,
        /// Beam material (the library's sleeper material).
        sleeper_young_modulus_pa: f64,
        sleeper_poisson_ratio: f64,
        sleeper_density_kg_per_m3: f64,
        ladder_support_vertical_stiffness_n_per_m: f64,
        ladder_support_lateral_stiffness_n_per_m: f64,
        /// None: no dashpot.
        ladder_support_vertical_damping_ns_per_m: Option<f64>,
        ladder_support_lateral_damping_ns_per_m: Option<f64>,
        ladder_support_spacing_m: f64,
    },
    /// Steel-spring floating slabs tiling the model.
    FloatingSlab {
        slab_length_m: f64,
        slab: BeamInputs,
        spring_vertical_stiffness_n_per_m: f64,
        spring_lateral_stiffness_n_per_m: f64,
        /// None: no dashpot (the seed gives none).
        spring_vertical_damping_ns_per_m: Option<f64>,
        spring_lateral_damping_ns_per_m: Option<f64>,
        spring_spacing_longitudinal_m: f64,
        spring_spacing_lateral_m: f64,
    },
    /// CRTS II: slab and concrete base as continuous beams, CA mortar and subgrade as layers.
    Crts2Slab {
        slab: BeamInputs,
        mortar_thickness_m: f64,
        mortar_young_modulus_pa: f64,
        mortar_poisson_ratio: f64,
        base: BeamInputs,
        foundation_modulus_n_per_m3: f64,
        base_horizontal_modulus_n_per_m3: f64,
    },
}

/// What the track model is built from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackInputs {
    pub gauge_m: f64,
    pub fastener_spacing_m: f64,
    /// Rail-seat cant (inclination) slope; None: 1:40 = 0.025, the Chinese standard.
    pub rail_seat_cant_slope: Option<f64>,
    /// Rail material; None: steel.
    pub rail: Option<RailInputs>,
    pub fastener: FastenerInputs,
    pub support: SupportInputs,
}

/// Primary suspension of one axle box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SuspensionInputs {
    pub vertical_stiffness_n_per_m: f64,
    pub vertical_damping_ns_per_m: f64,
    pub lateral_stiffness_n_per_m: f64,
    pub longitudinal_stiffness_n_per_m: f64,
    /// None: no dashpot.
    pub lateral_damping_ns_per_m: Option<f64>,
    pub longitudinal_damping_ns_per_m: Option<f64>,
}

/// What the wheelset model takes from the vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleInputs {
    /// Nominal rolling radius, m.
    pub wheel_radius_m: f64,
    /// Library wheelset mass (the solid's shortfall is lumped at the axle boxes), kg.
    pub wheelset_mass_kg: f64,
    pub sprung_mass_per_wheelset_kg: f64,
    /// Static axle load, N.
    pub axle_load_n: f64,
    /// Axle-mounted brake discs (0–3).
    pub brake_discs: usize,
    pub primary_suspension: SuspensionInputs,
}

fn bad(place: &'static str, name: &'static str, value: f64, allowed: &'static str) -> FeError {
    FeError::BadParameter {
        place,
        name,
        value,
        allowed,
    }
}

const TRACK: &str = "track::TrackModel::build";

/// A required positive support parameter.
fn positive(key: &'static str, v: f64) -> Result<f64, FeError> {
    if v > 0.0 && v.is_finite() {
        Ok(v)
    } else {
        Err(bad(TRACK, key, v, "> 0 (support_parameters)"))
    }
}

/// An optional non-negative support parameter (damping); None gives `default`.
fn non_negative_or(key: &'static str, v: Option<f64>, default: f64) -> Result<f64, FeError> {
    match v {
        Some(v) if v >= 0.0 && v.is_finite() => Ok(v),
        Some(v) => Err(bad(TRACK, key, v, ">= 0 (support_parameters)")),
        None => Ok(default),
    }
}

/// The beam's section: its parameters checked as the library's keys `{prefix}_*` first.
fn beam_section(
    names: [&'static str; 5],
    b: &BeamInputs,
    check_size: bool,
) -> Result<BeamSection, FeError> {
    let [t, w, e, nu, rho] = names;
    if check_size {
        positive(t, b.thickness_m)?;
        positive(w, b.width_m)?;
    }
    BeamSection::rectangle(
        positive(e, b.young_modulus_pa)?,
        positive(nu, b.poisson_ratio)?,
        positive(rho, b.density_kg_per_m3)?,
        b.width_m,
        b.thickness_m,
    )
}

const SLAB: [&str; 5] = [
    "slab_thickness_m",
    "slab_width_m",
    "slab_young_modulus_pa",
    "slab_poisson_ratio",
    "slab_density_kg_per_m3",
];
const BASE: [&str; 5] = [
    "base_thickness_m",
    "base_width_m",
    "base_young_modulus_pa",
    "base_poisson_ratio",
    "base_density_kg_per_m3",
];

/// The support parameters in the form the track builder uses them (every default applied),
/// each checked in the builder's order.
#[derive(Debug, Clone)]
pub(crate) enum Support {
    RigidBase,
    SlabOnFoundation {
        t: f64,
        sec: BeamSection,
        kv: f64,
        cv: f64,
        kl: f64,
        cl: f64,
    },
    ShortSleepers {
        mass: f64,
        size: [f64; 3],
        kv: f64,
        kl: f64,
        cv: f64,
        cl: f64,
        klong: f64,
        clong: f64,
    },
    LadderSleepers {
        lb: f64,
        wb: f64,
        hb: f64,
        sec: BeamSection,
        kv: f64,
        kl: f64,
        cv: f64,
        cl: f64,
        spacing: f64,
    },
    FloatingSlab {
        ls: f64,
        t: f64,
        sec: BeamSection,
        kv: f64,
        kl: f64,
        cv: f64,
        cl: f64,
        sz: f64,
        sx: f64,
    },
    Crts2Slab {
        ts: f64,
        ws: f64,
        slab: BeamSection,
        tm: f64,
        em: f64,
        num: f64,
        tb: f64,
        wb: f64,
        base: BeamSection,
        kf: f64,
        kfh: f64,
    },
}

/// The checked values the track builder uses.
#[derive(Debug, Clone)]
pub(crate) struct CheckedTrack {
    pub spacing: f64,
    pub gauge: f64,
    pub cant: f64,
    pub material: Material,
    pub fastener: FastenerInputs,
    pub support: Support,
}

impl TrackInputs {
    /// Checks every value against its physical range and the mesh options (`bays`, the layers)
    /// against theirs, without meshing: the errors [`super::track::TrackModel::build`] would
    /// return for them, in its order.
    pub fn validate(&self, opts: &TrackMeshOptions) -> Result<(), FeError> {
        self.checked(opts).map(|_| ())
    }

    pub(crate) fn checked(&self, opts: &TrackMeshOptions) -> Result<CheckedTrack, FeError> {
        let b = |name, value, allowed| Err(bad(TRACK, name, value, allowed));
        if opts.bays < 4 || !opts.bays.is_multiple_of(2) {
            return b("bays", opts.bays as f64, "even, >= 4");
        }
        if opts.elements_per_bay < 2 || !opts.elements_per_bay.is_multiple_of(2) {
            return b(
                "elements_per_bay",
                opts.elements_per_bay as f64,
                "even, >= 2",
            );
        }
        if opts.support_elements_per_bay < 1 || opts.fine_factor < 1 {
            return b(
                "support_elements_per_bay / fine_factor",
                opts.support_elements_per_bay.min(opts.fine_factor) as f64,
                ">= 1",
            );
        }
        let spacing = self.fastener_spacing_m;
        if !(spacing > 0.2 && spacing < 2.0) {
            return b("fastener_spacing_m", spacing, "(0.2, 2.0) m");
        }
        let gauge = self.gauge_m;
        if !(gauge > 0.9 && gauge < 1.8) {
            return b("gauge_m", gauge, "(0.9, 1.8) m");
        }
        let cant = match self.rail_seat_cant_slope {
            None => 0.025,
            Some(c) if (0.0..=0.1).contains(&c) => c,
            Some(c) => return b("rail_seat_cant_slope", c, "[0, 0.1]"),
        };
        let material = match &self.rail {
            Some(r) => Material {
                e: r.young_modulus_pa,
                nu: r.poisson_ratio,
                rho: r.density_kg_per_m3,
            },
            None => Material::STEEL,
        };
        material.validate()?;
        let f = &self.fastener;
        f.validate()?;
        let length = spacing * opts.bays as f64;
        let support = match self.support {
            SupportInputs::RigidBase => Support::RigidBase,
            SupportInputs::SlabOnFoundation {
                slab,
                foundation_vertical_stiffness_n_per_m,
                foundation_vertical_damping_ns_per_m,
                foundation_lateral_stiffness_n_per_m,
                foundation_lateral_damping_ns_per_m,
            } => Support::SlabOnFoundation {
                t: slab.thickness_m,
                sec: beam_section(SLAB, &slab, true)?,
                kv: positive(
                    "foundation_vertical_stiffness_n_per_m",
                    foundation_vertical_stiffness_n_per_m,
                )?,
                cv: positive(
                    "foundation_vertical_damping_ns_per_m",
                    foundation_vertical_damping_ns_per_m,
                )?,
                kl: positive(
                    "foundation_lateral_stiffness_n_per_m",
                    foundation_lateral_stiffness_n_per_m,
                )?,
                cl: positive(
                    "foundation_lateral_damping_ns_per_m",
                    foundation_lateral_damping_ns_per_m,
                )?,
            },
            SupportInputs::ShortSleepers {
                sleeper_mass_kg,
                sleeper_length_m,
                sleeper_width_m,
                sleeper_height_m,
                bed_vertical_stiffness_n_per_m,
                bed_lateral_stiffness_n_per_m,
                bed_vertical_damping_ns_per_m,
                bed_lateral_damping_ns_per_m,
                bed_longitudinal_stiffness_n_per_m,
                bed_longitudinal_damping_ns_per_m,
            } => {
                let mass = positive("sleeper_mass_kg", sleeper_mass_kg)?;
                let size = [
                    positive("sleeper_length_m", sleeper_length_m)?,
                    positive("sleeper_width_m", sleeper_width_m)?,
                    positive("sleeper_height_m", sleeper_height_m)?,
                ];
                let kv = positive(
                    "bed_vertical_stiffness_n_per_m",
                    bed_vertical_stiffness_n_per_m,
                )?;
                let kl = positive(
                    "bed_lateral_stiffness_n_per_m",
                    bed_lateral_stiffness_n_per_m,
                )?;
                let cv = non_negative_or(
                    "bed_vertical_damping_ns_per_m",
                    bed_vertical_damping_ns_per_m,
                    0.0,
                )?;
                let cl = non_negative_or(
                    "bed_lateral_damping_ns_per_m",
                    bed_lateral_damping_ns_per_m,
                    0.0,
                )?;
                Support::ShortSleepers {
                    mass,
                    size,
                    kv,
                    kl,
                    cv,
                    cl,
                    klong: non_negative_or(
                        "bed_longitudinal_stiffness_n_per_m",
                        bed_longitudinal_stiffness_n_per_m,
                        kl,
                    )?,
                    clong: non_negative_or(
                        "bed_longitudinal_damping_ns_per_m",
                        bed_longitudinal_damping_ns_per_m,
                        cl,
                    )?,
                }
            }
            SupportInputs::LadderSleepers {
                ladder_beam_length_m,
                ladder_beam_width_m,
                ladder_beam_depth_m,
                sleeper_young_modulus_pa,
                sleeper_poisson_ratio,
                sleeper_density_kg_per_m3,
                ladder_support_vertical_stiffness_n_per_m,
                ladder_support_lateral_stiffness_n_per_m,
                ladder_support_vertical_damping_ns_per_m,
                ladder_support_lateral_damping_ns_per_m,
                ladder_support_spacing_m,
            } => {
                let lb = positive("ladder_beam_length_m", ladder_beam_length_m)?;
                let wb = positive("ladder_beam_width_m", ladder_beam_width_m)?;
                let hb = positive("ladder_beam_depth_m", ladder_beam_depth_m)?;
                let sec = BeamSection::rectangle(
                    positive("sleeper_young_modulus_pa", sleeper_young_modulus_pa)?,
                    positive("sleeper_poisson_ratio", sleeper_poisson_ratio)?,
                    positive("sleeper_density_kg_per_m3", sleeper_density_kg_per_m3)?,
                    wb,
                    hb,
                )?;
                Support::LadderSleepers {
                    lb,
                    wb,
                    hb,
                    sec,
                    kv: positive(
                        "ladder_support_vertical_stiffness_n_per_m",
                        ladder_support_vertical_stiffness_n_per_m,
                    )?,
                    kl: positive(
                        "ladder_support_lateral_stiffness_n_per_m",
                        ladder_support_lateral_stiffness_n_per_m,
                    )?,
                    cv: non_negative_or(
                        "ladder_support_vertical_damping_ns_per_m",
                        ladder_support_vertical_damping_ns_per_m,
                        0.0,
                    )?,
                    cl: non_negative_or(
                        "ladder_support_lateral_damping_ns_per_m",
                        ladder_support_lateral_damping_ns_per_m,
                        0.0,
                    )?,
                    spacing: positive("ladder_support_spacing_m", ladder_support_spacing_m)?,
                }
            }
            SupportInputs::FloatingSlab {
                slab_length_m,
                slab,
                spring_vertical_stiffness_n_per_m,
                spring_lateral_stiffness_n_per_m,
                spring_vertical_damping_ns_per_m,
                spring_lateral_damping_ns_per_m,
                spring_spacing_longitudinal_m,
                spring_spacing_lateral_m,
            } => {
                let ls = positive("slab_length_m", slab_length_m)?;
                let sec = beam_section(SLAB, &slab, true)?;
                let s = Support::FloatingSlab {
                    ls,
                    t: slab.thickness_m,
                    sec,
                    kv: positive(
                        "spring_vertical_stiffness_n_per_m",
                        spring_vertical_stiffness_n_per_m,
                    )?,
                    kl: positive(
                        "spring_lateral_stiffness_n_per_m",
                        spring_lateral_stiffness_n_per_m,
                    )?,
                    cv: non_negative_or(
                        "spring_vertical_damping_ns_per_m",
                        spring_vertical_damping_ns_per_m,
                        0.0,
                    )?,
                    cl: non_negative_or(
                        "spring_lateral_damping_ns_per_m",
                        spring_lateral_damping_ns_per_m,
                        0.0,
                    )?,
                    sz: positive(
                        "spring_spacing_longitudinal_m",
                        spring_spacing_longitudinal_m,
                    )?,
                    sx: positive("spring_spacing_lateral_m", spring_spacing_lateral_m)?,
                };
                if length < ls {
                    return b(
                        "bays",
                        opts.bays as f64,
                        "a model at least one slab long (bays * spacing >= slab_length_m)",
                    );
                }
                s
            }
            SupportInputs::Crts2Slab {
                slab,
                mortar_thickness_m,
                mortar_young_modulus_pa,
                mortar_poisson_ratio,
                base,
                foundation_modulus_n_per_m3,
                base_horizontal_modulus_n_per_m3,
            } => {
                let ts = positive(SLAB[0], slab.thickness_m)?;
                let ws = positive(SLAB[1], slab.width_m)?;
                let slab_sec = beam_section(SLAB, &slab, false)?;
                let tm = positive("mortar_thickness_m", mortar_thickness_m)?;
                let em = positive("mortar_young_modulus_pa", mortar_young_modulus_pa)?;
                let num = positive("mortar_poisson_ratio", mortar_poisson_ratio)?;
                let tb = positive(BASE[0], base.thickness_m)?;
                let wb = positive(BASE[1], base.width_m)?;
                let base_sec = beam_section(BASE, &base, false)?;
                Support::Crts2Slab {
                    ts,
                    ws,
                    slab: slab_sec,
                    tm,
                    em,
                    num,
                    tb,
                    wb,
                    base: base_sec,
                    kf: positive("foundation_modulus_n_per_m3", foundation_modulus_n_per_m3)?,
                    kfh: positive(
                        "base_horizontal_modulus_n_per_m3",
                        base_horizontal_modulus_n_per_m3,
                    )?,
                }
            }
        };
        Ok(CheckedTrack {
            spacing,
            gauge,
            cant,
            material,
            fastener: *f,
            support,
        })
    }
}

impl FastenerInputs {
    /// Stiffnesses > 0, dashpots >= 0, all finite (named by the library keys).
    pub fn validate(&self) -> Result<(), FeError> {
        for (name, v) in [
            (
                "fastener.vertical_stiffness_n_per_m",
                self.vertical_stiffness_n_per_m,
            ),
            (
                "fastener.lateral_stiffness_n_per_m",
                self.lateral_stiffness_n_per_m,
            ),
            (
                "fastener.longitudinal_stiffness_n_per_m",
                self.longitudinal_stiffness_n_per_m,
            ),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(bad(TRACK, name, v, "> 0 N/m"));
            }
        }
        for (name, v) in [
            (
                "fastener.vertical_damping_ns_per_m",
                self.vertical_damping_ns_per_m,
            ),
            (
                "fastener.lateral_damping_ns_per_m",
                self.lateral_damping_ns_per_m,
            ),
            (
                "fastener.longitudinal_damping_ns_per_m",
                self.longitudinal_damping_ns_per_m,
            ),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(bad(TRACK, name, v, ">= 0 N*s/m"));
            }
        }
        Ok(())
    }
}

impl VehicleInputs {
    /// Checks the values the wheelset model uses and the mesh options `opts` against their
    /// ranges, without meshing: the errors [`super::wheelset::WheelsetModel::build`] would
    /// return for them, in its order (the suspension and sprung mass only when `opts` includes
    /// them).
    pub fn validate(&self, opts: &WheelsetMeshOptions) -> Result<(), FeError> {
        const PLACE: &str = "wheelset";
        let b = |name, value, allowed| Err(bad(PLACE, name, value, allowed));
        let n = opts.circumferential;
        if !n.is_multiple_of(8) || !(16..=96).contains(&n) {
            return b("circumferential", n as f64, "a multiple of 8 in 16..=96");
        }
        let r0 = self.wheel_radius_m;
        if !(0.3..=0.6).contains(&r0) {
            return b("wheel_radius_m", r0, "0.3..=0.6 m");
        }
        for (name, v) in [
            ("rim_element", opts.rim_element),
            ("seat_element", opts.seat_element),
            ("body_element", opts.body_element),
        ] {
            if !(v > 1e-3 && v <= 0.5) {
                return b(name, v, "0.001..=0.5 m");
            }
        }
        for (name, v) in [
            ("rim_layers", opts.rim_layers),
            ("web_layers", opts.web_layers),
            ("hub_layers", opts.hub_layers),
            ("disc_layers", opts.disc_layers),
            ("web_across", opts.web_across),
        ] {
            if !(1..=20).contains(&v) {
                return b(name, v as f64, "1..=20");
            }
        }
        if !(5.0..=45.0).contains(&opts.flange_arc_step_deg) {
            return b(
                "flange_arc_step_deg",
                opts.flange_arc_step_deg,
                "5..=45 degrees",
            );
        }
        if opts.brake_discs > 3 {
            return b("brake_discs", opts.brake_discs as f64, "0..=3");
        }
        opts.material.validate()?;
        if opts.suspension {
            let ps = &self.primary_suspension;
            for (name, v) in [
                (
                    "sprung_mass_per_wheelset_kg",
                    self.sprung_mass_per_wheelset_kg,
                ),
                ("vertical_stiffness_n_per_m", ps.vertical_stiffness_n_per_m),
                ("lateral_stiffness_n_per_m", ps.lateral_stiffness_n_per_m),
                (
                    "longitudinal_stiffness_n_per_m",
                    ps.longitudinal_stiffness_n_per_m,
                ),
            ] {
                if !(v > 0.0 && v.is_finite()) {
                    return b(name, v, "> 0");
                }
            }
            if !(ps.vertical_damping_ns_per_m >= 0.0 && ps.vertical_damping_ns_per_m.is_finite()) {
                return b(
                    "vertical_damping_ns_per_m",
                    ps.vertical_damping_ns_per_m,
                    ">= 0",
                );
            }
        }
        Ok(())
    }
}
