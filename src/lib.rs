//! corrmon: an on-track rail corrugation monitor.
//!
//! Modules in reading order along the data flow (see `ARCHITECTURE.md`):
//! bag or DDS sample -> [`ingest`] -> [`section`] (passages) -> [`dsp`] (spectra, peaks) ->
//! [`judge`] (verdicts, alerts) -> [`record`] (MCAP) and JSONL outputs; [`pipeline`] drives
//! the stages for `replay`; [`sim`] writes synthetic runs with known truth.

pub mod buffers;
pub mod config;
pub mod dsp;
pub mod fe;
pub mod ingest;
pub mod judge;
pub mod modes;
pub mod msg;
pub mod pipeline;
pub mod record;
pub mod section;
pub mod sim;
pub mod spectra;
