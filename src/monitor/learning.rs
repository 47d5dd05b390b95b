//! Vehicle signatures learned while the run goes on.
//!
//! Role: pure state. The policy (written down in ARCHITECTURE.md, "Online vehicle
//! signatures"): after each analysed axle-box passage, the signatures of its sensor are
//! learned again from every observation of that sensor so far, by the same rule the whole
//! run uses ([`signatures::learn`]: a wavelength the vehicle library explains — gear mesh
//! 2πR/teeth, out-of-roundness order 2πR/n — must recur in at least two sections and in
//! `recurrence_fraction` of the sensor's sections so far; an unexplained one in
//! `min_sections` and `unexplained_fraction` of them; four or more orders together are a
//! wheel flat's comb). A signature so confirmed applies to every passage of the sensor, the
//! earlier ones too: the monitor judges them again, and an alert that a signature now
//! explains is withdrawn. Because the rule is the whole run's, the set after the last
//! passage is the one a judgement after the run would use, so the final records and alerts
//! do not depend on the order in which passages came.
//!
//! A wavelength is not taken as a signature at its first sighting, even where the vehicle
//! library explains it: with the default tolerance (1.5 %) and the orders up to 33 that it
//! can tell apart, the wheel's out-of-roundness orders cover most of the 80–300 mm
//! corrugation band, so a first-sight rule would hide real corrugation there.

use crate::config::{SignatureSettings, Vehicle};
use crate::judge::signatures::{self, Observation, Signature, SignatureSet};
use std::collections::BTreeMap;

/// Per sensor: its observations and the signatures learned from them.
#[derive(Debug, Default)]
pub struct Learner {
    sensors: BTreeMap<String, SensorSignatures>,
}

#[derive(Debug, Default)]
struct SensorSignatures {
    observations: Vec<Observation>,
    set: SignatureSet,
}

impl Learner {
    /// Adds an observation; true when the sensor's signatures changed (a signature added,
    /// dropped, or its wavelength or kind changed), so its passages must be judged again.
    pub fn observe(&mut self, o: Observation, vehicle: &Vehicle, s: &SignatureSettings) -> bool {
        let e = self.sensors.entry(o.sensor_id.clone()).or_default();
        e.observations.push(o);
        let set = signatures::learn(&e.observations, vehicle, s);
        let same = set.signatures.len() == e.set.signatures.len()
            && set
                .signatures
                .iter()
                .zip(&e.set.signatures)
                .all(|(a, b)| a.wavelength_mm == b.wavelength_mm && a.kind == b.kind);
        e.set = set;
        !same
    }

    /// The signatures of `sensor_id` now (an empty set for a sensor never observed).
    pub fn set(&self, sensor_id: &str) -> Option<&SignatureSet> {
        self.sensors.get(sensor_id).map(|e| &e.set)
    }

    /// Every signature now, by sensor.
    pub fn all(&self) -> Vec<Signature> {
        self.sensors
            .values()
            .flat_map(|e| e.set.signatures.iter().cloned())
            .collect()
    }
}
