//! Vehicle signatures (role: source, part of the excitation): the roughness ring of one wheel
//! — out-of-roundness and wheel flats over one circumference 2πR — and the gear-mesh ring of
//! the motored wheelsets, both read at the distance the wheel has rolled. Lengths in m
//! (ring positions in m around the wheel), gear-mesh amplitude in m/s².

use super::roughness::Ring;
use super::VehicleSignatures;
use crate::config::Side;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

/// The roughness of the wheel of wheelset `k` on `side` on a ring of spacing `dx` around the
/// circumference `circ`; None when the wheel has neither out-of-roundness nor flats. Draws
/// the random phases (OOR) and flat positions from `rng`, in scenario order.
pub(super) fn wheel_ring(
    sig: &VehicleSignatures,
    k: u16,
    side: Side,
    circ: f64,
    dx: f64,
    rng: &mut ChaCha8Rng,
) -> Option<Ring> {
    let oor: Vec<(f64, f64, f64)> = sig
        .wheel_oor
        .iter()
        .filter(|o| o.wheelset == k && o.side.side() == side)
        .map(|o| {
            (
                o.order as f64,
                o.amplitude_um * 1e-6,
                rng.gen::<f64>() * 2.0 * PI,
            )
        })
        .collect();
    let flats: Vec<(f64, f64, f64)> = sig
        .wheel_flat
        .iter()
        .filter(|f| f.wheelset == k && f.side.side() == side)
        .map(|f| {
            (
                f.depth_mm * 1e-3,
                f.length_mm * 1e-3,
                rng.gen::<f64>() * circ,
            )
        })
        .collect();
    if oor.is_empty() && flats.is_empty() {
        None
    } else {
        Some(Ring::from_fn(circ, dx, |s| {
            let th = 2.0 * PI * s / circ;
            let mut r: f64 = oor.iter().map(|&(n, a, p)| a * (n * th + p).cos()).sum();
            for &(d, l, s0) in &flats {
                // distance to the flat's centre around the wheel
                let ds = (s - s0 + circ / 2.0).rem_euclid(circ) - circ / 2.0;
                if ds.abs() < l / 2.0 {
                    r -= 0.5 * d * (1.0 + (2.0 * PI * ds / l).cos());
                }
            }
            r
        }))
    }
}

/// Gear mesh on the motored wheelsets: A·ring(s), both sides.
pub(super) struct Gear {
    /// cos(2π·teeth·s/2πR + φ) around the wheel.
    pub ring: Ring,
    /// A, m/s².
    pub amplitude_mps2: f64,
    /// Motored wheelsets, 1-based.
    pub wheelsets: Vec<u16>,
}

/// The gear mesh of the scenario, None without one or when the vehicle has no `gear_teeth`.
/// Draws its phase from `rng` (after the wheels'). `n_wheelsets` is the default set.
pub(super) fn gear(
    sig: &VehicleSignatures,
    gear_teeth: Option<u32>,
    circ: f64,
    dx: f64,
    n_wheelsets: u16,
    rng: &mut ChaCha8Rng,
) -> Option<Gear> {
    match (&sig.gear_mesh, gear_teeth) {
        (Some(g), Some(teeth)) => {
            let phase = rng.gen::<f64>() * 2.0 * PI;
            let ring = Ring::from_fn(circ, dx.min(circ / teeth as f64 / 16.0), |s| {
                (2.0 * PI * teeth as f64 * s / circ + phase).cos()
            });
            let wheelsets = g
                .wheelsets
                .clone()
                .unwrap_or_else(|| (1..=n_wheelsets).collect());
            Some(Gear {
                ring,
                amplitude_mps2: g.amplitude_mps2,
                wheelsets,
            })
        }
        _ => None,
    }
}
