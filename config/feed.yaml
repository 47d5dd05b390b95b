# Webhook endpoints of the maintenance feed (`corrmon feed --webhooks config/feed.yaml`,
# `corrmon replay --feed URL --webhooks FILE`, or the node's `feed.webhooks`). Each stored
# alert and withdrawal is POSTed to every endpoint as JSON, signed with the endpoint's shared
# secret: header `X-Corrmon-Signature: sha256=<hex HMAC-SHA256(secret, exact body)>`,
# `Idempotency-Key: <alert_id>:<revision>` (dedupe on it: delivery is at least once).
webhooks:
  - name: maintenance              # the endpoint's name in the outbox (keep it: renaming re-sends everything)
    url: http://127.0.0.1:9000/corrmon   # http:// only (put a TLS proxy on loopback in front of https)
    secret_env: CORRMON_WEBHOOK_SECRET   # or `secret_file: PATH`, or `secret: TEXT` (exactly one)
    max_attempts: 10               # then the delivery is a dead letter (`corrmon feed --dead-letters`, GET /deliveries?state=dead)
    backoff_initial_s: 1.0         # delay after the first failure; doubles each attempt ...
    backoff_max_s: 300.0           # ... up to this; each delay times a random factor in [0.5, 1] (jitter)
    timeout_s: 10.0                # per request
