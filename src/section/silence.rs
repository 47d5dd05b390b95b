//! Silences of receive time: a passage left open when data stops (the end of a run, a lost
//! link, a sensor that goes quiet) is closed after `AssemblerOptions::silence_s` of receive
//! time instead of waiting for [`Assembler::finish`].
//!
//! Role: the assembler's only clock. Receive time is the log time given with each input
//! (and to [`Assembler::tick`]); nothing here reads a wall clock, so a bag played faster than
//! real time gives the same passages. A silence is judged at the first tick after it has
//! lasted `silence_s` (every push ticks first, with its own log time, before its input is
//! taken), so it always finds the same inputs taken, and extra ticks change nothing.
//!
//! A stream slower than that by design waits two of its own intervals instead (chunks of
//! several seconds, fixes at 0.5 Hz).
//!
//! - No position fix for `silence_s`: every open passage is closed as `finish` closes it
//!   (up to the last fix; complete if its sensor had entered cleanly and was at the section's
//!   exit edge then, else incomplete: "position fixes stopped at log time …"), the pending
//!   ones are built with the samples received so far; the next fix places every sensor
//!   afresh (a passage it is then inside of did not enter cleanly).
//! - One sensor without a chunk for `silence_s` while it has a passage open or pending (a
//!   wayside sensor may send only while a train is near): its open passage is closed with
//!   the samples received ("sensor went quiet at log time …"), its pending ones are built;
//!   it opens no passage until its chunks resume, and is then placed afresh from its first
//!   new sample.
//!
//! A passage opened after such a closing starts after the samples the closed one took (no
//! sample in two passages), and is incomplete if it starts later than the sensor entered.
//! Each silence is reported once as a warning line naming the topic or sensor and the log
//! time of its last input.

use super::assembler::{Assembler, Pending};
use super::passage::Passage;

impl Assembler {
    /// A clock tick at receive time `now_log_time_ns` (ns, the inputs' log-time clock): closes
    /// what a silence of `silence_s` ended and returns those passages. Every push ticks with
    /// its log time first; a live driver also ticks when no input comes.
    pub fn tick(&mut self, now_log_time_ns: u64) -> Vec<Passage> {
        let silence_ns = ns(self.opts.silence_s);
        let mut closed = false;
        if let Some(last) = self.last_fix_log_ns {
            let wait_ns = silence_ns.max(ns(2.0 * self.pos.typical_dt().unwrap_or(0.0)));
            if !self.positions_quiet && now_log_time_ns > last.saturating_add(wait_ns) {
                self.positions_quiet = true;
                self.close_for_positions(last, wait_ns);
                closed = true;
            }
        }
        let quiet: Vec<(String, u64)> = self
            .sensors
            .iter()
            // Only a sensor with a passage open or pending: a wayside sensor may send only
            // while a train is near.
            .filter(|(_, s)| {
                !s.unusable && !s.quiet && (s.inside.is_some() || !s.pending.is_empty())
            })
            .map(|(key, s)| {
                (
                    key,
                    s.last_chunk_log_ns,
                    silence_ns.max(ns(2.0 * s.chunk_s)),
                )
            })
            .filter(|&(_, last, wait_ns)| now_log_time_ns > last.saturating_add(wait_ns))
            .map(|(key, _, wait_ns)| (key.clone(), wait_ns))
            .collect();
        for (key, wait_ns) in quiet {
            self.close_for_sensor(&key, wait_ns);
            closed = true;
        }
        if closed {
            self.collect_ready(false)
        } else {
            Vec::new()
        }
    }

    /// No fix since log time `last_ns` for `wait_ns`: the open passages closed at the last
    /// fix, the pending ones due now.
    fn close_for_positions(&mut self, last_ns: u64, wait_ns: u64) {
        // When the silence was over (never before the input taken last).
        let decided_ns = last_ns.saturating_add(wait_ns).max(self.last_log_time_ns);
        let t_last = self.pos.last_t();
        let log_s = Self::log_s(last_ns);
        let why = format!("position fixes stopped at log time {log_s:.3} s");
        let mut n = 0;
        // As `finish` closes them: a passage whose sensor was at the section's exit edge at
        // the last fix is complete (the data stopped where the section ends).
        let at_exit: Vec<bool> = self
            .sensors
            .values()
            .map(|s| match (&s.inside, s.last_x) {
                (Some(i), Some((_, xs))) => {
                    i.entered_cleanly && self.near_edge(&s.info, i.section_idx, xs, false)
                }
                _ => false,
            })
            .collect();
        for (s, clean) in self.sensors.values_mut().zip(at_exit) {
            if let Some(i) = s.inside.take() {
                let t_exit = t_last.unwrap_or(i.t_entry).max(i.t_entry);
                s.pending.push(Pending {
                    section_idx: i.section_idx,
                    passage_idx: i.passage_idx,
                    t_entry: i.t_entry,
                    t_exit,
                    clean,
                    deadline: f64::NEG_INFINITY,
                    closed_by: (!clean).then(|| why.clone()),
                    decided_ns: Some(decided_ns),
                });
            }
            for pd in &mut s.pending {
                pd.deadline = f64::NEG_INFINITY;
                pd.decided_ns.get_or_insert(decided_ns);
                s.claimed_until = s.claimed_until.max(pd.t_exit);
                n += 1;
            }
            s.last_x = None;
        }
        self.warnings.push(format!(
            "position fixes stopped at log time {log_s:.3} s (no fix for {:.1} s of receive time): {n} passages closed; the next fix places the sensors afresh",
            Self::log_s(wait_ns)
        ));
    }

    /// Sensor `key` has sent no chunk for `wait_ns`: its open passage closed with the
    /// samples received, its pending ones due now.
    fn close_for_sensor(&mut self, key: &str, wait_ns: u64) {
        let wait_s = Self::log_s(wait_ns);
        let last_input_ns = self.last_log_time_ns;
        let Some(s) = self.sensors.get_mut(key) else {
            return;
        };
        s.quiet = true;
        // When the silence was over, or the input taken last if later (a passage opened
        // after the sensor had gone quiet).
        let decided_ns = s
            .last_chunk_log_ns
            .saturating_add(wait_ns)
            .max(last_input_ns);
        let log_s = Self::log_s(s.last_chunk_log_ns);
        // Half a sample past the last sample received: exactly the samples received.
        let received_to = s
            .runs
            .last()
            .map(|r| r.t_end() - 0.5 / r.fs)
            .unwrap_or(f64::NEG_INFINITY);
        if let Some(i) = s.inside.take() {
            s.pending.push(Pending {
                section_idx: i.section_idx,
                passage_idx: i.passage_idx,
                t_entry: i.t_entry,
                t_exit: received_to.max(i.t_entry),
                clean: false,
                deadline: f64::NEG_INFINITY,
                closed_by: Some(format!("sensor went quiet at log time {log_s:.3} s")),
                decided_ns: Some(decided_ns),
            });
        }
        let mut n = 0;
        for pd in &mut s.pending {
            pd.deadline = f64::NEG_INFINITY;
            pd.decided_ns.get_or_insert(decided_ns);
            s.claimed_until = s.claimed_until.max(pd.t_exit.min(received_to));
            n += 1;
        }
        s.last_x = None;
        self.warnings.push(format!(
            "sensor {} went quiet at log time {log_s:.3} s (no chunk for {wait_s:.1} s of receive time): {n} passages closed with the samples received",
            s.info.sensor_id
        ));
    }
}

/// A duration in ns; NaN is forever (a NaN silence disables the closing).
fn ns(s: f64) -> u64 {
    if s.is_nan() {
        u64::MAX
    } else {
        // Saturates for an infinite duration.
        (s.max(0.0) * 1e9) as u64
    }
}
