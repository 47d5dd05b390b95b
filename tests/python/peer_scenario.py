"""One live run of `corrmon run` fed and watched by an independent DDS peer (ddspeer.py).

Run it inside ONE `tests/netns.sh` so that the node and the peer see each other and nothing
else:

    tests/netns.sh .venv/bin/python tests/python/peer_scenario.py \
        --corrmon target/release/corrmon --params P.yaml --bag BAG --result R.json

Steps:
1. the peer's readers (`/corrmon/alerts` reliable + transient local, `/diagnostics`,
   `ros_discovery_info`, the Foxglove topics `/corrmon/spectrum_plot` and
   `/corrmon/alerts_geojson`) and writers (`/corrmon/accel`, `/corrmon/position`: reliable,
   volatile, keep all) are made, and the bag's input messages decoded (mcap +
   mcap-ros2-support) into the IDL mirrors;
2. `corrmon run --params P.yaml` starts; the peer waits until its writers have matched the
   node's subscriptions (`get_matched_subscriptions`), its readers the node's writers, and the
   node's /diagnostics reports the peer's writers as matched publishers;
3. the bag is published at `--rate` times real time, in log-time order, each message when its
   log time (relative to the first, divided by the rate) is due;
4. the parameter services (GetParameters, ListParameters) are called and ros_discovery_info
   read;
5. once the node has had the silence timeout to judge the last passages and its pipeline
   counts stay put, a late joiner (a second participant) subscribes to `/corrmon/alerts`
   (transient local) and collects what it is given;
6. the node gets SIGINT; the peer keeps reading until it exits.

Everything seen goes to the JSON file `--result` (floats as JSON does: NaN -> null). Exit 0
when the scenario ran to the end (whatever the node did: the tests judge), 1 when it could
not (no match within the timeouts, ...; the reason is in the result's `error`).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import threading
import time
import traceback
from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

import ddspeer as dp_

ACCEL_TYPE = "corrmon_msgs/msg/AccelChunk"
POSITION_TYPE = "corrmon_msgs/msg/TrackPosition"
ALERT_TYPE = "corrmon_msgs/msg/CorrugationAlert"
DIAG_TYPE = "diagnostic_msgs/msg/DiagnosticArray"
DISCOVERY_TYPE = "rmw_dds_common/msg/ParticipantEntitiesInfo"
PLOT_TYPE = "corrmon_msgs/msg/SpectrumPlot"
GEOJSON_TYPE = "foxglove_msgs/msg/GeoJSON"

MATCH_TIMEOUT_S = 60.0
QUIET_TIMEOUT_S = 90.0
EXIT_TIMEOUT_S = 60.0


def now_ns() -> int:
    return time.time_ns()


def axis_names() -> dict[int, str]:
    """AccelChunk's AXIS_* constants -> the axis word (`vertical`, ...)."""
    return {
        v: k.removeprefix("AXIS_").lower()
        for k, v in dp_.constants(ACCEL_TYPE).items()
        if k.startswith("AXIS_")
    }


def load_bag(path: Path, publish_on: dict[str, str]):
    """[(log_time_ns, topic to publish on, IDL message)] of the bag's messages of the types
    in `publish_on` ({ROS type: topic}), in log-time order, and the chunk counts per
    `sensor axis`."""
    out = []
    chunks: dict[str, int] = {}
    axes = axis_names()
    with path.open("rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        topics = [
            ch.topic
            for ch in summary.channels.values()
            if summary.schemas[ch.schema_id].name in publish_on
        ]
        for schema, channel, message, decoded in reader.iter_decoded_messages(
            topics=topics, log_time_order=True
        ):
            ros_type = schema.name
            out.append((message.log_time, publish_on[ros_type], dp_.to_idl(decoded, ros_type)))
            if ros_type == ACCEL_TYPE:
                key = f"{decoded.sensor_id} {axes.get(decoded.axis, 'axis?')}"
                chunks[key] = chunks.get(key, 0) + 1
    return out, chunks


class Collector(threading.Thread):
    """Takes what the readers hold every 20 ms, with the wall time of taking."""

    def __init__(self):
        super().__init__(daemon=True)
        self.lock = threading.Lock()
        self.readers: dict[str, tuple] = {}
        self.samples: dict[str, list] = {}
        self.stop_flag = threading.Event()
        self.errors: list[str] = []

    def add(self, name: str, reader, ros_type: str):
        with self.lock:
            self.readers[name] = (reader, ros_type)
            self.samples.setdefault(name, [])

    def count(self, name: str) -> int:
        with self.lock:
            return len(self.samples.get(name, []))

    def get(self, name: str) -> list:
        with self.lock:
            return list(self.samples.get(name, []))

    def poll_once(self):
        with self.lock:
            readers = list(self.readers.items())
        for name, (reader, ros_type) in readers:
            got = dp_.take_all(reader)
            if not got:
                continue
            t = now_ns()
            rows = [
                {
                    "recv_ns": t,
                    "source_ns": s.sample_info.source_timestamp,
                    "msg": dp_.json_like(dp_.to_plain(s, ros_type)),
                }
                for s in got
            ]
            with self.lock:
                self.samples[name].extend(rows)

    def run(self):
        while not self.stop_flag.is_set():
            try:
                self.poll_once()
            except Exception as e:  # noqa: BLE001 - reported in the result
                self.errors.append(f"{type(e).__name__}: {e}")
            time.sleep(0.02)
        self.poll_once()


def _endpoint(e) -> dict:
    return {
        "guid": list(e.key.bytes),
        "participant": list(e.participant_key.bytes),
        "topic": e.topic_name,
        "type": e.type_name,
        "qos": e.qos.asdict(),
    }


def matched_endpoints(readers: dict, writers: dict) -> dict:
    """The node's endpoints the peer matched, as Cyclone discovered them (SEDP): GUIDs, DDS
    topic and type names, QoS."""
    return {
        "writers": {
            name: [_endpoint(r.get_matched_publication_data(h)) for h in r.get_matched_publications()]
            for name, r in readers.items()
        },
        "readers": {
            topic: [_endpoint(w.get_matched_subscription_data(h)) for h in w.get_matched_subscriptions()]
            for topic, w in writers.items()
        },
    }


def status_values(array: dict, name: str) -> dict[str, str] | None:
    for s in array["status"]:
        if s["name"] == name:
            return {kv["key"]: kv["value"] for kv in s["values"]}
    return None


def matched_count(value: str) -> int:
    """`/corrmon/accel: 1` -> 1 (the node's `topic: n` list; 0 when empty)."""
    return sum(int(part.rsplit(":", 1)[1]) for part in value.split(",") if ":" in part)


def node_sees_peer(collector: Collector, since_ns: int) -> bool:
    for row in collector.get("diagnostics"):
        if row["recv_ns"] < since_ns:
            continue
        pipe = status_values(row["msg"], "corrmon: pipeline")
        pos = status_values(row["msg"], "corrmon: position")
        if (
            pipe
            and pos
            and matched_count(pipe.get("matched_accel_publishers", "")) >= 1
            and matched_count(pos.get("matched_publishers", "")) >= 1
        ):
            return True
    return False


def pipeline_counts(row: dict):
    pipe = status_values(row["msg"], "corrmon: pipeline") or {}
    return tuple(pipe.get(k) for k in ("section_records", "alerts", "withdrawals"))


def call_parameter_services(participant, fqn: str, names: list[str], result: dict):
    out = result.setdefault("parameters", {})
    get = dp_.ServiceClient(participant, fqn, "get_parameters", "rcl_interfaces/srv/GetParameters")
    lst = dp_.ServiceClient(
        participant, fqn, "list_parameters", "rcl_interfaces/srv/ListParameters"
    )
    out["topics"] = {"get": list(get.names), "list": list(lst.names)}
    for key, client, request, ros_type in (
        ("get", get, {"names": names}, "rcl_interfaces/srv/GetParameters_Response"),
        ("list", lst, {"prefixes": [], "depth": 0}, "rcl_interfaces/srv/ListParameters_Response"),
    ):
        t0 = time.monotonic()
        if not client.wait_for_service(30.0):
            out[key] = None
            out[f"{key}_error"] = (
                f"no match within 30 s: request writer matched "
                f"{len(client.writer.get_matched_subscriptions())}, reply reader matched "
                f"{len(client.reader.get_matched_publications())}"
            )
            continue
        resp = client.call(request, timeout_s=15.0)
        out[f"{key}_s"] = round(time.monotonic() - t0, 3)
        if resp is None:
            out[key] = None
            out[f"{key}_error"] = "matched both ways, but no reply within 15 s"
        else:
            out[key] = dp_.json_like(dp_.to_plain(resp, ros_type))


def scenario(args, result: dict) -> None:
    domain = int(os.environ.get("ROS_DOMAIN_ID", "0"))
    phases = result["phases"]

    def phase(name: str):
        phases[name] = now_ns()

    messages, chunks = load_bag(
        args.bag, {ACCEL_TYPE: args.accel_topic, POSITION_TYPE: args.position_topic}
    )
    result["published"] = {
        "messages": len(messages),
        "per_topic": {
            tp: sum(1 for _, x, _ in messages if x == tp) for tp in (args.accel_topic, args.position_topic)
        },
        "chunks_per_sensor": chunks,
    }
    phase("bag_loaded")

    participant = dp_.participant(domain)
    collector = Collector()
    alerts_q = dp_.qos(reliable=True, transient_local=True, depth=None)
    alerts = dp_.reader(participant, args.alerts_topic, ALERT_TYPE, alerts_q)
    diags = dp_.reader(participant, "/diagnostics", DIAG_TYPE, dp_.qos(depth=None))
    disc = dp_.reader(
        participant,
        "",
        DISCOVERY_TYPE,
        dp_.qos(reliable=True, transient_local=True, depth=100),
        dds_name="ros_discovery_info",
    )
    plots = dp_.reader(participant, "/corrmon/spectrum_plot", PLOT_TYPE, dp_.qos(depth=None))
    geojson = dp_.reader(participant, "/corrmon/alerts_geojson", GEOJSON_TYPE, alerts_q)
    collector.add("alerts", alerts, ALERT_TYPE)
    collector.add("diagnostics", diags, DIAG_TYPE)
    collector.add("plots", plots, PLOT_TYPE)
    collector.add("geojson", geojson, GEOJSON_TYPE)
    collector.add("discovery", disc, DISCOVERY_TYPE)
    in_q = dp_.qos(reliable=True, transient_local=False, depth=None, max_blocking_s=10.0)
    writers = {
        args.accel_topic: dp_.writer(participant, args.accel_topic, ACCEL_TYPE, in_q),
        args.position_topic: dp_.writer(participant, args.position_topic, POSITION_TYPE, in_q),
    }
    collector.start()

    env = {**os.environ, "ROS_DOMAIN_ID": str(domain)}
    node_err = open(args.log_dir / "corrmon_run.stderr", "w")
    node_out = open(args.log_dir / "corrmon_run.stdout", "w")
    node = subprocess.Popen(
        [str(args.corrmon), "run", "--params", str(args.params)],
        cwd=args.cwd,
        stdout=node_out,
        stderr=node_err,
        env=env,
    )  # in the scenario's process group: the test's kill of the group takes it too
    phase("node_started")
    try:
        def matched():
            return (
                all(len(w.get_matched_subscriptions()) >= 1 for w in writers.values())
                and len(alerts.get_matched_publications()) >= 1
                and len(diags.get_matched_publications()) >= 1
                and len(plots.get_matched_publications()) >= 1
                and len(geojson.get_matched_publications()) >= 1
            )

        if not dp_.wait_until(lambda: matched() or node.poll() is not None, MATCH_TIMEOUT_S) or not matched():
            raise RuntimeError(
                f"no match within {MATCH_TIMEOUT_S} s (node exit {node.poll()}): writers "
                + str({tp: len(w.get_matched_subscriptions()) for tp, w in writers.items()})
                + f", alerts reader {len(alerts.get_matched_publications())}, diagnostics "
                f"reader {len(diags.get_matched_publications())}"
            )
        phase("peer_matched")
        result["node_endpoints"] = matched_endpoints(
            {"alerts": alerts, "diagnostics": diags}, writers
        )
        t_match = now_ns()
        if not dp_.wait_until(lambda: node_sees_peer(collector, t_match), MATCH_TIMEOUT_S):
            raise RuntimeError("the node's /diagnostics never reported the peer's writers as matched")
        phase("node_matched")

        # ---- the run, at args.rate x real time
        lateness = []
        windows: dict[str, list[int]] = {}  # sensor key -> [first, last] publish wall time
        axes = axis_names()
        t0_log = messages[0][0]
        start = time.monotonic()
        phase("publish_start")
        for log_ns, topic, msg in messages:
            due = start + (log_ns - t0_log) * 1e-9 / args.rate
            d = due - time.monotonic()
            if d > 0:
                time.sleep(d)
            lateness.append(time.monotonic() - due)
            writers[topic].write(msg)
            if topic == args.accel_topic:
                w = windows.setdefault(f"{msg.sensor_id} {axes.get(msg.axis, 'axis?')}", [0, 0])
                w[1] = now_ns()
                w[0] = w[0] or w[1]
        phase("publish_end")
        result["published"]["sensor_windows_ns"] = windows
        acked = {tp: bool(w.wait_for_acks(dp_.duration(seconds=30))) for tp, w in writers.items()}
        phase("acked")
        lateness.sort()
        result["publish"] = {
            "rate": args.rate,
            "bag_span_s": (messages[-1][0] - t0_log) * 1e-9,
            "wall_span_s": (phases["publish_end"] - phases["publish_start"]) * 1e-9,
            "lateness_median_s": lateness[len(lateness) // 2],
            "lateness_max_s": lateness[-1],
            "acked": acked,
        }

        # ---- parameters and discovery while the node runs
        call_parameter_services(participant, args.node_fqn, args.get_params, result)
        phase("parameters_done")

        # ---- quiet: the last passages judged after the silence timeout, counts stable
        quiet_from = phases["publish_end"] + int((args.silence_s + 0.5) * 1e9)

        def quiet():
            rows = [r for r in collector.get("diagnostics") if r["recv_ns"] >= quiet_from]
            return len(rows) >= 3 and len({pipeline_counts(r) for r in rows[-3:]}) == 1

        result["quiet"] = dp_.wait_until(quiet, QUIET_TIMEOUT_S, 0.1)
        phase("quiet")

        # ---- a late joiner: a new participant subscribing to the alerts now
        n_before = collector.count("alerts")
        result["alerts_before_late_joiner"] = n_before
        late_dp = dp_.participant(domain)
        late = dp_.reader(late_dp, args.alerts_topic, ALERT_TYPE, alerts_q)
        collector.add("late_alerts", late, ALERT_TYPE)
        phase("late_joiner_created")
        result["late_joiner_matched"] = dp_.wait_matched_publications(late, 1, MATCH_TIMEOUT_S)
        want = min(n_before, args.alerts_depth)

        def late_done():
            return collector.count("late_alerts") >= want

        dp_.wait_until(late_done, 20.0)
        time.sleep(1.0)  # anything beyond what is expected would show up too
        result["alerts_after_late_joiner"] = collector.count("alerts")
        phase("late_joiner_done")
    finally:
        # ---- stop the node
        if node.poll() is None:
            node.send_signal(signal.SIGINT)
        phase("sigint")
        try:
            rc = node.wait(timeout=EXIT_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            node.kill()
            rc = node.wait()
            result["node_killed"] = True
        phase("node_exited")
        time.sleep(0.5)
        collector.stop_flag.set()
        collector.join(5.0)
        node_err.close()
        node_out.close()
        result["node"] = {"rc": rc}
        for name in ("alerts", "late_alerts", "diagnostics", "discovery", "plots", "geojson"):
            result[name] = collector.get(name)
        result["collector_errors"] = collector.errors


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--corrmon", type=Path, required=True, help="the corrmon binary")
    ap.add_argument("--params", type=Path, required=True, help="parameters file of corrmon run")
    ap.add_argument("--bag", type=Path, required=True)
    ap.add_argument("--result", type=Path, required=True)
    ap.add_argument("--log-dir", type=Path, default=None, help="node stdout/stderr (default: beside --result)")
    ap.add_argument("--cwd", type=Path, default=Path.cwd())
    ap.add_argument("--rate", type=float, default=10.0)
    ap.add_argument("--silence-s", type=float, default=2.0, help="the node's silence_timeout_s")
    ap.add_argument("--alerts-depth", type=int, default=100, help="the node's qos.alerts_depth")
    ap.add_argument("--node-fqn", default="/corrmon")
    ap.add_argument("--accel-topic", default="/corrmon/accel", help="publish the bag's AccelChunks here")
    ap.add_argument("--position-topic", default="/corrmon/position", help="and its TrackPositions here")
    ap.add_argument("--alerts-topic", default="/corrmon/alerts")
    ap.add_argument("--get-params", nargs="*", default=["topics.accel", "qos.depth", "line"])
    args = ap.parse_args(argv)
    args.log_dir = args.log_dir or args.result.parent
    result: dict = {"phases": {}, "error": None}
    rc = 0
    try:
        scenario(args, result)
    except Exception as e:  # noqa: BLE001 - reported in the result
        result["error"] = f"{type(e).__name__}: {e}\n{traceback.format_exc()}"
        rc = 1
    args.result.write_text(json.dumps(result, indent=1), encoding="utf-8")
    if result["error"]:
        print(result["error"], file=sys.stderr)
    return rc


if __name__ == "__main__":
    raise SystemExit(main())
