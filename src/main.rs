//! `corrmon` command line: arguments -> configuration -> run. The only place that maps errors
//! to exit codes (0 success, 2 bad arguments or configuration, 3 input data unreadable).

use clap::{Parser, Subcommand};
use corrmon::ingest::Topics;
use corrmon::pipeline::{self, ReplayOptions};
use std::path::PathBuf;
use std::process::ExitCode;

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
        /// FE mode matching: `auto` computes (or loads from the cache) the sections' mode
        /// tables at start; `off` skips it (matched_mode stays null).
        #[arg(long, default_value = "auto", value_parser = ["auto", "off"])]
        modes: String,
        /// Damping input of the FE model: full | none | scale=<factor>.
        #[arg(long, default_value = "full")]
        damping: corrmon::modes::Damping,
        /// Mode-table cache directory (default $CORRMON_CACHE, else ~/.cache/corrmon/modes).
        #[arg(long)]
        cache: Option<PathBuf>,
        /// FE mesh: `default` or `coarse` (about half the DOFs; faster first run).
        #[arg(long, default_value = "default", value_parser = ["default", "coarse"])]
        mesh: String,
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
        /// Mesh: `default` (the field-table model) or `coarse` (about half the DOFs; quick
        /// qualitative looks).
        #[arg(long, default_value = "default", value_parser = ["default", "coarse"])]
        mesh: String,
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
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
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
            modes,
            damping,
            cache,
            mesh,
        } => {
            let libs = match load_libs(cli.config.as_deref()) {
                Ok(l) => l,
                Err(code) => return code,
            };
            let modes = (modes == "auto").then(|| {
                let mut m = corrmon::modes::ModesOptions::new(&libs);
                m.variants[0].damping = damping;
                if cache.is_some() {
                    m.cache_dir = cache;
                }
                if mesh == "coarse" {
                    m.model = corrmon::fe::model::ModelOptions::coarse();
                }
                m
            });
            let opts = ReplayOptions {
                bag,
                line,
                out,
                config_dir: cli.config,
                topics: Topics {
                    accel: accel_topic,
                    position: position_topic,
                },
                progress: !quiet,
                record: !no_record,
                modes,
            };
            match pipeline::replay(&opts) {
                Ok(outcome) => {
                    if !quiet {
                        print!("{}", pipeline::summary_table(&outcome));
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
                    ExitCode::from(e.exit_code() as u8)
                }
            }
        }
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
            mesh,
        } => {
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
            if mesh == "coarse" {
                opts.model = corrmon::fe::model::ModelOptions::coarse();
            }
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
            ExitCode::SUCCESS
        }
        Command::Simulate {
            line,
            scenario,
            out,
        } => match pipeline::simulate_to_bag(&line, &scenario, &out, cli.config.as_deref()) {
            Ok(summary) => {
                println!("{summary}");
                ExitCode::SUCCESS
            }
            Err((code, msg)) => {
                eprintln!("corrmon: {msg}");
                ExitCode::from(code)
            }
        },
    }
}
