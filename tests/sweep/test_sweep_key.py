"""A sweep's run keys depend on the blocks its scenario runs, not on the whole components package."""
from __future__ import annotations

from pathlib import Path

import components.provenance as provenance
from orchestration.sweep.key import code_hash

PROJECT = Path(__file__).resolve().parents[2]
AUV = PROJECT / "scenarios" / "auv" / "case1_ic1.toml"
HELIDECK = PROJECT / "scenarios" / "helideck" / "ss2.toml"


def test_an_edit_to_one_seeds_blocks_changes_only_the_keys_of_its_scenarios(monkeypatch):
    real = provenance.block_source_hash
    before = code_hash(AUV), code_hash(HELIDECK)

    def edited(module, *args, **kwargs):   # as if every helideck module had been edited
        h = real(module, *args, **kwargs)
        return ("edited" + h) if module.startswith("components.helideck.") else h

    monkeypatch.setattr(provenance, "block_source_hash", edited)
    after = code_hash(AUV), code_hash(HELIDECK)
    assert after[0] == before[0] and after[1] != before[1]


def test_without_a_scenario_it_is_the_whole_package_for_the_runner_handshake():
    from components import source_hash

    assert code_hash() == source_hash() != code_hash(AUV)
