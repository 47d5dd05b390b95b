//! Analysis jobs: the passages the [`Monitor`](super::Monitor) hands out to be analysed, and
//! the pure function that analyses them.
//!
//! Role: pure computation, run wherever the driver likes (inline, or on worker threads it
//! owns): [`Job::run`] copies a passage's samples out of the received chunks, densifies its
//! track, computes both domains' spectra and peaks, and gives the sample buffers back to the
//! pool. The axle-box passages of one wheelset through one section come as one job and are
//! resampled together ([`Analyser::analyse_many`]); the results do not depend on it.

use super::Analysed;
use crate::buffers::BufferPool;
use crate::config::{Analysis, Line, Rail};
use crate::section::{Location, Passage};
use crate::spectra::{Analyser, PassageSpectra};
use std::sync::Arc;

/// What a job needs besides its passages (shared by every job of a run).
#[derive(Debug)]
pub struct JobContext {
    pub line: Line,
    pub analysis: Analysis,
    pub pool: BufferPool,
}

/// Passages to analyse, with their place in the order of the run.
#[derive(Debug)]
pub struct Job {
    /// Jobs are numbered in the order they were handed out; results are taken in that order.
    pub seq: u64,
    pub passages: Vec<Passage>,
    pub ctx: Arc<JobContext>,
}

/// A job's results.
#[derive(Debug)]
pub struct Done {
    pub seq: u64,
    pub analysed: Vec<Analysed>,
    /// One line per passage that could not be analysed.
    pub warnings: Vec<String>,
}

/// The message of a caught panic.
pub fn panic_text(panic: &(dyn std::any::Any + Send)) -> String {
    panic
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "no message".into())
}

fn internal(panic: &(dyn std::any::Any + Send)) -> String {
    format!(
        "internal error in the analysis ({}); passage skipped",
        panic_text(panic)
    )
}

impl Job {
    /// Analyses the job's passages with `analyser` (a worker's reusable state). A bug in the
    /// analysis of one passage does not take the others with it: that passage is reported as
    /// not analysed.
    pub fn run(self, analyser: &mut Analyser) -> Done {
        let Job {
            seq,
            passages: mut group,
            ctx,
        } = self;
        let Some(first) = group.first() else {
            return Done {
                seq,
                analysed: vec![],
                warnings: vec![],
            };
        };
        let line = &ctx.line;
        let section = &line.sections[first.section_idx];
        // Wheel-flat combs are looked for on axle-box sensors (the wheel above them).
        let circumference = (first.sensor.location == Location::AxleBox)
            .then(|| line.vehicle.wheel_circumference_m());
        // Wayside sensors: segments no longer than the bogie wheelbase.
        let cap = (first.sensor.location == Location::Rail)
            .then(|| crate::spectra::rail_segment_cap_m(&line.vehicle))
            .flatten();
        let (settings, limits) = (&ctx.analysis.spectra, &ctx.analysis.roughness_limit[..]);
        let one = |analyser: &mut Analyser, p: &Passage| {
            let run = std::panic::AssertUnwindSafe(|| {
                analyser.analyse(p, settings, limits, circumference, cap)
            });
            match std::panic::catch_unwind(run) {
                Ok(r) => r.map_err(|e| e.to_string()),
                Err(panic) => {
                    *analyser = Analyser::new();
                    Err(internal(&*panic))
                }
            }
        };
        // The samples are copied and the track densified here, passage by passage, so that
        // a failure loses only its own.
        let mut results: Vec<Option<Result<PassageSpectra, String>>> = group
            .iter_mut()
            .map(|p| {
                let run = std::panic::AssertUnwindSafe(|| p.materialise());
                std::panic::catch_unwind(run)
                    .err()
                    .map(|panic| Err(internal(&*panic)))
            })
            .collect();
        let ready: Vec<usize> = (0..group.len()).filter(|&i| results[i].is_none()).collect();
        if let [i] = ready[..] {
            results[i] = Some(one(analyser, &group[i]));
        } else if ready.len() > 1 {
            let refs: Vec<&Passage> = ready.iter().map(|&i| &group[i]).collect();
            let run = std::panic::AssertUnwindSafe(|| {
                analyser.analyse_many(&refs, settings, limits, circumference, cap)
            });
            let rs: Vec<Result<_, String>> = match std::panic::catch_unwind(run) {
                Ok(rs) => rs
                    .into_iter()
                    .map(|r| r.map_err(|e| e.to_string()))
                    .collect(),
                // One by one, so that only the passage at fault is lost.
                Err(_) => {
                    *analyser = Analyser::new();
                    refs.iter().map(|p| one(analyser, p)).collect()
                }
            };
            for (&i, r) in ready.iter().zip(rs) {
                results[i] = Some(r);
            }
        }
        let mut analysed = Vec::with_capacity(group.len());
        let mut warnings = Vec::new();
        for (mut p, result) in group.into_iter().zip(results) {
            let result = result.unwrap_or_else(|| Err("not analysed".to_string()));
            let rail: Rail = section.rail_for_side(p.sensor.side);
            if let Err(e) = &result {
                warnings.push(format!(
                    "section {} passage {} sensor {}: not analysed: {e}",
                    section.id, p.passage_idx, p.sensor.sensor_id
                ));
            }
            // The sample buffers go back to the pool for the passages to come.
            let samples_used = p.samples_used();
            p.recycle(&ctx.pool);
            analysed.push(Analysed {
                passage: p,
                samples_used,
                rail,
                result,
            });
        }
        Done {
            seq,
            analysed,
            warnings,
        }
    }
}
