"""One live-node scenario, run INSIDE tests/netns.sh (every DDS participant of it in one private
network namespace): `corrmon run`, optionally a listener printing /diagnostics and alerts, and
publishers run one after the other; then SIGINT to the node, then to the listener.

    tests/netns.sh python tests/python/node_scenario.py SPEC.json

SPEC (written by the pytest side): {"work": dir, "node": [argv of corrmon run], "listener":
[argv] or null, "publishers": [[argv], ...], "settle_s": seconds to wait after the last
publisher before SIGINT, "timeout_s": bound of each step}. Writes WORK/result.json: the exit
codes, stderr of every process, the wall times; the listener's stdout is WORK/listener.jsonl.
Every process is started in its own process group and killed (the group) on any failure.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path


def start(argv, out, err):
    return subprocess.Popen(argv, stdout=out, stderr=err, start_new_session=True)


def kill_group(p: subprocess.Popen) -> None:
    if p.poll() is None:
        try:
            os.killpg(p.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        p.wait()


def main() -> int:
    spec = json.loads(Path(sys.argv[1]).read_text())
    work = Path(spec["work"])
    timeout = float(spec.get("timeout_s", 120))
    result: dict = {"publishers": []}
    procs: list[subprocess.Popen] = []
    t_start = time.monotonic()
    try:
        listener = None
        if spec.get("listener"):
            listener = start(
                spec["listener"],
                open(work / "listener.jsonl", "w"),
                open(work / "listener.err", "w"),
            )
            procs.append(listener)
        node = start(spec["node"], open(work / "node.out", "w"), open(work / "node.err", "w"))
        procs.append(node)
        for i, argv in enumerate(spec["publishers"]):
            t0 = time.monotonic()
            with open(work / f"pub{i}.err", "w") as err:
                p = start(argv, subprocess.DEVNULL, err)
                procs.append(p)
                try:
                    rc = p.wait(timeout=timeout)
                except subprocess.TimeoutExpired:
                    rc = "timeout"
            result["publishers"].append(
                {
                    "rc": rc,
                    "wall_s": time.monotonic() - t0,
                    "stderr": (work / f"pub{i}.err").read_text(),
                }
            )
            if node.poll() is not None:
                break
        time.sleep(float(spec.get("settle_s", 1.0)))
        result["node_alive_at_sigint"] = node.poll() is None
        t0 = time.monotonic()
        if node.poll() is None:
            node.send_signal(signal.SIGINT)
        try:
            result["node_rc"] = node.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            result["node_rc"] = "timeout"
        result["node_shutdown_s"] = time.monotonic() - t0
        if listener is not None:
            time.sleep(0.5)
            listener.send_signal(signal.SIGINT)
            try:
                result["listener_rc"] = listener.wait(timeout=30)
            except subprocess.TimeoutExpired:
                result["listener_rc"] = "timeout"
    finally:
        for p in procs:
            kill_group(p)
        result["wall_s"] = time.monotonic() - t_start
        result["node_stderr"] = (work / "node.err").read_text()
        result["node_stdout"] = (work / "node.out").read_text()
        (work / "result.json").write_text(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
