"""Issue 18, faults: the live node under the faults of the issue's list, each injected by
`examples/fault_publisher.rs` (the demo bag onto DDS at 10x, faults by flags) inside one
`tests/netns.sh` with the node and `examples/node_listener.rs` (/diagnostics and alerts as JSON
lines).

For every fault: the node does not crash (alive at SIGINT, exit 0, summary line); /diagnostics
says what and where; the passage the fault hit is `complete: false` with an issue naming the
cause; and recovery: the sections before and after the fault are judged as `corrmon replay`
judges the clean bag (records equal once `header` is dropped).

Demo bag timing (bag seconds since the first message, 10x: a tenth of that in wall time):
S01 0-12.3 s, S02 12.3-28 s, S03 28-41.5 s, S04 41.5-62 s, S05 62-71.3 s. Sensors ab_w1_left,
ab_w1_right (axle boxes, all sections) and rail_s02_left (wayside, S02).
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

import nodekit

RATE = "10"
SECTIONS = ["S01", "S02", "S03", "S04", "S05"]
WARN, ERROR, STALE = 1, 2, 3  # diagnostic_msgs/DiagnosticStatus levels

# name: (fault_publisher flags, or a list of such for successive processes; sections hit;
#        sensors hit; issue regex; sections judged as replay judges the clean bag)
FAULTS = {
    "sensor_stops": (
        ["--drop-sensor", "ab_w1_right", "--drop-from", "20", "--drop-until", "52"],
        ["S02", "S04"],
        ["ab_w1_right"],
        r"sensor went quiet|sample gap|not observed from section start|samples cover",
        ["S01", "S05"],
    ),
    "position_stalls": (
        ["--stall-from", "45", "--stall-until", "60"],
        ["S04"],
        ["ab_w1_left", "ab_w1_right"],
        r"position gap|position fixes stopped",
        ["S01", "S02", "S03", "S05"],
    ),
    "publisher_restarts": (
        [["--stop-at", "35"], ["--start-at", "35"]],
        ["S03"],
        ["ab_w1_left", "ab_w1_right"],
        r"position fixes stopped|sensor went quiet|not observed from section start",
        ["S01", "S02", "S04", "S05"],
    ),
    "duplicates_out_of_order": (
        ["--dup-from", "15", "--dup-until", "22"],
        ["S02"],
        ["ab_w1_left", "ab_w1_right"],
        r"clock jump in sample stamps|sample gap",
        ["S01", "S03", "S04", "S05"],
    ),
    "clock_jump": (
        ["--jump-at", "50", "--jump-s", "100"],
        ["S04"],
        ["ab_w1_left", "ab_w1_right"],
        r"sample gap|position gap|clock jump",
        ["S01", "S02", "S03", "S05"],
    ),
    "garbage_on_accel": (
        ["--garbage-at", "30", "--garbage-count", "5"],
        [],
        [],
        r"",
        SECTIONS,
    ),
}


@pytest.fixture(scope="module")
def clean_replay(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo_replay")
    nodekit.replay(nodekit.DEMO_BAG, nodekit.DEMO_LINE, out)
    return nodekit.jsonl(out / "sections.jsonl")


@pytest.fixture(scope="module", params=sorted(FAULTS))
def faulted(request, tmp_path_factory):
    name = request.param
    flags = FAULTS[name][0]
    runs = flags if flags and isinstance(flags[0], list) else [flags]
    work = tmp_path_factory.mktemp(f"fault_{name}")
    out = work / "out"
    # Diagnostics 4 times a second: a 1.5 s stall is seen at an age above 1 s whatever the phase.
    params = nodekit.write_params(
        work / "params.yaml", nodekit.DEMO_LINE, out, "reliable", diagnostics_period_s=0.25
    )
    pub = str(nodekit.binaries()["fault_publisher"])
    publishers = [[pub, str(nodekit.DEMO_BAG), "--rate", RATE, *f] for f in runs]
    if len(publishers) > 1:
        # The restart takes longer than the node's silence timeout (2 s): a real outage.
        publishers.insert(1, ["sleep", "3"])
    result = nodekit.run_scenario(work, ["--params", str(params)], publishers, listener=True)
    print(f"\nfault {name}: scenario {result['netns_wall_s']:.1f} s wall")
    diags = []
    for line in (work / "listener.jsonl").read_text().splitlines():
        m = json.loads(line)
        if m["topic"] == "/diagnostics":
            diags.append(m["msg"])
    sections = nodekit.jsonl(out / "sections.jsonl") if (out / "sections.jsonl").is_file() else []
    return {"name": name, "result": result, "diags": diags, "sections": sections}


def statuses(run, name_prefix: str) -> list[dict]:
    return [s for d in run["diags"] for s in d["status"] if s["name"].startswith(name_prefix)]


def values(status: dict) -> dict:
    return {kv["key"]: kv["value"] for kv in status["values"]}


def test_node_survives_and_exits_cleanly(faulted):
    nodekit.assert_clean_exit(faulted["result"])
    assert faulted["diags"], "the listener received no /diagnostics"


def test_diagnostics_say_what_and_where(faulted):
    name = faulted["name"]
    if name == "sensor_stops":
        st = statuses(faulted, "corrmon: sensor ab_w1_right")
        assert any(s["level"] == STALE and "no data for" in s["message"] for s in st), st[-3:]
        assert any(s["level"] == WARN and int(values(s)["gaps"]) >= 1 for s in st), st[-3:]
        # the other sensor is never STALE while data flows (the report at shutdown, after the
        # publisher's end, is left out: every sensor is silent then)
        running = {**faulted, "diags": faulted["diags"][:-1]}
        other = statuses(running, "corrmon: sensor ab_w1_left")
        assert other and not any(s["level"] == STALE for s in other)
    elif name == "position_stalls":
        st = statuses(faulted, "corrmon: position")
        assert any(s["level"] == WARN and "position stalled" in s["message"] for s in st), [
            s["message"] for s in st
        ]
    elif name == "duplicates_out_of_order":
        for sensor in ("ab_w1_left", "ab_w1_right"):
            st = statuses(faulted, f"corrmon: sensor {sensor}")
            assert any(
                s["level"] == WARN and int(values(s)["duplicate_or_out_of_order_chunks"]) > 0
                for s in st
            ), st[-3:]
    elif name == "clock_jump":
        st = statuses(faulted, "corrmon: sensor ab_w1_left")
        assert any(s["level"] == WARN and int(values(s)["gaps"]) >= 1 for s in st), st[-3:]
    elif name == "garbage_on_accel":
        st = statuses(faulted, "corrmon: pipeline")
        assert any(
            s["level"] == ERROR and "undecodable messages on /corrmon/accel" in s["message"]
            for s in st
        ), [s["message"] for s in st]
    elif name == "publisher_restarts":
        st = statuses(faulted, "corrmon: position")
        assert any(s["level"] == WARN and "position stalled" in s["message"] for s in st), [
            s["message"] for s in st
        ]
    else:
        raise AssertionError(name)


def test_hit_passages_are_incomplete_naming_the_cause(faulted):
    _, hit_sections, hit_sensors, cause, _ = FAULTS[faulted["name"]]
    missing = []
    for sec in hit_sections:
        for sensor in hit_sensors:
            recs = [
                r
                for r in faulted["sections"]
                if r["section_id"] == sec and r["sensor_id"].startswith(sensor)
            ]
            ok = [
                r
                for r in recs
                if not r["complete"] and any(re.search(cause, i) for i in r["issues"])
            ]
            if not ok:
                missing.append(
                    f"{sec} {sensor}: "
                    + "; ".join(f"complete={r['complete']} issues={r['issues']}" for r in recs)
                )
    assert not missing, f"{faulted['name']}: no incomplete record naming /{cause}/:\n" + "\n".join(
        missing
    )


REL = 1e-7


def _close(a, b, path="") -> list[str]:
    """Differences of two JSON values: everything exact but floats, which agree to 1e-7
    relative: a passage cut from a run whose time origin moved at a gap, or whose stamps were
    shifted by 100 s (f64 seconds since the epoch resolve 0.24 us, so every sample time is
    rounded anew), differs in the last digits (seen: up to 6e-9); a wrong judgement differs by
    far more."""
    if isinstance(a, float) or isinstance(b, float):
        ok = isinstance(a, (int, float)) and isinstance(b, (int, float))
        ok = ok and abs(a - b) <= REL * max(abs(a), abs(b), 1.0)
        return [] if ok else [f"{path}: {a!r} != {b!r}"]
    if isinstance(a, dict) and isinstance(b, dict):
        if set(a) != set(b):
            return [f"{path}: keys {sorted(set(a) ^ set(b))}"]
        return [d for k in sorted(a) for d in _close(a[k], b[k], f"{path}.{k}")]
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path}: {len(a)} items != {len(b)}"]
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in _close(x, y, f"{path}[{i}]")]
    return [] if a == b else [f"{path}: {a!r} != {b!r}"]


def test_sections_away_from_the_fault_are_judged_as_replay(faulted, clean_replay, request):
    """Records of the sections away from the fault equal the clean replay's, `header` dropped;
    after the clock jump their times are 100 s later."""
    name = faulted["name"]
    failures = []
    for sec in FAULTS[name][4]:
        shift = 100.0 if name == "clock_jump" and SECTIONS.index(sec) > 3 else 0.0

        def keyed(recs):
            return {
                (r["rail"], r["sensor_id"], r["passage"]): {
                    k: (v - shift if k in ("t_start_s", "t_end_s") else v)
                    for k, v in r.items()
                    if k != "header"
                }
                for r in recs
                if r["section_id"] == sec
            }

        got = keyed(faulted["sections"])
        want = keyed_clean(clean_replay, sec)
        assert want, sec
        if set(got) != set(want):
            failures.append(f"{sec}: records {sorted(got)} != replay's {sorted(want)}")
            continue
        for k in sorted(want):
            d = _close(got[k], want[k])
            if d:
                failures.append(f"{sec} {k}: " + "; ".join(d[:6]))
    assert not failures, f"{name}:\n" + "\n".join(failures)


def keyed_clean(recs, sec):
    return {
        (r["rail"], r["sensor_id"], r["passage"]): {k: v for k, v in r.items() if k != "header"}
        for r in recs
        if r["section_id"] == sec
    }
