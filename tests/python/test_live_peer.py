"""The live node (`corrmon run`) against an independent DDS peer (Cyclone DDS, ddspeer.py).

Each case is one live run (peer_scenario.py inside one tests/netns.sh): the peer publishes a
bag at 10x real time onto /corrmon/accel and /corrmon/position and watches /corrmon/alerts,
/diagnostics, ros_discovery_info and the parameter services. The oracle is `corrmon replay`
of the same bag with `--modes off` (the node runs with `modes: "off"` too):

- (a) per alert_id, the last alert the peer received equals replay's `alerts.jsonl` on every
  field but header.stamp (the node stamps decisions with its receive time); the withdrawals
  received equal the withdrawals replay published (its run.mcap, /corrmon/alerts, level 0);
- (b) /diagnostics about every second, with the statuses of every sensor, the position and
  the pipeline, OK while data flows, the peer's writers counted as matched publishers, and
  the counts of what the peer sent;
- (c) the node in ros_discovery_info (namespace `/`, name `corrmon`) with the endpoints the
  peer matched; its parameters readable through GetParameters / ListParameters
  (ros2-client's 'Enhanced' service mapping) with the values of the parameters file;
- (d) a late joiner on /corrmon/alerts (transient local) still gets the run's alerts.

Cases: the demo bag (bags/demo.mcap, with a withdrawal) and the blind `basic` bag of
blindgen.py — the issue's "done when": a blind run published by an independent DDS peer at
10x real time yields on /corrmon/alerts the alerts replay gives for the same bag.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from mcap_ros2.reader import read_ros2_messages
from ruamel.yaml import YAML

import blindgen
import ddspeer
import msgkit

REPO = msgkit.REPO
NETNS = REPO / "tests" / "netns.sh"
SCENARIO = Path(__file__).with_name("peer_scenario.py")
PYTHON = sys.executable  # the venv of the tests, also inside the namespace
ALERT_TYPE = "corrmon_msgs/msg/CorrugationAlert"
LEVEL_NONE = ddspeer.constants(ALERT_TYPE)["LEVEL_NONE"]
RATE = 10.0
SCENARIO_TIMEOUT_S = 300
DOMAIN_ID = 42

# The node's parameters file of every case (plus `line` and `output_dir`); the values that
# differ from the defaults (config/params.yaml) show that the file, not a default, is served.
PARAMS = {
    "modes": "off",
    "topics": {"accel": "/train1/corrmon/accel"},
    "qos": {"inputs": "reliable", "depth": 1500, "alerts_depth": 100},
    "silence_timeout_s": 2.0,
    "diagnostics_period_s": 1.0,
}
POSITION_TOPIC = "/corrmon/position"
UNKNOWN_PARAMETER = "no.such.parameter"
ALERTS_TOPIC = "/corrmon/alerts"


def _yaml_lines(d: dict, indent: int) -> list[str]:
    out = []
    for k, v in d.items():
        if isinstance(v, dict):
            out.append(" " * indent + f"{k}:")
            out += _yaml_lines(v, indent + 2)
        else:
            out.append(" " * indent + f"{k}: {json.dumps(v)}")
    return out


def _flatten(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


@pytest.fixture(scope="module")
def corrmon(tmp_path_factory):
    return msgkit.corrmon_binary(tmp_path_factory.mktemp("bin"))


def _prepare(case: str, work: Path) -> tuple[Path, Path]:
    if case == "demo":
        return REPO / "bags" / "demo.mcap", REPO / "bags" / "demo_line.yaml"
    truth = blindgen.generate(blindgen.CASES[case.removeprefix("blind_")](), work / "gen")
    return Path(truth["bag"]), Path(truth["line"])


def _jsonl(path: Path) -> list[dict]:
    return [json.loads(x) for x in path.read_text(encoding="utf-8").splitlines() if x.strip()]


def _run_scenario(cmd: list[str], log: Path) -> int:
    """Runs the scenario in its own process group; the whole group is killed on a timeout."""
    with log.open("w") as fh:
        proc = subprocess.Popen(
            cmd, cwd=REPO, stdout=fh, stderr=subprocess.STDOUT, start_new_session=True,
            env={**os.environ, "ROS_DOMAIN_ID": str(DOMAIN_ID)},
        )  # fmt: skip
        try:
            return proc.wait(timeout=SCENARIO_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
            pytest.fail(f"peer scenario took over {SCENARIO_TIMEOUT_S} s; log: {log}")


@pytest.fixture(scope="module", params=["demo", "blind_basic"])
def live(request, corrmon, tmp_path_factory):
    """One live run of the node fed by the peer, and the replay of the same bag."""
    case = request.param
    work = tmp_path_factory.mktemp(f"live_{case}")
    bag, line = _prepare(case, work)
    replay_out = work / "replay"
    proc = subprocess.run(
        [str(corrmon), "replay", str(bag), "--line", str(line), "--modes", "off"]
        + ["--out", str(replay_out)],
        cwd=REPO, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert proc.returncode == 0, f"corrmon replay {bag}: exit {proc.returncode}\n{proc.stderr}"

    params_path = work / "params.yaml"
    node_out = work / "node_out"
    file_params = {"line": str(line), "output_dir": str(node_out), **PARAMS}
    params_path.write_text(
        "\n".join(["corrmon:", "  ros__parameters:"] + _yaml_lines(file_params, 4)) + "\n",
        encoding="utf-8",
    )
    # what the file says, read back by an independent YAML parser
    served = _flatten(YAML(typ="safe").load(params_path.read_text())["corrmon"]["ros__parameters"])
    result_path = work / "result.json"
    cmd = [str(NETNS), PYTHON, str(SCENARIO)]
    cmd += ["--corrmon", str(corrmon), "--params", str(params_path), "--bag", str(bag)]
    cmd += ["--result", str(result_path), "--rate", str(RATE)]
    cmd += ["--silence-s", str(PARAMS["silence_timeout_s"])]
    cmd += ["--alerts-depth", str(PARAMS["qos"]["alerts_depth"])]
    cmd += ["--accel-topic", PARAMS["topics"]["accel"], "--position-topic", POSITION_TOPIC]
    cmd += ["--alerts-topic", ALERTS_TOPIC, "--get-params", *sorted(served), UNKNOWN_PARAMETER]
    rc = _run_scenario(cmd, work / "scenario.log")
    assert result_path.is_file(), f"the scenario wrote no result (exit {rc}): {work}/scenario.log"
    result = json.loads(result_path.read_text())
    replay_alerts_published = [
        ddspeer.json_like(ddspeer.to_plain(m.ros_msg, ALERT_TYPE))
        for m in read_ros2_messages(str(replay_out / "run.mcap"), topics=[ALERTS_TOPIC])
    ]
    return {
        "case": case,
        "work": work,
        "scenario_rc": rc,
        "result": result,
        "served": served,
        "node_out": node_out,
        "replay_out": replay_out,
        "replay_alerts": _jsonl(replay_out / "alerts.jsonl"),
        "replay_sections": _jsonl(replay_out / "sections.jsonl"),
        "replay_published": replay_alerts_published,
        "line": line,
    }


def _stamp_ns(msg: dict) -> int:
    s = msg["header"]["stamp"]
    return s["sec"] * 10**9 + s["nanosec"]


def _without_stamp(msg: dict) -> dict:
    m = json.loads(json.dumps(msg))
    del m["header"]["stamp"]
    return m


DECIDED_AT = re.compile(r"the alert of the passage decided at (\d+\.\d{3}) s is withdrawn")


def _withdrawal_key(msg: dict) -> dict:
    """A withdrawal without header.stamp and with the earlier alert's decision time in its
    summary masked (that time is the node's receive time live, the bag's log time in replay)."""
    m = _without_stamp(msg)
    m["summary"], n = DECIDED_AT.subn("the alert of the passage decided at <T> s is withdrawn", m["summary"])
    assert n == 1, f"withdrawal summary without its decision time: {msg['summary']!r}"
    return m


def _check_decided_at(published: list[dict], what: str):
    """In a stream of alerts as published, each withdrawal names the decision time of the
    alert it withdraws (the last one of that alert_id), to the millisecond."""
    last: dict[str, dict] = {}
    for a in published:
        if a["level"] == LEVEL_NONE:
            earlier = last.get(a["alert_id"])
            assert earlier is not None and earlier["level"] != LEVEL_NONE, (
                f"{what}: withdrawal of {a['alert_id']} with no standing alert before it"
            )
            got = DECIDED_AT.search(a["summary"]).group(1)
            assert got == f"{_stamp_ns(earlier) * 1e-9:.3f}", (what, a["summary"], earlier["header"])
            assert _stamp_ns(a) >= _stamp_ns(earlier), (what, a["header"], earlier["header"])
        last[a["alert_id"]] = a


def _rows(live, name: str) -> list[dict]:
    return live["result"].get(name) or []


def _phase(live, name: str) -> int:
    return live["result"]["phases"][name]


def _status(array: dict, name: str) -> dict | None:
    return next((s for s in array["status"] if s["name"] == name), None)


def _values(status: dict) -> dict[str, str]:
    return {kv["key"]: kv["value"] for kv in status["values"]}


# ---------------------------------------------------------------- the run itself


def test_scenario_ran_and_node_exited_cleanly(live):
    r = live["result"]
    assert r["error"] is None and live["scenario_rc"] == 0, (
        f"{live['case']}: {r['error']} (see {live['work']}/scenario.log, corrmon_run.stderr)"
    )
    assert r["node"]["rc"] == 0 and not r.get("node_killed"), r["node"]
    assert not r["collector_errors"], r["collector_errors"]
    assert all(r["publish"]["acked"].values()), r["publish"]
    assert r["quiet"], "the node's pipeline counts did not settle after the input ended"
    # the run really was 10x real time (published late by at most a fraction of a second)
    pub = r["publish"]
    assert pub["wall_span_s"] == pytest.approx(pub["bag_span_s"] / RATE, abs=1.0), pub


# ---------------------------------------------------------------- (a) alerts = replay's


def test_alerts_received_equal_replay(live):
    """Per alert_id the last alert received (withdrawals are level 0) equals replay's
    alerts.jsonl on every field but header.stamp."""
    received = [row["msg"] for row in _rows(live, "alerts")]
    last: dict[str, dict] = {}
    for a in received:
        last[a["alert_id"]] = a
    standing = sorted(
        (_without_stamp(a) for a in last.values() if a["level"] != LEVEL_NONE),
        key=lambda a: a["alert_id"],
    )
    expected = sorted((_without_stamp(a) for a in live["replay_alerts"]), key=lambda a: a["alert_id"])
    assert expected, f"{live['case']}: replay gave no alert: the comparison would be empty"
    assert standing == expected


def test_withdrawals_received_equal_replay(live):
    """The withdrawals received equal those replay published (its run.mcap), but for
    header.stamp and the decision time they name; each names the stamp of the alert it
    withdraws, live as in replay."""
    received = [row["msg"] for row in _rows(live, "alerts")]
    live_w = [_withdrawal_key(a) for a in received if a["level"] == LEVEL_NONE]
    replay_w = [_withdrawal_key(a) for a in live["replay_published"] if a["level"] == LEVEL_NONE]
    key = lambda a: (a["alert_id"], a["summary"])  # noqa: E731
    assert sorted(live_w, key=key) == sorted(replay_w, key=key)
    _check_decided_at(received, "live")
    _check_decided_at(live["replay_published"], "replay")
    if live["case"] == "demo":
        assert len(replay_w) == 1, "the demo bag's run withdraws one alert (S01 right)"


def test_alert_stamps_are_the_nodes_decision_times(live):
    """Live decisions are stamped with the node's receive time: within the run, on the wall
    clock (the bag's times are years earlier), never after the alert arrived."""
    rows = _rows(live, "alerts")
    assert rows
    lo, hi = _phase(live, "publish_start"), _phase(live, "node_exited")
    for row in rows:
        assert lo <= _stamp_ns(row["msg"]) <= min(hi, row["recv_ns"]), row["msg"]["header"]


def test_node_output_files_equal_replay(live):
    """The node's own sections.jsonl and alerts.jsonl (final state at shutdown) equal
    replay's, but for the header (decision stamps)."""

    def strip(records):
        return sorted(json.dumps({k: v for k, v in r.items() if k != "header"}, sort_keys=True) for r in records)

    assert strip(_jsonl(live["node_out"] / "alerts.jsonl")) == strip(live["replay_alerts"])
    assert strip(_jsonl(live["node_out"] / "sections.jsonl")) == strip(live["replay_sections"])


def test_foxglove_topics_received(live):
    """/corrmon/spectrum_plot: one message per section record of the node's sections.jsonl,
    its array pairs of one length; /corrmon/alerts_geojson (when the line has coordinates):
    one message per alert received, the last one's features = the alerts standing."""
    plots = [row["msg"] for row in _rows(live, "plots")]
    records = _jsonl(live["node_out"] / "sections.jsonl")
    key = lambda m: (m["section_id"], m["passage"], m["rail"], m["sensor_id"])  # noqa: E731
    assert sorted(key(p) for p in plots) == sorted(key(r) for r in records)
    for p in plots:
        assert len(p["frequency_hz"]) == len(p["time_psd_db"]) > 100
        assert len(p["wavelength_mm"]) == len(p["distance_psd_db"]) > 100
    geo = [json.loads(row["msg"]["geojson"]) for row in _rows(live, "geojson")]
    alerts = [row["msg"] for row in _rows(live, "alerts")]
    if "coordinates" not in YAML(typ="safe").load(live["line"].read_text()):
        assert geo == []
        return
    assert len(geo) == len(alerts) > 0
    assert [g["properties"]["event_alert_id"] for g in geo] == [a["alert_id"] for a in alerts]
    standing = {a["alert_id"] for a in live["replay_alerts"]}
    assert {f["id"] for f in geo[-1]["features"]} == standing
    assert all(f["geometry"]["type"] == "LineString" for f in geo[-1]["features"])


# ---------------------------------------------------------------- (b) /diagnostics


def test_diagnostics_every_second(live):
    """/diagnostics arrives about every second (the peer's 20 ms polling included), and the
    node's own stamps are a period (1 s) or more apart."""
    rows = [
        r for r in _rows(live, "diagnostics")
        if _phase(live, "node_matched") <= r["recv_ns"] < _phase(live, "sigint")
    ]  # fmt: skip
    assert len(rows) >= 8, f"{len(rows)} /diagnostics samples over the run"
    recv = [r["recv_ns"] for r in rows]
    gaps = sorted((b - a) * 1e-9 for a, b in zip(recv, recv[1:]))
    assert 0.9 <= gaps[len(gaps) // 2] <= 1.3 and gaps[-1] <= 3.0, gaps
    stamps = [_stamp_ns(r["msg"]) for r in rows]
    periods = [(b - a) * 1e-9 for a, b in zip(stamps, stamps[1:])]
    assert min(periods) >= PARAMS["diagnostics_period_s"] - 1e-3, periods
    for r in rows:  # stamped with the node's clock when made, and sent at once
        assert 0 <= r["source_ns"] - _stamp_ns(r["msg"]) < 500_000_000, r["msg"]["header"]


def test_diagnostics_statuses_while_the_data_flows(live):
    """The statuses `corrmon: sensor <id> <axis>` of every sensor the peer published,
    `corrmon: position` and `corrmon: pipeline`; the sensors OK while their data flows, the
    position OK, the peer's writer the one matched accel and position publisher."""
    pub = live["result"]["published"]
    windows = pub["sensor_windows_ns"]
    assert set(windows) == set(pub["chunks_per_sensor"]) and windows
    rows = _rows(live, "diagnostics")
    start, end = _phase(live, "publish_start"), _phase(live, "publish_end")
    during = [r for r in rows if start + 1_000_000_000 <= r["recv_ns"] <= end]
    assert len(during) >= 3, f"{len(during)} /diagnostics samples while publishing"
    for r in during:
        pos, pipe = _status(r["msg"], "corrmon: position"), _status(r["msg"], "corrmon: pipeline")
        assert pos and pipe, [s["name"] for s in r["msg"]["status"]]
        assert pos["level"] == ddspeer.DIAG_OK, pos
        assert _values(pos)["matched_publishers"] == f"{POSITION_TOPIC}: 1", pos
        assert _values(pipe)["matched_accel_publishers"] == f"{PARAMS['topics']['accel']}: 1", pipe
        assert _values(pipe)["undecodable_messages"] == "0", pipe
    checked = 0
    for key, (first, last) in windows.items():
        for r in rows:
            if first + 1_000_000_000 <= r["recv_ns"] <= last:
                st = _status(r["msg"], f"corrmon: sensor {key}")
                assert st is not None, (key, [s["name"] for s in r["msg"]["status"]])
                assert st["level"] == ddspeer.DIAG_OK, st
                checked += 1
    assert checked >= 3 * len(windows) // 2, f"only {checked} sensor statuses while data flowed"


def test_diagnostics_count_what_the_peer_sent(live):
    """After the run: every chunk and fix the peer sent was counted (reliable inputs lose
    nothing), the pipeline's counts are replay's, and the silent sensors are STALE."""
    pub = live["result"]["published"]
    rows = [r for r in _rows(live, "diagnostics") if r["recv_ns"] < _phase(live, "sigint")]
    final = rows[-1]["msg"]
    assert rows[-1]["recv_ns"] >= _phase(live, "quiet") - 1_500_000_000
    for key, n in pub["chunks_per_sensor"].items():
        st = _status(final, f"corrmon: sensor {key}")
        assert st is not None, key
        assert _values(st)["chunks"] == str(n), st
        assert st["level"] == ddspeer.DIAG_STALE, st
    pos = _status(final, "corrmon: position")
    assert _values(pos)["fixes"] == str(pub["per_topic"][POSITION_TOPIC]), pos
    assert pos["level"] == ddspeer.DIAG_WARN and "stalled" in pos["message"], pos
    pipe = _values(_status(final, "corrmon: pipeline"))
    n_withdrawn = sum(1 for a in live["replay_published"] if a["level"] == LEVEL_NONE)
    assert (pipe["section_records"], pipe["alerts"], pipe["withdrawals"]) == (
        str(len(live["replay_sections"])),
        str(len(live["replay_alerts"])),
        str(n_withdrawn),
    ), pipe


# ---------------------------------------------------------------- (c) graph and parameters


def _node_entries(live):
    """(participant gid, NodeEntitiesInfo) of every node named in ros_discovery_info."""
    return [
        (row["msg"]["gid"]["data"], n)
        for row in _rows(live, "discovery")
        for n in row["msg"]["node_entities_info_seq"]
    ]


def test_node_in_ros_discovery_info_with_its_endpoints(live):
    ends = live["result"]["node_endpoints"]
    entries = [(g, n) for g, n in _node_entries(live) if (n["node_namespace"], n["node_name"]) == ("/", "corrmon")]
    assert entries, f"node /corrmon not in ros_discovery_info: {_node_entries(live)}"
    gid, info = entries[-1]
    # the participant of the writers the peer matched
    participants = {tuple(e["participant"]) for es in ends["writers"].values() for e in es}
    assert participants == {tuple(gid)}, (gid, participants)
    writer_gids = {tuple(g["data"]) for g in info["writer_gid_seq"]}
    reader_gids = {tuple(g["data"]) for g in info["reader_gid_seq"]}
    for name, es in ends["writers"].items():
        assert len(es) == 1 and tuple(es[0]["guid"]) in writer_gids, (name, es)
    for topic, es in ends["readers"].items():
        assert len(es) == 1 and tuple(es[0]["guid"]) in reader_gids, (topic, es)


def test_matched_endpoints_names_and_qos(live):
    """The node's endpoints as SEDP announced them: ROS 2 DDS names and the QoS of each
    topic (contract: alerts reliable + transient local, keep last alerts_depth; diagnostics
    reliable volatile; inputs reliable with `qos.inputs: reliable`)."""
    ends = live["result"]["node_endpoints"]
    (alerts,) = ends["writers"]["alerts"]
    assert (alerts["topic"], alerts["type"]) == (
        "rt/corrmon/alerts", "corrmon_msgs::msg::dds_::CorrugationAlert_",
    )  # fmt: skip
    assert alerts["qos"]["Reliability"]["kind"] == "Reliable"
    assert alerts["qos"]["Durability"]["kind"] == "TransientLocal"
    (diag,) = ends["writers"]["diagnostics"]
    assert (diag["topic"], diag["type"]) == (
        "rt/diagnostics", "diagnostic_msgs::msg::dds_::DiagnosticArray_",
    )  # fmt: skip
    assert diag["qos"]["Reliability"]["kind"] == "Reliable"
    assert diag["qos"]["Durability"]["kind"] == "Volatile"
    (accel,) = ends["readers"][PARAMS["topics"]["accel"]]
    assert accel["topic"] == "rt" + PARAMS["topics"]["accel"]
    assert accel["type"] == "corrmon_msgs::msg::dds_::AccelChunk_"
    (pos,) = ends["readers"][POSITION_TOPIC]
    assert pos["type"] == "corrmon_msgs::msg::dds_::TrackPosition_"
    for e in (accel, pos):
        assert e["qos"]["Reliability"]["kind"] == "Reliable", e["qos"]
        assert e["qos"]["Durability"]["kind"] == "Volatile", e["qos"]


def _value_of(pv: dict):
    t = pv["type"]
    if t == ddspeer.PARAMETER_BOOL:
        return pv["bool_value"]
    if t == ddspeer.PARAMETER_INTEGER:
        return pv["integer_value"]
    if t == ddspeer.PARAMETER_DOUBLE:
        return pv["double_value"]
    if t == ddspeer.PARAMETER_STRING:
        return pv["string_value"]
    return ("type", t)


def test_parameters_served_with_the_files_values(live):
    """GetParameters (topics.accel, qos.depth, line and every other key of the file) returns
    the file's values with their ROS 2 types; ListParameters names them all."""
    p = live["result"]["parameters"]
    assert p.get("get") is not None, f"GetParameters failed: {p.get('get_error')} ({p['topics']})"
    served = live["served"]
    names = sorted(served)
    values = p["get"]["values"]
    assert len(values) == len(names) + 1  # and UNKNOWN_PARAMETER
    got = dict(zip(names, values))
    for name in ("topics.accel", "qos.depth", "line"):
        assert name in got
    for name, want in served.items():
        pv = got[name]
        if isinstance(want, bool):
            assert pv["type"] == ddspeer.PARAMETER_BOOL, (name, pv)
        elif isinstance(want, int):
            assert pv["type"] == ddspeer.PARAMETER_INTEGER, (name, pv)
        elif isinstance(want, float):
            assert pv["type"] == ddspeer.PARAMETER_DOUBLE, (name, pv)
        else:
            assert pv["type"] == ddspeer.PARAMETER_STRING, (name, pv)
        assert _value_of(pv) == want, (name, pv)
    assert p.get("list") is not None, f"ListParameters failed: {p.get('list_error')}"
    listed = set(p["list"]["result"]["names"])
    assert set(names) <= listed, set(names) - listed
    assert {"qos", "topics"} <= set(p["list"]["result"]["prefixes"])


def test_parameter_of_an_unknown_name_is_not_set(live):
    """An undeclared name, asked for after the file's keys, comes back NOT_SET: the values
    above are the node's, not an echo of the request."""
    p = live["result"]["parameters"]
    assert p.get("get") is not None, p.get("get_error")
    values = p["get"]["values"]
    assert len(values) == len(live["served"]) + 1
    assert values[-1]["type"] == ddspeer.PARAMETER_NOT_SET, values[-1]
    assert UNKNOWN_PARAMETER not in set(p["list"]["result"]["names"])


# ---------------------------------------------------------------- (d) late joiner


def test_late_joiner_gets_the_runs_alerts(live):
    r = live["result"]
    n = r["alerts_before_late_joiner"]
    assert n >= 1 and r["late_joiner_matched"]
    assert n <= PARAMS["qos"]["alerts_depth"]
    assert r["alerts_after_late_joiner"] == n, "alerts arrived while the late joiner joined"
    early = [row["msg"] for row in _rows(live, "alerts")][:n]
    late = [row["msg"] for row in _rows(live, "late_alerts")]
    # the same samples (stamps included), in the same order: the node's history for late joiners
    assert late == early
    for row in _rows(live, "late_alerts"):
        assert row["recv_ns"] >= _phase(live, "late_joiner_created")
