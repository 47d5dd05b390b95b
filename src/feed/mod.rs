//! The maintenance alert feed: every alert and withdrawal of the monitor, and every section
//! verdict, written to a durable store (SQLite by default, PostgreSQL for a fleet) before it
//! is published anywhere; webhook delivery from that outbox; a read-only HTTP API over it.
//!
//! Role: a sink of the monitor's events (both front ends call [`FeedSink`] where they take
//! the events, before run.mcap / DDS) and the `corrmon feed` service. Files: `store` (schema,
//! migrations, every statement), `sqlite` and `postgres` (the two engines' adapters),
//! `deliver` (webhooks: signature, backoff, dead letters), `api` (axum), `export` (CSV and
//! GeoJSON, pure), `service` (the API and the delivery running together).

pub mod store;

pub mod sqlite;

pub mod postgres;

pub mod export;

pub mod deliver;

pub mod api;

pub mod service;

use crate::monitor::judging::SectionRecord;
use crate::msg::CorrugationAlert;
use std::collections::HashMap;
pub use store::{Store, StoreError};

/// The run's identity in the store: its line and reference time (the time `alert_id`s are
/// made of), so that the same run processed again (or resumed by a restarted node) is the
/// same run.
pub fn run_id(line_id: &str, run_start_ns: u64) -> String {
    format!("{line_id}:{run_start_ns}")
}

/// The front ends' sink: the events of one run into the store, in the order decided.
pub struct FeedSink {
    store: Store,
    /// Per `alert_id`, how many of its events this process has stored (the next ordinal).
    ordinals: HashMap<String, u32>,
    /// Events stored as new rows / found already stored.
    pub new_events: u64,
    pub existing_events: u64,
}

impl FeedSink {
    pub fn new(store: Store) -> FeedSink {
        FeedSink {
            store,
            ordinals: HashMap::new(),
            new_events: 0,
            existing_events: 0,
        }
    }

    pub fn store(&mut self) -> &mut Store {
        &mut self.store
    }

    /// Stores an alert or withdrawal (idempotent, see [`Store::put_alert`]); its revision.
    pub fn alert(&mut self, a: &CorrugationAlert, run_start_ns: u64) -> Result<u32, StoreError> {
        let n = self.ordinals.entry(a.alert_id.clone()).or_insert(0);
        let ordinal = *n;
        let stored = self
            .store
            .put_alert(&run_id(&a.line_id, run_start_ns), a, ordinal)?;
        *n = stored.revision() + 1;
        match stored {
            store::Stored::New(_) => self.new_events += 1,
            store::Stored::Existing(_) => self.existing_events += 1,
        }
        Ok(stored.revision())
    }

    /// Stores a section record's verdict in the history.
    pub fn section(
        &mut self,
        r: &SectionRecord,
        revision: u32,
        run_start_ns: u64,
    ) -> Result<(), StoreError> {
        self.store.put_verdict(&verdict(r, revision, run_start_ns))
    }
}

/// The history row of a section record.
pub fn verdict(r: &SectionRecord, revision: u32, run_start_ns: u64) -> store::Verdict {
    store::Verdict {
        run_id: run_id(&r.line_id, run_start_ns),
        run_start_ns: run_start_ns as i64,
        line_id: r.line_id.clone(),
        section_id: r.section_id.clone(),
        rail: r.rail.as_str().to_string(),
        passage: r.passage as i64,
        sensor_id: r.sensor_id.clone(),
        revision: revision as i64,
        t_start_s: Some(r.t_start_s),
        level: r.level.as_str().to_string(),
        risk_score: Some(r.risk_score),
        dominant_frequency_hz: r.dominant.as_ref().map(|p| p.frequency_hz),
        wavelength_mm: r.dominant.as_ref().map(|p| p.wavelength_mm),
        roughness_excess_db: r.roughness_excess_db,
        chainage_start_m: Some(r.chainage_start_m),
        chainage_end_m: Some(r.chainage_end_m),
        complete: r.complete,
    }
}
