// Integration tests: one binary, a module per area.

// dsp: Welch vs scipy goldens, Parseval, resampling, peaks, roughness levels
mod dsp;
// ingest: bags of every supported layout read back equal; damaged bags give one-line errors.
mod ingest;
// record: the recorder's MCAP layout checked with the mcap crate's reader.
mod record;
// sim: the simulator against closed-form transfer functions, ordering, truth.
mod sim;
// replay: the whole pipeline against simulated truth, damaged bags, bad configuration.
mod replay;
// monitor: the core fed from memory equals replay, whatever the chunking; silence; siblings.
mod monitor;
// fe: CHN60 section, hexahedron, assembly, eigen-solvers against closed forms
mod fe;
// fe_model: the coupled wheelset–track model (coarse): CD phenomenon, stability, trends, cache
mod fe_model;
// tidy: architecture invariants read off src/ (pure fe/ and dsp/, unsafe, length, docs, exit)
mod tidy;
// record_rotate: a rotating recording's bag directory read back file by file with the mcap crate;
// copies taken while it is open (a kill -9) read with corrmon::ingest.
mod record_rotate;
// feed: the alert store on SQLite and a throwaway PostgreSQL cluster: idempotence, revisions,
// eight concurrent writers, injection attempts, replay into a store twice.
mod feed;
// fuzz_regressions: the inputs the fuzz targets (fuzz/) found, kept in tests/data/fuzz/: clean
// one-line errors, bounded memory.
mod fuzz_regressions;
