"""Issue 20 item 3: the Foxglove-ready topics of the recordings, read with independent readers.

- `/corrmon/spectrum_plot` (corrmon_msgs/msg/SpectrumPlot): for every `/corrmon/section_spectra`
  message one plot message of the same passage, rail and sensor whose curves are its PSDs in
  dB reduced by max-hold (checked against the SectionSpectrum's own arrays by the envelope
  properties of such a reduction, not by re-running corrmon's grouping);
- `/corrmon/alerts_geojson` (foxglove_msgs/msg/GeoJSON, schema = the foxglove_msgs package's
  one field `string geojson`): one message per alert event, each a FeatureCollection of the
  alerts standing after it (a withdrawal removes its alert), placed along the line by its own
  coordinates (interpolated here from the YAML, not by corrmon), the last one = the final
  alerts.jsonl; no such topic when the line has no coordinates.

The node's recording is checked with the same functions in test_node_record.py.
"""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.typesys import get_types_from_msg

import nodekit

SPECTRA = "/corrmon/section_spectra"
PLOT = "/corrmon/spectrum_plot"
ALERTS = "/corrmon/alerts"
GEOJSON = "/corrmon/alerts_geojson"
LEVELS = {0: "none", 1: "advisory", 2: "warning", 3: "critical"}


def read_topics(files: list[Path], topics: set[str]) -> dict[str, list]:
    """(schema name, schema text, log time, decoded message) per topic, in file order."""
    out: dict[str, list] = {t: [] for t in topics}
    for f in files:
        with open(f, "rb") as fh:
            reader = make_reader(fh, decoder_factories=[DecoderFactory()])
            for schema, channel, message, m in reader.iter_decoded_messages():
                if channel.topic in out:
                    out[channel.topic].append(
                        (schema.name, schema.data.decode(), message.log_time, m))
    return out


def _key(m) -> tuple:
    return (m.section_id, m.passage, m.rail, m.sensor_id)


def check_reduced(xs, ys, values, bin_width: float, to_x, lo=-np.inf, hi=np.inf, what=""):
    """A curve reduced by max-hold over groups of bins, checked without its grouping rule:
    every point is a bin of the PSD (x = to_x(k * bin), y = 10 lg PSD[k]), x ascending, at
    most 600 points; the largest bin in [lo, hi] is a point; every bin with power that lies
    between two neighbouring points is no higher than the higher of the two (it was in the
    group of one of them)."""
    v = np.asarray(values, dtype=np.float64)
    k = np.arange(len(v))
    with np.errstate(divide="ignore"):
        x_all = to_x(k * bin_width)
    ok = (k >= 1) & np.isfinite(v) & (v > 0) & (x_all >= lo) & (x_all <= hi)
    xs, ys = np.asarray(xs, dtype=np.float64), np.asarray(ys, dtype=np.float64)
    assert len(xs) == len(ys) and 100 < len(xs) <= 600, f"{what}: {len(xs)} points"
    assert np.all(np.diff(xs) > 0), f"{what}: x not ascending"
    order = np.argsort(x_all[ok])
    bx, bdb = x_all[ok][order], 10.0 * np.log10(v[ok][order])
    idx = np.searchsorted(bx, xs)
    idx = np.clip(idx, 0, len(bx) - 1)
    np.testing.assert_allclose(bx[idx], xs, rtol=1e-12, err_msg=f"{what}: x off the bins")
    np.testing.assert_allclose(ys, bdb[idx], atol=1e-4, err_msg=f"{what}: y off the PSD")
    assert np.isclose(ys.max(), bdb.max(), atol=1e-4), f"{what}: the highest bin is missing"
    for a, b in zip(idx, idx[1:]):
        between = bdb[a + 1 : b]
        if len(between):
            assert between.max() <= max(bdb[a], bdb[b]) + 1e-9, f"{what}: a skipped bin stands higher"
    return bx, bdb


def check_spectrum_plots(spectra: list, plots: list) -> int:
    """Every spectrum has one plot message with its PSDs reduced; returns the count."""
    assert spectra, "no spectra recorded"
    assert {p[0] for p in plots} == {"corrmon_msgs/msg/SpectrumPlot"}
    by_key = {}
    for _, _, _, p in plots:
        assert _key(p) not in by_key, f"two plots for {_key(p)}"
        by_key[_key(p)] = p
    assert len(by_key) == len(spectra) == len(plots)
    for _, _, _, s in spectra:
        p = by_key[_key(s)]
        assert (p.header.stamp.sec, p.header.stamp.nanosec) == (
            s.header.stamp.sec, s.header.stamp.nanosec)
        assert (p.line_id, p.level) == (s.line_id, s.level)
        assert p.speed_mps == s.speed_mps
        check_reduced(p.frequency_hz, p.time_psd_db, s.time_psd, s.time_bin_hz,
                      lambda f: f, what=f"{_key(s)} time")  # fmt: skip
        # the distance arrays: wavelengths 10 mm to 2 m (contract §2)
        check_reduced(p.wavelength_mm, p.distance_psd_db, s.distance_psd, s.distance_bin_per_m,
                      lambda n: 1000.0 / n, 10.0, 2000.0, what=f"{_key(s)} distance")  # fmt: skip
        assert list(p.peak_frequency_hz) == list(s.peak_frequency_hz)
        assert list(p.peak_wavelength_mm) == list(s.peak_wavelength_mm)
        assert list(p.peak_psd_db) == list(s.peak_psd_db)
        # the strongest peak is on the plotted curve, at its height
        if len(s.peak_frequency_hz):
            f = np.asarray(p.frequency_hz)
            i = int(np.argmin(np.abs(f - s.peak_frequency_hz[0])))
            assert abs(f[i] - s.peak_frequency_hz[0]) <= 2 * s.time_bin_hz
    return len(plots)


def _position(coords: list[dict], chainage: float) -> tuple[float, float]:
    for a, b in zip(coords, coords[1:]):
        if a["chainage_m"] <= chainage <= b["chainage_m"]:
            u = (chainage - a["chainage_m"]) / (b["chainage_m"] - a["chainage_m"])
            return (a["lon"] + u * (b["lon"] - a["lon"]), a["lat"] + u * (b["lat"] - a["lat"]))
    raise AssertionError(f"chainage {chainage} outside the line's coordinates")


def check_geojson(line_yaml: Path, alerts: list, geojson: list, final_alerts: list[dict]) -> int:
    """One GeoJSON message per alert event: the standing alerts after it, placed by the line's
    coordinates; the last equals the final alerts.jsonl. Returns the count."""
    coords = yaml.safe_load(line_yaml.read_text())["coordinates"]
    assert geojson, "no GeoJSON recorded"
    names = {g[0] for g in geojson}
    assert names == {"foxglove_msgs/msg/GeoJSON"}, names
    # the schema is foxglove_msgs' own: a single string field named geojson
    fields = get_types_from_msg(geojson[0][1], "foxglove_msgs/msg/GeoJSON")
    assert fields["foxglove_msgs/msg/GeoJSON"][1] == [("geojson", (1, ("string", 0)))]
    assert len(geojson) == len(alerts), "one GeoJSON message per alert event"
    standing: dict[str, object] = {}
    for (_, _, t_alert, a), (_, _, t_geo, g) in zip(alerts, geojson):
        if a.level == 0:
            standing.pop(a.alert_id, None)
        else:
            standing[a.alert_id] = a
        doc = json.loads(g.geojson)
        assert doc["type"] == "FeatureCollection"
        assert doc["properties"]["event_alert_id"] == a.alert_id
        assert doc["properties"]["event_level"] == LEVELS[a.level]
        assert t_geo == t_alert
        ids = [f["id"] for f in doc["features"]]
        assert sorted(ids) == sorted(standing), (ids, list(standing))
        for feat in doc["features"]:
            s = standing[feat["id"]]
            props = feat["properties"]
            assert (props["section_id"], props["rail"], props["level"]) == (
                s.section_id, s.rail, LEVELS[s.level])
            assert math.isclose(props["dominant_frequency_hz"], s.dominant_frequency_hz)
            geom = feat["geometry"]
            assert geom["type"] == "LineString"
            pts = geom["coordinates"]
            lo, hi = sorted((s.chainage_start_m, s.chainage_end_m))
            for got, want in ((pts[0], _position(coords, lo)), (pts[-1], _position(coords, hi))):
                assert math.isclose(got[0], want[0], abs_tol=1e-9), (got, want)
                assert math.isclose(got[1], want[1], abs_tol=1e-9), (got, want)
            # the path goes through every coordinate point inside the span, in order
            inner = [(c["lon"], c["lat"]) for c in coords if lo < c["chainage_m"] < hi]
            assert [tuple(p) for p in pts[1:-1]] == inner
    last = {f["id"]: f["properties"]["level"] for f in json.loads(geojson[-1][3].geojson)["features"]}
    final = {a["alert_id"]: a["level"] for a in final_alerts if a["level"] not in (0, "none")}
    final = {k: LEVELS[v] if isinstance(v, int) else v for k, v in final.items()}
    assert last == final
    return len(geojson)


@pytest.fixture(scope="module")
def demo_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("foxglove_demo")
    proc = subprocess.run(
        [str(nodekit.binaries()["corrmon"]), "replay", str(nodekit.DEMO_BAG),
         "--line", str(nodekit.DEMO_LINE), "--out", str(out)],
        cwd=nodekit.REPO, capture_output=True, text=True, timeout=600, env=nodekit.ENV,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    return out


def test_replay_records_plot_ready_spectra_and_geojson_alerts(demo_run):
    got = read_topics([demo_run / "run.mcap"], {SPECTRA, PLOT, ALERTS, GEOJSON})
    n_plots = check_spectrum_plots(got[SPECTRA], got[PLOT])
    final = nodekit.jsonl(demo_run / "alerts.jsonl")
    assert any(a.level == 0 for *_, a in got[ALERTS]), "the demo has a withdrawal"
    n_geo = check_geojson(nodekit.DEMO_LINE, got[ALERTS], got[GEOJSON], final)
    print(f"\n{n_plots} spectrum plots, {n_geo} GeoJSON states")


def test_a_line_without_coordinates_gives_plots_but_no_geojson(tmp_path):
    doc = yaml.safe_load(nodekit.DEMO_LINE.read_text())
    del doc["coordinates"]
    line = tmp_path / "line.yaml"
    line.write_text(yaml.safe_dump(doc))
    out = tmp_path / "out"
    proc = subprocess.run(
        [str(nodekit.binaries()["corrmon"]), "replay", str(nodekit.DEMO_BAG),
         "--line", str(line), "--modes", "off", "--out", str(out)],
        cwd=nodekit.REPO, capture_output=True, text=True, timeout=600, env=nodekit.ENV,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    with open(out / "run.mcap", "rb") as fh:
        topics = {c.topic for c in make_reader(fh).get_summary().channels.values()}
    assert PLOT in topics and ALERTS in topics
    assert GEOJSON not in topics
