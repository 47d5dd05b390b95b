"""Perturbed blind cases (blind_sweep.py) that once failed, kept as regression tests: each is
generated afresh from its seed by the independent generator (blindgen.py) and judged by the
acceptance checks of test_blind.py.

- 402 (harder): the accelerating tangent section T2 showed humps of the gear-mesh smear
  (27.2 mm, 572-632 Hz in time) as frequency-fixed peaks on both clean rails (alerts); now
  recognised as the smear (spectra::smear_hump).
- 210 (harder): a 26.6 mm corrugation, 2 % from the gear-mesh wavelength, must still be found
  on the low rail (an intermediate version of that fix explained it away as the smear).
- 949 and 958 (harder): on the wayside rail sensor of C350 the corrugation (174.5 and 235.1
  mm) came out 3.8 and 3.1 % long: the distance spectrum's 8 m segments resolved the ripple
  of the wheelbase's array factor; rail sensors now use segments no longer than the bogie
  wheelbase (spectra::rail_segment_cap_m).
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

import blind_sweep

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def binary():
    subprocess.run(
        ["cargo", "build", "--release", "--quiet", "--bin", "corrmon"], cwd=REPO, check=True
    )
    return REPO / "target" / "release" / "corrmon"


@pytest.mark.parametrize("seed", [402, 210, 949, 958])
def test_perturbed_blind_case(seed, binary):
    case, hidden, bad = blind_sweep.run_case(seed, binary)
    assert not bad, f"seed {seed} ({case}, hidden {hidden}):\n" + "\n".join(bad)
