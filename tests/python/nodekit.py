"""Helpers of the live-node tests (test_node_play.py, test_node_record.py, test_node_faults.py):
the built binaries, a parameters file, one scenario inside tests/netns.sh (node_scenario.py),
the outputs read back and compared with `corrmon replay`'s.

Every DDS participant runs inside ONE `tests/netns.sh` invocation per scenario; the pytest
process itself starts none.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from collections import Counter
from functools import lru_cache
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
NETNS = REPO / "tests" / "netns.sh"
SCENARIO = Path(__file__).resolve().parent / "node_scenario.py"
DEMO_BAG = REPO / "bags" / "demo.mcap"
DEMO_LINE = REPO / "bags" / "demo_line.yaml"
ENV = {**os.environ, "CARGO_TERM_COLOR": "never"}


@lru_cache(maxsize=None)
def binaries() -> dict[str, Path]:
    """`corrmon` and the test examples, built once (release) in the cargo target dir; or, with
    CORRMON_NODE_TEST_BIN set, taken from that directory as they are (a target dir shared by
    several worktrees of the crate may hold another worktree's build)."""
    pre = os.environ.get("CORRMON_NODE_TEST_BIN")
    if pre:
        names = ("corrmon", "fault_publisher", "node_listener")
        return {n: Path(pre) / n for n in names}
    proc = subprocess.run(
        ["cargo", "build", "--release", "--quiet", "--bin", "corrmon"]
        + ["--example", "fault_publisher", "--example", "node_listener"],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=1800,
        env=ENV,
    )
    assert proc.returncode == 0, f"cargo build failed:\n{proc.stderr}"
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    if not target.is_absolute():
        target = REPO / target
    rel = target / "release"
    out = {
        "corrmon": rel / "corrmon",
        "fault_publisher": rel / "examples" / "fault_publisher",
        "node_listener": rel / "examples" / "node_listener",
    }
    for name, p in out.items():
        assert p.is_file(), f"{name}: {p} not built"
    return out


def write_params(path: Path, line: Path, out_dir: Path, inputs: str, **extra) -> Path:
    """A ROS 2 parameters file for `corrmon run` (modes off: no FE tables, for CI time)."""
    lines = [
        "corrmon:",
        "  ros__parameters:",
        f'    line: "{line}"',
        f'    output_dir: "{out_dir}"',
        '    modes: "off"',
        "    qos:",
        f"      inputs: {inputs}",
    ]
    lines += [f"    {k}: {v}" for k, v in extra.items()]
    path.write_text("\n".join(lines) + "\n")
    return path


def run_scenario(
    work: Path,
    node_args: list[str],
    publishers: list[list[str]],
    listener: bool = False,
    settle_s: float = 1.0,
    timeout_s: float = 120.0,
) -> dict:
    """Runs node_scenario.py inside tests/netns.sh; returns its result.json (plus `wall_s` of
    the whole invocation as `netns_wall_s`)."""
    b = binaries()
    spec = {
        "work": str(work),
        "node": [str(b["corrmon"]), "run", *node_args],
        "listener": [str(b["node_listener"])] if listener else None,
        "publishers": publishers,
        "settle_s": settle_s,
        "timeout_s": timeout_s,
    }
    spec_path = work / "spec.json"
    spec_path.write_text(json.dumps(spec, indent=1))
    t0 = time.monotonic()
    proc = subprocess.run(
        [str(NETNS), sys.executable, str(SCENARIO), str(spec_path)],
        capture_output=True,
        text=True,
        timeout=timeout_s * (len(publishers) + 3) + 60,
        env={**ENV, "RUST_LOG": "info,rustdds=error"},
    )
    assert proc.returncode == 0, f"node_scenario.py failed ({proc.returncode}):\n{proc.stderr}"
    result = json.loads((work / "result.json").read_text())
    result["netns_wall_s"] = time.monotonic() - t0
    return result


def replay(bag: Path, line: Path, out: Path) -> None:
    """The oracle: `corrmon replay BAG --line LINE --modes off --out OUT`."""
    proc = subprocess.run(
        [str(binaries()["corrmon"]), "replay", str(bag), "--line", str(line)]
        + ["--modes", "off", "--out", str(out), "--no-record"],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=600,
        env=ENV,
    )
    assert proc.returncode == 0, f"corrmon replay {bag} exit {proc.returncode}:\n{proc.stderr}"


def jsonl(path: Path) -> list[dict]:
    return [json.loads(x) for x in path.read_text().splitlines() if x.strip()]


def without_header(records: list[dict]) -> Counter:
    """The records as a multiset, `header` (decision stamps = receive time) dropped."""
    return Counter(
        json.dumps({k: v for k, v in r.items() if k != "header"}, sort_keys=True) for r in records
    )


def diff(a: Counter, b: Counter, what: str) -> str:
    only_a = sorted((a - b).elements())
    only_b = sorted((b - a).elements())
    return (
        f"{what}: {len(only_a)} only in the node's, {len(only_b)} only in replay's\n"
        + "node:   "
        + "\n        ".join(x[:400] for x in only_a[:5])
        + "\nreplay: "
        + "\n        ".join(x[:400] for x in only_b[:5])
    )


def assert_clean_exit(result: dict) -> None:
    """The node was alive at SIGINT, exited 0 and printed its summary line."""
    err = result["node_stderr"]
    assert result["node_alive_at_sigint"], f"the node was gone before SIGINT:\n{err[-3000:]}"
    assert result["node_rc"] == 0, f"corrmon run exit {result['node_rc']}:\n{err[-3000:]}"
    assert "section records" in err and " messages, " in err, f"no summary line:\n{err[-3000:]}"
    for p in result["publishers"]:
        assert p["rc"] == 0, f"a publisher exited {p['rc']}:\n{p['stderr'][-2000:]}"
