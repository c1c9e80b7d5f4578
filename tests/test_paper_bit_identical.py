"""Every paper scenario gives bit-identical results across changes to the core.

``tests/data/paper_golden.json`` holds SHA-256 fingerprints of every log column and of the
summary of each paper scenario (and of the literal / no-compensation variants of Tables 1-2),
recorded before the beyond-the-paper pipeline (allocation, fault estimation, guidance) was
added. The paper's form ("paper" allocation, no estimation, the reference model of Eq. 9) must
reproduce them to the last bit.
"""

from __future__ import annotations

import json

import pytest

from golden import GOLDEN, fingerprint, golden_scenarios

_GOLDEN = json.loads(GOLDEN.read_text())
_SCENARIOS = golden_scenarios()


def test_golden_covers_every_paper_scenario():
    assert set(_GOLDEN) == set(_SCENARIOS)


@pytest.mark.parametrize("name", sorted(_SCENARIOS))
def test_paper_scenario_bit_identical(name):
    got = fingerprint(_SCENARIOS[name])
    want = _GOLDEN[name]
    changed = sorted(k for k in want if got.get(k) != want[k])
    assert not changed, f"{name}: changed {changed}"
