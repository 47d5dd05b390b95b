"""Independent readers of MCAP files: every message must decode with both Python stacks.

`check_mcap(path)` reads a ROS 2 MCAP file (one `.mcap` file; rosbags reads it directly, no
rosbag2 `metadata.yaml` needed) with
(a) `mcap` + `mcap-ros2-support` (`mcap_ros2.reader.read_ros2_messages`) and
(b) `rosbags` (`rosbags.highlevel.AnyReader`, which builds its types from the schema texts in
    the file),
and checks: the ros2 profile and encodings of the contract; per-topic counts agree between the
two readers and with the file's statistics; the decoded values agree message by message; log and
publish times agree; and the values obey the invariants the .msg files state.

`CORRMON_RUN_MCAP` names the run.mcap of a `corrmon replay` (tests/all.sh sets it when replay
can run); the checker itself is validated on a file written by mcap-ros2-support's own writer.
"""

from __future__ import annotations

import json
import math
import os
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import Writer as RawWriter
from mcap_ros2.reader import read_ros2_messages
from mcap_ros2.writer import Writer as Ros2Writer
from rosbags.highlevel import AnyReader

import msgkit

INPUT_TOPICS = {
    "/corrmon/accel": "corrmon_msgs/msg/AccelChunk",
    "/corrmon/position": "corrmon_msgs/msg/TrackPosition",
}
# foxglove_msgs/msg/GeoJSON: the Map panel's type (schema from foxglove_msgs, in the file).
KNOWN_TYPES = set(msgkit.ALL_TYPES) | {"foxglove_msgs/msg/GeoJSON"}


@dataclass
class McapCheck:
    """What `check_mcap` saw: counts and types per topic, and every message in log-time order
    as `(topic, log_time_ns, canonical value)`."""

    counts: dict[str, int]
    types: dict[str, str]
    messages: list[tuple[str, int, dict]] = field(repr=False)


def _stamp_ns(value: dict) -> int:
    stamp = value["header"]["stamp"]
    return stamp["sec"] * 1_000_000_000 + stamp["nanosec"]


def _floats(canon_array) -> np.ndarray:
    _tag, dtype, raw = canon_array
    return np.frombuffer(raw, dtype=dtype)


def _check_values(topic: str, typename: str, v: dict) -> None:
    """Invariants stated by the .msg files (and diagnostic_msgs); `v` is canonical."""
    where = f"{topic} ({typename})"
    f = float.fromhex
    if typename == "corrmon_msgs/msg/AccelChunk":
        assert v["location"] in (0, 1) and v["side"] in (0, 1) and v["axis"] in (0, 1, 2), where
        rate = f(v["sample_rate_hz"])
        assert math.isfinite(rate) and rate > 0, f"{where}: sample_rate_hz {rate}"
        assert v["sensor_id"], f"{where}: empty sensor_id"
    elif typename == "corrmon_msgs/msg/TrackPosition":
        speed = f(v["speed_mps"])
        assert math.isfinite(speed) and speed >= 0, f"{where}: speed_mps {speed}"
    elif typename == "corrmon_msgs/msg/CorrugationAlert":
        # 0 (LEVEL_NONE) is a withdrawal of the alert with the same alert_id (contract §1).
        assert v["level"] in (0, 1, 2, 3), f"{where}: level {v['level']}"
        risk = f(v["risk_score"])
        assert 0.0 <= risk <= 1.0, f"{where}: risk_score {risk}"
        assert f(v["chainage_start_m"]) <= f(v["chainage_end_m"]), where
        assert v["alert_id"] and v["section_id"] and v["rail"], f"{where}: empty id field"
    elif typename == "corrmon_msgs/msg/SectionSpectrum":
        assert v["level"] in (0, 1, 2, 3), f"{where}: level {v['level']}"
        peaks = [
            len(_floats(v[k]))
            for k in (
                "peak_frequency_hz",
                "peak_wavelength_mm",
                "peak_psd_db",
                "peak_prominence_db",
                "peak_kind",
            )
        ]
        assert len(set(peaks)) == 1, f"{where}: peak arrays of lengths {peaks}"
        bands = [
            len(_floats(v[k]))
            for k in ("roughness_band_wavelength_cm", "roughness_level_db", "roughness_limit_db")
        ]
        assert len(set(bands)) == 1, f"{where}: roughness arrays of lengths {bands}"
        assert all(k in (0, 1, 2, 3) for k in _floats(v["peak_kind"])), where
        for k in ("time_psd", "distance_psd"):
            psd = _floats(v[k])
            assert np.all(np.isfinite(psd)) and np.all(
                psd >= 0
            ), f"{where}: {k} not finite and >= 0"
    elif typename == "foxglove_msgs/msg/GeoJSON":
        doc = json.loads(v["geojson"])
        assert doc["type"] == "FeatureCollection", f"{where}: {doc['type']}"
        for feature in doc["features"]:
            assert feature["type"] == "Feature" and feature["geometry"]["type"], where
    elif typename == "diagnostic_msgs/msg/DiagnosticArray":
        for status in v["status"]:
            assert status["level"] in (0, 1, 2, 3), f"{where}: status level {status['level']}"
            assert status["name"], f"{where}: status without name"


def check_mcap(path: str | Path) -> McapCheck:
    """Decodes every message of `path` with mcap_ros2 and with rosbags; asserts they agree."""
    path = Path(path)
    assert path.is_file() and path.stat().st_size > 0, f"{path}: missing or empty"

    # the file's own summary: profile, encodings, statistics
    with path.open("rb") as fh:
        reader = make_reader(fh)
        header = reader.get_header()
        summary = reader.get_summary()
    assert header.profile == "ros2", f"{path}: profile {header.profile!r}"
    assert summary is not None, f"{path}: no summary section"
    types = {}
    for ch in summary.channels.values():
        schema = summary.schemas[ch.schema_id]
        assert ch.message_encoding == "cdr", f"{path}: {ch.topic}: encoding {ch.message_encoding!r}"
        assert (
            schema.encoding == "ros2msg"
        ), f"{path}: {ch.topic}: schema encoding {schema.encoding!r}"
        assert schema.name in KNOWN_TYPES, f"{path}: {ch.topic}: unknown type {schema.name}"
        assert (
            types.setdefault(ch.topic, schema.name) == schema.name
        ), f"{path}: {ch.topic}: two types"
    stats_counts = Counter()
    if summary.statistics is not None:
        for ch_id, n in summary.statistics.channel_message_counts.items():
            stats_counts[summary.channels[ch_id].topic] += n

    # (a) mcap + mcap-ros2-support; (b) rosbags; both in log-time order
    a = [
        (m.channel.topic, m.log_time_ns, m.publish_time_ns, m.ros_msg)
        for m in read_ros2_messages(str(path))
    ]
    b = []
    with AnyReader([path]) as rb:
        store = rb.typestore
        for conn, timestamp, raw in rb.messages():
            assert (
                conn.msgtype == types[conn.topic]
            ), f"{path}: {conn.topic}: rosbags sees {conn.msgtype}"
            b.append((conn.topic, timestamp, rb.deserialize(raw, conn.msgtype)))

    counts_a = Counter(t for t, *_ in a)
    counts_b = Counter(t for t, *_ in b)
    assert (
        counts_a == counts_b
    ), f"{path}: mcap_ros2 counts {dict(counts_a)} != rosbags {dict(counts_b)}"
    if summary.statistics is not None:
        assert (
            counts_a == stats_counts
        ), f"{path}: decoded {dict(counts_a)} != statistics {dict(stats_counts)}"

    # message by message (a stable sort on (log_time, topic) removes any tie-order difference)
    a.sort(key=lambda m: (m[1], m[0]))
    b.sort(key=lambda m: (m[1], m[0]))
    messages = []
    for (ta, log_a, pub_a, msg_a), (tb, log_b, msg_b) in zip(a, b):
        assert (ta, log_a) == (
            tb,
            log_b,
        ), f"{path}: message order differs: {(ta, log_a)} vs {(tb, log_b)}"
        typename = types[ta]
        va = msgkit.canonical(msg_a, typename, store)
        vb = msgkit.canonical(msg_b, typename, store)
        assert va == vb, f"{path}: {ta} at {log_a}: mcap_ros2 and rosbags decode different values"
        if "header" in va:
            assert pub_a == _stamp_ns(
                va
            ), f"{path}: {ta} at {log_a}: publish time {pub_a} != header stamp {_stamp_ns(va)}"
        _check_values(ta, typename, va)
        messages.append((ta, log_a, va))
    return McapCheck(counts=dict(counts_a), types=types, messages=messages)


# ---------------------------------------------------------------- fixtures and tests


FIXTURE_TOPICS = {
    "/corrmon/accel": ("corrmon_msgs/msg/AccelChunk", 37),
    "/corrmon/position": ("corrmon_msgs/msg/TrackPosition", 11),
    "/corrmon/alerts": ("corrmon_msgs/msg/CorrugationAlert", 3),
    "/corrmon/spectra": ("corrmon_msgs/msg/SectionSpectrum", 4),
    "/diagnostics": ("diagnostic_msgs/msg/DiagnosticArray", 5),
}


def _sane(rng, typename, store) -> dict:
    """A random message that also obeys the invariants `_check_values` asserts."""
    m = msgkit.random_message(rng, typename, store)
    m["header"]["stamp"] = {
        "sec": int(rng.integers(1_700_000_000, 1_800_000_000)),
        "nanosec": int(rng.integers(0, 10**9)),
    }
    if typename.endswith("AccelChunk"):
        m.update(
            location=int(rng.integers(0, 2)),
            side=int(rng.integers(0, 2)),
            axis=int(rng.integers(0, 3)),
        )
        m.update(
            sample_rate_hz=5120.0,
            sensor_id="ab-L-1",
            samples=[float(np.float32(x)) for x in rng.normal(size=int(rng.integers(0, 600)))],
        )
    elif typename.endswith("TrackPosition"):
        m["speed_mps"] = float(rng.uniform(0, 30))
    elif typename.endswith("CorrugationAlert"):
        m.update(
            level=int(rng.integers(1, 4)),
            risk_score=float(rng.uniform()),
            alert_id="a1",
            section_id="S03",
            rail="inner",
        )
        m.update(chainage_start_m=1200.0, chainage_end_m=1589.0)
    elif typename.endswith("SectionSpectrum"):
        n, k = int(rng.integers(0, 6)), int(rng.integers(0, 18))
        for key in ("peak_frequency_hz", "peak_wavelength_mm", "peak_psd_db", "peak_prominence_db"):
            m[key] = list(rng.normal(size=n))
        m["peak_kind"] = [int(x) for x in rng.integers(0, 4, n)]
        for key in ("roughness_band_wavelength_cm", "roughness_level_db", "roughness_limit_db"):
            m[key] = list(rng.normal(size=k))
        for key in ("time_psd", "distance_psd"):
            m[key] = [float(np.float32(x)) for x in rng.exponential(size=int(rng.integers(0, 300)))]
        m["level"] = int(rng.integers(0, 4))
    else:
        for status in m["status"]:
            status.update(level=int(rng.integers(0, 4)), name="corrmon: x")
    return m


def write_fixture(path: Path, schemas: dict, store, seed: int = 7) -> list[tuple[str, int, dict]]:
    """Writes an MCAP with mcap-ros2-support's writer (not ours); returns what it wrote."""
    rng = np.random.default_rng(seed)
    written = []
    with path.open("wb") as fh:
        writer = Ros2Writer(fh)
        registered = {t: writer.register_msgdef(t, schemas[t]) for t, _ in FIXTURE_TOPICS.values()}
        plan = [topic for topic, (_, n) in FIXTURE_TOPICS.items() for _ in range(n)]
        rng.shuffle(plan)
        log_time = 1_700_000_000_000_000_000
        for topic in plan:
            typename = FIXTURE_TOPICS[topic][0]
            m = _sane(rng, typename, store)
            log_time += int(rng.integers(1, 10**7))
            writer.write_message(
                topic, registered[typename], m, log_time=log_time, publish_time=_stamp_ns(m)
            )
            written.append((topic, log_time, m))
        writer.finish()
    return written


def test_check_mcap_on_an_independently_written_file(tmp_path, schemas, store):
    path = tmp_path / "fixture.mcap"
    written = write_fixture(path, schemas, store)
    result = check_mcap(path)
    assert result.counts == {topic: n for topic, (_, n) in FIXTURE_TOPICS.items()}
    assert result.types == {topic: t for topic, (t, _) in FIXTURE_TOPICS.items()}
    assert len(result.messages) == len(written)
    for (topic, log_time, value), (w_topic, w_time, w_plain) in zip(result.messages, written):
        assert (topic, log_time) == (w_topic, w_time)
        assert value == msgkit.canonical(w_plain, FIXTURE_TOPICS[topic][0], store)


def test_check_mcap_rejects_undecodable_message(tmp_path, schemas, store):
    """A message cut short must make the check fail, not be skipped."""
    path = tmp_path / "bad.mcap"
    typename = "corrmon_msgs/msg/TrackPosition"
    good = store.serialize_cdr(
        msgkit.to_rosbags(_sane(np.random.default_rng(1), typename, store), typename, store),
        typename,
    )
    with path.open("wb") as fh:
        w = RawWriter(fh)
        w.start(profile="ros2", library="test")
        sid = w.register_schema(typename, "ros2msg", schemas[typename].encode())
        cid = w.register_channel("/corrmon/position", "cdr", sid)
        w.add_message(cid, log_time=1, publish_time=1, data=bytes(good))
        w.add_message(cid, log_time=2, publish_time=2, data=bytes(good)[:-6])
        w.finish()
    with pytest.raises(Exception):
        check_mcap(path)


def test_check_mcap_rejects_insane_values(tmp_path, schemas, store):
    path = tmp_path / "insane.mcap"
    typename = "corrmon_msgs/msg/TrackPosition"
    m = _sane(np.random.default_rng(2), typename, store)
    m["speed_mps"] = -1.0
    with path.open("wb") as fh:
        writer = Ros2Writer(fh)
        schema = writer.register_msgdef(typename, schemas[typename])
        writer.write_message("/corrmon/position", schema, m, log_time=5, publish_time=_stamp_ns(m))
        writer.finish()
    with pytest.raises(AssertionError, match="speed_mps"):
        check_mcap(path)


def test_run_mcap_of_corrmon_replay():
    run_mcap = os.environ.get("CORRMON_RUN_MCAP")
    if not run_mcap:
        pytest.skip(
            "CORRMON_RUN_MCAP is not set: no `corrmon replay` run.mcap to check "
            "(tests/all.sh sets it once replay can run)"
        )
    result = check_mcap(run_mcap)
    for topic, typename in INPUT_TOPICS.items():
        assert (
            result.types.get(topic) == typename
        ), f"{run_mcap}: input topic {topic} missing or mistyped"
        assert result.counts[topic] > 0, f"{run_mcap}: no messages on {topic}"
