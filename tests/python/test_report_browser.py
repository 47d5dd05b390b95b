"""report.html of the demo replay in a real headless browser (issue 20, item 4).

tests/all.sh replays bags/demo.mcap with FE mode matching (coarse mesh) into $CORRMON_DEMO_OUT;
this test opens that directory's report.html in Debian's chromium, driven over the DevTools
protocol (cdp.py), and checks, against files the page did not produce:

- the page loads from file:// with no console error, no exception and no request for anything
  but the page itself (no network asset);
- every plot is there and drawn: one strip map, and a time PSD, a distance spectrum and a
  roughness plot per (section, rail) of sections.jsonl, each an SVG of non-zero size with a
  drawn curve;
- every number printed in the page equals the value of sections.jsonl / alerts.jsonl (parsed
  here with json): the cell's data-value exactly, and its text to the decimals it shows (text =
  value x data-scale, e.g. m/s shown in km/h);
- every record and alert of the JSONL files has its row;
- at a glance: the S02 corrugation with its matched unstable mode and the S04 vibration with
  none (the demo's hidden truth, bags/demo_scenario.yaml).

A full-page screenshot is kept as out/test-artifacts/report.png. Without chromium the test is
skipped, unless CORRMON_REQUIRE_CHROMIUM=1 (set by tests/all.sh), when it fails.
"""

from __future__ import annotations

import base64
import json
import math
import os
import re
from pathlib import Path

import pytest

import cdp

ROOT = Path(__file__).resolve().parents[2]
ARTIFACTS = ROOT / "out" / "test-artifacts"

# Collected in the page by the test (the report itself has no script).
COLLECT = r"""
(() => {
  const cells = el => [...el.querySelectorAll('td[data-field]')].map(td => ({
      field: td.dataset.field, value: td.dataset.value, scale: td.dataset.scale || null,
      text: td.textContent.trim()}));
  const figs = [...document.querySelectorAll('figure.plot')].map(f => {
      const svg = f.querySelector('svg');
      const r = svg ? svg.getBoundingClientRect() : {width: 0, height: 0};
      return {plot: f.dataset.plot, section: f.dataset.section || null, rail: f.dataset.rail || null,
              width: r.width, height: r.height,
              curves: svg ? svg.querySelectorAll('polyline, path').length : 0,
              shapes: svg ? svg.querySelectorAll('rect, circle, polygon, polyline, path').length : 0,
              text: svg ? svg.textContent : ''};
  });
  return {
    title: document.title,
    records: [...document.querySelectorAll('table.records tr[data-section]')].map(tr => ({
        key: [tr.dataset.section, +tr.dataset.passage, tr.dataset.rail, tr.dataset.sensor],
        cells: cells(tr)})),
    alerts: [...document.querySelectorAll('#alerts tr[data-alert-id]')].map(tr => ({
        id: tr.dataset.alertId, cells: cells(tr)})),
    cards: [...document.querySelectorAll('#glance .card')].map(c => ({
        id: c.dataset.alertId || null, text: c.textContent})),
    figures: figs,
    scripts: document.scripts.length,
    height: document.documentElement.scrollHeight,
  };
})()
"""


@pytest.fixture(scope="module")
def demo_out():
    out = os.environ.get("CORRMON_DEMO_OUT")
    required = os.environ.get("CORRMON_REQUIRE_CHROMIUM") == "1"
    if not out:
        if required:
            pytest.fail("CORRMON_DEMO_OUT is not set (tests/all.sh sets it after the demo replay)")
        pytest.skip("CORRMON_DEMO_OUT is not set (tests/all.sh sets it after the demo replay)")
    return Path(out)


@pytest.fixture(scope="module")
def page(demo_out):
    binary = cdp.find_chromium()
    if binary is None:
        if os.environ.get("CORRMON_REQUIRE_CHROMIUM") == "1":
            pytest.fail("chromium not found and CORRMON_REQUIRE_CHROMIUM=1")
        pytest.skip("chromium not installed")
    report = demo_out / "report.html"
    assert report.is_file(), f"{report}: not written"
    b = cdp.Browser(binary)
    try:
        for domain in ("Page", "Runtime", "Log", "Network"):
            b.call(f"{domain}.enable")
        b.call("Emulation.setDeviceMetricsOverride", width=1400, height=1000, deviceScaleFactor=1,
               mobile=False)
        b.call("Page.navigate", url=report.as_uri())
        b.wait_event("Page.loadEventFired")
        data = b.evaluate(COLLECT)
        b.call("Emulation.setDeviceMetricsOverride", width=1400, height=int(data["height"]),
               deviceScaleFactor=1, mobile=False)
        shot = b.call("Page.captureScreenshot", format="png", captureBeyondViewport=True)
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        (ARTIFACTS / "report.png").write_bytes(base64.b64decode(shot["data"]))
        # Late console messages, if any.
        b.evaluate("1")
        events = list(b.events)
    finally:
        b.close()
    return data, events, report


def jsonl(path: Path):
    return [json.loads(l) for l in path.read_text().splitlines() if l.strip()]


def lookup(obj, path):
    for part in path.split("."):
        if obj is None:
            return None
        obj = obj[part]
    return obj


LEVELS = ["none", "advisory", "warning", "critical"]
NUM = re.compile(r"-?\d+(?:\.\d+)?")


def check_cell(cell, expected, where):
    """A cell against the JSON value it names."""
    f, text = cell["field"], cell["text"]
    if cell["value"] == "null":
        assert expected is None or (isinstance(expected, float) and math.isnan(expected)), \
            f"{where} {f}: page shows none, JSON has {expected!r}"
        assert text == "—", f"{where} {f}: {text!r}"
        return
    if f == "level" and isinstance(expected, int):
        assert int(cell["value"]) == expected and text == LEVELS[expected], f"{where}: {text!r}"
        return
    if isinstance(expected, bool):
        assert cell["value"] == str(expected).lower(), f"{where} {f}: {cell['value']} vs {expected}"
        return
    if isinstance(expected, (int, float)):
        v = float(cell["value"])
        assert v == float(expected), f"{where} {f}: data-value {v!r} vs JSON {expected!r}"
        m = NUM.search(text)
        assert m, f"{where} {f}: no number in {text!r}"
        shown = float(m.group(0))
        decimals = len(m.group(0).split(".")[1]) if "." in m.group(0) else 0
        scale = float(cell["scale"]) if cell["scale"] else 1.0
        assert abs(shown - float(expected) * scale) <= 0.5 * 10 ** -decimals + 1e-9, \
            f"{where} {f}: page prints {text!r}, JSON {expected!r} (x{scale})"
        return
    assert isinstance(expected, str), f"{where} {f}: JSON {expected!r}"
    assert cell["value"] == expected and text == expected, f"{where} {f}: {text!r} vs {expected!r}"


def test_page_loads_without_errors_or_network(page):
    data, events, report = page
    assert data["title"].startswith("corrmon report"), data["title"]
    assert data["scripts"] == 0, "the report must not need a script"
    errors = [e for e in events if e["method"] == "Runtime.exceptionThrown"]
    errors += [e for e in events if e["method"] == "Runtime.consoleAPICalled"
               and e["params"]["type"] in ("error", "assert")]
    errors += [e for e in events if e["method"] == "Log.entryAdded"
               and e["params"]["entry"]["level"] == "error"]
    assert not errors, f"console errors: {errors[:3]}"
    urls = [e["params"]["request"]["url"] for e in events if e["method"] == "Network.requestWillBeSent"]
    assert urls, "the navigation itself was not seen"
    assert all(u == report.as_uri() for u in urls), f"requests besides the page: {urls}"
    assert (ARTIFACTS / "report.png").stat().st_size > 50_000


def test_every_plot_is_present_and_drawn(page, demo_out):
    data, _, _ = page
    records = jsonl(demo_out / "sections.jsonl")
    pairs = {(r["section_id"], r["rail"]) for r in records}
    figs = data["figures"]
    assert [f["plot"] for f in figs].count("strip-map") == 1
    for kind in ("time-psd", "distance-psd", "roughness"):
        got = {(f["section"], f["rail"]) for f in figs if f["plot"] == kind}
        assert got == pairs, f"{kind}: plots for {sorted(got)}, records for {sorted(pairs)}"
    for f in figs:
        where = f"{f['plot']} {f['section']} {f['rail']}"
        assert f["width"] > 300 and f["height"] > 150, f"{where}: {f['width']}x{f['height']}"
        assert f["curves"] >= 1 and f["shapes"] >= 5, f"{where}: nothing drawn"
        assert "plot failed" not in f["text"] and "no spectrum" not in f["text"], where


def test_numbers_in_the_page_equal_the_jsonl_files(page, demo_out):
    data, _, _ = page
    records = {(r["section_id"], r["passage"], r["rail"], r["sensor_id"]): r
               for r in jsonl(demo_out / "sections.jsonl")}
    alerts = {a["alert_id"]: a for a in jsonl(demo_out / "alerts.jsonl")}
    rows = {tuple(r["key"]): r for r in data["records"]}
    assert set(rows) == set(records), "record rows differ from sections.jsonl"
    n_numbers = 0
    for key, row in rows.items():
        for c in row["cells"]:
            check_cell(c, lookup(records[key], c["field"]), key)
            n_numbers += c["value"] != "null"
    arows = {r["id"]: r for r in data["alerts"]}
    assert set(arows) == set(alerts), "alert rows differ from alerts.jsonl"
    for aid, row in arows.items():
        for c in row["cells"]:
            check_cell(c, alerts[aid][c["field"]], aid)
    assert n_numbers > 5 * len(records)


def test_s02_corrugation_with_its_mode_and_s04_unmatched_at_a_glance(page, demo_out):
    data, _, _ = page
    alerts = jsonl(demo_out / "alerts.jsonl")
    by_sec = {a["section_id"]: a for a in alerts}
    assert {"S02", "S04"} <= set(by_sec), f"demo alerts: {sorted(by_sec)}"
    cards = {c["id"]: c["text"] for c in data["cards"]}
    s02, s04 = by_sec["S02"], by_sec["S04"]
    assert s02["matched_mode_frequency_hz"] is not None and s02["matched_mode_damping_ratio"] < 0
    t = cards[s02["alert_id"]]
    assert "explained by an unstable mode" in t, t
    assert f"{s02['matched_mode_frequency_hz']:.1f} Hz" in t and f"{s02['matched_mode_damping_ratio']:.4f}" in t, t
    assert s04["matched_mode_frequency_hz"] is None
    assert "no unstable mode matched" in cards[s04["alert_id"]], cards[s04["alert_id"]]
    # The matched mode is drawn on S02's spectra of that rail (modes.json read here).
    modes = json.loads((demo_out / "modes.json").read_text())
    table = next(s for s in modes["sections"] if s["section_id"] == "S02")
    mf = s02["matched_mode_frequency_hz"]
    assert any(m["unstable"] and abs(m["frequency_hz"] - mf) < 1e-6 for m in table["modes"])
    fig = next(f for f in data["figures"] if f["plot"] == "time-psd" and f["section"] == "S02"
               and f["rail"] == s02["rail"])
    assert f"mode {mf:.0f} Hz" in fig["text"], fig["text"][:400]
