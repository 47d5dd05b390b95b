"""The maintenance feed end to end, with real parts in other processes.

- Delivery: a store of 240 alert events (6 sections x 40 revisions) delivered by
  `corrmon feed --drain` to `flaky_receiver.py` (another process: 50 % of requests fail,
  seeded; signatures checked; down at the start and again while corrmon is restarted),
  corrmon killed with SIGKILL mid-run and started again: every event arrives, none twice
  after dedupe by Idempotency-Key, in order per section, nothing dead-lettered.
- API: `corrmon feed --listen 127.0.0.1:0` over the store of a demo replay: no token 401,
  bad parameters 400 with a message, an injection attempt finds nothing, oversized and
  malformed requests refused while the server stays up, JSON = CSV = SSE = run.mcap's alert
  events (Python `mcap` reader), the OpenAPI document served and fuzzed by schemathesis with
  no 5xx.
"""

from __future__ import annotations

import csv
import io
import json
import os
import signal
import socket
import sqlite3
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest

import msgkit

REPO = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
TOKEN = "test-token-0123456789abcdef"


@pytest.fixture(scope="module")
def binary(tmp_path_factory):
    return msgkit.corrmon_binary(tmp_path_factory.mktemp("feedbin"))


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def seed_store(binary: Path, db: Path, sections: int, revisions: int) -> list[tuple[str, str, int]]:
    """The schema made by corrmon itself, then events written as its store writes them."""
    subprocess.run([binary, "feed", "--db", db, "--dead-letters"], check=True, timeout=30)
    con = sqlite3.connect(db)
    events = []
    for rev in range(revisions):
        for s in range(sections):
            sec = f"S{s:02d}"
            aid = f"line:1:{sec}:inner"
            alert = {"alert_id": aid, "line_id": "line", "section_id": sec, "rail": "inner",
                     "level": 0 if rev % 7 == 6 else 2, "summary": f"revision {rev}"}
            con.execute(
                "INSERT INTO alert_events (alert_id, revision, run_id, line_id, section_id, rail,"
                " level, stamp_ns, chainage_start_m, chainage_end_m, body, body_sha256, stored_ns)"
                " VALUES (?, ?, 'line:1', 'line', ?, 'inner', ?, ?, 0, 100, ?, 'x', 0)",
                (aid, rev, sec, alert["level"], rev, json.dumps(alert)),
            )
            events.append((sec, aid, rev))
    con.commit()
    con.close()
    return events


def test_delivery_survives_a_flaky_receiver_and_kill_9(binary, tmp_path):
    db = tmp_path / "feed.db"
    events = seed_store(binary, db, sections=6, revisions=40)
    port = free_port()
    secret = "shared-secret-for-the-test"
    hooks = tmp_path / "hooks.yaml"
    hooks.write_text(
        "webhooks:\n  - name: maint\n    url: http://127.0.0.1:%d/hook\n    secret_env: TEST_HOOK_SECRET\n"
        "    max_attempts: 1000\n    backoff_initial_s: 0.02\n    backoff_max_s: 0.2\n    timeout_s: 2\n" % port
    )
    log = tmp_path / "received.jsonl"
    env = {**os.environ, "TEST_HOOK_SECRET": secret, "RUST_LOG": "error"}
    feed_cmd = [binary, "feed", "--db", db, "--webhooks", hooks, "--drain", "--poll-s", "0.1"]

    def receiver(seed: int) -> subprocess.Popen:
        p = subprocess.Popen([sys.executable, HERE / "flaky_receiver.py", str(port), secret, log, str(seed)])
        deadline = time.time() + 10
        while time.time() < deadline:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=0.2).close()
                return p
            except OSError:
                time.sleep(0.05)
        raise AssertionError("receiver did not start")

    def lines() -> list[dict]:
        return [json.loads(l) for l in log.read_text().splitlines()] if log.exists() else []

    corrmon = subprocess.Popen(feed_cmd, env=env, stderr=subprocess.DEVNULL)
    try:
        time.sleep(1.0)  # the receiver is down: connection refused, retries back off
        recv = receiver(seed=7)
        deadline = time.time() + 60
        while len(lines()) < 60 and time.time() < deadline:
            time.sleep(0.02)
        assert corrmon.poll() is None, "corrmon finished before the kill"
        corrmon.send_signal(signal.SIGKILL)
        corrmon.wait(timeout=10)
        recv.kill()
        recv.wait(timeout=10)
        got_before = len(lines())
        assert got_before < len(events), "killed mid-run"
        corrmon = subprocess.Popen(feed_cmd, env=env, stderr=subprocess.DEVNULL)
        time.sleep(1.0)  # down again while corrmon resumes from its outbox
        recv = receiver(seed=11)
        assert corrmon.wait(timeout=120) == 0
    finally:
        if corrmon.poll() is None:
            corrmon.kill()
        corrmon.wait(timeout=10)
        recv.kill()
        recv.wait(timeout=10)
    got = lines()
    assert all(g["key"] == g["body_key"] and g["signature_ok"] for g in got)
    first: dict[str, dict] = {}
    for g in got:
        first.setdefault(g["key"], g)
    expected = {f"{aid}:{rev}" for _, aid, rev in events}
    assert set(first) == expected, f"missing {sorted(expected - set(first))[:5]}"
    # Order per section kept: the first arrivals of each section come in revision order.
    for s in {sec for sec, _, _ in events}:
        revs = [g["revision"] for g in first.values() if g["section"] == s]
        assert revs == sorted(revs) and len(revs) == 40, (s, revs)
    con = sqlite3.connect(db)
    states = dict(con.execute("SELECT state, COUNT(*) FROM deliveries GROUP BY state").fetchall())
    assert states == {"delivered": len(events)}, states
    dead = subprocess.run([binary, "feed", "--db", db, "--dead-letters"], capture_output=True, text=True)
    assert dead.returncode == 0 and dead.stdout == ""


@pytest.fixture(scope="module")
def api(binary, tmp_path_factory):
    d = tmp_path_factory.mktemp("feedapi")
    db = d / "feed.db"
    subprocess.run(
        [binary, "replay", REPO / "bags/demo.mcap", "--line", REPO / "bags/demo_line.yaml",
         "--out", d / "out", "--modes", "off", "--quiet", "--feed", f"sqlite:{db}"],
        check=True, timeout=120,
    )
    tokens = d / "tokens"
    tokens.write_text(f"# API tokens\n{TOKEN}\n")
    p = subprocess.Popen(
        [binary, "feed", "--db", db, "--listen", "127.0.0.1:0", "--token-file", tokens,
         "--line", REPO / "bags/demo_line.yaml"],
        stderr=subprocess.PIPE, text=True,
    )
    base = None
    for _ in range(20):
        line = p.stderr.readline()
        if "API on http://" in line:
            base = line.strip().split("API on ")[1]
            break
    assert base, "no API address on stderr"
    try:
        yield {"base": base, "out": d / "out", "proc": p}
    finally:
        p.send_signal(signal.SIGTERM)
        rc = p.wait(timeout=10)
        p.stderr.close()
    assert rc == 0


def get(api, path: str, token: str | None = TOKEN, headers: dict | None = None):
    req = urllib.request.Request(api["base"] + path, headers=headers or {})
    if token:
        req.add_header("Authorization", f"Bearer {token}")
    try:
        with urllib.request.urlopen(req, timeout=10) as r:
            return r.status, r.headers, r.read()
    except urllib.error.HTTPError as e:
        return e.code, e.headers, e.read()


def mcap_alerts(out: Path) -> list[dict]:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(out / "run.mcap", "rb") as f:
        r = make_reader(f, decoder_factories=[DecoderFactory()])
        return [{"alert_id": m.alert_id, "level": m.level}
                for _, _, _, m in r.iter_decoded_messages(topics=["/corrmon/alerts"])]


def test_api_auth_and_listings_agree_with_run_mcap(api):
    assert get(api, "/health", token=None)[0] == 200
    status, headers, _ = get(api, "/alerts", token=None)
    assert status == 401 and headers["WWW-Authenticate"].startswith("Bearer")
    assert get(api, "/alerts", token="wrong-token-0123456789")[0] == 401
    assert get(api, "/sections/S02/history", token=None)[0] == 401
    published = mcap_alerts(api["out"])
    status, _, body = get(api, "/alerts")
    assert status == 200
    rows = json.loads(body)["alerts"]
    assert [(r["alert_id"], r["level"]) for r in rows] == [(a["alert_id"], a["level"]) for a in published]
    status, headers, body = get(api, "/alerts?format=csv")
    assert headers["Content-Type"].startswith("text/csv")
    assert [r["alert_id"] for r in csv.DictReader(io.StringIO(body.decode()))] == [a["alert_id"] for a in published]
    crit = json.loads(get(api, "/alerts?level=critical")[2])["alerts"]
    assert [r["section_id"] for r in crit] == ["S02"]
    aid = crit[0]["alert_id"]
    one = json.loads(get(api, "/alerts/" + urllib.request.quote(aid, safe=""))[2])
    assert one["latest"]["level"] == 3
    assert get(api, "/alerts/nope")[0] == 404
    secs = json.loads(get(api, "/sections")[2])["sections"]
    assert any(s["section_id"] == "S02" and s["level"] == "critical" for s in secs)
    geo = json.loads(get(api, "/sections?format=geojson")[2])
    assert geo["type"] == "FeatureCollection" and len(geo["features"]) == len(secs)
    assert all(f["properties"]["linear_reference"]["chainage_start_m"] is not None for f in geo["features"])
    # Geometry from the line file's coordinates (read here with PyYAML, interpolated here).
    import yaml

    pts = yaml.safe_load((REPO / "bags/demo_line.yaml").read_text())["coordinates"]

    def at(ch: float) -> tuple[float, float]:
        for a, b in zip(pts, pts[1:]):
            if a["chainage_m"] <= ch <= b["chainage_m"]:
                t = (ch - a["chainage_m"]) / (b["chainage_m"] - a["chainage_m"])
                return (a["lon"] + t * (b["lon"] - a["lon"]), a["lat"] + t * (b["lat"] - a["lat"]))
        raise AssertionError(ch)

    for f in geo["features"]:
        p, g = f["properties"], f["geometry"]
        ends = [g["coordinates"]] if g["type"] == "Point" else [g["coordinates"][0], g["coordinates"][-1]]
        want = [at(p["chainage_start_m"])] if g["type"] == "Point" else [at(p["chainage_start_m"]), at(p["chainage_end_m"])]
        for e, w in zip(ends, want):
            assert abs(e[0] - w[0]) < 1e-9 and abs(e[1] - w[1]) < 1e-9, (f["id"], e, w)
    hist = json.loads(get(api, "/sections/S02/history")[2])["history"]
    assert hist and all(h["section_id"] == "S02" for h in hist)


def test_api_stream_sends_every_event_in_order(api):
    n = len(mcap_alerts(api["out"]))
    req = urllib.request.Request(api["base"] + "/alerts/stream", headers={"Authorization": f"Bearer {TOKEN}"})
    ids = []
    with urllib.request.urlopen(req, timeout=10) as r:
        assert r.headers["Content-Type"].startswith("text/event-stream")
        while len(ids) < n:
            line = r.readline().decode()
            if line.startswith("id: "):
                ids.append(int(line[4:]))
    assert ids == sorted(ids) and len(set(ids)) == n


def test_api_rejects_bad_parameters_injection_and_oversized_requests(api):
    for q, word in [("level=bogus", "level"), ("since=-1", "since"), ("limit=0", "limit"),
                    ("limit=abc", "limit"), ("colour=red", "unknown query parameter"),
                    ("format=xml", "format")]:
        status, _, body = get(api, "/alerts?" + q)
        assert status == 400, q
        msg = json.loads(body)["error"]
        assert word in msg and "\n" not in msg, (q, msg)
    n = len(json.loads(get(api, "/alerts")[2])["alerts"])
    for evil in ["S02' OR '1'='1", "S02'; DROP TABLE alert_events; --"]:
        status, _, body = get(api, "/alerts?section=" + urllib.request.quote(evil))
        assert status == 200 and json.loads(body)["alerts"] == []
        assert get(api, "/sections/" + urllib.request.quote(evil, safe="") + "/history")[0] == 200
    assert len(json.loads(get(api, "/alerts")[2])["alerts"]) == n
    assert get(api, "/alerts?section=" + "x" * 10_000)[0] == 414
    host, port = api["base"][len("http://"):].split(":")
    for raw in [b"GARBAGE\r\n\r\n",
                b"GET /alerts HTTP/1.1\r\nHost: x\r\nX-Big: " + b"a" * 200_000 + b"\r\n\r\n",
                b"POST /alerts HTTP/1.1\r\nHost: x\r\nContent-Length: 100000000\r\n\r\nabc"]:
        with socket.create_connection((host, int(port)), timeout=5) as s:
            try:
                s.sendall(raw)
                reply = s.recv(200)
            except (ConnectionResetError, BrokenPipeError):
                reply = b""
            assert reply == b"" or reply.split(b" ")[1][:1] == b"4", reply
    assert get(api, "/health", token=None)[0] == 200, "still serving"
    assert api["proc"].poll() is None


def test_openapi_document_is_served_and_fuzzing_finds_no_5xx(api, tmp_path):
    status, _, body = get(api, "/openapi.json", token=None)
    doc = json.loads(body)
    assert status == 200 and doc["openapi"].startswith("3.")
    for path in ["/alerts", "/alerts/{id}", "/alerts/stream", "/sections", "/sections/{id}/history",
                 "/deliveries", "/health"]:
        assert "get" in doc["paths"][path], path
    schema = tmp_path / "openapi.json"
    schema.write_bytes(body)
    exe = Path(sys.executable).with_name("schemathesis")
    r = subprocess.run(
        [exe, "run", schema, "--url", api["base"], "--checks", "not_a_server_error",
         "-H", f"Authorization: Bearer {TOKEN}", "--max-examples", "25", "--seed", "1",
         "--request-timeout", "5", "--exclude-path", "/alerts/stream"],
        capture_output=True, text=True, timeout=300,
    )
    assert r.returncode == 0, r.stdout[-4000:] + r.stderr[-2000:]


def events_by_place(db: Path) -> dict[tuple[str, str], list[tuple[int, int]]]:
    """(section, rail) -> [(revision, level)] in store order, read with Python's sqlite3."""
    con = sqlite3.connect(db)
    out: dict[tuple[str, str], list[tuple[int, int]]] = {}
    for sec, rail, rev, level in con.execute(
        "SELECT section_id, rail, revision, level FROM alert_events ORDER BY seq"
    ):
        out.setdefault((sec, rail), []).append((rev, level))
    con.close()
    return out


def test_live_node_feeds_the_store_like_replay(tmp_path, binary):
    """`corrmon run` with `feed.db` (inside tests/netns.sh, fed by `corrmon play`) stores the
    same alert events as `corrmon replay --feed` of the same bag, and its alerts standing at
    the end (alerts.jsonl) are the latest revisions in the store."""
    import nodekit

    replay_db = tmp_path / "replay.db"
    subprocess.run(
        [binary, "replay", nodekit.DEMO_BAG, "--line", nodekit.DEMO_LINE, "--out", tmp_path / "replay",
         "--modes", "off", "--quiet", "--feed", replay_db],
        check=True, timeout=120,
    )
    node_db = tmp_path / "node.db"
    out = tmp_path / "out"
    params = nodekit.write_params(
        tmp_path / "params.yaml", nodekit.DEMO_LINE, out, "reliable", feed=f'{{db: "sqlite:{node_db}"}}'
    )
    b = nodekit.binaries()
    result = nodekit.run_scenario(
        tmp_path, ["--params", str(params)], [[str(b["corrmon"]), "play", str(nodekit.DEMO_BAG), "--rate", "10"]]
    )
    nodekit.assert_clean_exit(result)
    node = events_by_place(node_db)
    assert node and node == events_by_place(replay_db)
    con = sqlite3.connect(node_db)
    latest = {
        aid: level
        for aid, level in con.execute(
            "SELECT alert_id, level FROM alert_events e WHERE revision = "
            "(SELECT MAX(revision) FROM alert_events f WHERE f.alert_id = e.alert_id)"
        )
    }
    standing = {a["alert_id"]: a["level"] for a in nodekit.jsonl(out / "alerts.jsonl")}
    assert standing and {k: v for k, v in latest.items() if v > 0} == standing
    assert con.execute("SELECT COUNT(*) FROM verdicts").fetchone()[0] == len(nodekit.jsonl(out / "sections.jsonl"))
