"""Issue 18: the node's recording (`corrmon run --record DIR`) decodes with independent readers.

Contract: a rosbag2 directory `DIR/corrmon_<stamp>/` with `.mcap` files and `metadata.yaml`.
Every `.mcap` file decodes completely with mcap-ros2-support; rosbags' AnyReader reads all
messages of the directory; the input messages recorded equal the bag's inputs (count and
content per topic); the alerts recorded include every alert of the final alerts.jsonl.
"""

from __future__ import annotations

import array
import struct
from collections import Counter
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

import nodekit

INPUTS = ("/corrmon/accel", "/corrmon/position")


def _decoded(path: Path):
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _schema, channel, _message, msg in reader.iter_decoded_messages():
            yield channel.topic, msg


def _f(x: float) -> bytes:
    """A float bit for bit (NaN chainage of axle-box chunks compares equal to itself)."""
    return struct.pack("<d", x)


def _content(topic: str, m) -> tuple:
    stamp = (m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id)
    if topic == "/corrmon/accel":
        samples = array.array("f", m.samples).tobytes()
        return (stamp, m.sensor_id, m.location, m.side, m.axis, m.wheelset, _f(m.chainage_m),
                _f(m.sample_rate_hz), samples)  # fmt: skip
    return (stamp, m.line_id, _f(m.chainage_m), _f(m.speed_mps))


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    work = tmp_path_factory.mktemp("node_record")
    out, rec = work / "out", work / "rec"
    params = nodekit.write_params(work / "params.yaml", nodekit.DEMO_LINE, out, "reliable")
    b = nodekit.binaries()
    result = nodekit.run_scenario(
        work,
        ["--params", str(params), "--record", str(rec)],
        [[str(b["corrmon"]), "play", str(nodekit.DEMO_BAG), "--rate", "10"]],
    )
    nodekit.assert_clean_exit(result)
    dirs = sorted(rec.glob("corrmon_*"))
    assert len(dirs) == 1 and dirs[0].is_dir(), f"expected one DIR/corrmon_<stamp>/: {dirs}"
    return dirs[0], nodekit.jsonl(out / "alerts.jsonl")


def test_every_mcap_file_decodes_completely_and_holds_the_inputs_and_alerts(recorded):
    d, alerts = recorded
    files = sorted(d.glob("*.mcap"))
    assert files, f"no .mcap file in {d}"
    got: dict[str, Counter] = {t: Counter() for t in INPUTS}
    recorded_alerts = []
    for f in files:
        for topic, m in _decoded(f):
            if topic in got:
                got[topic][_content(topic, m)] += 1
            elif topic == "/corrmon/alerts":
                recorded_alerts.append(m)
    want: dict[str, Counter] = {t: Counter() for t in INPUTS}
    for topic, m in _decoded(nodekit.DEMO_BAG):
        if topic in want:
            want[topic][_content(topic, m)] += 1
    for t in INPUTS:
        assert sum(got[t].values()) == sum(want[t].values()), t
        assert got[t] == want[t], f"{t}: recorded messages differ from the bag's"
    assert alerts, "the demo run has alerts"
    fields = ("alert_id", "level", "section_id", "rail", "dominant_frequency_hz", "summary")
    rec = {tuple(getattr(a, k) for k in fields) for a in recorded_alerts}
    missing = [a for a in alerts if tuple(a[k] for k in fields) not in rec]
    assert not missing, f"alerts of alerts.jsonl not in the recording: {missing}"


def test_rosbags_reads_the_recording_directory(recorded, store):
    d, _ = recorded
    assert (d / "metadata.yaml").is_file(), f"no metadata.yaml in {d}"
    n_files = 0
    for f in sorted(d.glob("*.mcap")):
        n_files += sum(1 for _ in _decoded(f))
    n = 0
    with AnyReader([d], default_typestore=store) as reader:
        for conn, _t, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
            n += 1
    assert n == n_files > 0


def test_the_recording_holds_the_foxglove_topics(recorded):
    """The node records the plot-ready spectra and the GeoJSON alert states as replay does
    (the same checks as tests/python/test_foxglove.py)."""
    import test_foxglove as fx

    d, alerts = recorded
    got = fx.read_topics(sorted(d.glob("*.mcap")), {fx.SPECTRA, fx.PLOT, fx.ALERTS, fx.GEOJSON})
    assert fx.check_spectrum_plots(got[fx.SPECTRA], got[fx.PLOT]) > 0
    assert fx.check_geojson(nodekit.DEMO_LINE, got[fx.ALERTS], got[fx.GEOJSON], alerts) > 0
