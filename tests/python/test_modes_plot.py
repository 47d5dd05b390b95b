"""`corrmon modes --plot DIR --sweep ...` on the demo line (issue 20, item 2), coarse mesh.

One run, section S02 (the R 350 curve on a floating slab, unstable in the demo), two sweeps:

- `fastener.kv=20e6:60e6:3`, projected on the basis of the track form's own value (40 MN/m):
  the CSV's projected rows at both ends are compared with the fresh solves (new model, new
  basis) written beside them. The tolerance is that of a Rayleigh-Ritz projection of a local
  stiffness change on an undamped basis up to 2 kHz (modes analysed below 1.2 kHz): the
  neglected part of the change lies above the basis, so a frequency is off by the square of a
  small residual — measured 6e-4 relative at the worst end, and ζ by 1.3e-4 — held to
  2e-3 relative in frequency and 1e-3 absolute in ζ (a tenth of the unstable mode's ζ).
- `mu=0:0.4:3`: with μ = 0 there is no friction coupling, and a passive damped structure has no
  mode with ζ < 0 (a closed-form fact); at μ = 0.4, the line's own value, the count of unstable
  modes equals that of the section's table printed by a separate `modes --json` call.

The stability diagrams of every section are SVGs with one dot per mode of the table.
"""

from __future__ import annotations

import csv
import json
import os
import re
import subprocess
from pathlib import Path

import pytest

import msgkit

ROOT = Path(__file__).resolve().parents[2]
LINE = ROOT / "bags" / "demo_line.yaml"


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    work = tmp_path_factory.mktemp("modes_plot")
    exe = msgkit.corrmon_binary(work)
    # The demo replay's coarse tables (tests/all.sh) when there, else a fresh cache.
    cache = ROOT / "out" / "all-sh-fe-cache"
    if not cache.is_dir():
        cache = work / "cache"
    common = ["modes", "--line", str(LINE), "--mesh", "coarse", "--cache", str(cache), "--quiet"]
    plot = work / "plots"
    p = subprocess.run(
        [str(exe), *common, "--plot", str(plot), "--section", "S02",
         "--sweep", "fastener.kv=20e6:60e6:3", "--sweep", "mu=0:0.4:3"],
        capture_output=True, text=True, timeout=900,
    )
    assert p.returncode == 0, p.stderr
    j = subprocess.run([str(exe), *common, "--json"], capture_output=True, text=True, timeout=900)
    assert j.returncode == 0, j.stderr
    print(p.stderr)
    return plot, json.loads(j.stdout), p.stderr


def rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_stability_diagrams_one_dot_per_mode(run):
    plot, modes, _ = run
    for t in modes["sections"]:
        svg = (plot / f"stability_{t['section_id']}.svg").read_text()
        assert svg.startswith("<svg")
        # Every mode a filled circle; unstable ones also ringed.
        n_un = sum(m["unstable"] for m in t["modes"])
        assert svg.count("<circle") == len(t["modes"]) + n_un, t["section_id"]
        assert f"{n_un} unstable" in svg


def test_projected_stiffness_sweep_agrees_with_fresh_solves_at_its_ends(run):
    plot, _, stderr = run
    r = rows(plot / "sweep_fastener.kv_S02.csv")
    assert {x["method"] for x in r} == {"projected", "fresh_check"}, "kv must be projected"
    assert sorted({float(x["value"]) for x in r if x["method"] == "projected"}) == [20e6, 40e6, 60e6]
    checked = 0
    for end in (20e6, 60e6):
        proj = {x["tracked_mode"]: x for x in r if x["method"] == "projected" and float(x["value"]) == end}
        fresh = {x["tracked_mode"]: x for x in r if x["method"] == "fresh_check" and float(x["value"]) == end}
        assert proj.keys() == fresh.keys() and proj
        for k in proj:
            fp, ff = float(proj[k]["frequency_hz"]), float(fresh[k]["frequency_hz"])
            zp, zf = float(proj[k]["damping_ratio"]), float(fresh[k]["damping_ratio"])
            assert abs(fp - ff) / ff < 2e-3, (end, k, fp, ff)
            assert abs(zp - zf) < 1e-3, (end, k, zp, zf)
            assert (proj[k]["unstable"] == "true") == (fresh[k]["unstable"] == "true")
            checked += 1
    assert checked >= 2
    assert re.search(r"time: basis [\d.]+ s, 3 points [\d.]+ s", stderr)
    svg = (plot / "sweep_fastener.kv_S02.svg").read_text()
    assert "<polyline" in svg and "fresh solve" in svg


def test_friction_sweep_no_instability_without_friction(run):
    plot, modes, _ = run
    r = rows(plot / "sweep_mu_S02.csv")
    assert {x["method"] for x in r} == {"projected"}
    by_mu = {float(x["value"]): int(x["n_unstable"]) for x in r}
    mins = {float(x["value"]): float(x["min_damping_ratio"]) for x in r}
    assert by_mu[0.0] == 0 and mins[0.0] >= -1e-5, "a passive damped structure cannot be unstable"
    s02 = next(t for t in modes["sections"] if t["section_id"] == "S02")
    assert by_mu[0.4] == sum(m["unstable"] for m in s02["modes"]) > 0
