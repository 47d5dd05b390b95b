"""Sweep of perturbed blind cases (not part of CI: about 10 s per case).

For each seed it takes one of blindgen's cases, draws the hidden defects afresh (corrugation
wavelength 25-250 mm and amplitude 8-30 um, frequency-fixed vibrations 120-900 Hz at
2.5-6 m/s^2), generates the bag, runs `corrmon replay` (release binary, `--modes off`) and
applies the acceptance checks of test_blind.py to the result. Usage, from the repository root
after `cargo build --release`:

    .venv/bin/python tests/python/blind_sweep.py [N_CASES] [FIRST_SEED]
"""

from __future__ import annotations

import json
import os
import random
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import blindgen  # noqa: E402
import test_blind  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
CHECKS = [
    "test_replay_exits_zero",
    "test_hidden_defects_are_top3_peaks_with_a_level",
    "test_no_alert_on_a_clean_rail",
    "test_records_are_incomplete_exactly_where_samples_were_lost",
]


def perturbed(seed: int):
    rnd = random.Random(seed)
    case = rnd.choice(sorted(blindgen.CASES))
    sc = blindgen.CASES[case](seed)
    for c in sc.corrugations:
        c.wavelength_mm = round(rnd.uniform(25.0, 250.0), 1)
        c.amplitude_um = round(rnd.uniform(8.0, 30.0), 1)
    for f in sc.frequency_fixed:
        f.frequency_hz = round(rnd.uniform(120.0, 900.0), 1)
        f.amplitude_mps2 = round(rnd.uniform(2.5, 6.0), 2)
    return case, sc


def run_case(seed: int, binary: Path) -> tuple[str, list, list[str]]:
    """Generates the perturbed case of `seed`, replays it with `binary` and applies the checks:
    (case name, hidden defects, failed checks with their messages)."""
    case, sc = perturbed(seed)
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        truth = blindgen.generate(sc, work)
        out = work / "out"
        proc = subprocess.run(
            [str(binary), "replay", truth["bag"], "--line", truth["line"]]
            + ["--out", str(out), "--modes", "off", "--quiet"],
            capture_output=True,
            text=True,
        )

        def records(name):
            p = out / name
            return [json.loads(x) for x in p.read_text().splitlines() if x] if p.is_file() else []

        run = {
            "case": case,
            "truth": truth,
            "rc": proc.returncode,
            "stderr": proc.stderr,
            "sections": records("sections.jsonl"),
            "alerts": records("alerts.jsonl"),
        }
        bad = []
        for name in CHECKS:
            try:
                getattr(test_blind, name)(run)
            except AssertionError as e:
                bad.append(f"{name}: {str(e)[:800]}")
    hidden = [(c.section, c.rail, f"{c.wavelength_mm} mm", f"{c.amplitude_um} um") for c in sc.corrugations]
    hidden += [(f.section, f.rail, f"{f.frequency_hz} Hz", f"{f.amplitude_mps2} m/s2") for f in sc.frequency_fixed]
    return case, hidden, bad


def main() -> int:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 24
    first = int(sys.argv[2]) if len(sys.argv) > 2 else 200
    binary = Path(os.environ.get("CORRMON_BIN", REPO / "target" / "release" / "corrmon"))
    failed = 0
    for seed in range(first, first + n):
        case, hidden, bad = run_case(seed, binary)
        print(f"seed {seed} {case}: {hidden}: {'FAIL' if bad else 'ok'}", flush=True)
        for b in bad:
            print("    " + b, flush=True)
        failed += bool(bad)
    print(f"{n - failed}/{n} cases pass")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
