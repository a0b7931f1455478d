"""`navservo verify` runs every claim and they hold (a smaller sample than the CLI default)."""

from navservo.derive import verify


def test_every_claim_holds(capsys):
    assert verify.run(points=400, seed=1)
    out = capsys.readouterr().out
    assert out.count("[PASS]") == len(verify.claims(400, 1)) == 10 and "[FAIL]" not in out


def test_a_false_claim_fails(capsys, monkeypatch):
    monkeypatch.setattr(verify, "claim_facts_b", lambda: (False, "forced"))
    assert not verify.run(points=100, seed=1)
    assert "[FAIL] 2." in capsys.readouterr().out
