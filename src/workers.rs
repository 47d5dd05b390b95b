//! The analysis workers of a front end: threads that run the monitor's jobs
//! ([`Job::run`], pure) and send their results back; one pool per run, shared by nothing.
//!
//! Role: driver plumbing, used by `replay` and the live node alike (the monitor core starts no
//! thread). Jobs go out on one channel; whichever worker is free takes the next; results come
//! back on another, in the order finished: [`Monitor::complete`](crate::monitor::Monitor::complete)
//! applies them in job order whatever that is.

use crate::config::SpectraSettings;
use crate::monitor::{Done, Job, Monitor};
use crate::spectra::Analyser;
use std::sync::{mpsc, Arc, Mutex};

/// Up to four worker threads (one per core), and the jobs handed out but not yet returned.
pub struct Workers {
    jobs: Option<mpsc::Sender<Job>>,
    done: mpsc::Receiver<Done>,
    outstanding: usize,
    threads: Vec<std::thread::JoinHandle<()>>,
}

impl Workers {
    /// Starts one worker per core, at most four; each prepares its analyser for `settings`.
    pub fn start(settings: &SpectraSettings) -> Workers {
        let n = std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
            .clamp(1, 4);
        let (job_tx, job_rx) = mpsc::channel::<Job>();
        let job_rx = Arc::new(Mutex::new(job_rx));
        let (done_tx, done) = mpsc::channel::<Done>();
        let threads = (0..n)
            .map(|i| {
                let (job_rx, done_tx, settings) =
                    (job_rx.clone(), done_tx.clone(), settings.clone());
                std::thread::Builder::new()
                    .name(format!("analysis-{i}"))
                    .spawn(move || {
                        let mut analyser = Analyser::new();
                        // While the input gets to the end of the first section.
                        analyser.prepare(&settings);
                        loop {
                            let next = job_rx.lock().map(|rx| rx.recv());
                            let Ok(Ok(job)) = next else { break };
                            if done_tx.send(job.run(&mut analyser)).is_err() {
                                break;
                            }
                        }
                    })
                    .expect("spawn an analysis thread")
            })
            .collect();
        Workers {
            jobs: Some(job_tx),
            done,
            outstanding: 0,
            threads,
        }
    }

    /// Hands out the monitor's pending jobs and gives it the results that are back; with
    /// `wait`, blocks until at least one result is back (when any is outstanding).
    pub fn turn(&mut self, monitor: &mut Monitor, wait: bool) {
        while let Some(job) = monitor.poll_job() {
            if let Some(jobs) = &self.jobs {
                if jobs.send(job).is_ok() {
                    self.outstanding += 1;
                }
            }
        }
        let mut first = wait;
        while self.outstanding > 0 {
            let done = if first {
                self.done.recv().ok()
            } else {
                self.done.try_recv().ok()
            };
            first = false;
            let Some(done) = done else { break };
            self.outstanding -= 1;
            monitor.complete(done);
        }
    }

    /// Jobs handed out and not yet back.
    pub fn outstanding(&self) -> usize {
        self.outstanding
    }
}

impl Drop for Workers {
    /// Closes the job channel and waits for the threads (each finishes its job first).
    fn drop(&mut self) {
        self.jobs.take();
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}
