//! The feed service: the HTTP API and the webhook delivery over one store, run by
//! `corrmon feed`, by `corrmon run` (in-process, `feed.*` parameters) and by
//! `corrmon replay --feed` (delivery until drained). Also the API tokens and the OpenAPI
//! document.
//!
//! Role: driver (threads, the tokio server, signals); the logic is in `store`, `deliver`
//! and `api`.

use super::deliver::{Deliverer, Endpoint};
use super::store::Store;
use std::net::SocketAddr;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// The OpenAPI 3 description of the API (served at `/openapi.json`).
pub const OPENAPI: &str = include_str!("openapi.json");

/// Environment variable holding an API token (besides a token file).
pub const TOKEN_ENV: &str = "CORRMON_FEED_TOKEN";

/// Errors of the service: one line.
#[derive(Debug, thiserror::Error)]
pub enum ServiceError {
    #[error("{0}")]
    Store(#[from] super::StoreError),
    #[error("{0}")]
    Config(String),
    #[error("{0}")]
    Runtime(String),
}

/// The API's bearer tokens: one per non-empty line of `file`, and `$CORRMON_FEED_TOKEN`.
pub fn load_tokens(file: Option<&Path>) -> Result<Vec<String>, ServiceError> {
    let mut tokens = Vec::new();
    if let Some(f) = file {
        let text = std::fs::read_to_string(f).map_err(|e| {
            ServiceError::Config(format!("{}: cannot read the token file: {e}", f.display()))
        })?;
        for (i, l) in text.lines().enumerate() {
            let t = l.trim();
            if t.is_empty() || t.starts_with('#') {
                continue;
            }
            if t.len() < 16 || t.chars().any(|c| c.is_whitespace() || c.is_control()) {
                return Err(ServiceError::Config(format!(
                    "{}:{}: a token must be at least 16 printable characters without spaces",
                    f.display(),
                    i + 1
                )));
            }
            tokens.push(t.to_string());
        }
    }
    if let Ok(t) = std::env::var(TOKEN_ENV) {
        if t.trim().len() >= 16 {
            tokens.push(t.trim().to_string());
        } else if !t.trim().is_empty() {
            return Err(ServiceError::Config(format!(
                "${TOKEN_ENV}: a token must be at least 16 characters"
            )));
        }
    }
    Ok(tokens)
}

/// What the service runs.
#[derive(Debug, Clone)]
pub struct ServeOptions {
    pub db: String,
    /// Serve the API there (None: delivery only).
    pub listen: Option<SocketAddr>,
    pub tokens: Vec<String>,
    /// Line descriptions for GeoJSON geometry (features of other lines: linear reference only).
    pub lines: Vec<crate::config::Line>,
    pub endpoints: Vec<Endpoint>,
    /// How often the delivery looks for new events and the SSE stream for new rows.
    pub poll: Duration,
    /// Stop once nothing is pending (every event delivered or dead).
    pub exit_when_drained: bool,
}

/// Runs the delivery loop until `stop` (or, with `exit_when_drained`, until nothing is
/// pending). Store failures are logged and retried after a pause: the service stays up.
pub fn delivery_loop(
    store: &mut Store,
    d: &Deliverer,
    poll: Duration,
    exit_when_drained: bool,
    stop: &AtomicBool,
) -> Result<(), ServiceError> {
    while !stop.load(Ordering::Relaxed) {
        let step = d.pass(store).and_then(|_| {
            if exit_when_drained && d.drained(store)? {
                return Ok(None);
            }
            d.idle_for(store, poll).map(Some)
        });
        match step {
            Ok(None) => return Ok(()),
            Ok(Some(wait)) => sleep_unless(stop, wait.max(Duration::from_millis(5))),
            Err(e) => {
                log::error!("corrmon feed: delivery: {e}");
                sleep_unless(stop, Duration::from_secs(1));
            }
        }
    }
    Ok(())
}

fn sleep_unless(stop: &AtomicBool, d: Duration) {
    let end = std::time::Instant::now() + d;
    while !stop.load(Ordering::Relaxed) {
        let now = std::time::Instant::now();
        if now >= end {
            return;
        }
        std::thread::sleep((end - now).min(Duration::from_millis(50)));
    }
}

/// Binds the API (127.0.0.1 unless told otherwise) and serves it until `stop` resolves.
pub async fn serve_api(
    opts: &ServeOptions,
    addr: SocketAddr,
    stop: impl std::future::Future<Output = ()> + Send + 'static,
) -> Result<(SocketAddr, tokio::task::JoinHandle<()>), ServiceError> {
    if opts.tokens.is_empty() {
        return Err(ServiceError::Config(format!(
            "the API needs a bearer token: give a token file or set ${TOKEN_ENV}"
        )));
    }
    let store = Store::open(&opts.db)?;
    let state = Arc::new(super::api::ApiState {
        store: Mutex::new(store),
        tokens: opts.tokens.clone(),
        lines: opts.lines.clone(),
        stream_poll: opts.poll.min(Duration::from_millis(500)),
    });
    let listener = tokio::net::TcpListener::bind(addr)
        .await
        .map_err(|e| ServiceError::Config(format!("--listen {addr}: cannot bind: {e}")))?;
    let bound = listener
        .local_addr()
        .map_err(|e| ServiceError::Runtime(e.to_string()))?;
    let app = super::api::router(state);
    let h = tokio::spawn(async move {
        if let Err(e) = axum::serve(listener, app)
            .with_graceful_shutdown(stop)
            .await
        {
            log::error!("corrmon feed: API server: {e}");
        }
    });
    Ok((bound, h))
}

/// Starts the delivery on its own thread with its own store connection.
pub fn spawn_delivery(
    opts: &ServeOptions,
    stop: Arc<AtomicBool>,
) -> Result<Option<std::thread::JoinHandle<Result<(), ServiceError>>>, ServiceError> {
    if opts.endpoints.is_empty() {
        return Ok(None);
    }
    let mut store = Store::open(&opts.db)?;
    let d = Deliverer::new(opts.endpoints.clone());
    let poll = opts.poll;
    let drain = opts.exit_when_drained;
    Ok(Some(std::thread::spawn(move || {
        delivery_loop(&mut store, &d, poll, drain, &stop)
    })))
}

/// `corrmon feed`: the API and the delivery until SIGINT / SIGTERM (or drained).
pub fn run(opts: ServeOptions) -> Result<(), ServiceError> {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(|e| ServiceError::Runtime(e.to_string()))?;
    rt.block_on(async move {
        let stop = Arc::new(AtomicBool::new(false));
        let (stop_tx, stop_rx) = tokio::sync::watch::channel(false);
        let api = match opts.listen {
            Some(addr) => {
                let mut rx = stop_rx.clone();
                let (bound, h) = serve_api(&opts, addr, async move {
                    let _ = rx.wait_for(|s| *s).await;
                })
                .await?;
                eprintln!("corrmon feed: API on http://{bound}");
                Some(h)
            }
            None => None,
        };
        let delivery = spawn_delivery(&opts, stop.clone())?;
        if let Some(d) = &delivery {
            let _ = d;
            eprintln!(
                "corrmon feed: delivering to {} webhook endpoint(s)",
                opts.endpoints.len()
            );
        }
        let drained = async {
            match &delivery {
                Some(h) if opts.exit_when_drained && api.is_none() => {
                    while !h.is_finished() {
                        tokio::time::sleep(Duration::from_millis(20)).await;
                    }
                }
                _ => std::future::pending::<()>().await,
            }
        };
        tokio::select! {
            _ = shutdown_signal() => {}
            _ = drained => {}
        }
        stop.store(true, Ordering::Relaxed);
        let _ = stop_tx.send(true);
        if let Some(h) = api {
            let _ = h.await;
        }
        if let Some(h) = delivery {
            h.join()
                .map_err(|_| ServiceError::Runtime("the delivery thread panicked".into()))??;
        }
        Ok(())
    })
}

/// SIGINT or SIGTERM.
pub async fn shutdown_signal() {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{signal, SignalKind};
        match signal(SignalKind::terminate()) {
            Ok(mut term) => {
                tokio::select! {
                    _ = tokio::signal::ctrl_c() => {}
                    _ = term.recv() => {}
                }
            }
            Err(_) => {
                let _ = tokio::signal::ctrl_c().await;
            }
        }
    }
    #[cfg(not(unix))]
    {
        let _ = tokio::signal::ctrl_c().await;
    }
}

/// The feed inside another command's process (`corrmon run`): delivery on its own thread,
/// the API on the caller's tokio runtime.
pub struct InProcess {
    stop: Arc<AtomicBool>,
    stop_tx: tokio::sync::watch::Sender<bool>,
    delivery: Option<std::thread::JoinHandle<Result<(), ServiceError>>>,
    api: Option<tokio::task::JoinHandle<()>>,
    /// Where the API listens, once bound.
    pub api_addr: Option<SocketAddr>,
}

impl InProcess {
    pub fn start(
        rt: &tokio::runtime::Runtime,
        opts: &ServeOptions,
    ) -> Result<InProcess, ServiceError> {
        let stop = Arc::new(AtomicBool::new(false));
        let (stop_tx, stop_rx) = tokio::sync::watch::channel(false);
        let (api_addr, api) = match opts.listen {
            Some(addr) => {
                let mut rx = stop_rx.clone();
                let (bound, h) = rt.block_on(serve_api(opts, addr, async move {
                    let _ = rx.wait_for(|s| *s).await;
                }))?;
                log::info!("corrmon: feed API on http://{bound}");
                (Some(bound), Some(h))
            }
            None => (None, None),
        };
        let delivery = spawn_delivery(opts, stop.clone())?;
        Ok(InProcess {
            stop,
            stop_tx,
            delivery,
            api,
            api_addr,
        })
    }

    /// Stops the API and the delivery (what is pending stays in the store).
    pub fn stop(self, rt: &tokio::runtime::Runtime) {
        self.stop.store(true, Ordering::Relaxed);
        let _ = self.stop_tx.send(true);
        if let Some(h) = self.api {
            let _ = rt.block_on(h);
        }
        if let Some(h) = self.delivery {
            match h.join() {
                Ok(Err(e)) => log::error!("corrmon: feed delivery: {e}"),
                Err(_) => log::error!("corrmon: feed delivery thread panicked"),
                Ok(Ok(())) => {}
            }
        }
    }
}

/// The service options of the node's `feed.*` parameters.
pub fn node_options(
    p: &crate::node::params::FeedParams,
    line: &crate::config::Line,
) -> Result<ServeOptions, ServiceError> {
    let endpoints = if p.webhooks.is_empty() {
        Vec::new()
    } else {
        super::deliver::load_endpoints(Path::new(&p.webhooks))
            .map_err(|e| ServiceError::Config(e.to_string()))?
    };
    let listen = if p.listen.is_empty() {
        None
    } else {
        Some(p.listen.parse().map_err(|_| {
            ServiceError::Config(format!("feed.listen = {:?}: expected IP:PORT", p.listen))
        })?)
    };
    let tokens = if listen.is_some() {
        load_tokens((!p.token_file.is_empty()).then(|| Path::new(&p.token_file)))?
    } else {
        Vec::new()
    };
    Ok(ServeOptions {
        db: p.db.clone(),
        listen,
        tokens,
        lines: vec![line.clone()],
        endpoints,
        poll: Duration::from_secs_f64(p.poll_s),
        exit_when_drained: false,
    })
}
