"""A rotating recording (`corrmon::record::rotate`) read as a rosbag2 directory by independent
readers.

`examples/record_rotate_demo.rs` records a known sequence the way the live node records (inputs
and outputs; 64 KiB or 2 s of log time per file, flushed every 200 ms) and prints every message it
wrote with its CDR bytes. Then
(a) `rosbags` `AnyReader([dir])` reads the directory through its metadata.yaml: every message of
    every file, in order, with the bytes written; each decoded both with the types rosbags builds
    from the files' schema texts and with the repository's msg/*.msg definitions (msgkit's
    typestore), to the same values;
(b) `mcap` + `mcap_ros2` decode every message of every file, to the same values;
(c) the demo killed with SIGKILL while its recorder is open: metadata.yaml lists the files; all
    but the last are complete; the last has no summary or footer, and mcap's `NonSeekingReader`
    (`log_time_order=False`) yields its messages up to the last flush, then raises `EndOfFile`;
    what is recovered is a prefix of what was written holding every message more than the flush
    interval older than the last one written. `rosbags` refuses such a directory (it requires the
    footer of every file): asserted, so that a change of that behaviour is noticed.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
from pathlib import Path

import pytest
import yaml
from mcap.exceptions import EndOfFile
from mcap.reader import NonSeekingReader, make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader, AnyReaderError

import msgkit


def _demo_binary() -> str:
    """Builds examples/record_rotate_demo.rs and returns the executable (run directly, so that a
    kill reaches the recorder, not cargo)."""
    proc = subprocess.run(
        ["cargo", "build", "--release", "--quiet", "--example", "record_rotate_demo",
         "--message-format=json-render-diagnostics"],
        cwd=msgkit.REPO,
        capture_output=True,
        text=True,
        timeout=1800,
        env={**os.environ, "CARGO_TERM_COLOR": "never"},
    )
    assert proc.returncode == 0, f"cargo build failed:\n{proc.stderr}"
    for line in proc.stdout.splitlines():
        msg = json.loads(line)
        if msg.get("reason") == "compiler-artifact" and msg.get("executable"):
            if msg["target"]["name"] == "record_rotate_demo":
                return msg["executable"]
    raise AssertionError("no executable for record_rotate_demo in cargo's output")


@pytest.fixture(scope="session")
def demo() -> str:
    return _demo_binary()


def _written(lines: list[str]) -> list[dict]:
    return [m for m in map(json.loads, lines) if "topic" in m]


def _files(bag: Path) -> list[Path]:
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    return [bag / p for p in info["relative_file_paths"]]


def _nonseeking(path: Path, validate_crcs: bool = True):
    """(channel, message, decoded) of a file read front to back by mcap + mcap_ros2; stops at the
    end of the readable part and returns whether it met the end of the data early."""
    out = []
    with open(path, "rb") as f:
        reader = NonSeekingReader(
            f, validate_crcs=validate_crcs, decoder_factories=[DecoderFactory()]
        )
        try:
            for _schema, channel, message, decoded in reader.iter_decoded_messages(
                log_time_order=False
            ):
                out.append((channel, message, decoded))
        except EndOfFile:
            return out, True
    return out, False


def test_rotated_recording_reads_as_one_rosbag2_bag(demo, store, tmp_path):
    bag = tmp_path / "rec"
    proc = subprocess.run([demo, str(bag)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    written = _written(lines)
    files = [Path(f) for f in json.loads(lines[-1])["files"]]
    assert len(files) >= 5, files
    assert _files(bag) == files
    assert {m["topic"] for m in written} == {
        "/corrmon/accel", "/corrmon/position", "/corrmon/alerts", "/diagnostics"}

    # (a) rosbags, through metadata.yaml: all files, every message once, in order.
    with AnyReader([bag]) as rb:
        assert rb.message_count == len(written)
        got = [(conn, ts, bytes(raw)) for conn, ts, raw in rb.messages()]
        assert len(got) == len(written)
        canon_rosbags = []
        for (conn, ts, raw), w in zip(got, written):
            assert (conn.topic, conn.msgtype, ts) == (w["topic"], w["type"], w["log_time"])
            assert raw.hex() == w["hex"]
            from_file = msgkit.canonical(rb.deserialize(raw, conn.msgtype), w["type"], store)
            from_msg_dir = msgkit.canonical(store.deserialize_cdr(raw, w["type"]), w["type"], store)
            assert from_file == from_msg_dir
            stamp = from_msg_dir["header"]["stamp"]
            assert stamp["sec"] * 10**9 + stamp["nanosec"] == w["publish_time"]
            canon_rosbags.append(from_msg_dir)

    # (b) mcap + mcap_ros2, file by file: each complete (summary), every message decoded.
    decoded = []
    for path in files:
        with open(path, "rb") as f:
            reader = make_reader(f)
            summary = reader.get_summary()
            assert summary is not None and summary.statistics is not None, path
            assert reader.get_header().profile == "ros2"
        msgs, cut = _nonseeking(path)
        assert not cut, path
        assert summary.statistics.message_count == len(msgs), path
        decoded.extend(msgs)
    assert len(decoded) == len(written)
    for (channel, message, ros_msg), w, canon in zip(decoded, written, canon_rosbags):
        assert (channel.topic, message.log_time, message.publish_time) == (
            w["topic"], w["log_time"], w["publish_time"])
        assert message.data.hex() == w["hex"]
        assert msgkit.canonical(ros_msg, w["type"], store) == canon


def test_killed_recording_keeps_all_but_the_last_flush_interval(demo, store, tmp_path):
    bag = tmp_path / "killed"
    proc = subprocess.Popen(
        [demo, str(bag), "--stall-at-ms", "2500"], stdout=subprocess.PIPE, text=True
    )
    try:
        lines = []
        for line in proc.stdout:
            lines.append(line)
            if '"stalled"' in line:
                break
        stall = json.loads(lines[-1])
        # The recorder is open and has unflushed messages in memory: kill it as `kill -9` would.
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=30)
        proc.stdout.close()
    assert proc.returncode == -signal.SIGKILL
    written = _written(lines)
    last_log, flush_ns = stall["stalled"], stall["flush_interval_ns"]

    files = _files(bag)
    assert sorted(bag.glob("*.mcap")) == sorted(files)
    assert len(files) >= 3
    recovered = []
    for k, path in enumerate(files):
        msgs, cut = _nonseeking(path)
        # Every file but the last was closed: complete, with its summary.
        assert cut == (k == len(files) - 1), path
        if not cut:
            with open(path, "rb") as f:
                assert make_reader(f).get_summary() is not None
        recovered.extend(msgs)
    assert 0 < len(recovered) < len(written)
    for (channel, message, ros_msg), w in zip(recovered, written):
        assert (channel.topic, message.log_time) == (w["topic"], w["log_time"])
        assert message.data.hex() == w["hex"]
        msgkit.canonical(ros_msg, w["type"], store)
    lost = written[len(recovered):]
    assert last_log - lost[0]["log_time"] < flush_ns, "a message older than the flush interval was lost"

    # metadata.yaml says how many messages each file held at its last flush: what is recoverable.
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == len(recovered)
    assert [f["path"] for f in info["files"]] == [p.name for p in files]

    # rosbags needs every file's footer: the directory of a killed recording is refused.
    with pytest.raises(AnyReaderError, match="magic"):
        with AnyReader([bag]) as rb:
            list(rb.messages())
