//! corrmon: an on-track rail corrugation monitor.
//!
//! Modules in reading order along the data flow (see `ARCHITECTURE.md`): a bag or a DDS sample
//! -> [`ingest`] (frames) -> [`monitor`], the core both front ends drive: [`section`]
//! (passages) -> [`spectra`] over [`dsp`] (spectra, peaks) -> [`judge`] (vehicle signatures,
//! verdicts) with the mode tables of [`modes`] over [`fe`] -> records, alerts, withdrawals ->
//! sinks: [`record`] (MCAP) and the files of [`replay`]. [`sim`] makes synthetic runs with
//! known truth, [`simulate`] records them as bags; [`buffers`] is the one buffer-recycling
//! policy; [`config`] and [`msg`] are the inputs' types, [`yaml`] the one YAML adapter.

#![deny(unsafe_code)]

// In reading order (rustfmt keeps the order of groups apart).
pub mod buffers;

pub mod config;

pub mod yaml;

pub mod msg;

pub mod ingest;

pub mod section;

pub mod dsp;

pub mod spectra;

pub mod judge;

pub mod fe;

pub mod modes;

pub mod monitor;

pub mod workers;

pub mod record;

pub mod report;

pub mod replay;

pub mod feed;

pub mod node;

pub mod sim;

pub mod simulate;
