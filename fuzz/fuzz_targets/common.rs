//! What the fuzz targets share: a scratch directory on tmpfs, the demo line and libraries
//! (parsed once), and the replay's read -> decode -> assemble -> analyse path over a bag.

#![allow(dead_code)]

use std::cell::RefCell;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use corrmon::buffers::BufferPool;
use corrmon::config::{Libraries, Line};
use corrmon::ingest::{self, Frame, Topics};
use corrmon::monitor::{Input, Monitor, MonitorOptions, MonitorSetup};
use corrmon::spectra::Analyser;

/// The record ceiling of the bag targets (`--max-record-mb 4`), so that a declared length
/// cannot take more than this at once and libFuzzer's `-rss_limit_mb` holds.
pub const MAX_RECORD_BYTES: u64 = 4 << 20;

/// This process's scratch directory: `$CORRMON_FUZZ_TMP`, else `/dev/shm` (tmpfs), else the
/// system temporary directory; one subdirectory per process (libFuzzer's `-jobs` run several).
pub fn scratch() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let base = std::env::var_os("CORRMON_FUZZ_TMP")
            .map(PathBuf::from)
            .or_else(|| Some(PathBuf::from("/dev/shm")).filter(|p| p.is_dir()))
            .unwrap_or_else(std::env::temp_dir);
        let dir = base.join(format!("corrmon-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("scratch directory");
        dir
    })
}

/// Writes `data` to `name` in the scratch directory (replacing what was there).
pub fn write(name: &str, data: &[u8]) -> PathBuf {
    let path = scratch().join(name);
    std::fs::write(&path, data).expect("write scratch file");
    path
}

pub fn libs() -> &'static Libraries {
    static LIBS: OnceLock<Libraries> = OnceLock::new();
    LIBS.get_or_init(|| Libraries::builtin().expect("built-in libraries"))
}

/// bags/demo_line.yaml, the line the demo bag (and so the seeds) was recorded on.
pub fn demo_line() -> &'static Line {
    static LINE: OnceLock<Line> = OnceLock::new();
    LINE.get_or_init(|| {
        let text = include_str!("../../bags/demo_line.yaml");
        Line::parse("bags/demo_line.yaml", text, libs()).expect("demo line")
    })
}

/// Panics unless `text` is one line (the contract's error and warning lines).
pub fn assert_one_line(what: &str, text: &str) {
    assert!(
        !text.contains('\n') && !text.contains('\r'),
        "{what} is not one line: {text:?}"
    );
}

thread_local! {
    static ANALYSER: RefCell<Analyser> = RefCell::new(Analyser::new());
}

/// Reads the bag at `path` as `corrmon replay` does (single-threaded: the reader's items and
/// warnings, each message pushed into a monitor on the demo line, its jobs run inline, its
/// events taken), with the record ceiling [`MAX_RECORD_BYTES`]. Every error and warning must
/// be one line; nothing may panic. Returns the number of messages delivered.
pub fn replay_bag(path: &Path) -> u64 {
    let mut reader = match ingest::open_bag(path, &Topics::default()) {
        Ok(r) => r,
        Err(e) => {
            assert_one_line("open_bag error", &e.to_string());
            return 0;
        }
    };
    reader.set_max_record_bytes(MAX_RECORD_BYTES);
    let pool = BufferPool::new();
    reader.use_pool(pool.clone());
    let mut monitor = Monitor::new(MonitorSetup {
        line: demo_line().clone(),
        analysis: libs().analysis.clone(),
        mode_tables: Vec::new(),
        pool: pool.clone(),
        options: MonitorOptions::default(),
    });
    let mut delivered = 0u64;
    ANALYSER.with(|a| {
        let analyser = &mut *a.borrow_mut();
        let mut turn = |monitor: &mut Monitor| {
            monitor.run_jobs(analyser);
            while let Some(ev) = monitor.poll_event() {
                if let corrmon::monitor::Event::Warning(w) = ev {
                    assert_one_line("monitor warning", &w);
                }
            }
        };
        while let Some(item) = reader.next_item() {
            for w in reader.take_warnings() {
                assert_one_line("reader warning", &w);
            }
            match item {
                Ok(r) => {
                    delivered += 1;
                    let input = match r.frame {
                        Frame::Accel(c) => Input::Accel(c),
                        Frame::Position(p) => Input::Position(p),
                    };
                    pool.bytes().give(r.raw);
                    monitor.push(r.log_time_ns, input);
                    if delivered % 32 == 0 {
                        turn(&mut monitor);
                    }
                }
                Err(e) => assert_one_line("reader error", &e.to_string()),
            }
        }
        for w in reader.take_warnings() {
            assert_one_line("reader warning", &w);
        }
        monitor.finish();
        turn(&mut monitor);
    });
    delivered
}
