//! The alert store: one schema and its migrations over two engines (embedded SQLite, the
//! default, and PostgreSQL for a fleet writing into one maintenance database), chosen by URL.
//!
//! Role: the outbox the feed writes before anything is published, and what the API and the
//! webhook delivery read. All SQL is written once here, with `?N` placeholders (PostgreSQL
//! gets them as `$N`), always parameterised; the engines ([`super::sqlite`],
//! [`super::postgres`]) only run statements and hand back rows of [`Val`]. Tables:
//! `alert_events` (every alert and withdrawal, keyed by `alert_id` + `revision`),
//! `verdicts` (a section's verdict per run, passage, rail and sensor: the history),
//! `deliveries` (the webhook outbox per endpoint), `schema_version`.

use crate::msg::CorrugationAlert;
use serde::Serialize;
use sha2::{Digest, Sha256};

/// Errors of the store: the database named, what failed.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("{url}: {message}")]
    Db { url: String, message: String },
    #[error("{0}")]
    Url(String),
}

pub type Result<T> = std::result::Result<T, StoreError>;

/// A value bound to a statement or read from a row.
#[derive(Debug, Clone, PartialEq)]
pub enum Val {
    Null,
    Int(i64),
    Real(f64),
    Text(String),
}

impl Val {
    pub fn int(&self) -> i64 {
        match self {
            Val::Int(i) => *i,
            Val::Real(f) => *f as i64,
            _ => 0,
        }
    }
    pub fn real(&self) -> Option<f64> {
        match self {
            Val::Real(f) => Some(*f),
            Val::Int(i) => Some(*i as f64),
            _ => None,
        }
    }
    pub fn text(&self) -> String {
        match self {
            Val::Text(s) => s.clone(),
            Val::Int(i) => i.to_string(),
            Val::Real(f) => f.to_string(),
            Val::Null => String::new(),
        }
    }
    /// A finite float, or null (NaN, the messages' "none", is stored as null).
    pub fn opt(f: f64) -> Val {
        if f.is_finite() {
            Val::Real(f)
        } else {
            Val::Null
        }
    }
}

impl From<&str> for Val {
    fn from(s: &str) -> Val {
        Val::Text(s.to_string())
    }
}
impl From<String> for Val {
    fn from(s: String) -> Val {
        Val::Text(s)
    }
}
impl From<i64> for Val {
    fn from(i: i64) -> Val {
        Val::Int(i)
    }
}

/// The PostgreSQL advisory lock key that serialises migrations ("corrmon" in ASCII).
const MIGRATION_LOCK: i64 = 0x0063_6f72_726d_6f6e;

/// Which engine a store runs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Engine {
    Sqlite,
    Postgres,
}

/// One engine's connection: statements with positional parameters, rows of values.
pub trait Db: Send {
    fn engine(&self) -> Engine;
    /// Runs a statement; the number of rows it changed.
    fn exec(&mut self, sql: &str, params: &[Val]) -> std::result::Result<u64, String>;
    fn query(&mut self, sql: &str, params: &[Val]) -> std::result::Result<Vec<Vec<Val>>, String>;
    /// Runs statements without parameters (DDL, BEGIN, COMMIT).
    fn batch(&mut self, sql: &str) -> std::result::Result<(), String>;
    /// Starts a write transaction (SQLite: IMMEDIATE, so one writer at a time).
    fn begin(&mut self) -> std::result::Result<(), String>;
    /// Whether an error is a unique-key conflict or a serialisation failure worth a retry.
    fn is_conflict(&self, message: &str) -> bool;
}

/// Where a store is: `sqlite:PATH`, a plain path, or `postgres://…` / `postgresql://…`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum StoreUrl {
    Sqlite(std::path::PathBuf),
    Postgres(String),
}

impl StoreUrl {
    pub fn parse(url: &str) -> Result<StoreUrl> {
        let u = url.trim();
        if u.is_empty() {
            return Err(StoreError::Url(
                "store URL: empty (expected sqlite:PATH, a file path or postgres://...)".into(),
            ));
        }
        if u.starts_with("postgres://") || u.starts_with("postgresql://") {
            return Ok(StoreUrl::Postgres(u.to_string()));
        }
        if let Some(p) = u.strip_prefix("sqlite://") {
            return Ok(StoreUrl::Sqlite(p.into()));
        }
        if let Some(p) = u.strip_prefix("sqlite:") {
            return Ok(StoreUrl::Sqlite(p.into()));
        }
        if u.contains("://") {
            return Err(StoreError::Url(format!(
                "store URL {u}: unknown scheme (expected sqlite:PATH, a file path or postgres://...)"
            )));
        }
        Ok(StoreUrl::Sqlite(u.into()))
    }

    /// The URL without a password, for messages.
    pub fn display(&self) -> String {
        match self {
            StoreUrl::Sqlite(p) => format!("sqlite:{}", p.display()),
            StoreUrl::Postgres(u) => redact(u),
        }
    }
}

/// `postgres://user:secret@host/db` -> `postgres://user:***@host/db`.
fn redact(u: &str) -> String {
    if let (Some(scheme_end), Some(at)) = (u.find("://"), u.rfind('@')) {
        let creds = &u[scheme_end + 3..at];
        if let Some(colon) = creds.find(':') {
            return format!(
                "{}{}:***{}",
                &u[..scheme_end + 3],
                &creds[..colon],
                &u[at..]
            );
        }
    }
    u.to_string()
}

/// The migrations, in order; `{SERIAL}`, `{INT}`, `{REAL}` become each engine's types.
const MIGRATIONS: &[&str] = &[
    // 1: the outbox of alerts and withdrawals, the verdict history, the delivery outbox.
    "CREATE TABLE alert_events (
        seq {SERIAL},
        alert_id TEXT NOT NULL,
        revision {INT} NOT NULL,
        run_id TEXT NOT NULL,
        line_id TEXT NOT NULL,
        section_id TEXT NOT NULL,
        rail TEXT NOT NULL,
        level {INT} NOT NULL,
        stamp_ns {INT} NOT NULL,
        chainage_start_m {REAL},
        chainage_end_m {REAL},
        body TEXT NOT NULL,
        body_sha256 TEXT NOT NULL,
        stored_ns {INT} NOT NULL,
        UNIQUE (alert_id, revision)
    );
    CREATE INDEX alert_events_section ON alert_events (line_id, section_id, seq);
    CREATE TABLE verdicts (
        run_id TEXT NOT NULL,
        run_start_ns {INT} NOT NULL,
        line_id TEXT NOT NULL,
        section_id TEXT NOT NULL,
        rail TEXT NOT NULL,
        passage {INT} NOT NULL,
        sensor_id TEXT NOT NULL,
        revision {INT} NOT NULL,
        t_start_s {REAL},
        level TEXT NOT NULL,
        level_rank {INT} NOT NULL,
        risk_score {REAL},
        dominant_frequency_hz {REAL},
        wavelength_mm {REAL},
        roughness_excess_db {REAL},
        chainage_start_m {REAL},
        chainage_end_m {REAL},
        complete {INT} NOT NULL,
        stored_ns {INT} NOT NULL,
        PRIMARY KEY (run_id, line_id, section_id, rail, passage, sensor_id)
    );
    CREATE INDEX verdicts_section ON verdicts (line_id, section_id, rail, run_start_ns);
    CREATE TABLE deliveries (
        endpoint TEXT NOT NULL,
        seq {INT} NOT NULL,
        alert_id TEXT NOT NULL,
        revision {INT} NOT NULL,
        line_id TEXT NOT NULL,
        section_id TEXT NOT NULL,
        state TEXT NOT NULL,
        attempts {INT} NOT NULL,
        next_attempt_ns {INT} NOT NULL,
        last_status {INT},
        last_error TEXT,
        updated_ns {INT} NOT NULL,
        PRIMARY KEY (endpoint, alert_id, revision)
    );
    CREATE INDEX deliveries_pending ON deliveries (endpoint, state, seq);",
];

fn ddl(engine: Engine, sql: &str) -> String {
    let (serial, int, real) = match engine {
        Engine::Sqlite => ("INTEGER PRIMARY KEY AUTOINCREMENT", "INTEGER", "REAL"),
        Engine::Postgres => ("BIGSERIAL PRIMARY KEY", "BIGINT", "DOUBLE PRECISION"),
    };
    sql.replace("{SERIAL}", serial)
        .replace("{INT}", int)
        .replace("{REAL}", real)
}

/// What storing an alert event did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stored {
    /// A new row at this revision.
    New(u32),
    /// The same body was already there at this revision (the same run processed again).
    Existing(u32),
}

impl Stored {
    pub fn revision(&self) -> u32 {
        match self {
            Stored::New(r) | Stored::Existing(r) => *r,
        }
    }
}

/// One (run, section passage, rail, sensor) verdict, as the history keeps it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Verdict {
    pub run_id: String,
    pub run_start_ns: i64,
    pub line_id: String,
    pub section_id: String,
    pub rail: String,
    pub passage: i64,
    pub sensor_id: String,
    pub revision: i64,
    pub t_start_s: Option<f64>,
    pub level: String,
    pub risk_score: Option<f64>,
    pub dominant_frequency_hz: Option<f64>,
    pub wavelength_mm: Option<f64>,
    pub roughness_excess_db: Option<f64>,
    pub chainage_start_m: Option<f64>,
    pub chainage_end_m: Option<f64>,
    pub complete: bool,
}

/// A stored alert event.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AlertRow {
    pub seq: i64,
    pub alert_id: String,
    pub revision: i64,
    pub run_id: String,
    pub line_id: String,
    pub section_id: String,
    pub rail: String,
    pub level: i64,
    pub stamp_ns: i64,
    pub chainage_start_m: Option<f64>,
    pub chainage_end_m: Option<f64>,
    /// The CorrugationAlert as JSON (contract §1 field names).
    pub alert: serde_json::Value,
}

/// A row of the delivery outbox.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DeliveryRow {
    pub endpoint: String,
    pub seq: i64,
    pub alert_id: String,
    pub revision: i64,
    pub section_id: String,
    pub state: String,
    pub attempts: i64,
    pub next_attempt_ns: i64,
    pub last_status: Option<i64>,
    pub last_error: Option<String>,
}

/// Filters of an alert listing (all optional; values are bound, never spliced).
#[derive(Debug, Clone, Default)]
pub struct AlertFilter {
    /// Only events stored after this sequence number.
    pub since_seq: Option<i64>,
    pub section_id: Option<String>,
    pub min_level: Option<i64>,
    pub limit: i64,
}

/// The level's rank (none 0 … critical 3), for the worst of several sensors.
pub fn level_rank(level: &str) -> i64 {
    match level {
        "advisory" => 1,
        "warning" => 2,
        "critical" => 3,
        _ => 0,
    }
}

pub fn now_ns() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as i64)
        .unwrap_or(0)
}

const ALERT_COLS: &str = "seq, alert_id, revision, run_id, line_id, section_id, rail, level, \
    stamp_ns, chainage_start_m, chainage_end_m, body";

fn alert_row(r: &[Val]) -> AlertRow {
    AlertRow {
        seq: r[0].int(),
        alert_id: r[1].text(),
        revision: r[2].int(),
        run_id: r[3].text(),
        line_id: r[4].text(),
        section_id: r[5].text(),
        rail: r[6].text(),
        level: r[7].int(),
        stamp_ns: r[8].int(),
        chainage_start_m: r[9].real(),
        chainage_end_m: r[10].real(),
        alert: serde_json::from_str(&r[11].text()).unwrap_or(serde_json::Value::Null),
    }
}

const VERDICT_COLS: &str = "run_id, run_start_ns, line_id, section_id, rail, passage, sensor_id, \
    revision, t_start_s, level, risk_score, dominant_frequency_hz, wavelength_mm, \
    roughness_excess_db, chainage_start_m, chainage_end_m, complete";

fn verdict_row(r: &[Val]) -> Verdict {
    Verdict {
        run_id: r[0].text(),
        run_start_ns: r[1].int(),
        line_id: r[2].text(),
        section_id: r[3].text(),
        rail: r[4].text(),
        passage: r[5].int(),
        sensor_id: r[6].text(),
        revision: r[7].int(),
        t_start_s: r[8].real(),
        level: r[9].text(),
        risk_score: r[10].real(),
        dominant_frequency_hz: r[11].real(),
        wavelength_mm: r[12].real(),
        roughness_excess_db: r[13].real(),
        chainage_start_m: r[14].real(),
        chainage_end_m: r[15].real(),
        complete: r[16].int() != 0,
    }
}

const DELIVERY_COLS: &str = "endpoint, seq, alert_id, revision, section_id, state, attempts, \
    next_attempt_ns, last_status, last_error";

fn delivery_row(r: &[Val]) -> DeliveryRow {
    DeliveryRow {
        endpoint: r[0].text(),
        seq: r[1].int(),
        alert_id: r[2].text(),
        revision: r[3].int(),
        section_id: r[4].text(),
        state: r[5].text(),
        attempts: r[6].int(),
        next_attempt_ns: r[7].int(),
        last_status: match &r[8] {
            Val::Null => None,
            v => Some(v.int()),
        },
        last_error: match &r[9] {
            Val::Null => None,
            v => Some(v.text()),
        },
    }
}

/// The store: one connection (one writer per process), the schema migrated on open.
pub struct Store {
    db: Box<dyn Db>,
    url: String,
}

impl Store {
    /// Opens (creating it when absent) the store at `url` and migrates its schema.
    pub fn open(url: &str) -> Result<Store> {
        let parsed = StoreUrl::parse(url)?;
        let shown = parsed.display();
        let db: Box<dyn Db> =
            match &parsed {
                StoreUrl::Sqlite(p) => {
                    Box::new(
                        super::sqlite::SqliteDb::open(p).map_err(|m| StoreError::Db {
                            url: shown.clone(),
                            message: m,
                        })?,
                    )
                }
                StoreUrl::Postgres(u) => Box::new(super::postgres::PgDb::connect(u).map_err(
                    |m| StoreError::Db {
                        url: shown.clone(),
                        message: m,
                    },
                )?),
            };
        let mut s = Store { db, url: shown };
        s.migrate()?;
        Ok(s)
    }

    pub fn engine(&self) -> Engine {
        self.db.engine()
    }

    pub fn url(&self) -> &str {
        &self.url
    }

    fn err(&self, message: impl std::fmt::Display) -> StoreError {
        StoreError::Db {
            url: self.url.clone(),
            message: message.to_string(),
        }
    }

    fn exec(&mut self, sql: &str, params: &[Val]) -> Result<u64> {
        self.db.exec(sql, params).map_err(|m| StoreError::Db {
            url: self.url.clone(),
            message: m,
        })
    }

    fn query(&mut self, sql: &str, params: &[Val]) -> Result<Vec<Vec<Val>>> {
        self.db.query(sql, params).map_err(|m| StoreError::Db {
            url: self.url.clone(),
            message: m,
        })
    }

    /// Runs `f` in a write transaction, again (up to 20 times) when another writer got in
    /// the way (a unique-key race, a serialisation failure, SQLite busy).
    fn transaction<T>(&mut self, mut f: impl FnMut(&mut Store) -> Result<T>) -> Result<T> {
        let mut last = String::new();
        for attempt in 0..20 {
            if let Err(m) = self.db.begin() {
                if self.db.is_conflict(&m) {
                    last = m;
                    std::thread::sleep(std::time::Duration::from_millis(2 << attempt.min(6)));
                    continue;
                }
                return Err(self.err(m));
            }
            match f(self) {
                Ok(v) => match self.db.batch("COMMIT") {
                    Ok(()) => return Ok(v),
                    Err(m) => {
                        let _ = self.db.batch("ROLLBACK");
                        if !self.db.is_conflict(&m) {
                            return Err(self.err(m));
                        }
                        last = m;
                    }
                },
                Err(StoreError::Db { message, .. }) if self.db.is_conflict(&message) => {
                    let _ = self.db.batch("ROLLBACK");
                    last = message;
                }
                Err(e) => {
                    let _ = self.db.batch("ROLLBACK");
                    return Err(e);
                }
            }
            std::thread::sleep(std::time::Duration::from_millis(1 << attempt.min(6)));
        }
        Err(self.err(format!("transaction kept conflicting: {last}")))
    }

    /// Creates or updates the schema to the newest version (each migration in a transaction;
    /// concurrent openers serialise on it).
    fn migrate(&mut self) -> Result<()> {
        let engine = self.engine();
        if engine == Engine::Postgres {
            // Concurrent first openers would race on the catalogue (CREATE TABLE IF NOT
            // EXISTS is not atomic there): one migrator at a time across processes, by a
            // session-level advisory lock held until the schema is current.
            self.db
                .batch(&format!("SELECT pg_advisory_lock({MIGRATION_LOCK})"))
                .map_err(|m| self.err(m))?;
        }
        let done = self.migrate_locked(engine);
        if engine == Engine::Postgres {
            let unlocked = self
                .db
                .batch(&format!("SELECT pg_advisory_unlock({MIGRATION_LOCK})"))
                .map_err(|m| self.err(m));
            done?;
            return unlocked;
        }
        done
    }

    fn migrate_locked(&mut self, engine: Engine) -> Result<()> {
        self.db
            .batch("CREATE TABLE IF NOT EXISTS schema_version (version BIGINT NOT NULL)")
            .map_err(|m| self.err(m))?;
        for (i, m) in MIGRATIONS.iter().enumerate() {
            let version = i as i64 + 1;
            let sql = ddl(engine, m);
            self.transaction(|s| {
                let have = s.query("SELECT MAX(version) FROM schema_version", &[])?;
                let current = have.first().map(|r| r[0].int()).unwrap_or(0);
                if current >= version {
                    return Ok(());
                }
                s.db.batch(&sql).map_err(|m| s.err(m))?;
                s.exec(
                    "INSERT INTO schema_version (version) VALUES (?1)",
                    &[Val::Int(version)],
                )?;
                Ok(())
            })?;
        }
        Ok(())
    }

    /// The schema version in the database.
    pub fn schema_version(&mut self) -> Result<i64> {
        let r = self.query("SELECT MAX(version) FROM schema_version", &[])?;
        Ok(r.first().map(|r| r[0].int()).unwrap_or(0))
    }

    /// Stores an alert or withdrawal as the `ordinal`-th event of its `alert_id` in this
    /// processing of the run. The same body at that revision already there (the same run
    /// processed again): nothing changes. A different body there (a restarted node judging
    /// again): it becomes the next revision. Idempotent, safe with concurrent writers.
    pub fn put_alert(
        &mut self,
        run_id: &str,
        a: &CorrugationAlert,
        ordinal: u32,
    ) -> Result<Stored> {
        let body = serde_json::to_string(a).map_err(|e| self.err(e))?;
        let sha = hex(&Sha256::digest(body.as_bytes()));
        self.transaction(|s| {
            let at = s.query(
                "SELECT body_sha256 FROM alert_events WHERE alert_id = ?1 AND revision = ?2",
                &[a.alert_id.as_str().into(), Val::Int(ordinal as i64)],
            )?;
            let revision = match at.first() {
                None => ordinal as i64,
                Some(r) if r[0].text() == sha => return Ok(Stored::Existing(ordinal)),
                Some(_) => {
                    let same = s.query(
                        "SELECT revision FROM alert_events WHERE alert_id = ?1 AND body_sha256 = ?2 \
                         AND revision > ?3 ORDER BY revision LIMIT 1",
                        &[
                            a.alert_id.as_str().into(),
                            sha.as_str().into(),
                            Val::Int(ordinal as i64),
                        ],
                    )?;
                    if let Some(r) = same.first() {
                        return Ok(Stored::Existing(r[0].int() as u32));
                    }
                    let m = s.query(
                        "SELECT MAX(revision) FROM alert_events WHERE alert_id = ?1",
                        &[a.alert_id.as_str().into()],
                    )?;
                    m.first().map(|r| r[0].int()).unwrap_or(-1) + 1
                }
            };
            s.exec(
                "INSERT INTO alert_events (alert_id, revision, run_id, line_id, section_id, rail, \
                 level, stamp_ns, chainage_start_m, chainage_end_m, body, body_sha256, stored_ns) \
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13)",
                &[
                    a.alert_id.as_str().into(),
                    Val::Int(revision),
                    run_id.into(),
                    a.line_id.as_str().into(),
                    a.section_id.as_str().into(),
                    a.rail.as_str().into(),
                    Val::Int(a.level as i64),
                    Val::Int(a.header.stamp.as_nanos() as i64),
                    Val::opt(a.chainage_start_m),
                    Val::opt(a.chainage_end_m),
                    body.as_str().into(),
                    sha.as_str().into(),
                    Val::Int(now_ns()),
                ],
            )?;
            Ok(Stored::New(revision as u32))
        })
    }

    /// Stores a verdict (upsert: a later revision of the same record replaces it).
    pub fn put_verdict(&mut self, v: &Verdict) -> Result<()> {
        let params = [
            v.run_id.as_str().into(),
            Val::Int(v.run_start_ns),
            v.line_id.as_str().into(),
            v.section_id.as_str().into(),
            v.rail.as_str().into(),
            Val::Int(v.passage),
            v.sensor_id.as_str().into(),
            Val::Int(v.revision),
            v.t_start_s.map_or(Val::Null, Val::opt),
            v.level.as_str().into(),
            Val::Int(level_rank(&v.level)),
            v.risk_score.map_or(Val::Null, Val::opt),
            v.dominant_frequency_hz.map_or(Val::Null, Val::opt),
            v.wavelength_mm.map_or(Val::Null, Val::opt),
            v.roughness_excess_db.map_or(Val::Null, Val::opt),
            v.chainage_start_m.map_or(Val::Null, Val::opt),
            v.chainage_end_m.map_or(Val::Null, Val::opt),
            Val::Int(v.complete as i64),
            Val::Int(now_ns()),
        ];
        self.transaction(|s| {
            s.exec(
                "INSERT INTO verdicts (run_id, run_start_ns, line_id, section_id, rail, passage, \
                 sensor_id, revision, t_start_s, level, level_rank, risk_score, \
                 dominant_frequency_hz, wavelength_mm, roughness_excess_db, chainage_start_m, \
                 chainage_end_m, complete, stored_ns) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, \
                 ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17, ?18, ?19) \
                 ON CONFLICT (run_id, line_id, section_id, rail, passage, sensor_id) DO UPDATE SET \
                 revision = excluded.revision, t_start_s = excluded.t_start_s, \
                 level = excluded.level, level_rank = excluded.level_rank, \
                 risk_score = excluded.risk_score, \
                 dominant_frequency_hz = excluded.dominant_frequency_hz, \
                 wavelength_mm = excluded.wavelength_mm, \
                 roughness_excess_db = excluded.roughness_excess_db, \
                 complete = excluded.complete, stored_ns = excluded.stored_ns \
                 WHERE verdicts.revision < excluded.revision",
                &params,
            )?;
            Ok(())
        })
    }

    /// Alert events in store order, filtered.
    pub fn alerts(&mut self, f: &AlertFilter) -> Result<Vec<AlertRow>> {
        let mut sql = format!("SELECT {ALERT_COLS} FROM alert_events WHERE 1 = 1");
        let mut params: Vec<Val> = Vec::new();
        if let Some(s) = f.since_seq {
            params.push(Val::Int(s));
            sql += &format!(" AND seq > ?{}", params.len());
        }
        if let Some(s) = &f.section_id {
            params.push(s.as_str().into());
            sql += &format!(" AND section_id = ?{}", params.len());
        }
        if let Some(l) = f.min_level {
            params.push(Val::Int(l));
            sql += &format!(" AND level >= ?{}", params.len());
        }
        params.push(Val::Int(if f.limit > 0 { f.limit } else { 1000 }));
        sql += &format!(" ORDER BY seq LIMIT ?{}", params.len());
        Ok(self
            .query(&sql, &params)?
            .iter()
            .map(|r| alert_row(r))
            .collect())
    }

    /// Every revision of one alert, oldest first.
    pub fn alert(&mut self, alert_id: &str) -> Result<Vec<AlertRow>> {
        let sql =
            format!("SELECT {ALERT_COLS} FROM alert_events WHERE alert_id = ?1 ORDER BY revision");
        Ok(self
            .query(&sql, &[alert_id.into()])?
            .iter()
            .map(|r| alert_row(r))
            .collect())
    }

    /// The latest verdict per (line, section, rail): the newest run's newest passage, its
    /// worst sensor.
    pub fn latest_verdicts(&mut self) -> Result<Vec<Verdict>> {
        let sql = format!(
            "SELECT {VERDICT_COLS} FROM (SELECT v.*, ROW_NUMBER() OVER (PARTITION BY line_id, \
             section_id, rail ORDER BY run_start_ns DESC, passage DESC, level_rank DESC, \
             risk_score DESC, sensor_id) AS rn FROM verdicts v) t WHERE rn = 1 \
             ORDER BY line_id, chainage_start_m, section_id, rail"
        );
        Ok(self
            .query(&sql, &[])?
            .iter()
            .map(|r| verdict_row(r))
            .collect())
    }

    /// A section's verdict history: per run, passage and rail the worst sensor, oldest first.
    pub fn history(&mut self, section_id: &str) -> Result<Vec<Verdict>> {
        let sql = format!(
            "SELECT {VERDICT_COLS} FROM (SELECT v.*, ROW_NUMBER() OVER (PARTITION BY run_id, \
             line_id, section_id, rail, passage ORDER BY level_rank DESC, risk_score DESC, \
             sensor_id) AS rn FROM verdicts v WHERE section_id = ?1) t WHERE rn = 1 \
             ORDER BY run_start_ns, passage, rail, line_id"
        );
        Ok(self
            .query(&sql, &[section_id.into()])?
            .iter()
            .map(|r| verdict_row(r))
            .collect())
    }

    /// Counts of the tables (health).
    pub fn counts(&mut self) -> Result<serde_json::Value> {
        let a = self.query(
            "SELECT COUNT(*), COALESCE(MAX(seq), 0) FROM alert_events",
            &[],
        )?;
        let v = self.query("SELECT COUNT(*) FROM verdicts", &[])?;
        let d = self.query(
            "SELECT state, COUNT(*) FROM deliveries GROUP BY state ORDER BY state",
            &[],
        )?;
        let mut deliveries = serde_json::Map::new();
        for r in d {
            deliveries.insert(r[0].text(), r[1].int().into());
        }
        Ok(serde_json::json!({
            "alert_events": a[0][0].int(),
            "last_seq": a[0][1].int(),
            "verdicts": v[0][0].int(),
            "deliveries": deliveries,
        }))
    }

    // ------------------------------------------------------------ the delivery outbox

    /// Puts every stored event not yet in the outbox of `endpoint` into it (pending);
    /// returns how many.
    pub fn enqueue(&mut self, endpoint: &str) -> Result<u64> {
        let now = now_ns();
        self.transaction(|s| {
            s.exec(
                "INSERT INTO deliveries (endpoint, seq, alert_id, revision, line_id, section_id, \
                 state, attempts, next_attempt_ns, last_status, last_error, updated_ns) \
                 SELECT ?1, e.seq, e.alert_id, e.revision, e.line_id, e.section_id, 'pending', 0, \
                 0, NULL, NULL, ?2 FROM alert_events e WHERE NOT EXISTS (SELECT 1 FROM \
                 deliveries d WHERE d.endpoint = ?1 AND d.alert_id = e.alert_id AND \
                 d.revision = e.revision) ON CONFLICT DO NOTHING",
                &[endpoint.into(), Val::Int(now)],
            )
        })
    }

    /// The pending deliveries of `endpoint` that may go now: per section only the oldest
    /// pending one (order per section is kept), due at `now_ns`; oldest first.
    pub fn due(&mut self, endpoint: &str, now_ns: i64, limit: i64) -> Result<Vec<DeliveryRow>> {
        let sql = format!(
            "SELECT {DELIVERY_COLS} FROM deliveries d WHERE d.endpoint = ?1 AND \
             d.state = 'pending' AND d.next_attempt_ns <= ?2 AND NOT EXISTS (SELECT 1 FROM \
             deliveries p WHERE p.endpoint = d.endpoint AND p.state = 'pending' AND \
             p.line_id = d.line_id AND p.section_id = d.section_id AND p.seq < d.seq) \
             ORDER BY d.seq LIMIT ?3"
        );
        Ok(self
            .query(&sql, &[endpoint.into(), Val::Int(now_ns), Val::Int(limit)])?
            .iter()
            .map(|r| delivery_row(r))
            .collect())
    }

    /// When the next pending delivery of `endpoint` is due (None: nothing pending).
    pub fn next_due_ns(&mut self, endpoint: &str) -> Result<Option<i64>> {
        let r = self.query(
            "SELECT MIN(next_attempt_ns) FROM deliveries WHERE endpoint = ?1 AND state = 'pending'",
            &[endpoint.into()],
        )?;
        Ok(r.first().and_then(|r| match r[0] {
            Val::Null => None,
            ref v => Some(v.int()),
        }))
    }

    /// The stored body of an event.
    pub fn body(&mut self, alert_id: &str, revision: i64) -> Result<Option<String>> {
        let r = self.query(
            "SELECT body FROM alert_events WHERE alert_id = ?1 AND revision = ?2",
            &[alert_id.into(), Val::Int(revision)],
        )?;
        Ok(r.first().map(|r| r[0].text()))
    }

    /// Records the outcome of one attempt: delivered, retry at `next_ns`, or dead.
    pub fn mark(
        &mut self,
        d: &DeliveryRow,
        state: &str,
        next_ns: i64,
        status: Option<u16>,
        error: Option<&str>,
    ) -> Result<()> {
        let now = now_ns();
        self.exec(
            "UPDATE deliveries SET state = ?1, attempts = attempts + 1, next_attempt_ns = ?2, \
             last_status = ?3, last_error = ?4, updated_ns = ?5 WHERE endpoint = ?6 AND \
             alert_id = ?7 AND revision = ?8",
            &[
                state.into(),
                Val::Int(next_ns),
                status.map_or(Val::Null, |s| Val::Int(s as i64)),
                error.map_or(Val::Null, |e| e.into()),
                Val::Int(now),
                d.endpoint.as_str().into(),
                d.alert_id.as_str().into(),
                Val::Int(d.revision),
            ],
        )?;
        Ok(())
    }

    /// Deliveries in a state (`pending`, `delivered`, `dead`), oldest first.
    pub fn deliveries(&mut self, state: Option<&str>, limit: i64) -> Result<Vec<DeliveryRow>> {
        let (sql, params): (String, Vec<Val>) = match state {
            Some(st) => (
                format!(
                    "SELECT {DELIVERY_COLS} FROM deliveries WHERE state = ?1 ORDER BY seq, \
                     endpoint LIMIT ?2"
                ),
                vec![st.into(), Val::Int(limit)],
            ),
            None => (
                format!("SELECT {DELIVERY_COLS} FROM deliveries ORDER BY seq, endpoint LIMIT ?1"),
                vec![Val::Int(limit)],
            ),
        };
        Ok(self
            .query(&sql, &params)?
            .iter()
            .map(|r| delivery_row(r))
            .collect())
    }
}

/// Lower-case hex of bytes.
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}
