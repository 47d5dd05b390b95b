#!/usr/bin/env bash
# Feed benchmarks (README "Maintenance feed"):
#   1. drain: 10 000 stored alert events delivered by `corrmon feed --drain` to a local
#      receiver (Python ThreadingHTTPServer, always 200, HMAC checked) — time and events/s;
#   2. writes: 8 concurrent writers into PostgreSQL (a throwaway cluster on 127.0.0.1, as the
#      tests start it) and into SQLite — alert writes per second.
# Usage: bash benches/feed_bench.sh   (root; Debian's postgresql installed)
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
cargo build --release --quiet --bin corrmon --example feed_write_bench
BIN=target/release/corrmon
WB=target/release/examples/feed_write_bench
PY=${PYTHON:-python3}
T=$(mktemp -d)
chmod 755 "$T"  # the postgres user must reach its cluster directory
trap 'kill ${RECV:-} 2>/dev/null || true; [ -n "${PGBIN:-}" ] && runuser -u postgres -- "$PGBIN/pg_ctl" -D "$T/pg/data" -m immediate stop >/dev/null 2>&1 || true; rm -rf "$T"' EXIT

echo "== drain 10000 alerts to a local receiver"
$BIN feed --db "$T/feed.db" --dead-letters >/dev/null
"$PY" - "$T/feed.db" <<'PY'
import json, sqlite3, sys
con = sqlite3.connect(sys.argv[1])
rows = []
for i in range(10000):
    sec = f"S{i % 50:02d}"
    aid = f"bench:1:{sec}:inner"
    body = json.dumps({"alert_id": aid, "section_id": sec, "level": 2, "summary": "bench"})
    rows.append((aid, i // 50, sec, body))
con.executemany("INSERT INTO alert_events (alert_id, revision, run_id, line_id, section_id, rail, level,"
                " stamp_ns, body, body_sha256, stored_ns) VALUES (?, ?, 'bench:1', 'bench', ?, 'inner', 2, 0, ?, 'x', 0)", rows)
con.commit()
PY
PORT=$("$PY" -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
"$PY" tests/python/flaky_receiver.py "$PORT" bench-secret "$T/recv.jsonl" 1 --always-ok &
RECV=$!
sleep 0.5
cat >"$T/hooks.yaml" <<YAML
webhooks:
  - name: bench
    url: http://127.0.0.1:$PORT/hook
    secret: bench-secret
YAML
t0=$(date +%s.%N)
$BIN feed --db "$T/feed.db" --webhooks "$T/hooks.yaml" --drain --poll-s 0.1
t1=$(date +%s.%N)
n=$(wc -l <"$T/recv.jsonl")
"$PY" -c "d=$t1-$t0; print(f'drained $n events in {d:.2f} s = {$n/d:.0f} events/s')"
kill $RECV; RECV=

echo "== 8 concurrent writers"
$WB "sqlite:$T/w.db" 8 1000 | sed 's/^/sqlite: /'
PGBIN=$(ls -d /usr/lib/postgresql/*/bin | sort -V | tail -1)
mkdir -p "$T/pg"; chown -R postgres:postgres "$T/pg"
runuser -u postgres -- "$PGBIN/initdb" -A trust -U postgres --no-sync -D "$T/pg/data" >/dev/null
PGPORT=$("$PY" -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
runuser -u postgres -- "$PGBIN/pg_ctl" -D "$T/pg/data" -o "-k $T/pg -h 127.0.0.1 -p $PGPORT" -w -l "$T/pg/log" start >/dev/null
$WB "postgres://postgres@127.0.0.1:$PGPORT/postgres" 8 2000 | sed 's/^/postgres: /'
