//! `corrmon` command line: arguments -> configuration -> run. The only place that maps errors
//! to exit codes (0 success, 2 bad arguments or configuration, 3 input data unreadable).

#![deny(unsafe_code)]

use clap::{Parser, Subcommand, ValueEnum};
use corrmon::ingest::Topics;
use corrmon::replay::{self, ReplayError, ReplayOptions};
use std::path::PathBuf;
use std::process::ExitCode;

#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

#[derive(Parser)]
#[command(name = "corrmon", version, about = "On-track rail corrugation monitor")]
struct Cli {
    /// Directory with vehicles.yaml, track_forms.yaml, analysis.yaml replacing the built-in
    /// copies of config/.
    #[arg(long, global = true)]
    config: Option<PathBuf>,
    #[command(subcommand)]
    command: Command,
}

/// FE mode matching of `replay`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum ModesSwitch {
    /// Compute (or load from the cache) the sections' mode tables at start.
    Auto,
    /// No FE matching (matched_mode stays null).
    Off,
}

/// The FE mesh.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Mesh {
    Default,
    /// About half the DOFs; faster first run.
    Coarse,
}

impl Mesh {
    fn model(self) -> corrmon::fe::model::ModelOptions {
        match self {
            Mesh::Default => corrmon::fe::model::ModelOptions::default(),
            Mesh::Coarse => corrmon::fe::model::ModelOptions::coarse(),
        }
    }
}

/// The exit code of a replay error: 2 for bad arguments, configuration or an unusable output
/// directory, 3 for damaged input.
fn replay_exit_code(e: &ReplayError) -> u8 {
    match e {
        ReplayError::Config(_) | ReplayError::Output { .. } => 2,
        ReplayError::Input(e) if e.is_damage() => 3,
        ReplayError::Input(_) => 2,
    }
}

#[derive(Subcommand)]
enum Command {
    /// Offline: run the monitoring pipeline over a recorded bag (.mcap file or rosbag2 dir).
    Replay {
        bag: PathBuf,
        #[arg(long)]
        line: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// Accelerometer topic.
        #[arg(long, default_value = "/corrmon/accel")]
        accel_topic: String,
        /// Position topic.
        #[arg(long, default_value = "/corrmon/position")]
        position_topic: String,
        /// Do not print the summary table.
        #[arg(long)]
        quiet: bool,
        /// Do not write DIR/run.mcap (benchmarks).
        #[arg(long)]
        no_record: bool,
        /// Ceiling of what one length declared in the bag (a chunk, compressed or not; a
        /// record) may bring into memory at once, in MiB; a chunk above it is reported and
        /// skipped.
        #[arg(long, default_value_t = corrmon::ingest::DEFAULT_MAX_RECORD_BYTES >> 20,
              value_parser = clap::value_parser!(u64).range(1..))]
        max_record_mb: u64,
        /// FE mode matching: `auto` computes (or loads from the cache) the sections' mode
        /// tables at start; `off` skips it (matched_mode stays null).
        #[arg(long, value_enum, default_value_t = ModesSwitch::Auto)]
        modes: ModesSwitch,
        /// Damping input of the FE model: full | none | scale=<factor>.
        #[arg(long, default_value = "full")]
        damping: corrmon::modes::Damping,
        /// Mode-table cache directory (default $CORRMON_CACHE, else ~/.cache/corrmon/modes).
        #[arg(long)]
        cache: Option<PathBuf>,
        /// FE mesh: `default` or `coarse` (about half the DOFs; faster first run).
        #[arg(long, value_enum, default_value_t = Mesh::Default)]
        mesh: Mesh,
        /// Maintenance feed: store every alert, withdrawal and verdict in this database
        /// (`sqlite:PATH`, a path, or `postgres://...`) before run.mcap; idempotent.
        #[arg(long, value_name = "URL")]
        feed: Option<String>,
        /// With --feed: deliver the store's events to these webhooks (YAML) after the
        /// replay, until every one is delivered or dead, or --feed-drain-s has passed
        /// (what is left stays pending for `corrmon feed`).
        #[arg(long, value_name = "FILE", requires = "feed")]
        webhooks: Option<PathBuf>,
        /// With --webhooks: how long to deliver after the replay at most, s.
        #[arg(long, default_value_t = 60.0)]
        feed_drain_s: f64,
    },
    /// Maintenance feed: serve the read-only HTTP API and deliver webhooks from an alert
    /// store (e.g. one filled by `replay --feed`), until SIGINT / SIGTERM.
    Feed {
        /// The store: `sqlite:PATH`, a path, or `postgres://...`.
        #[arg(long, value_name = "URL")]
        db: String,
        /// Serve the API at this address (default 127.0.0.1:8686; `none`: no API).
        #[arg(long, default_value = "127.0.0.1:8686")]
        listen: String,
        /// Bearer tokens of the API, one per line (also: $CORRMON_FEED_TOKEN).
        #[arg(long, value_name = "FILE")]
        token_file: Option<PathBuf>,
        /// Webhook endpoints (YAML, see config/feed.yaml).
        #[arg(long, value_name = "FILE")]
        webhooks: Option<PathBuf>,
        /// How often to look for new events, s.
        #[arg(long, default_value_t = 0.5)]
        poll_s: f64,
        /// Exit once every event is delivered or dead (no API).
        #[arg(long)]
        drain: bool,
        /// Print the dead letters (JSON lines) and exit.
        #[arg(long)]
        dead_letters: bool,
        /// Line descriptions whose `coordinates:` give GeoJSON features their geometry
        /// (repeatable; features of other lines carry the linear reference only).
        #[arg(long, value_name = "LINE.yaml")]
        line: Vec<PathBuf>,
    },
    /// Embedded FE solver: friction-coupled wheelset–track modes per section of a line.
    Modes {
        #[arg(long)]
        line: PathBuf,
        /// Print JSON (contract §5) instead of the readable table.
        #[arg(long)]
        json: bool,
        /// Damping input: full | none | scale=<factor> (repeatable: one table per value).
        #[arg(long, default_value = "full")]
        damping: Vec<corrmon::modes::Damping>,
        /// Lateral creep direction: derived (toward the outer rail) | opposite (repeatable).
        #[arg(long, default_value = "derived")]
        creep: Vec<corrmon::modes::Creep>,
        /// Readable table: list every mode in the band, not only the unstable ones.
        #[arg(long)]
        all: bool,
        /// Write K, M, C, the friction matrices and the reduced state matrix of each distinct
        /// model to DIR/<section>/ (Matrix Market).
        #[arg(long)]
        export_matrices: Option<PathBuf>,
        /// Mode-table cache directory (default $CORRMON_CACHE, else ~/.cache/corrmon/modes).
        #[arg(long)]
        cache: Option<PathBuf>,
        /// Do not read or write the cache.
        #[arg(long)]
        no_cache: bool,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
        /// Write stability diagrams (and the sweeps' plots and CSV) to DIR.
        #[arg(long, value_name = "DIR")]
        plot: Option<PathBuf>,
        /// What-if sweep NAME=FROM:TO:N (repeatable; needs --plot): mu, speed_kmh,
        /// fastener.<kv|cv|kl|cl|kx|cx> or a support parameter of the track form.
        #[arg(long, value_name = "NAME=FROM:TO:N")]
        sweep: Vec<corrmon::modes::sweep::SweepSpec>,
        /// Sweep only these sections (repeatable; default: every section).
        #[arg(long, value_name = "ID")]
        section: Vec<String>,
        /// Mesh: `default` (the field-table model) or `coarse` (about half the DOFs; quick
        /// qualitative looks).
        #[arg(long, value_enum, default_value_t = Mesh::Default)]
        mesh: Mesh,
    },
    /// Live ROS 2 node: subscribe, judge, publish alerts and diagnostics, record.
    Run {
        /// ROS 2 parameters file (`corrmon: ros__parameters:`); default config/params.yaml.
        #[arg(long, default_value = "config/params.yaml")]
        params: PathBuf,
        /// Line description (overrides the parameter `line`).
        #[arg(long)]
        line: Option<PathBuf>,
        /// Record inputs and outputs into a new rosbag2 directory under DIR (overrides
        /// `record.dir`).
        #[arg(long)]
        record: Option<PathBuf>,
        /// Output directory (overrides `output_dir`).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Stop after this many seconds without input once input has arrived (tests, batch
        /// use of a played bag); default: run until SIGINT / SIGTERM.
        #[arg(long)]
        exit_after_idle: Option<f64>,
        /// FE mesh of the mode tables: `default` or `coarse`.
        #[arg(long, value_enum, default_value_t = Mesh::Default)]
        mesh: Mesh,
    },
    /// Publish a bag's input messages on DDS with their original timing.
    Play {
        bag: PathBuf,
        /// Speed factor (2 = twice as fast).
        #[arg(long, default_value_t = 1.0)]
        rate: f64,
        /// Start again at the end (until SIGINT / SIGTERM).
        #[arg(long = "loop")]
        repeat: bool,
        /// Topics to publish (default: both input topics).
        #[arg(long, num_args = 1..)]
        topics: Vec<String>,
        /// Accelerometer topic of the bag.
        #[arg(long, default_value = "/corrmon/accel")]
        accel_topic: String,
        /// Position topic of the bag.
        #[arg(long, default_value = "/corrmon/position")]
        position_topic: String,
        /// Wait for this many matched subscriptions on each published topic first (0: none).
        #[arg(long, default_value_t = 1)]
        wait_for_subscribers: usize,
        /// IPv4 address of the network interface DDS uses (default: every interface).
        #[arg(long)]
        interface: Option<std::net::Ipv4Addr>,
    },
    /// Write a physically based synthetic run (MCAP) with known truth (BAG.truth.json).
    Simulate {
        #[arg(long)]
        line: PathBuf,
        #[arg(long)]
        scenario: PathBuf,
        #[arg(long)]
        out: PathBuf,
    },
}

struct FeedArgs {
    lines: Vec<PathBuf>,
    config: Option<PathBuf>,
    db: String,
    listen: String,
    token_file: Option<PathBuf>,
    webhooks: Option<PathBuf>,
    poll_s: f64,
    drain: bool,
    dead_letters: bool,
}

/// `corrmon feed`: exit 2 for bad arguments, a bad webhooks or token file or a store that
/// cannot be opened.
fn feed_command(a: FeedArgs) -> ExitCode {
    use corrmon::feed::{deliver, service, Store};
    let fail = |e: &dyn std::fmt::Display| {
        eprintln!("corrmon: {e}");
        ExitCode::from(2)
    };
    if !(a.poll_s > 0.0 && a.poll_s <= 60.0) {
        return fail(&format!("--poll-s {}: expected 0 < s <= 60", a.poll_s));
    }
    if a.dead_letters {
        let mut store = match Store::open(&a.db) {
            Ok(s) => s,
            Err(e) => return fail(&e),
        };
        return match store.deliveries(Some("dead"), i64::MAX) {
            Ok(rows) => {
                for r in rows {
                    println!("{}", serde_json::to_string(&r).unwrap_or_default());
                }
                ExitCode::SUCCESS
            }
            Err(e) => fail(&e),
        };
    }
    let listen = if a.drain || a.listen == "none" {
        None
    } else {
        match a.listen.parse::<std::net::SocketAddr>() {
            Ok(addr) => Some(addr),
            Err(_) => {
                return fail(&format!(
                    "--listen {}: expected IP:PORT (e.g. 127.0.0.1:8686) or none",
                    a.listen
                ))
            }
        }
    };
    let endpoints = match a.webhooks.as_deref().map(deliver::load_endpoints) {
        Some(Err(e)) => return fail(&e),
        Some(Ok(e)) => e,
        None => Vec::new(),
    };
    let mut lines = Vec::new();
    if !a.lines.is_empty() {
        let libs = match load_libs(a.config.as_deref()) {
            Ok(l) => l,
            Err(code) => return code,
        };
        for p in &a.lines {
            match corrmon::config::Line::load(p, &libs) {
                Ok(l) => lines.push(l),
                Err(e) => return fail(&e),
            }
        }
    }
    let tokens = match service::load_tokens(a.token_file.as_deref()) {
        Ok(t) => t,
        Err(e) => return fail(&e),
    };
    if listen.is_none() && endpoints.is_empty() {
        return fail(&"corrmon feed: nothing to do (no --webhooks and no API)");
    }
    // Open once here, so that a bad URL is a clear exit 2 before anything starts.
    if let Err(e) = Store::open(&a.db) {
        return fail(&e);
    }
    let opts = service::ServeOptions {
        db: a.db,
        listen,
        tokens,
        lines,
        endpoints,
        poll: std::time::Duration::from_secs_f64(a.poll_s),
        exit_when_drained: a.drain,
    };
    match service::run(opts) {
        Ok(()) => ExitCode::SUCCESS,
        Err(corrmon::feed::service::ServiceError::Runtime(e)) => {
            eprintln!("corrmon: {e}");
            ExitCode::from(1)
        }
        Err(e) => fail(&e),
    }
}

/// `replay --feed --webhooks`: deliver until drained or `limit_s` passed.
fn drain_feed(
    db: &str,
    endpoints: Vec<corrmon::feed::deliver::Endpoint>,
    limit_s: f64,
) -> Result<(), ExitCode> {
    use corrmon::feed::{deliver::Deliverer, service, Store};
    let mut store = Store::open(db).map_err(|e| {
        eprintln!("corrmon: {e}");
        ExitCode::from(2)
    })?;
    let d = Deliverer::new(endpoints);
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let s2 = stop.clone();
    let limit = std::time::Duration::from_secs_f64(limit_s.max(0.0));
    let timer = std::thread::spawn(move || {
        let end = std::time::Instant::now() + limit;
        while std::time::Instant::now() < end {
            if s2.load(std::sync::atomic::Ordering::Relaxed) {
                return;
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        s2.store(true, std::sync::atomic::Ordering::Relaxed);
    });
    let r = service::delivery_loop(
        &mut store,
        &d,
        std::time::Duration::from_millis(200),
        true,
        &stop,
    );
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let _ = timer.join();
    if let Err(e) = r {
        eprintln!("corrmon: {e}");
        return Err(ExitCode::from(2));
    }
    match d.drained(&mut store) {
        Ok(true) => {}
        Ok(false) => eprintln!(
            "corrmon: feed: deliveries still pending after {limit_s} s; `corrmon feed --db {}` resumes them",
            store.url()
        ),
        Err(e) => eprintln!("corrmon: {e}"),
    }
    Ok(())
}

fn load_libs(dir: Option<&std::path::Path>) -> Result<corrmon::config::Libraries, ExitCode> {
    let r = match dir {
        Some(d) => corrmon::config::Libraries::load_dir(d),
        None => corrmon::config::Libraries::builtin(),
    };
    r.map_err(|e| {
        eprintln!("corrmon: {e}");
        ExitCode::from(2)
    })
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) if e.kind() == clap::error::ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
            // A bare `corrmon`: the whole help, on stderr.
            let _ = e.print();
            return ExitCode::from(2);
        }
        Err(e) if e.use_stderr() => {
            eprintln!("{}", one_line_usage_error(&e.render().to_string()));
            return ExitCode::from(2);
        }
        Err(e) => {
            // --help, --version: clap's full text on stdout.
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
    };
    match cli.command {
        Command::Replay {
            bag,
            line,
            out,
            accel_topic,
            position_topic,
            quiet,
            no_record,
            max_record_mb,
            modes,
            damping,
            cache,
            mesh,
            feed,
            webhooks,
            feed_drain_s,
        } => {
            let endpoints = match webhooks
                .as_deref()
                .map(corrmon::feed::deliver::load_endpoints)
            {
                Some(Err(e)) => {
                    eprintln!("corrmon: {e}");
                    return ExitCode::from(2);
                }
                Some(Ok(e)) => e,
                None => Vec::new(),
            };
            // The libraries, loaded once for the whole run.
            let libs = match load_libs(cli.config.as_deref()) {
                Ok(libs) => libs,
                Err(code) => return code,
            };
            let modes = (modes == ModesSwitch::Auto).then(|| {
                let mut m = corrmon::modes::ModesOptions::new(&libs);
                m.variants[0].damping = damping;
                if cache.is_some() {
                    m.cache_dir = cache;
                }
                m.model = mesh.model();
                m
            });
            let opts = ReplayOptions {
                bag,
                line,
                out,
                libs,
                topics: Topics {
                    accel: accel_topic,
                    position: position_topic,
                },
                progress: !quiet,
                record: !no_record,
                modes,
                monitor: Default::default(),
                feed: feed.clone(),
                max_record_bytes: max_record_mb.saturating_mul(1 << 20),
            };
            match replay::replay(&opts) {
                Ok(outcome) => {
                    if !quiet {
                        print!("{}", replay::outputs::summary_table(&outcome));
                    }
                    if let (Some(db), false) = (feed, endpoints.is_empty()) {
                        if let Err(code) = drain_feed(&db, endpoints, feed_drain_s) {
                            return code;
                        }
                    }
                    if outcome.input_errors.is_empty() {
                        ExitCode::SUCCESS
                    } else {
                        eprintln!(
                            "corrmon: {} input error(s); everything readable was processed and written to {}",
                            outcome.input_errors.len(),
                            opts.out.display()
                        );
                        ExitCode::from(3)
                    }
                }
                Err(e) => {
                    eprintln!("corrmon: {e}");
                    ExitCode::from(replay_exit_code(&e))
                }
            }
        }
        Command::Feed {
            db,
            listen,
            token_file,
            webhooks,
            poll_s,
            drain,
            dead_letters,
            line,
        } => feed_command(FeedArgs {
            lines: line,
            config: cli.config.clone(),
            db,
            listen,
            token_file,
            webhooks,
            poll_s,
            drain,
            dead_letters,
        }),
        Command::Modes {
            line,
            json,
            damping,
            creep,
            all,
            export_matrices,
            cache,
            no_cache,
            quiet,
            plot,
            sweep,
            section,
            mesh,
        } => {
            if !sweep.is_empty() && plot.is_none() {
                eprintln!("corrmon: --sweep needs --plot DIR (where its plots and CSV go)");
                return ExitCode::from(2);
            }
            let libs = match load_libs(cli.config.as_deref()) {
                Ok(l) => l,
                Err(code) => return code,
            };
            let line_file = line.display().to_string();
            let line = match corrmon::config::Line::load(&line, &libs) {
                Ok(l) => l,
                Err(e) => {
                    eprintln!("corrmon: {e}");
                    return ExitCode::from(2);
                }
            };
            if let Err(e) = corrmon::modes::check_line(&line, &line_file) {
                eprintln!("corrmon: {e}");
                return ExitCode::from(2);
            }
            let mut opts = corrmon::modes::ModesOptions::new(&libs);
            opts.variants = damping
                .iter()
                .flat_map(|&d| {
                    creep.iter().map(move |&c| corrmon::modes::Variant {
                        damping: d,
                        creep: c,
                    })
                })
                .collect();
            if cache.is_some() {
                opts.cache_dir = cache;
            }
            if no_cache {
                opts.cache_dir = None;
            }
            opts.export_dir = export_matrices;
            opts.model = mesh.model();
            opts.progress = !quiet;
            let lm = corrmon::modes::line_modes(&line, &opts);
            if json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&corrmon::modes::to_json(&lm)).unwrap_or_default()
                );
            } else {
                print!("{}", corrmon::modes::to_table(&lm, all));
            }
            let failed = lm
                .tables
                .first()
                .map(|t| t.iter().filter(|s| s.error.is_some()).count())
                .unwrap_or(0);
            if failed > 0 {
                eprintln!("corrmon: {failed} section(s) without a mode table (see above)");
            }
            if let Some(dir) = plot {
                let unknown: Vec<&String> = section
                    .iter()
                    .filter(|id| !line.sections.iter().any(|s| &s.id == *id))
                    .collect();
                if let Some(id) = unknown.first() {
                    eprintln!("corrmon: --section {id}: no such section in {line_file}");
                    return ExitCode::from(2);
                }
                let mut sweeps = Vec::new();
                for spec in &sweep {
                    for (idx, s) in line.sections.iter().enumerate() {
                        if !section.is_empty() && !section.contains(&s.id) {
                            continue;
                        }
                        if let Err(e) = corrmon::modes::sweep::with_param(s, &spec.name, 0.0) {
                            eprintln!("corrmon: {e}");
                            return ExitCode::from(2);
                        }
                        match corrmon::modes::sweep::run_sweep(&line, idx, spec, &opts) {
                            Ok(w) => {
                                eprint!("{}", corrmon::modes::sweep::summary(&w));
                                sweeps.push(w);
                            }
                            Err(e) => eprintln!("corrmon: sweep {} on {}: {e}", spec.name, s.id),
                        }
                    }
                }
                match corrmon::modes::sweep::write_plots(&dir, &lm, &sweeps) {
                    Ok(paths) => {
                        for p in paths {
                            eprintln!("wrote {}", p.display());
                        }
                    }
                    Err(e) => {
                        eprintln!("corrmon: {e}");
                        return ExitCode::from(2);
                    }
                }
            }
            ExitCode::SUCCESS
        }
        Command::Run {
            params,
            line,
            record,
            out,
            exit_after_idle,
            mesh,
        } => {
            let libs = match load_libs(cli.config.as_deref()) {
                Ok(l) => l,
                Err(code) => return code,
            };
            let mut p = match corrmon::node::params::NodeParams::load(&params) {
                Ok(p) => p,
                Err(e) => {
                    eprintln!("corrmon: {e}");
                    return ExitCode::from(2);
                }
            };
            if let Some(l) = line {
                p.line = l.display().to_string();
            }
            if let Some(r) = record {
                p.record.dir = r.display().to_string();
            }
            if let Some(o) = out {
                p.output_dir = o.display().to_string();
            }
            init_logging(&p.log_level);
            let modes = (p.modes == corrmon::node::params::ModesParam::Auto).then(|| {
                let mut m = corrmon::modes::ModesOptions::new(&libs);
                if !p.mode_cache.is_empty() {
                    m.cache_dir = Some(PathBuf::from(&p.mode_cache));
                }
                m.model = mesh.model();
                m
            });
            let opts = corrmon::node::RunOptions {
                params: p,
                libs,
                modes,
                exit_after_idle: exit_after_idle.map(std::time::Duration::from_secs_f64),
            };
            match corrmon::node::run(opts) {
                Ok(s) => {
                    eprintln!(
                        "corrmon: {} messages, {} section records, {} alerts standing, {} withdrawn{}",
                        s.messages,
                        s.section_records,
                        s.alerts,
                        s.withdrawals,
                        s.recording
                            .map(|r| format!(", recorded in {}", r.display()))
                            .unwrap_or_default()
                    );
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("corrmon: {e}");
                    ExitCode::from(if e.is_config() { 2 } else { 1 })
                }
            }
        }
        Command::Play {
            bag,
            rate,
            repeat,
            topics,
            accel_topic,
            position_topic,
            wait_for_subscribers,
            interface,
        } => {
            init_logging("info");
            let opts = corrmon::node::play::PlayOptions {
                publish_accel: topics.is_empty() || topics.contains(&accel_topic),
                publish_position: topics.is_empty() || topics.contains(&position_topic),
                bag,
                rate,
                repeat,
                topics: Topics {
                    accel: accel_topic,
                    position: position_topic,
                },
                wait_for_subscribers,
                depth: 1000,
                interface,
            };
            if let Some(t) = topics
                .iter()
                .find(|t| **t != opts.topics.accel && **t != opts.topics.position)
            {
                eprintln!(
                    "corrmon: --topics {t}: not an input topic of the bag (expected {} or {})",
                    opts.topics.accel, opts.topics.position
                );
                return ExitCode::from(2);
            }
            match corrmon::node::play::play(&opts) {
                Ok(o) => {
                    eprintln!("corrmon play: {} messages published", o.published);
                    if o.input_errors.is_empty() {
                        ExitCode::SUCCESS
                    } else {
                        ExitCode::from(3)
                    }
                }
                Err(e) => {
                    eprintln!("corrmon: {e}");
                    ExitCode::from(2)
                }
            }
        }
        Command::Simulate {
            line,
            scenario,
            out,
        } => {
            match corrmon::simulate::simulate_to_bag(&line, &scenario, &out, cli.config.as_deref())
            {
                Ok(summary) => {
                    println!("{summary}");
                    ExitCode::SUCCESS
                }
                Err((code, msg)) => {
                    eprintln!("corrmon: {msg}");
                    ExitCode::from(code)
                }
            }
        }
    }
}

/// Logging to stderr: corrmon's own lines at `level` (a `log` level, or a whole env_logger
/// filter when it names targets), the DDS libraries' at warn; `RUST_LOG` replaces it all.
/// Silenced: RustDDS's warning per datagram over 1 500 bytes, ros2-client's error line each
/// time a matched count is asked for before the first match (it answers 0, rightly) and its
/// warning per parameter request from a client that sends no related-sample identity (plain
/// DDS clients; the request is served all the same).
fn init_logging(level: &str) {
    let spec = std::env::var("RUST_LOG").unwrap_or_else(|_| {
        if level.contains('=') {
            level.to_string()
        } else {
            format!("warn,corrmon={level}")
        }
    });
    env_logger::Builder::new()
        .parse_filters(&format!(
            "{spec},rustdds::network::udp_sender=error,ros2_client::node=off,ros2_client::service::wrappers=error"
        ))
        .format_timestamp_millis()
        .init();
}

/// clap's multi-line usage error as one line: the message with its continuation lines, then
/// the usage line ("corrmon: error: the following required arguments were not provided:
/// --line <LINE>, <BAG> (usage: corrmon replay --line <LINE> --out <OUT> <BAG>; --help for
/// more)").
fn one_line_usage_error(rendered: &str) -> String {
    let mut message: Vec<String> = Vec::new();
    let mut usage = None;
    for line in rendered.lines().map(str::trim).filter(|l| !l.is_empty()) {
        if let Some(u) = line.strip_prefix("Usage:") {
            usage = Some(u.trim().to_string());
        } else if line.starts_with("For more information") || line.starts_with("tip:") {
            continue;
        } else if usage.is_none() {
            message.push(line.to_string());
        }
    }
    let mut out = String::from("corrmon: ");
    if let Some((head, rest)) = message.split_first() {
        out.push_str(head);
        if !rest.is_empty() {
            out.push(' ');
            out.push_str(&rest.join(", "));
        }
    }
    if let Some(u) = usage {
        out.push_str(&format!(" (usage: {u}; --help for more)"));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err_line(args: &[&str]) -> String {
        let Err(e) = Cli::try_parse_from(args) else {
            panic!("{args:?} parsed");
        };
        assert!(e.use_stderr());
        one_line_usage_error(&e.render().to_string())
    }

    #[test]
    fn usage_errors_are_one_line_naming_what_was_expected() {
        let missing = err_line(&["corrmon", "replay"]);
        assert!(!missing.contains('\n'), "{missing}");
        assert_eq!(
            missing,
            "corrmon: error: the following required arguments were not provided: \
             --line <LINE>, --out <OUT>, <BAG> \
             (usage: corrmon replay --line <LINE> --out <OUT> <BAG>; --help for more)"
        );
        let unknown = err_line(&[
            "corrmon", "replay", "b.mcap", "--line", "l", "--out", "o", "--bogus",
        ]);
        assert!(!unknown.contains('\n'), "{unknown}");
        assert!(
            unknown.starts_with("corrmon: error: unexpected argument '--bogus' found (usage:"),
            "{unknown}"
        );
        let value = err_line(&["corrmon", "modes", "--line", "l", "--damping", "foo"]);
        assert!(!value.contains('\n'), "{value}");
        assert!(
            value.contains("invalid value 'foo' for '--damping <DAMPING>'"),
            "{value}"
        );
        assert!(value.contains("expected full | none | scale="), "{value}");
    }
}
