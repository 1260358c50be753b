"""The committed proofs/*.md must equal a fresh run of the generator."""

from __future__ import annotations

import difflib
from pathlib import Path

from hsea_analysis.ledger import proofs
from hsea_analysis.symbolic import paper_eqs as pe

COMMITTED = Path(__file__).resolve().parents[1] / "proofs"


def test_transcripts_match_committed(tmp_path):
    paths = proofs.write_transcripts(tmp_path)
    assert {p.name for p in paths} == set(proofs.transcripts())
    for p in paths:
        committed = COMMITTED / p.name
        assert committed.exists(), f"{committed} missing: run python -m hsea_analysis.ledger.proofs"
        new, old = p.read_text(encoding="utf-8"), committed.read_text(encoding="utf-8")
        if new != old:
            diff = "".join(difflib.unified_diff(old.splitlines(True), new.splitlines(True),
                                                str(committed), "regenerated", n=1))
            raise AssertionError(f"{p.name} is stale; run python -m hsea_analysis.ledger.proofs\n{diff}")


def test_no_stray_transcripts():
    expected = set(proofs.transcripts())
    present = {p.name for p in COMMITTED.glob("*.md")}
    assert present <= expected | {"README.md"}, present - expected


def test_transcript_changes_with_a_transcription(monkeypatch):
    gen = proofs._TRANSCRIPTS["hydraulics.md"]
    before = gen()
    monkeypatch.setattr(pe, "eq4_beta", -pe.eq4_beta)
    after = gen()
    assert before != after
    assert "(4) confirmed." in after and "(4) confirmed." not in before


def test_main_writes(tmp_path, capsys):
    assert proofs.main([str(tmp_path)]) == 0
    assert (tmp_path / "impedance_loop.md").read_text().startswith("<!-- generated")
    assert proofs.main(["a", "b"]) == 2
