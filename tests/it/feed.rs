//! The feed's store against the real engines: SQLite in a temporary directory and a
//! throwaway PostgreSQL cluster (Debian's server binaries, started as the `postgres` user);
//! results read back by independent readers (rusqlite on the file, `psql` in its own
//! process), not by the store under test.

use corrmon::feed::store::{AlertFilter, Store, Stored};
use corrmon::msg::{CorrugationAlert, Header, Time};
use std::path::{Path, PathBuf};
use std::process::Command;

fn alert(run: u64, section: &str, level: u8, summary: &str) -> CorrugationAlert {
    CorrugationAlert {
        header: Header {
            stamp: Time::from_nanos(run + 1_000_000_000),
            frame_id: String::new(),
        },
        alert_id: format!("line:{run}:{section}:inner"),
        line_id: "line".into(),
        section_id: section.into(),
        chainage_start_m: 100.0,
        chainage_end_m: 200.0,
        rail: "inner".into(),
        level,
        risk_score: 0.5,
        speed_mps: 15.0,
        dominant_frequency_hz: 400.0,
        wavelength_mm: 37.5,
        peak_psd_db: -3.0,
        peak_prominence_db: 15.0,
        matched_mode_frequency_hz: f64::NAN,
        matched_mode_damping_ratio: f64::NAN,
        summary: summary.into(),
    }
}

fn sqlite_count(path: &Path, sql: &str) -> i64 {
    let c = rusqlite::Connection::open(path).unwrap();
    c.query_row(sql, [], |r| r.get(0)).unwrap()
}

#[test]
fn sqlite_store_is_idempotent_and_a_changed_body_is_the_next_revision() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("feed.db");
    let url = format!("sqlite:{}", db.display());
    let run = 1_718_100_000_000_000_000;
    {
        let mut s = Store::open(&url).unwrap();
        let a = alert(run, "S02", 3, "critical");
        let w = alert(run, "S02", 0, "withdrawn: a vehicle signature");
        assert_eq!(s.put_alert("r", &a, 0).unwrap(), Stored::New(0));
        assert_eq!(s.put_alert("r", &w, 1).unwrap(), Stored::New(1));
        // The same run processed again: nothing new.
        assert_eq!(s.put_alert("r", &a, 0).unwrap(), Stored::Existing(0));
        assert_eq!(s.put_alert("r", &w, 1).unwrap(), Stored::Existing(1));
        // A restarted writer judging differently at an ordinal already taken: next revision.
        let again = alert(run, "S02", 2, "warning after restart");
        assert_eq!(s.put_alert("r", &again, 0).unwrap(), Stored::New(2));
        assert_eq!(s.put_alert("r", &again, 0).unwrap(), Stored::Existing(2));
    }
    // Reopened: the migration is not run twice, nothing is lost.
    let mut s = Store::open(db.to_str().unwrap()).unwrap();
    assert_eq!(s.schema_version().unwrap(), 1);
    assert_eq!(sqlite_count(&db, "SELECT COUNT(*) FROM alert_events"), 3);
    assert_eq!(
        sqlite_count(&db, "SELECT COUNT(*) FROM schema_version"),
        1,
        "one migration row"
    );
    let mode: String = rusqlite::Connection::open(&db)
        .unwrap()
        .query_row("PRAGMA journal_mode", [], |r| r.get(0))
        .unwrap();
    assert_eq!(mode, "wal");
    let revs = s.alert(&format!("line:{run}:S02:inner")).unwrap();
    let levels: Vec<i64> = revs.iter().map(|r| r.level).collect();
    assert_eq!(levels, vec![3, 0, 2]);
    // NaN ("no matched mode") is stored as JSON null, not as a string.
    assert!(revs[0].alert["matched_mode_frequency_hz"].is_null());
}

#[test]
fn an_injection_attempt_in_a_filter_finds_nothing_and_changes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("feed.db");
    let mut s = Store::open(db.to_str().unwrap()).unwrap();
    s.put_alert("r", &alert(1, "S01", 2, "x"), 0).unwrap();
    for evil in [
        "S01' OR '1'='1",
        "S01'; DROP TABLE alert_events; --",
        "S01\" OR \"1\"=\"1",
    ] {
        let rows = s
            .alerts(&AlertFilter {
                section_id: Some(evil.into()),
                limit: 100,
                ..Default::default()
            })
            .unwrap();
        assert!(rows.is_empty(), "{evil}: {rows:?}");
        assert!(s.history(evil).unwrap().is_empty());
        assert!(s.alert(evil).unwrap().is_empty());
    }
    assert_eq!(sqlite_count(&db, "SELECT COUNT(*) FROM alert_events"), 1);
}

#[test]
fn replay_into_a_store_twice_duplicates_nothing_and_keeps_the_history() {
    let repo = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("feed.db");
    let libs = corrmon::config::Libraries::builtin().unwrap();
    let mut outcome = None;
    for _ in 0..2 {
        let opts = corrmon::replay::ReplayOptions {
            bag: repo.join("bags/demo.mcap"),
            line: repo.join("bags/demo_line.yaml"),
            out: dir.path().join("out"),
            libs: libs.clone(),
            topics: Default::default(),
            progress: false,
            record: true,
            modes: None,
            monitor: Default::default(),
            feed: Some(db.display().to_string()),
            max_record_bytes: corrmon::ingest::DEFAULT_MAX_RECORD_BYTES,
        };
        outcome = Some(corrmon::replay::replay(&opts).unwrap());
    }
    let o = outcome.unwrap();
    // Oracle: the alerts and withdrawals published in run.mcap (read with the mcap crate),
    // the replay's withdrawals and its section records.
    let bytes = std::fs::read(dir.path().join("out/run.mcap")).unwrap();
    let events = mcap::MessageStream::new(&bytes)
        .unwrap()
        .filter(|m| m.as_ref().unwrap().channel.topic == "/corrmon/alerts")
        .count() as i64;
    assert!(events >= 2, "the demo has alerts");
    assert_eq!(
        sqlite_count(&db, "SELECT COUNT(*) FROM alert_events"),
        events
    );
    assert_eq!(
        sqlite_count(&db, "SELECT COUNT(*) FROM alert_events WHERE level = 0"),
        o.withdrawals.len() as i64
    );
    assert_eq!(
        sqlite_count(&db, "SELECT COUNT(*) FROM verdicts"),
        o.sections.len() as i64
    );
    // The alert standing at the end is the latest revision of its id.
    let mut s = Store::open(db.to_str().unwrap()).unwrap();
    for a in &o.alerts {
        let revs = s.alert(&a.alert_id).unwrap();
        let last = revs.last().unwrap();
        assert_eq!(last.level, a.level as i64, "{}", a.alert_id);
    }
    // The S02 critical verdict is in the latest verdicts.
    let latest = s.latest_verdicts().unwrap();
    assert!(latest
        .iter()
        .any(|v| v.section_id == "S02" && v.level == "critical"));
}

// ------------------------------------------------------------------ PostgreSQL

/// A throwaway PostgreSQL cluster on 127.0.0.1, stopped on drop.
struct Pg {
    dir: tempfile::TempDir,
    bin: PathBuf,
    port: u16,
}

impl Pg {
    /// Starts one; None (skip) when no server binary is installed, unless
    /// CORRMON_REQUIRE_POSTGRES=1 (CI), where that is a failure.
    fn start() -> Option<Pg> {
        let bin = ["17", "16", "15", "14", "13"]
            .iter()
            .map(|v| PathBuf::from(format!("/usr/lib/postgresql/{v}/bin")))
            .find(|p| p.join("initdb").exists());
        let required = std::env::var("CORRMON_REQUIRE_POSTGRES").as_deref() == Ok("1");
        let Some(bin) = bin else {
            assert!(
                !required,
                "CORRMON_REQUIRE_POSTGRES=1 but no PostgreSQL server binaries"
            );
            eprintln!("SKIP: no PostgreSQL server binaries (apt-get install postgresql)");
            return None;
        };
        let dir = tempfile::tempdir().unwrap();
        let data = dir.path().join("data");
        let chown = Command::new("chown")
            .args(["-R", "postgres:postgres"])
            .arg(dir.path())
            .status()
            .unwrap();
        assert!(chown.success(), "chown to postgres (tests run as root)");
        let initdb = Command::new("runuser")
            .args(["-u", "postgres", "--"])
            .arg(bin.join("initdb"))
            .args(["-A", "trust", "-U", "postgres", "--no-sync", "-D"])
            .arg(&data)
            .output()
            .unwrap();
        assert!(initdb.status.success(), "{initdb:?}");
        let port = {
            let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
            l.local_addr().unwrap().port()
        };
        let opts = format!(
            "-k {} -h 127.0.0.1 -p {port} -c fsync=off -c max_connections=50",
            dir.path().display()
        );
        let start = Command::new("runuser")
            .args(["-u", "postgres", "--"])
            .arg(bin.join("pg_ctl"))
            .arg("-D")
            .arg(&data)
            .args(["-o", &opts, "-w", "-l"])
            .arg(dir.path().join("log"))
            .arg("start")
            .output()
            .unwrap();
        assert!(
            start.status.success(),
            "{start:?} {}",
            std::fs::read_to_string(dir.path().join("log")).unwrap_or_default()
        );
        Some(Pg { dir, bin, port })
    }

    fn url(&self) -> String {
        format!("postgres://postgres@127.0.0.1:{}/postgres", self.port)
    }

    /// `psql` in its own process: the independent reader.
    fn scalar(&self, sql: &str) -> String {
        let o = Command::new(self.bin.join("psql"))
            .args([
                "-h",
                "127.0.0.1",
                "-U",
                "postgres",
                "-d",
                "postgres",
                "-tAc",
                sql,
            ])
            .arg("-p")
            .arg(self.port.to_string())
            .output()
            .unwrap();
        assert!(o.status.success(), "{o:?}");
        String::from_utf8(o.stdout).unwrap().trim().to_string()
    }
}

impl Drop for Pg {
    fn drop(&mut self) {
        let _ = Command::new("runuser")
            .args(["-u", "postgres", "--"])
            .arg(self.bin.join("pg_ctl"))
            .arg("-D")
            .arg(self.dir.path().join("data"))
            .args(["-m", "immediate", "stop"])
            .output();
    }
}

/// Eight writers at once, each with its own connection: 8 × 150 alerts of their own runs,
/// and the same 50 events of a shared run written by every one of them. Nothing is lost,
/// nothing duplicated.
fn eight_writers(url: &str) {
    let shared_run = 7_000_000_000;
    std::thread::scope(|scope| {
        for w in 0..8u64 {
            let url = url.to_string();
            scope.spawn(move || {
                let mut s = Store::open(&url).unwrap();
                for i in 0..150u64 {
                    let a = alert(w * 1_000_000 + 1, &format!("S{i:03}"), 2, "own");
                    s.put_alert(&format!("run{w}"), &a, 0).unwrap();
                }
                for i in 0..50u64 {
                    let a = alert(
                        shared_run,
                        &format!("S{:03}", i % 10),
                        1 + (i % 3) as u8,
                        &format!("event {i}"),
                    );
                    s.put_alert("shared", &a, (i / 10) as u32).unwrap();
                }
            });
        }
    });
}

#[test]
fn sqlite_eight_concurrent_writers_lose_nothing_and_duplicate_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("feed.db");
    eight_writers(db.to_str().unwrap());
    assert_eq!(
        sqlite_count(&db, "SELECT COUNT(*) FROM alert_events"),
        8 * 150 + 50
    );
    assert_eq!(
        sqlite_count(
            &db,
            "SELECT COUNT(*) FROM (SELECT alert_id, revision FROM alert_events GROUP BY alert_id, revision)"
        ),
        8 * 150 + 50
    );
}

#[test]
fn postgres_store_eight_concurrent_writers_lose_nothing_and_duplicate_nothing() {
    let Some(pg) = Pg::start() else { return };
    eight_writers(&pg.url());
    assert_eq!(
        pg.scalar("SELECT COUNT(*) FROM alert_events"),
        (8 * 150 + 50).to_string()
    );
    assert_eq!(
        pg.scalar("SELECT COUNT(DISTINCT (alert_id, revision)) FROM alert_events"),
        (8 * 150 + 50).to_string()
    );
    assert_eq!(pg.scalar("SELECT MAX(version) FROM schema_version"), "1");
    assert_eq!(pg.scalar("SELECT COUNT(*) FROM schema_version"), "1");
    // The same statements answer on PostgreSQL as on SQLite.
    let mut s = Store::open(&pg.url()).unwrap();
    let shared = s
        .alerts(&AlertFilter {
            section_id: Some("S003".into()),
            min_level: Some(1),
            limit: 10_000,
            ..Default::default()
        })
        .unwrap();
    // Section S003: 8 own alerts (one per writer) + 5 shared events.
    assert_eq!(shared.len(), 8 + 5);
    let injected = s
        .alerts(&AlertFilter {
            section_id: Some("S003' OR '1'='1".into()),
            limit: 10_000,
            ..Default::default()
        })
        .unwrap();
    assert!(injected.is_empty());
    // The outbox over PostgreSQL: enqueue is idempotent.
    assert_eq!(s.enqueue("hook").unwrap(), 8 * 150 + 50);
    assert_eq!(s.enqueue("hook").unwrap(), 0);
    let due = s.due("hook", i64::MAX, 100_000).unwrap();
    // Only the oldest pending event per section may go: 150 sections in all.
    assert_eq!(due.len(), 150);
}
