//! Webhook delivery from the store's outbox: each stored alert event POSTed as JSON to every
//! configured endpoint, signed (HMAC-SHA256 over the exact body with the endpoint's shared
//! secret), with the idempotency key `alert_id:revision`; retried with exponential backoff
//! and jitter, resumed after a restart (the state is in the store), dead-lettered after
//! `max_attempts` with the last diagnostic. At least once on the wire; receivers dedupe by key.
//! Order per section is kept: a section's next event waits until the one before it is
//! delivered or dead.
//!
//! Role: an adapter (HTTP client, `ureq`) around pure pieces ([`envelope`], [`signature`],
//! [`backoff_s`]) and the store. Headers: `Content-Type: application/json`,
//! `Idempotency-Key: <alert_id>:<revision>`, `X-Corrmon-Signature: sha256=<hex>`,
//! `X-Corrmon-Attempt: <n>` (1 for the first).

use super::store::{now_ns, DeliveryRow, Store, StoreError};
use hmac::{Hmac, Mac};
use rand::Rng;
use serde::Deserialize;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The webhooks file (YAML): `webhooks:` a list of endpoints.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    webhooks: Vec<RawEndpoint>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawEndpoint {
    name: String,
    url: String,
    secret: Option<String>,
    secret_file: Option<PathBuf>,
    secret_env: Option<String>,
    #[serde(default = "default_attempts")]
    max_attempts: u32,
    #[serde(default = "default_initial")]
    backoff_initial_s: f64,
    #[serde(default = "default_max")]
    backoff_max_s: f64,
    #[serde(default = "default_timeout")]
    timeout_s: f64,
}

fn default_attempts() -> u32 {
    10
}
fn default_initial() -> f64 {
    1.0
}
fn default_max() -> f64 {
    300.0
}
fn default_timeout() -> f64 {
    10.0
}

/// One configured endpoint, validated.
#[derive(Debug, Clone)]
pub struct Endpoint {
    /// Its name in the outbox (`deliveries.endpoint`).
    pub name: String,
    pub url: String,
    pub secret: Vec<u8>,
    pub max_attempts: u32,
    pub backoff_initial_s: f64,
    pub backoff_max_s: f64,
    pub timeout_s: f64,
}

/// A bad webhooks file: one line naming the file, the place, the expectation.
#[derive(Debug, thiserror::Error)]
#[error("{file}: {message}")]
pub struct WebhooksError {
    pub file: String,
    pub message: String,
}

/// Reads and checks a webhooks file; secrets come from the file, a file it names, or an
/// environment variable.
pub fn load_endpoints(path: &Path) -> Result<Vec<Endpoint>, WebhooksError> {
    let file = path.display().to_string();
    let err = |message: String| WebhooksError {
        file: file.clone(),
        message,
    };
    let text = std::fs::read_to_string(path).map_err(|e| err(format!("cannot read: {e}")))?;
    let raw: RawFile = crate::yaml::from_str(&text).map_err(|e| err(crate::yaml::one_line(&e)))?;
    let mut out: Vec<Endpoint> = Vec::new();
    for (i, e) in raw.webhooks.into_iter().enumerate() {
        let place = format!("webhooks[{i}] ({})", e.name);
        if e.name.trim().is_empty() {
            return Err(err(format!(
                "webhooks[{i}].name: expected a non-empty name"
            )));
        }
        if out.iter().any(|o| o.name == e.name) {
            return Err(err(format!("{place}.name: repeated")));
        }
        if !e.url.starts_with("http://") {
            return Err(err(format!(
                "{place}.url: {}: expected an http:// URL (this build has no TLS client; put a \
                 TLS-terminating proxy on loopback in front of an https endpoint)",
                e.url
            )));
        }
        let secret = match (&e.secret, &e.secret_file, &e.secret_env) {
            (Some(s), None, None) => s.clone(),
            (None, Some(f), None) => std::fs::read_to_string(f)
                .map_err(|x| err(format!("{place}.secret_file: {}: {x}", f.display())))?
                .trim()
                .to_string(),
            (None, None, Some(v)) => {
                std::env::var(v).map_err(|_| err(format!("{place}.secret_env: ${v} is not set")))?
            }
            _ => {
                return Err(err(format!(
                    "{place}: expected exactly one of secret, secret_file, secret_env"
                )))
            }
        };
        if secret.is_empty() {
            return Err(err(format!("{place}: the secret is empty")));
        }
        if e.max_attempts == 0 {
            return Err(err(format!("{place}.max_attempts: expected >= 1")));
        }
        if !(e.backoff_initial_s > 0.0 && e.backoff_max_s >= e.backoff_initial_s) {
            return Err(err(format!(
                "{place}: expected 0 < backoff_initial_s <= backoff_max_s"
            )));
        }
        if !(e.timeout_s > 0.0 && e.timeout_s.is_finite()) {
            return Err(err(format!("{place}.timeout_s: expected > 0")));
        }
        out.push(Endpoint {
            name: e.name,
            url: e.url,
            secret: secret.into_bytes(),
            max_attempts: e.max_attempts,
            backoff_initial_s: e.backoff_initial_s,
            backoff_max_s: e.backoff_max_s,
            timeout_s: e.timeout_s,
        });
    }
    Ok(out)
}

/// The body POSTed for a stored event: the same bytes at every attempt.
pub fn envelope(alert_id: &str, revision: i64, stored_body: &str) -> String {
    let alert: serde_json::Value =
        serde_json::from_str(stored_body).unwrap_or(serde_json::Value::Null);
    let withdrawal = alert.get("level").and_then(|l| l.as_u64()) == Some(0);
    serde_json::json!({
        "idempotency_key": idempotency_key(alert_id, revision),
        "alert_id": alert_id,
        "revision": revision,
        "event": if withdrawal { "withdrawal" } else { "alert" },
        "alert": alert,
    })
    .to_string()
}

pub fn idempotency_key(alert_id: &str, revision: i64) -> String {
    format!("{alert_id}:{revision}")
}

/// `sha256=<hex of HMAC-SHA256(secret, body)>`.
pub fn signature(secret: &[u8], body: &[u8]) -> String {
    let mut mac = Hmac::<sha2::Sha256>::new_from_slice(secret).expect("HMAC takes any key length");
    mac.update(body);
    format!("sha256={}", super::store::hex(&mac.finalize().into_bytes()))
}

/// Delay before attempt `attempts + 1` (after `attempts` failures): initial·2^(attempts−1)
/// capped at max, scaled by a jitter factor `u` in [0.5, 1].
pub fn backoff_s(e: &Endpoint, attempts: u32, u: f64) -> f64 {
    let exp = e.backoff_initial_s * 2f64.powi(attempts.saturating_sub(1).min(60) as i32);
    exp.min(e.backoff_max_s) * u.clamp(0.5, 1.0)
}

/// What one pass did.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct PassStats {
    pub delivered: u64,
    pub failed: u64,
    pub dead: u64,
}

/// The delivery worker: an HTTP agent and the endpoints.
pub struct Deliverer {
    pub endpoints: Vec<Endpoint>,
    agents: Vec<ureq::Agent>,
}

impl Deliverer {
    pub fn new(endpoints: Vec<Endpoint>) -> Deliverer {
        let agents = endpoints
            .iter()
            .map(|e| {
                ureq::AgentBuilder::new()
                    .timeout(Duration::from_secs_f64(e.timeout_s))
                    .redirects(0)
                    .build()
            })
            .collect();
        Deliverer { endpoints, agents }
    }

    /// One attempt at one delivery: Ok(status) on 2xx, else the status (if any) and why.
    fn post(&self, i: usize, d: &DeliveryRow, body: &str) -> Result<u16, (Option<u16>, String)> {
        let e = &self.endpoints[i];
        let res = self.agents[i]
            .post(&e.url)
            .set("Content-Type", "application/json")
            .set("Idempotency-Key", &idempotency_key(&d.alert_id, d.revision))
            .set(
                "X-Corrmon-Signature",
                &signature(&e.secret, body.as_bytes()),
            )
            .set("X-Corrmon-Attempt", &(d.attempts + 1).to_string())
            .send_string(body);
        match res {
            Ok(r) if (200..300).contains(&r.status()) => Ok(r.status()),
            Ok(r) => Err((Some(r.status()), format!("HTTP {}", r.status()))),
            Err(ureq::Error::Status(code, r)) => {
                let text = r.into_string().unwrap_or_default();
                let text: String = text.chars().take(200).collect();
                Err((Some(code), format!("HTTP {code}: {}", text.trim())))
            }
            Err(ureq::Error::Transport(t)) => Err((None, t.to_string())),
        }
    }

    /// Enqueues what is new and makes every attempt that is due now, section by section in
    /// order, until nothing more is due.
    pub fn pass(&self, store: &mut Store) -> Result<PassStats, StoreError> {
        let mut stats = PassStats::default();
        let mut rng = rand::thread_rng();
        for (i, e) in self.endpoints.iter().enumerate() {
            store.enqueue(&e.name)?;
            loop {
                let due = store.due(&e.name, now_ns(), 256)?;
                if due.is_empty() {
                    break;
                }
                for d in &due {
                    let Some(stored) = store.body(&d.alert_id, d.revision)? else {
                        store.mark(d, "dead", 0, None, Some("the stored event is gone"))?;
                        continue;
                    };
                    let body = envelope(&d.alert_id, d.revision, &stored);
                    match self.post(i, d, &body) {
                        Ok(status) => {
                            store.mark(d, "delivered", 0, Some(status), None)?;
                            stats.delivered += 1;
                        }
                        Err((status, why)) => {
                            let attempts = d.attempts as u32 + 1;
                            if attempts >= e.max_attempts {
                                let diag = format!(
                                    "dead after {attempts} attempts; last: {why} (POST {})",
                                    e.url
                                );
                                log::error!(
                                    "corrmon feed: webhook {}: {} revision {}: {diag}",
                                    e.name,
                                    d.alert_id,
                                    d.revision
                                );
                                store.mark(d, "dead", 0, status, Some(&diag))?;
                                stats.dead += 1;
                            } else {
                                let delay = backoff_s(e, attempts, rng.gen_range(0.5..=1.0));
                                log::warn!(
                                    "corrmon feed: webhook {}: {} revision {}: attempt {attempts} \
                                     failed ({why}); next in {delay:.2} s",
                                    e.name,
                                    d.alert_id,
                                    d.revision
                                );
                                let next = now_ns() + (delay * 1e9) as i64;
                                store.mark(d, "pending", next, status, Some(&why))?;
                                stats.failed += 1;
                            }
                        }
                    }
                }
            }
        }
        Ok(stats)
    }

    /// How long to sleep before the next pass: until the earliest retry, at most `poll`
    /// (new events may come from other writers meanwhile).
    pub fn idle_for(&self, store: &mut Store, poll: Duration) -> Result<Duration, StoreError> {
        let now = now_ns();
        let mut wait = poll;
        for e in &self.endpoints {
            if let Some(t) = store.next_due_ns(&e.name)? {
                let d = Duration::from_nanos((t - now).max(0) as u64);
                wait = wait.min(d);
            }
        }
        Ok(wait)
    }

    /// Whether nothing is pending on any endpoint (after enqueueing what is new).
    pub fn drained(&self, store: &mut Store) -> Result<bool, StoreError> {
        for e in &self.endpoints {
            store.enqueue(&e.name)?;
            if store.next_due_ns(&e.name)?.is_some() {
                return Ok(false);
            }
        }
        Ok(true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn signature_matches_rfc4231_case_2() {
        // RFC 4231 test case 2: key "Jefe", data "what do ya want for nothing?".
        assert_eq!(
            signature(b"Jefe", b"what do ya want for nothing?"),
            "sha256=5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843"
        );
    }

    #[test]
    fn backoff_doubles_up_to_the_cap_and_jitter_stays_in_half_to_one() {
        let e = Endpoint {
            name: "x".into(),
            url: "http://127.0.0.1:1/".into(),
            secret: b"s".to_vec(),
            max_attempts: 5,
            backoff_initial_s: 0.5,
            backoff_max_s: 3.0,
            timeout_s: 1.0,
        };
        assert_eq!(backoff_s(&e, 1, 1.0), 0.5);
        assert_eq!(backoff_s(&e, 2, 1.0), 1.0);
        assert_eq!(backoff_s(&e, 3, 1.0), 2.0);
        assert_eq!(backoff_s(&e, 4, 1.0), 3.0);
        assert_eq!(backoff_s(&e, 40, 1.0), 3.0);
        assert_eq!(backoff_s(&e, 3, 0.5), 1.0);
        assert_eq!(backoff_s(&e, 3, 0.1), 1.0);
    }

    #[test]
    fn envelope_is_stable_and_names_withdrawals() {
        let a = envelope(
            "l:1:S02:inner",
            3,
            r#"{"level":0,"alert_id":"l:1:S02:inner"}"#,
        );
        assert_eq!(
            a,
            envelope(
                "l:1:S02:inner",
                3,
                r#"{"alert_id":"l:1:S02:inner","level":0}"#
            )
        );
        let v: serde_json::Value = serde_json::from_str(&a).unwrap();
        assert_eq!(v["event"], "withdrawal");
        assert_eq!(v["idempotency_key"], "l:1:S02:inner:3");
    }
}
