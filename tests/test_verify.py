"""`navservo verify` runs every claim and they hold (a smaller sample than the CLI default)."""

import pytest

from navservo.derive import verify


@pytest.mark.slow
def test_every_claim_holds(capsys):
    assert verify.run(points=400, seed=1)
    out = capsys.readouterr().out
    assert out.count("[PASS]") == len(verify.claims(400, 1)) == 14 and "[FAIL]" not in out


@pytest.mark.slow
def test_a_false_claim_fails(capsys, monkeypatch):
    monkeypatch.setattr(verify, "claim_facts_b", lambda: (False, "forced"))
    assert not verify.run(points=100, seed=1)
    assert "[FAIL] 2." in capsys.readouterr().out


def test_the_held_command_claim_fails_for_a_torque_that_raises_the_energy_without_braking(monkeypatch):
    """Claim 9 passes only if every second-order frame whose energy rose is a brake to rest: a servo
    whose torque pushes on along the velocity must fail it, and its detail must say so."""
    import navservo as nv

    step = nv.ImageServo.step

    def pushing(self, z, t, qdot=None):
        u = step(self, z, t, qdot)
        return u if qdot is None else u + 15 * qdot

    monkeypatch.setattr(nv.ImageServo, "step", pushing)
    ok, detail = verify.claim_discrete_time(400, 1)
    assert not ok and "0 of them other than a brake" not in detail, detail


def test_the_unicycle_claim_fails_for_a_field_that_slides(monkeypatch):
    """Claim 11 must catch a derivation whose base moves sideways: the fixed camera's field with the x and y
    rates of its v column swapped (the base would run along its x axis)."""
    import sympy as sp

    from navservo.derive import model as M

    derived = M.unicycle_field

    def sliding(camera, *args, **kw):
        B = derived(camera, *args, **kw)
        return sp.Matrix([[B[0, 0], B[0, 1]], [B[2, 0], B[1, 1]], [B[1, 0], B[2, 1]]]) if camera == "fixed" else B

    monkeypatch.setattr(M, "unicycle_field", sliding)
    assert not verify.claim_unicycle()[0]


def test_each_claim_s_title_is_on_stderr_while_it_runs(capsys, monkeypatch):
    """Before: a minute with nothing new on screen (claim 5 alone 30 s)."""
    seen = []

    def check(title):
        def run():
            seen.append(capsys.readouterr())           # what stdout and stderr hold while the claim runs
            return True, "checked"
        return run

    monkeypatch.setattr(verify, "claims", lambda points, seed: [(t, check(t)) for t in ("1. one", "2. two")])
    assert verify.run(progress=True)
    assert [err for _, err in seen] == ["verify: 1. one ...\n", "verify: 2. two ...\n"]
    assert seen[1].out.startswith("[PASS] 1. one\n       checked (")              # the result, then the next
    assert verify.run() and capsys.readouterr().err == ""          # progress=None: silent into a capture


def test_the_sphere_claim_fails_for_a_model_that_does_not_invert(monkeypatch):
    """Claim 12 must catch a change of coordinates that is not one: mu's h read as beta / alpha squared, whose
    inverse (still beta = alpha h) then misses the pose."""
    from navservo.derive import se3

    derived = se3._coordinates

    def squashed(*args, **kw):
        mu = derived(*args, **kw)
        return mu[:2] + [mu[2] ** 2] + mu[3:]

    monkeypatch.setattr(se3, "_coordinates", squashed)
    ok, detail = verify.claim_se3_diffeomorphism(40, 0)
    assert not ok, detail


def test_the_se3_law_claim_fails_for_a_law_that_climbs(monkeypatch):
    """Claim 13 compares the generated law's model rate with the derivation's descent: a descent of the wrong
    sign must fail it."""
    from navservo.derive import se3

    derived = se3.model_descent
    monkeypatch.setattr(se3, "model_descent", lambda *a, **k: [-m for m in derived(*a, **k)])
    assert not verify.claim_se3_law(40, 0)[0]


def test_the_se3_energy_claim_fails_for_a_law_that_pumps_energy(monkeypatch):
    """Claim 14's symbolic part reads the derivation's model acceleration: a damping of the wrong sign must fail."""
    from navservo.derive import se3

    derived = se3.model_rate_descent
    monkeypatch.setattr(se3, "model_rate_descent", lambda mu=se3.MU, rate=se3.MU_RATE, *a, **k: derived(
        mu, [-r for r in rate], *a, **k))
    assert not verify.claim_se3_energy(16, 0)[0]


def test_the_se3_energy_claim_fails_for_a_command_without_its_curvature(monkeypatch):
    """Claim 14 moves the plant under the derivation's tau: a chain rule that drops the second-order terms (the
    K' mu' of tau = K mu'' + K' mu') must fail it."""
    from navservo.derive import se3

    derived = se3.second_derivatives
    monkeypatch.setattr(se3, "second_derivatives", lambda outputs, variables, rates, accelerations, prefix: derived(
        outputs, variables, [0 * r for r in rates], accelerations, prefix))
    assert not verify.claim_se3_energy(16, 0)[0]
