"""FE mode matching in the README's main job: `corrmon replay bags/demo.mcap` (run by
tests/all.sh with `--mesh coarse` and a fresh cache; its output directory is
$CORRMON_DEMO_OUT).

Independent of corrmon's judge code, this re-derives from the written files what the matching
rule of issue 3 says must happen: a record's dominant peak (its frequency in Hz; for a
wavelength-fixed peak that is v/λ, checked here against speed_mps and wavelength_mm) matches the
nearest unstable mode of its section that is mainly on the record's rail (kinetic-energy share
on that rail at least 0.01 and at least 0.9 times that on the other rail), within ±10 % (the
default tolerance of config/judge). The mode tables are
DIR/modes.json (contract §5 shape). The hidden truth of bags/demo_scenario.yaml puts a 45 mm
corrugation on the inner rail of the R 350 curve S02 (≈ 420 Hz at 68 km/h) and no saturated
creep on the tangent coasting sections S01 and S05.
"""

import json
import math
import os
from pathlib import Path

import pytest

TOL = 0.10


@pytest.fixture(scope="module")
def demo():
    out = os.environ.get("CORRMON_DEMO_OUT")
    if not out:
        pytest.skip("CORRMON_DEMO_OUT is not set (tests/all.sh sets it after the demo replay)")
    out = Path(out)
    records = [json.loads(l) for l in (out / "sections.jsonl").read_text().splitlines() if l]
    alerts = [json.loads(l) for l in (out / "alerts.jsonl").read_text().splitlines() if l]
    modes = json.loads((out / "modes.json").read_text())
    tables = {s["section_id"]: s for s in modes["sections"]}
    return records, alerts, tables


def other_rail(rail):
    return {"inner": "outer", "outer": "inner", "left": "right", "right": "left"}[rail]


def expected_match(record, table):
    """The mode the matching rule selects for this record, or None."""
    if not record["peaks"]:
        return None
    peak = record["peaks"][0]
    f = peak["frequency_hz"]
    best = None
    for m in table["modes"]:
        if not m["unstable"]:
            continue
        p = m["participation"]
        share, other = p.get(record["rail"], 0.0), p.get(other_rail(record["rail"]), 0.0)
        if not (share >= 0.01 and share >= 0.9 * other):
            continue
        rel = abs(m["frequency_hz"] - f) / f
        if rel <= TOL and (best is None or rel < best[0]):
            best = (rel, m)
    return best[1] if best else None


def test_mode_tables_have_the_contract_shape(demo):
    _, _, tables = demo
    assert set(tables) == {"S01", "S02", "S03", "S04", "S05"}
    for sid, t in tables.items():
        assert t.get("error") in (None, ""), f"{sid}: {t.get('error')}"
        freqs = [m["frequency_hz"] for m in t["modes"]]
        assert freqs == sorted(freqs), f"{sid}: modes not sorted by frequency"
        assert t["modes"], f"{sid}: empty mode table"
        for m in t["modes"]:
            s = sum(m["participation"].values())
            assert abs(s - 1.0) < 1e-6, f"{sid} {m['frequency_hz']:.1f} Hz: participation sums to {s}"
            # Unstable means ζ < −1e-5 (README, corrmon modes); |ζ| ~1e-14 is round-off.
            assert m["unstable"] == (m["damping_ratio"] < -1e-5), f"{sid}: unstable flag vs ζ"


def test_no_unstable_mode_without_saturated_creep(demo):
    # Tangent, coasting: no saturated creep, so no friction coupling; a passive damped
    # structure cannot have negative damping.
    _, _, tables = demo
    for sid in ("S01", "S05"):
        assert tables[sid]["saturated"] == [], f"{sid}: saturated {tables[sid]['saturated']}"
        bad = [m for m in tables[sid]["modes"] if m["unstable"]]
        assert not bad, f"{sid}: unstable modes without friction coupling: {bad[:3]}"


def test_every_record_matches_exactly_what_the_rule_selects(demo):
    records, _, tables = demo
    for r in records:
        want = expected_match(r, tables[r["section_id"]])
        got = r["matched_mode"]
        where = f"{r['section_id']} {r['rail']} {r['sensor_id']}"
        if want is None:
            assert got is None, f"{where}: matched {got} but the rule selects none"
            continue
        assert got is not None, f"{where}: the rule selects {want['frequency_hz']:.1f} Hz, none matched"
        assert math.isclose(got["frequency_hz"], want["frequency_hz"], rel_tol=1e-9), where
        assert math.isclose(got["damping_ratio"], want["damping_ratio"], rel_tol=1e-9), where
        peak = r["peaks"][0]
        if peak["kind"] == "wavelength_fixed":
            f_pass = r["speed_mps"] / (peak["wavelength_mm"] / 1000.0)
            assert math.isclose(peak["frequency_hz"], f_pass, rel_tol=0.02), (
                f"{where}: peak {peak['frequency_hz']:.1f} Hz vs v/λ {f_pass:.1f} Hz"
            )


def test_the_corrugated_low_rail_of_the_tight_curve_is_matched(demo):
    records, alerts, _ = demo
    s02 = [r for r in records if r["section_id"] == "S02" and r["rail"] == "inner"]
    assert s02, "no S02 inner-rail records"
    for r in s02:
        peak = r["peaks"][0]
        assert abs(peak["wavelength_mm"] - 45.0) < 2.0, f"{r['sensor_id']}: {peak}"
        mm = r["matched_mode"]
        assert mm is not None, f"{r['sensor_id']}: no matched mode"
        assert mm["damping_ratio"] < 0
        assert abs(mm["frequency_hz"] - peak["frequency_hz"]) <= TOL * peak["frequency_hz"]
    alert = [a for a in alerts if a["section_id"] == "S02" and a["rail"] == "inner"]
    assert len(alert) == 1, alert
    a = alert[0]
    f = a["matched_mode_frequency_hz"]
    assert any(math.isclose(f, r["matched_mode"]["frequency_hz"]) for r in s02)
    assert f"unstable mode {f:.1f} Hz" in a["summary"], a["summary"]
    # Alerts without a matched mode carry NaN (contract §1), which JSON writes as null.
    for other in alerts:
        if other is not a and other["matched_mode_frequency_hz"] is not None:
            assert other["matched_mode_damping_ratio"] < 0
