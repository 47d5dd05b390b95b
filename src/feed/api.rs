//! The read-only HTTP API of the feed (axum; bound to 127.0.0.1 unless told otherwise):
//! `GET /alerts`, `/alerts/{id}`, `/alerts/stream` (Server-Sent Events), `/sections`,
//! `/sections/{id}/history`, `/deliveries`, `/health`, `/openapi.json`; JSON, and CSV or
//! GeoJSON with `format=`. Every route but `/health` and `/openapi.json` needs
//! `Authorization: Bearer <token>`. Query parameters are checked (unknown names and bad
//! values are 400 with a one-line message) and bound as SQL parameters by the store.
//!
//! Role: adapter (HTTP in, store queries out); the store connection is shared behind a
//! mutex and used on tokio's blocking threads.

use super::export;
use super::store::{AlertFilter, Store};
use axum::extract::{DefaultBodyLimit, Path, Query, Request, State};
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::middleware::{self, Next};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::Router;
use serde_json::{json, Value};
use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// Longest request target accepted (bytes).
pub const MAX_URI_BYTES: usize = 4096;
/// Largest request body accepted (the API is read-only: GETs carry none).
pub const MAX_BODY_BYTES: usize = 1024;
/// Most rows one listing returns.
pub const MAX_LIMIT: i64 = 10_000;

/// What the handlers share.
pub struct ApiState {
    pub store: Mutex<Store>,
    pub tokens: Vec<String>,
    /// Line descriptions whose `coordinates:` place GeoJSON features (by `line_id`).
    pub lines: Vec<crate::config::Line>,
    /// How often the SSE stream looks for new events.
    pub stream_poll: Duration,
}

/// An API error: status and one line.
struct ApiError(StatusCode, String);

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        (self.0, axum::Json(json!({"error": self.1}))).into_response()
    }
}

fn bad(msg: impl Into<String>) -> ApiError {
    ApiError(StatusCode::BAD_REQUEST, msg.into())
}

type ApiResult = Result<Response, ApiError>;

/// Runs a store query on a blocking thread.
async fn with_store<T: Send + 'static>(
    st: &Arc<ApiState>,
    f: impl FnOnce(&mut Store) -> Result<T, super::StoreError> + Send + 'static,
) -> Result<T, ApiError> {
    let st = st.clone();
    tokio::task::spawn_blocking(move || {
        let mut s = st.store.lock().unwrap_or_else(|p| p.into_inner());
        f(&mut s)
    })
    .await
    .map_err(|e| ApiError(StatusCode::INTERNAL_SERVER_ERROR, e.to_string()))?
    .map_err(|e| {
        log::error!("corrmon feed: {e}");
        ApiError(StatusCode::SERVICE_UNAVAILABLE, "the store failed".into())
    })
}

/// The router with its limits and the bearer check.
pub fn router(state: Arc<ApiState>) -> Router {
    let authed = Router::new()
        .route("/alerts", get(alerts))
        .route("/alerts/stream", get(stream))
        .route("/alerts/{id}", get(alert))
        .route("/sections", get(sections))
        .route("/sections/{id}/history", get(history))
        .route("/deliveries", get(deliveries))
        .route_layer(middleware::from_fn_with_state(state.clone(), auth));
    Router::new()
        .route("/health", get(health))
        .route("/openapi.json", get(openapi))
        .merge(authed)
        .fallback(|| async { ApiError(StatusCode::NOT_FOUND, "no such resource".into()) })
        .layer(DefaultBodyLimit::max(MAX_BODY_BYTES))
        .layer(middleware::from_fn(limits))
        .with_state(state)
}

/// Oversized targets and bodies are refused before any handler runs.
async fn limits(req: Request, next: Next) -> Response {
    let uri_len = req.uri().to_string().len();
    if uri_len > MAX_URI_BYTES {
        return ApiError(
            StatusCode::URI_TOO_LONG,
            format!("request target of {uri_len} bytes; at most {MAX_URI_BYTES}"),
        )
        .into_response();
    }
    let body_len = req
        .headers()
        .get(header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.parse::<u64>().ok())
        .unwrap_or(0);
    if body_len > MAX_BODY_BYTES as u64 {
        return ApiError(
            StatusCode::PAYLOAD_TOO_LARGE,
            format!("request body of {body_len} bytes; at most {MAX_BODY_BYTES}"),
        )
        .into_response();
    }
    next.run(req).await
}

/// Constant-time comparison of a presented token with the configured ones.
fn token_ok(tokens: &[String], presented: &str) -> bool {
    let mut ok = false;
    for t in tokens {
        let (a, b) = (t.as_bytes(), presented.as_bytes());
        let mut diff = a.len() ^ b.len();
        for i in 0..a.len().max(b.len()) {
            diff |= (a.get(i).copied().unwrap_or(0) ^ b.get(i).copied().unwrap_or(0)) as usize;
        }
        ok |= diff == 0;
    }
    ok
}

async fn auth(State(st): State<Arc<ApiState>>, req: Request, next: Next) -> Response {
    let presented = req
        .headers()
        .get(header::AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.strip_prefix("Bearer "))
        .map(str::trim);
    match presented {
        Some(t) if token_ok(&st.tokens, t) => next.run(req).await,
        _ => {
            let mut r = ApiError(
                StatusCode::UNAUTHORIZED,
                "missing or wrong bearer token (Authorization: Bearer <token>)".into(),
            )
            .into_response();
            r.headers_mut().insert(
                header::WWW_AUTHENTICATE,
                HeaderValue::from_static("Bearer realm=\"corrmon\""),
            );
            r
        }
    }
}

/// The output format of a listing.
#[derive(Clone, Copy, PartialEq)]
enum Format {
    Json,
    Csv,
    GeoJson,
}

/// Checks the query's names against `allowed` and gives them back as a map.
fn params(q: &HashMap<String, String>, allowed: &[&str]) -> Result<(), ApiError> {
    let mut names: Vec<&String> = q.keys().collect();
    names.sort();
    for k in names {
        if !allowed.contains(&k.as_str()) {
            return Err(bad(format!(
                "unknown query parameter {k:?}; expected one of {}",
                allowed.join(", ")
            )));
        }
    }
    Ok(())
}

fn format_of(q: &HashMap<String, String>, geo: bool) -> Result<Format, ApiError> {
    match q.get("format").map(String::as_str) {
        None | Some("json") => Ok(Format::Json),
        Some("csv") => Ok(Format::Csv),
        Some("geojson") if geo => Ok(Format::GeoJson),
        Some(f) => Err(bad(format!(
            "format={f:?}: expected json, csv{}",
            if geo { " or geojson" } else { "" }
        ))),
    }
}

fn int_param(
    q: &HashMap<String, String>,
    name: &str,
    min: i64,
    max: i64,
) -> Result<Option<i64>, ApiError> {
    match q.get(name) {
        None => Ok(None),
        Some(v) => match v.parse::<i64>() {
            Ok(n) if (min..=max).contains(&n) => Ok(Some(n)),
            _ => Err(bad(format!(
                "{name}={v:?}: expected an integer from {min} to {max}"
            ))),
        },
    }
}

/// A section or alert id as given: printable, at most 256 bytes.
fn id_param(name: &str, v: &str) -> Result<String, ApiError> {
    if v.is_empty() || v.len() > 256 || v.chars().any(|c| c.is_control()) {
        return Err(bad(format!(
            "{name}: expected 1 to 256 printable characters"
        )));
    }
    Ok(v.to_string())
}

fn level_param(q: &HashMap<String, String>) -> Result<Option<i64>, ApiError> {
    match q.get("level").map(String::as_str) {
        None => Ok(None),
        Some("none") | Some("0") => Ok(Some(0)),
        Some("advisory") | Some("1") => Ok(Some(1)),
        Some("warning") | Some("2") => Ok(Some(2)),
        Some("critical") | Some("3") => Ok(Some(3)),
        Some(v) => Err(bad(format!(
            "level={v:?}: expected none, advisory, warning or critical (or 0..3): the lowest level listed"
        ))),
    }
}

fn render_json(v: Value) -> Response {
    axum::Json(v).into_response()
}

fn render_text(ct: &'static str, body: String) -> Response {
    ([(header::CONTENT_TYPE, ct)], body).into_response()
}

fn filter_of(q: &HashMap<String, String>) -> Result<AlertFilter, ApiError> {
    Ok(AlertFilter {
        since_seq: int_param(q, "since", 0, i64::MAX)?,
        section_id: q
            .get("section")
            .map(|s| id_param("section", s))
            .transpose()?,
        min_level: level_param(q)?,
        limit: int_param(q, "limit", 1, MAX_LIMIT)?.unwrap_or(1000),
    })
}

async fn alerts(
    State(st): State<Arc<ApiState>>,
    Query(q): Query<HashMap<String, String>>,
) -> ApiResult {
    params(&q, &["since", "section", "level", "limit", "format"])?;
    let fmt = format_of(&q, true)?;
    let f = filter_of(&q)?;
    let rows = with_store(&st, move |s| s.alerts(&f)).await?;
    Ok(match fmt {
        Format::Json => render_json(json!({"alerts": rows})),
        Format::Csv => render_text("text/csv; charset=utf-8", export::alerts_csv(&rows)),
        Format::GeoJson => render_text(
            "application/geo+json",
            export::alerts_geojson(&rows, &st.lines).to_string(),
        ),
    })
}

async fn alert(
    State(st): State<Arc<ApiState>>,
    Path(id): Path<String>,
    Query(q): Query<HashMap<String, String>>,
) -> ApiResult {
    params(&q, &[])?;
    let id = id_param("alert id", &id)?;
    let shown = id.clone();
    let rows = with_store(&st, move |s| s.alert(&id)).await?;
    if rows.is_empty() {
        return Err(ApiError(
            StatusCode::NOT_FOUND,
            format!("no alert {shown:?}"),
        ));
    }
    let latest = rows.last().cloned();
    Ok(render_json(
        json!({"alert_id": shown, "latest": latest, "revisions": rows}),
    ))
}

async fn sections(
    State(st): State<Arc<ApiState>>,
    Query(q): Query<HashMap<String, String>>,
) -> ApiResult {
    params(&q, &["format"])?;
    let fmt = format_of(&q, true)?;
    let rows = with_store(&st, |s| s.latest_verdicts()).await?;
    Ok(match fmt {
        Format::Json => render_json(json!({"sections": rows})),
        Format::Csv => render_text("text/csv; charset=utf-8", export::verdicts_csv(&rows)),
        Format::GeoJson => render_text(
            "application/geo+json",
            export::verdicts_geojson(&rows, &st.lines).to_string(),
        ),
    })
}

async fn history(
    State(st): State<Arc<ApiState>>,
    Path(id): Path<String>,
    Query(q): Query<HashMap<String, String>>,
) -> ApiResult {
    params(&q, &["format"])?;
    let fmt = format_of(&q, false)?;
    let id = id_param("section id", &id)?;
    let shown = id.clone();
    let rows = with_store(&st, move |s| s.history(&id)).await?;
    Ok(match fmt {
        Format::Csv => render_text("text/csv; charset=utf-8", export::verdicts_csv(&rows)),
        _ => render_json(json!({"section_id": shown, "history": rows})),
    })
}

async fn deliveries(
    State(st): State<Arc<ApiState>>,
    Query(q): Query<HashMap<String, String>>,
) -> ApiResult {
    params(&q, &["state", "limit"])?;
    let state = match q.get("state").map(String::as_str) {
        None => None,
        Some(s @ ("pending" | "delivered" | "dead")) => Some(s.to_string()),
        Some(s) => {
            return Err(bad(format!(
                "state={s:?}: expected pending, delivered or dead"
            )))
        }
    };
    let limit = int_param(&q, "limit", 1, MAX_LIMIT)?.unwrap_or(1000);
    let rows = with_store(&st, move |s| s.deliveries(state.as_deref(), limit)).await?;
    Ok(render_json(json!({"deliveries": rows})))
}

async fn health(
    State(st): State<Arc<ApiState>>,
    Query(q): Query<HashMap<String, String>>,
) -> ApiResult {
    params(&q, &[])?;
    let (counts, engine) = with_store(&st, |s| {
        let c = s.counts()?;
        Ok((c, format!("{:?}", s.engine()).to_lowercase()))
    })
    .await?;
    Ok(render_json(
        json!({"status": "ok", "engine": engine, "store": counts}),
    ))
}

async fn openapi(Query(q): Query<HashMap<String, String>>) -> ApiResult {
    params(&q, &[])?;
    Ok(render_text(
        "application/json",
        super::service::OPENAPI.to_string(),
    ))
}

/// New alert events as they are stored: `event: alert`, `id: <seq>`, `data: <row JSON>`;
/// resumes after `Last-Event-ID` (or `since=`).
async fn stream(
    State(st): State<Arc<ApiState>>,
    headers: HeaderMap,
    Query(q): Query<HashMap<String, String>>,
) -> Result<Sse<impl futures::Stream<Item = Result<Event, std::convert::Infallible>>>, ApiError> {
    params(&q, &["since", "section", "level"])?;
    let mut f = filter_of(&q)?;
    if let Some(h) = headers.get("last-event-id") {
        let v = h.to_str().unwrap_or("");
        f.since_seq = Some(v.parse::<i64>().map_err(|_| {
            bad(format!(
                "Last-Event-ID {v:?}: expected an event sequence number"
            ))
        })?);
    }
    f.limit = 500;
    let poll = st.stream_poll;
    let s = futures::stream::unfold(
        (st, f, std::collections::VecDeque::<Event>::new()),
        move |(st, mut f, mut queue)| async move {
            loop {
                if let Some(ev) = queue.pop_front() {
                    return Some((Ok(ev), (st, f, queue)));
                }
                let ff = f.clone();
                match with_store(&st, move |s| s.alerts(&ff)).await {
                    Ok(rows) => {
                        for r in rows {
                            f.since_seq = Some(r.seq);
                            let data = serde_json::to_string(&r).unwrap_or_default();
                            queue.push_back(
                                Event::default()
                                    .event("alert")
                                    .id(r.seq.to_string())
                                    .data(data),
                            );
                        }
                    }
                    Err(_) => return None,
                }
                if queue.is_empty() {
                    tokio::time::sleep(poll).await;
                }
            }
        },
    );
    Ok(Sse::new(s).keep_alive(KeepAlive::default()))
}
