//! Shared by the FE measurement examples (`mod common;`): the Suzhou floating-slab case of the
//! README field table and a CPU clock. Not an example itself (cargo only builds
//! `examples/*.rs` and `examples/*/main.rs`).
#![allow(dead_code)]

use corrmon::config::{Libraries, TrackForm, Vehicle};
use corrmon::fe::inputs::Side;
use corrmon::fe::model::SectionInputs;

/// Track form and vehicle of the Suzhou case: SSFST DTVI2 floating slab, metro B.
pub fn suzhou_parts() -> (TrackForm, Vehicle) {
    let libs = Libraries::builtin().expect("built-in libraries");
    (
        libs.track_forms.forms["ssfst_dtvi2"].clone(),
        libs.vehicles.vehicles["metro_b"].clone(),
    )
}

/// The Suzhou section: R 350 m with the outer rail on the right, 120 mm cant, 50 km/h.
pub fn suzhou_inputs(form: &TrackForm, vehicle: &Vehicle) -> SectionInputs {
    SectionInputs {
        track: corrmon::modes::track_inputs(form).expect("complete track form"),
        vehicle: corrmon::modes::vehicle_inputs(vehicle),
        curve: Some((350.0, Side::Right)),
        superelevation_m: 0.12,
        speed_mps: 50.0 / 3.6,
    }
}

/// CPU time of this process (user + system), seconds, from /proc/self/stat (Linux; 100 Hz
/// ticks). The benchmark machine is shared, so CPU time, not wall time, is what is compared.
pub fn cpu() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let rest = s.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |i: usize| f.get(i).and_then(|x| x.parse::<f64>().ok()).unwrap_or(0.0);
    (tick(11) + tick(12)) / 100.0
}
