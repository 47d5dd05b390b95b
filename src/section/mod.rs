//! Passage assembly: chainage of every sample, assignment to track sections, one [`Passage`]
//! per (section passage, sensor).
//!
//! Role: transform, incremental (the same code serves replay and the live node). Input: the
//! decoded TrackPosition and AccelChunk messages in log-time order; output: passages, each
//! holding the contiguous, finite sample segments recorded while the sensor was in the section
//! and the sensor's chainage track over that time (copied and densified by
//! [`Passage::materialise`], on the assembler's thread or, deferred, on the consumer's). Times are seconds relative to the first
//! stamp seen (f64 keeps sub-microsecond precision for days); chainage in metres.
//!
//! Where a sensor is:
//! - axle-box sensor of wheelset k: chainage of the leading wheelset (TrackPosition) minus the
//!   vehicle's `wheelset_offsets_m[k-1]` in the direction of travel;
//! - rail (wayside) sensor: fixed at its mounting chainage; its passage is the time the train
//!   is near it: from the leading wheelset `rail_window_m` before the sensor until the last
//!   wheelset is `rail_window_m` past it (one passage per train). Its distance-domain signal is
//!   resampled on the leading wheelset's chainage.
//!
//! Damaged data never stops assembly: gaps, non-finite samples, sample-rate changes, clock
//! jumps and position gaps split the samples into segments and mark the passage
//! `complete = false` with the reasons in `issues`; each anomaly is reported once as a
//! warning line naming the sensor (or topic) and the time.
//!
//! A silence of receive time (no position fix, or no chunk of one sensor, for
//! [`AssemblerOptions::silence_s`]) closes what it leaves open instead of waiting for
//! [`Assembler::finish`] (`silence.rs`).
//!
//! Files: `assembler.rs` (the [`Assembler`]: placing sensors, sections, closing passages),
//! `sensors.rs` (the accelerometer streams and their chunks), `positions.rs` (the position
//! stream, direction of travel, the densified track), `runs.rs` (received chunks held without
//! copying), `passage.rs` (the output types, materialisation), `pool.rs` (buffers back to the
//! run's `BufferPool`), `silence.rs` (silences of receive time).

mod assembler;
mod passage;
mod pool;
mod positions;
mod runs;
mod sensors;
mod silence;
#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_reorder;
#[cfg(test)]
mod tests_silence;

pub use assembler::{Assembler, AssemblerOptions};
pub use passage::{Deferred, Fix, Location, Passage, Segment, SensorInfo};
pub use pool::SamplePool;
