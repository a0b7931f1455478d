"""The comparison with classical IBVS and PBVS: nominal guarantees, the straight-line argument,
wrong models, determinism, the CSV contract and `navservo compare`."""

import csv
import subprocess
import sys

import numpy as np
import pytest

import navservo as nv
from conftest import visible_states
from navservo import compare as C
from navservo import config

PROMISED = ["controller", "plant", "perturbation", "n", "success_rate", "left_view_rate", "stall_rate",
            "median_time", "p95_time", "median_path_length"]


@pytest.fixture(scope="module")
def nominal(ctrl):
    """The paper's law (ctrl) and IBVS, nominally, within the pilot's 3000 s: the guarantees are about
    reaching the goal, not how soon (the paper's law takes over 50 times IBVS's median from some starts)."""
    return C.compare(ctrl, 2000, seed=1, laws=["nf", "ibvs-current"], perturbations=["none"], progress=False,
                     time_limit=C.BASE.t_max)


@pytest.mark.parametrize("plant", ["first-order", "second-order"])
def test_navigation_function_converges_from_all_nominal_starts(nominal, plant):
    """Theory: every start in V (second order: within the energy bound) reaches the goal."""
    row = nominal.row(("nf", plant, "none"))
    assert row["n"] == 2000
    assert row["success_rate"] >= 0.999, nominal.reasons(("nf", plant, "none"))
    assert row["left_view_rate"] == 0


def test_second_order_starts_respect_the_energy_bound(ctrl, nominal):
    s = nominal.starts["second-order"]
    assert np.all(0.5 * np.sum(s[:, 3:6] ** 2, axis=1) < ctrl.one_minus_phi(s[:, :3]))
    assert np.all(np.any(s[:, 3:6] != 0, axis=1))


def test_current_L_ibvs_first_order_converges_from_all_of_V(nominal):
    """z' = L u = -(z - z*): z runs straight to z*, and I is convex, so it never leaves V."""
    row = nominal.row(("ibvs-current", "first-order", "none"))
    assert row["success_rate"] == 1.0 and row["left_view_rate"] == 0


def test_current_L_ibvs_moves_the_image_on_a_straight_line(ctrl, nominal):
    loop = C.make_loop(ctrl, "ibvs-current")
    zstar = ctrl.goal_image
    for x0 in nominal.starts["first-order"][:20]:
        tr = loop.trajectory(x0)
        assert tr.reason == "converged"
        t, z = tr.t, nv.sense(ctrl.camera, ctrl.edge, tr.q)
        d = (z[0] - zstar) / np.linalg.norm(z[0] - zstar)
        off_line = (z - zstar) - np.outer((z - zstar) @ d, d)
        assert np.max(np.linalg.norm(off_line, axis=1)) < 1e-6 * np.linalg.norm(z[0] - zstar)
        # and along it at the rate exp(-t) of u = -L^-1 (z - z*)
        np.testing.assert_allclose((z - zstar) @ d, np.exp(-t) * np.linalg.norm(z[0] - zstar), rtol=1e-5, atol=1e-9)


@pytest.mark.parametrize("name", ["focal +30%", "focal -10%", "spacing +10%"])
def test_a_wrong_model_keeps_the_image_goal_and_phi(ctrl, visible_set, name):
    """The model's goal pose differs from the true one, but phi of the estimated pose is the
    true phi: the navigation function is a function of the image alone."""
    pert = C.PERTURBATIONS[name]
    camera, edge = pert.model(ctrl.camera, ctrl.edge)
    assert camera.image_edge == pytest.approx(ctrl.camera.image_edge, rel=1e-15)
    loop = C.make_loop(ctrl, "nf", perturbation=name)
    assert np.linalg.norm(loop.qstar - ctrl.goal) > 1e-2
    believed = nv.EdgeController(camera, edge, loop.qstar, k=ctrl.k)
    q_hat = nv.pose_from_image(camera, edge, nv.sense(ctrl.camera, ctrl.edge, visible_set))
    np.testing.assert_allclose(believed.phi(q_hat), ctrl.phi(visible_set), rtol=1e-9, atol=1e-12)


@pytest.fixture(scope="module")
def visible_set(ctrl):
    return visible_states(ctrl, 300, seed=5)


@pytest.mark.slow
def test_results_are_deterministic_for_a_seed(ctrl):
    kw = dict(perturbations=["none", "noise 0.001", "delay 1 frame"], progress=False)
    a, b = C.compare(ctrl, 24, seed=3, **kw), C.compare(ctrl, 24, seed=3, workers=1, **kw)
    c = C.compare(ctrl, 24, seed=4, **kw)
    assert a.outcomes.keys() == b.outcomes.keys()
    for key in a.outcomes:
        np.testing.assert_array_equal(a.outcomes[key], b.outcomes[key])
    assert not np.array_equal(a.starts["first-order"], c.starts["first-order"])


def test_a_filtered_row_in_continuous_time_is_its_laws_row_computed_once(ctrl):
    """In continuous time every law acts on the exact image's c^-1, so compare runs a ``<law>-ekf`` row once
    with its law's; under sampled control the filter changes the run and the row is its own."""
    kw = dict(laws=["nf", "nf-ekf", "ibvs-mean-ekf"], perturbations=["focal +30%", "noise 0.003"],
              progress=False, time_limit=60.0)
    cmp = C.compare(ctrl, 4, seed=2, **kw)
    for plant in C.SERVO_PLANTS:
        x0 = cmp.starts[plant]
        for law in kw["laws"]:
            for pert in kw["perturbations"]:
                own = C.make_loop(ctrl, law, plant, pert, cmp.limits[plant]).run(x0)   # the row's own loop
                np.testing.assert_array_equal(cmp.outcomes[(law, plant, pert)], own)
        assert not np.array_equal(cmp.outcomes[("nf-ekf", plant, "noise 0.003")],
                                  cmp.outcomes[("nf", plant, "noise 0.003")])
    cmp.outcomes[("nf-ekf", "first-order", "focal +30%")][0, 0] = -1          # rows are copies, not one array
    assert cmp.outcomes[("nf", "first-order", "focal +30%")][0, 0] != -1


def test_noise_changes_the_run_and_its_seed_matters(ctrl):
    x0 = C.compare(ctrl, 1, seed=0, laws=["nf"], plants=["first-order"], perturbations=["none"],
                   progress=False).starts["first-order"][0]
    clean = C.make_loop(ctrl, "ibvs-desired", perturbation="30 Hz").trajectory(x0)
    noisy = C.make_loop(ctrl, "ibvs-desired", perturbation="noise 0.001")
    a, b = noisy.trajectory(x0), noisy.trajectory(np.append(x0[:6], x0[6] + 1))
    assert not np.array_equal(clean.q, a.q) and not np.array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.q, noisy.trajectory(x0).q)


def test_csv_has_the_promised_columns(ctrl, tmp_path):
    result = C.compare(ctrl, 10, seed=0, perturbations=["none", "focal -30%"], progress=False)
    paths = C.write_tables(ctrl, result, tmp_path)
    with open(paths[0]) as f:
        rows = list(csv.DictReader(f))
    header = list(rows[0])
    assert header[:4] == PROMISED[:4] and set(PROMISED) <= set(header)
    assert {(r["controller"], r["plant"], r["perturbation"]) for r in rows} == set(result.outcomes)
    assert {r["plant"] for r in rows} == {"first-order", "second-order"}
    assert all(r["n"] == "10" for r in rows)
    assert "| nf | first-order | none | 10 |" in paths[1].read_text()


def test_bad_inputs_are_named(ctrl):
    with pytest.raises(ValueError, match="law"):
        C.make_loop(ctrl, "ibvs-fancy")
    with pytest.raises(ValueError, match="perturbation"):
        C.make_loop(ctrl, "nf", perturbation="focal +50%")
    with pytest.raises(ValueError, match="plant"):
        C.make_loop(ctrl, "nf", plant="third-order")
    with pytest.raises(ValueError, match="n: must be at least 1"):
        C.compare(ctrl, 0)
    with pytest.raises(ValueError, match="controller"):
        C.make_loop("nf", "nf")


@pytest.mark.slow
def test_compare_command_writes_table_and_figures(tmp_path):
    run = subprocess.run([sys.executable, "-m", "navservo.cli", "compare", "--n", "40", "--out", str(tmp_path),
                          "--quiet"], capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr
    assert "| nf | first-order | none | 40 |" in run.stdout
    for name in ("comparison.csv", "comparison.md", "success.png"):
        assert (tmp_path / name).stat().st_size > 500, name
    with open(tmp_path / "comparison.csv") as f:
        rows = list(csv.DictReader(f))
    planar = [law for law in C.VARIANTS if C.drives(law, "first-order")]
    perts = [p for p in C.PERTURBATIONS.values() if p.applies("first-order")]
    assert len(rows) == len(planar) * 2 * len(perts) and len(perts) == len(C.PERTURBATIONS) - 2
    if "example:" in run.stdout:
        assert (tmp_path / "example.png").stat().st_size > 5_000


def test_interaction_matrix_is_dz_dq(ctrl, visible_set):
    """The generated L of IBVS against central differences of the generated sensor."""
    from navservo._compiled import Compiled

    z, L = Compiled("navservo_interaction")(visible_set, ctrl.compiled.geometry)
    np.testing.assert_allclose(z, nv.sense(ctrl.camera, ctrl.edge, visible_set), rtol=1e-14, atol=1e-15)
    h = 1e-6
    for j in range(3):
        step = np.zeros(3)
        step[j] = h
        fd = (nv.sense(ctrl.camera, ctrl.edge, visible_set + step)
              - nv.sense(ctrl.camera, ctrl.edge, visible_set - step)) / (2 * h)
        ok = np.all(np.isfinite(fd), axis=1)
        np.testing.assert_allclose(L.reshape(-1, 3, 3)[ok, :, j], fd[ok], rtol=1e-5, atol=1e-7)


def _with(loop, **options):
    """The loop with some of its compiled options changed (each in the struct that has it)."""
    parts = {part: dict(getattr(loop, part)) for part in ("servo", "limits", "loop")}
    for name, value in options.items():
        (part,) = [p for p in parts.values() if name in p]
        part[name] = value
    return C.Loop(**{**vars(loop), **parts})


@pytest.mark.parametrize("perturbation", ["none", "30 Hz"])
def test_every_failure_is_detected(ctrl, perturbation):
    x0 = np.array([0.2, 0.5, 3.5, 0.0, 0.0, 0.0, 7.0])
    loop = C.make_loop(ctrl, "pbvs", perturbation=perturbation)
    assert loop.trajectory(x0).reason == "converged"
    assert _with(loop, gain=0.0).trajectory(x0).reason == "stalled"
    assert _with(loop, gain=-1.0).trajectory(x0).reason == "left view"
    end = _with(loop, t_max=0.5).trajectory(x0)
    assert end.reason == "time limit" and end.t[-1] == pytest.approx(0.5, abs=1 / 30)
    assert end.final_error > C.SETTINGS["tol"]


def test_a_singular_mean_interaction_matrix_is_reported(ctrl):
    result = C.compare(ctrl, 2000, seed=0, laws=["ibvs-mean"], plants=["first-order"], perturbations=["none"],
                       progress=False)
    why = result.reasons(("ibvs-mean", "first-order", "none"))
    singular = np.flatnonzero(why == "singular")
    assert len(singular) > 0
    # at the end the mean matrix (L(q) + L*)/2 is numerically singular
    from navservo._compiled import Compiled

    L = Compiled("navservo_interaction")
    res = result.outcomes[("ibvs-mean", "first-order", "none")]
    q_end = res[singular, C.RESULTS.index("x0"):C.RESULTS.index("x0") + 3]
    _, Lq = L(q_end, ctrl.compiled.geometry)
    _, Ls = L(ctrl.goal[None, :], ctrl.compiled.geometry)
    M = 0.5 * (Lq.reshape(-1, 3, 3) + Ls.reshape(3, 3))
    assert np.all(np.linalg.cond(M) > 1e6)


def test_a_filter_over_frames_beats_a_single_frame_under_noise(ctrl):
    """At sigma = 0.01 theta is barely observable in one frame (README); the Kalman filter over frames
    with the known input recovers it: the -ekf rows succeed far more often than their single-frame law,
    reaching the tolerance at all (the first frame within it, 3000 s) by 30 % of 60 starts, and settled
    within the comparison's limits by 20 % (nf: a single frame's wandering error touches it more often
    than it stays)."""
    laws = ["nf", "nf-ekf", "pbvs", "pbvs-ekf"]
    for limits, margin in (({"time_limit": C.BASE.t_max, "settle": 0.0}, 18), ({}, 12)):
        result = C.compare(C.default_controller(), 60, seed=1, laws=laws, plants=["first-order"],
                           perturbations=["noise 0.01"], progress=False, **limits)
        wins = {key[0]: int(np.sum(result.reasons(key) == "converged")) for key in result.outcomes}
        assert wins["nf-ekf"] >= wins["nf"] + margin and wins["pbvs-ekf"] >= wins["pbvs"] + margin, (limits, wins)


def test_delay_is_compensated_by_the_commands_sent(ctrl):
    """With an exact model and no noise, a frame d periods old brought to the present by the model
    plant and the commands since gives the same pose as a frame taken now: the delayed loop's
    trajectory is the undelayed one's, shifted by nothing but the first d held-still frames."""
    x0 = C.compare(ctrl, 1, seed=2, laws=["nf"], plants=["first-order"], perturbations=["none"],
                   progress=False).starts["first-order"][0]
    now = C.make_loop(ctrl, "pbvs", perturbation="30 Hz").trajectory(x0)
    late = C.make_loop(ctrl, "pbvs", perturbation="delay 2 frames").trajectory(x0)
    assert now.reason == late.reason == "converged"
    # the delayed loop holds u = 0 for its first two frames, then acts on the present pose
    np.testing.assert_allclose(late.q[2], now.q[0], atol=1e-12)
    np.testing.assert_allclose(late.q[3:40], now.q[1:38], rtol=1e-9, atol=1e-12)


def test_polygon_comparison_counts_starts_the_goal_edge_cannot_see(tmp_path):
    """compare-polygon: the hybrid servo converges from every start with some edge in view; a law on
    the goal edge alone fails exactly where that edge is out of view (and may fail elsewhere)."""
    r = subprocess.run([sys.executable, "-m", "navservo.cli", "compare-polygon", "--n", "60", "--quiet",
                        "--out", str(tmp_path)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    with open(tmp_path / "polygon.csv") as f:
        rows = list(csv.DictReader(f))
    assert tuple(rows[0]) == C.POLYGON_COLUMNS
    assert {(row["controller"], row["plant"]) for row in rows} == \
        {(c, p) for c in (C.HYBRID, *C.LAWS) for p in ("first-order", "second-order")
         if c == C.HYBRID or C.drives(c, p)}
    for row in rows:
        unseen = float(row["goal_edge_not_in_view"])
        assert 0.2 < unseen < 0.8                      # starts uniform where *some* edge is in view
        ends = sum(float(row[k]) for k in ("success_rate", "left_view_rate", "time_limit_rate", "other_failure_rate"))
        if row["controller"] == C.HYBRID:
            assert float(row["success_rate"]) == 1.0 and ends == 1.0
        else:
            assert float(row["success_rate"]) <= 1 - unseen + 1e-12
            assert ends + unseen == pytest.approx(1.0, abs=5e-6), row    # every start's end (6 digits)
    # nf-paper reported 0.0 % with NaN times and no reason: nearly every run it can make runs out of time
    # (M = I at gain 1: the slowest time constant near this goal is 1/lambda_min(Hess phi), about 1360 s)
    for plant in ("first-order", "second-order"):
        row = next(r for r in rows if r["controller"] == "nf-paper" and r["plant"] == plant)
        seen, late = 1 - float(row["goal_edge_not_in_view"]), float(row["time_limit_rate"])
        assert late >= 0.9 * seen and late + float(row["success_rate"]) == pytest.approx(seen, abs=5e-6), row
    md = (tmp_path / "polygon.md").read_text()
    assert "goal edge 0" in md and "| time limit % |" in md


def test_a_polygon_row_says_how_its_runs_ended():
    """Every start's end is in one column; where nothing converged the times say so ("-", NaN)."""
    unseen = np.array([True, False, False, False, False, False, False, False])
    why = np.array(["not in view", "time limit", "step limit", "left view", "stalled", "diverged", "singular",
                    "time limit"])
    r = C.PolygonComparison(starts={}, goal_in_view={"first-order": ~unseen}, reasons={("pbvs", "first-order"): why},
                            times={("pbvs", "first-order"): np.full(8, 3000.0)})
    row = r.row(("pbvs", "first-order"))
    assert (row["success_rate"], row["goal_edge_not_in_view"], row["left_view_rate"], row["time_limit_rate"],
            row["other_failure_rate"]) == (0.0, 1 / 8, 1 / 8, 3 / 8, 3 / 8)
    assert np.isnan(row["median_time"]) and np.isnan(row["p95_time"])
    assert r.to_markdown().splitlines()[2] == "| pbvs | first-order | 8 | 0.0 | 12.5 | 12.5 | 37.5 | 37.5 | - | - |"


def test_polygon_comparison_checks_its_inputs(ctrl, tmp_path):
    with pytest.raises(ValueError, match="hybrid: expected a navservo.HybridController"):
        C.compare_polygon(ctrl, 10)
    from navservo import demo

    h, _ = demo.demo_problem()
    with pytest.raises(ValueError, match="laws: must be one of"):
        C.compare_polygon(h, 10, laws=["ibvs"])
    with pytest.raises(ValueError, match="laws: 'polar' drives none of the plants first-order"):
        C.compare_polygon(h, 10, laws=["polar"], plants=["first-order"])      # once silently left out
    with pytest.raises(ValueError, match="plants: must be one of first-order, second-order, got 'unicycle'"):
        C.compare_polygon(h, 10, plants=["unicycle"])
    edge = nv.__file__.replace("__init__.py", "examples/edge.toml")
    r = subprocess.run([sys.executable, "-m", "navservo.cli", "compare-polygon", edge, "--out", str(tmp_path)],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "body.polygon: the polygon comparison needs a polygon body" in r.stderr


@pytest.fixture(scope="module")
def narrow():
    """A narrow camera and a far goal (NOTES.md), where the image law with a constant inertia lost the view
    from a third of first-order starts under focal +30 %."""
    return nv.EdgeController(nv.Camera(2.5, 0.45), nv.Edge((-0.3, 0.05, 0.35)), (0.35, 0.2, 4.5), k=5.0)


@pytest.mark.parametrize("plant", ["first-order", "second-order"])
@pytest.mark.parametrize("pert", ["focal +30%", "30 Hz focal +30%", "focal +10%", "spacing +30%", "spacing -10%"])
def test_a_wrong_model_keeps_the_view_on_a_narrow_camera(narrow, pert, plant):
    """The law's inertia grows toward dV (EdgeController.inertia_at): every start stays in view and converges,
    continuous and sampled, on both plants (with a constant inertia, focal +30 % lost the view from a third
    of first-order and nearly half of second-order starts here, 200 starts of seed 0)."""
    cmp = C.compare(narrow, 200, seed=2, laws=["nf"], perturbations=[pert], plants=[plant], progress=False)
    row = cmp.row(("nf", plant, pert))
    assert row["left_view_rate"] == 0 and row["success_rate"] == 1.0, cmp.reasons(("nf", plant, pert))


@pytest.fixture(scope="module")
def stiff():
    """benchmarks/calibration.py's random 2: local rates 1, 4.6 and 24 at the goal, where the second-order law
    with the one damping K_d = 2 lost the goal under focal +30 %: a wrong model couples the stiff image
    direction, damped at ratio 0.2, into the others, and the goal itself is unstable (0 of 300 converged, in
    view)."""
    return nv.EdgeController(nv.Camera(1.3017079087734276, 0.479094686048474),
                             nv.Edge((-0.4897008694378837, 0.1201206311587848, 0.3770708887131363)),
                             (-0.37451871196007586, -1.1042393190429671, 4.778522370653076), k=6.0)


@pytest.mark.parametrize("pert", ["focal +30%", "30 Hz focal +30%", "focal -30%"])
def test_a_wrong_model_does_not_make_a_stiff_goal_unstable(stiff, pert):
    """The brake damps each image direction as the goal's stiffness there needs (damping_weights), and the
    energy watch doubles K_d where the measured energy rose (a limit cycle far from the goal, 6 of 100 starts
    with the brake alone): every start converges, continuous and at 30 Hz (before: 0 % at focal +30 %,
    33 % at -30 %)."""
    assert stiff.conditioning > 20 and stiff.damping_weights.max() > 2.5
    cmp = C.compare(stiff, 100, seed=0, laws=["nf"], perturbations=[pert], plants=["second-order"], progress=False)
    row = cmp.row(("nf", "second-order", pert))
    assert row["left_view_rate"] == 0 and row["success_rate"] == 1.0, cmp.reasons(("nf", "second-order", pert))


def test_a_wrong_model_does_not_trap_the_first_order_law_in_a_cycle():
    """benchmarks/calibration.py's random 13 under focal -30 %: the wrong model's first-order field circulates,
    and its flow has a limit cycle in view (5 % converged, 100 starts).  Where the certificate stops falling the
    watch doubles the metric's inertia, which weighs the model's interaction matrix less: every start converges."""
    c = nv.EdgeController(nv.Camera(2.6890344501381485, 0.8131815089592354),
                          nv.Edge((-0.5073606507378943, -0.28626436630022806, 0.37322807854121054)),
                          (0.13655002925652227, -3.028154173135479, 5.759096012007285), k=6.0)
    cmp = C.compare(c, 100, seed=0, laws=["nf"], perturbations=["focal -30%"], plants=["first-order"],
                    progress=False)
    row = cmp.row(("nf", "first-order", "focal -30%"))
    assert row["left_view_rate"] == 0 and row["success_rate"] == 1.0, cmp.reasons(("nf", "first-order", "focal -30%"))


def test_the_energy_watch_acts_on_a_wrong_model_and_never_on_the_exact_one(stiff):
    """At 30 Hz from the same starts: on the exact model the measured energy does not rise, and the watch never
    doubles the damping; under focal +30 % it does on some starts, and every start converges."""
    camera = nv.Camera(1.3 * stiff.camera.focal_length, stiff.camera.half_angle)      # the model's: the goal
    model = nv.EdgeController(camera, stiff.edge, nv.pose_from_image(camera, stiff.edge, stiff.goal_image), k=stiff.k)
    starts = visible_states(stiff, 6, seed=21)
    boosts = {}
    for name, law in (("exact", stiff), ("focal +30%", model)):
        servo, T = nv.ImageServo(law, 30.0, plant="second-order"), 1 / 30
        boosts[name] = []
        for q0 in starts:
            servo.reset()
            q, qdot = q0.copy(), np.zeros(3)
            for k in range(30 * 120):
                tau = servo.step(nv.sense(stiff.camera, stiff.edge, q), k * T, qdot=qdot)
                q, qdot = q + T * qdot + 0.5 * T * T * tau, qdot + T * tau
                assert stiff.visible(q)
            assert np.linalg.norm(q - stiff.goal) < 1e-2, (name, q0, q)
            boosts[name].append(servo.watch_boosts)
    assert boosts["exact"] == [0] * len(starts) and max(boosts["focal +30%"]) >= 1, boosts


def test_a_sampled_loop_too_fast_for_a_wrong_model_is_halved_not_lost():
    """benchmarks/calibration.py's random 6 at 30 Hz under focal +30 %, first order: the wrong model's sampled loop
    is too fast, its command reverses every frame, larger each time, until the view is lost (15 of 200 starts; PBVS
    loses none).  The watch halves the command where that happens: those starts converge, nf at or above PBVS.  On
    the exact model the watch never halves."""
    c = nv.EdgeController(nv.Camera(2.155339426996436, 0.7045943583026961),
                          nv.Edge((-0.45243315013537194, -0.20404385353744997, 0.21590119339682678)),
                          (0.42022961617054444, -0.7234768659014096, 1.7327815439269885), k=6.0)
    pert = "30 Hz focal +30%"
    cmp = C.compare(c, 200, seed=0, laws=["nf", "pbvs"], plants=["first-order"], perturbations=[pert], progress=False)
    reasons = cmp.reasons(("nf", "first-order", pert))
    assert all(reasons[i] == "converged" for i in (3, 4, 22, 73, 119, 120, 136)), reasons   # left view before
    rate = {law: cmp.row((law, "first-order", pert))["success_rate"] for law in ("nf", "pbvs")}
    assert rate["nf"] >= rate["pbvs"], rate
    servo, T = nv.ImageServo(c, 30.0), 1 / 30
    for q0 in cmp.starts["first-order"][:6, :3]:
        servo.reset()
        q = q0.copy()
        for k in range(30 * 200):
            q = q + T * servo.step(nv.sense(c.camera, c.edge, q), k * T)
            assert c.visible(q) and servo.watch_halvings == 0
        assert np.linalg.norm(q - c.goal) < 2e-3


@pytest.mark.parametrize("plant", ["first-order", "second-order"])
def test_a_noisy_image_at_the_goal_does_not_stiffen_the_law(stiff, plant):
    """At the goal a noisy image's certificate stops falling at the noise's floor: the watch does not count a
    stall below the certificate of three sigmas of the noise the servo assumes (ten minutes at 30 Hz, the
    filter); a servo told of no noise does, on such frames."""
    rng, T = np.random.default_rng(5), 1 / 30
    z = nv.sense(stiff.camera, stiff.edge, stiff.goal)
    told = {}
    for noise in (0.003, 0.0):
        servo = nv.ImageServo(stiff, 30.0, plant=plant, noise=noise)
        q, qdot = stiff.goal.copy(), np.zeros(3)
        for k in range(30 * 600):
            u = servo.step(nv.sense(stiff.camera, stiff.edge, q) + rng.normal(0, 0.003, 3), k * T,
                           qdot=qdot if plant == "second-order" else None)
            if plant == "second-order":
                q, qdot = q + T * qdot + 0.5 * T * T * u, qdot + T * u
            else:
                q = q + T * u
        told[noise] = servo.watch_boosts
    assert told[0.003] == 0 and told[0.0] >= 1, (told, z)


def test_the_inertia_is_the_rule_at_the_goal_and_grows_with_phi_squared(narrow):
    """m(q) = m + phi(q)^2 tr(S^-1/2 L*^T L* S^-1/2) / IMAGE_CAP, L* at the goal; the law's u uses it."""
    from navservo.controller import IMAGE_CAP

    goal = narrow.image_space(narrow.goal)
    assert goal.phi == 0 and narrow.inertia_at(goal.phi) == narrow.inertia
    s = np.array([1.0, narrow.scale, narrow.scale])
    np.testing.assert_allclose(narrow.far_inertia, np.sum((goal.L[0] * s) ** 2) / IMAGE_CAP, rtol=1e-14)
    Q = visible_states(narrow, 200, seed=3)
    phi, gz, L, _ = narrow.image_space(Q)
    G = np.einsum("nki,nkj->nij", L, L) + (narrow.inertia + phi**2 * narrow.far_inertia)[:, None, None] * np.diag(s**-2)
    expected = -narrow.gain * np.linalg.solve(G, np.einsum("nki,nk->ni", L, gz)[..., None])[..., 0]
    np.testing.assert_allclose(narrow.u(Q), expected, rtol=1e-9, atol=1e-12 * np.abs(expected).max())
    np.testing.assert_allclose(narrow.u(Q[0]), expected[0], rtol=1e-9)


def test_a_stiff_goal_held_at_30_hz_keeps_its_fastest_mode_below_the_camera_rate():
    """A goal whose local rates span 54 (benchmarks/calibration.py, random 3): at 30 Hz the gain rule's
    fastest mode would move 1.8 of its error a period, and a 30 % focal error makes that unstable (14 %
    converged, none left the view); capped at the camera rate, every start converges."""
    c = nv.EdgeController(nv.Camera(0.896993084430336, 0.4420863039576598),
                          nv.Edge((-0.48704562931152096, 0.09859444327724132, 0.3615293582476763)),
                          (-0.02513844, -0.55549489, 3.44907123), k=6.0)
    assert c.conditioning > 30
    assert c.sampled_gain(30.0) == pytest.approx(30.0 * c.gain / c.rates[-1], rel=1e-15)
    assert c.sampled_gain(30.0) < c.gain
    assert c.sampled_gain(30.0, "second-order") == c.gain == c.sampled_gain(1e6)
    cmp = C.compare(c, 100, seed=4, laws=["nf"], perturbations=["30 Hz focal +30%"], plants=["first-order"],
                    progress=False)
    assert cmp.row(("nf", "first-order", "30 Hz focal +30%"))["success_rate"] == 1.0


def test_the_inertia_and_sampled_gain_refuse_bad_input(narrow):
    for bad in (-0.1, 1.5):
        with pytest.raises(ValueError, match="phi: a navigation function's value lies in"):
            narrow.inertia_at(bad)
    assert np.isnan(narrow.inertia_at(np.array([0.5, np.nan]))[1])     # a batch row outside V stays NaN
    for bad in (0.0, -30.0, float("nan"), "fast"):
        with pytest.raises(ValueError, match="rate"):
            narrow.sampled_gain(bad)
    with pytest.raises(ValueError, match="plant: must be one of"):
        narrow.sampled_gain(30.0, "third-order")


def _error(loop, x0):
    """The run's pose error at each kept sample (lengths in the edge's feature span), and its times."""
    tr = loop.trajectory(x0, samples=200_000)
    scale = loop.controller.compiled.scale
    d = tr.q - loop.controller.goal
    return tr, np.hypot(np.hypot(np.remainder(d[:, 0] + np.pi, 2 * np.pi) - np.pi, d[:, 1] / scale), d[:, 2] / scale)


def test_a_wandering_error_that_touches_the_tolerance_once_does_not_count():
    """Under noise a single frame's error wanders at its floor: the first frame within the tolerance
    ended the run as converged (settle 0); settled (1 s) the same start is not, because within the
    second after touching it the error is outside again.  A run whose error stays reports the time of
    the first frame within, as before."""
    ctrl = C.default_controller()
    limits = {s: C.Limits.of(200.0, s) for s in (0.0, 1.0)}
    loops = {s: C.make_loop(ctrl, "ibvs-current", "first-order", "noise 0.003", limits[s]) for s in limits}
    starts = C.compare(ctrl, 40, seed=2, laws=["ibvs-current"], plants=["first-order"], perturbations=["none"],
                       progress=False, time_limit=200.0).starts["first-order"]
    first, settled = (loops[s].run(starts) for s in (0.0, 1.0))
    code = C.REASONS.index("converged")
    touched = np.flatnonzero((first[:, 0] == code) & (settled[:, 0] != code))
    assert len(touched) >= 5, (first[:, 0], settled[:, 0])
    tol = loops[1.0].options["tol"]
    for i in touched[:3]:
        t0 = first[i, C.RESULTS.index("t")]
        tr, err = _error(loops[1.0], starts[i])
        at = np.searchsorted(tr.t, t0)
        assert tr.t[at] == t0 and err[at] <= tol                        # the same run touched it at t0 ...
        assert np.any(err[(tr.t > t0) & (tr.t <= t0 + 1.0)] > tol)      # ... and left it within the second
    nominal = {s: C.make_loop(ctrl, "nf", "first-order", "30 Hz", limits[s]).run(starts) for s in limits}
    assert np.all(nominal[0.0][:, 0] == code) and np.all(nominal[1.0][:, 0] == code)
    assert np.array_equal(nominal[0.0][:, 1], nominal[1.0][:, 1])        # the first frame of the window


def test_the_time_limit_is_fifty_times_the_fastest_nominal_median():
    """The pilot: every law nominally from the first PILOT starts within 3000 s; the limit of each plant
    is 50 times the least median time of a law's converged runs, and sets "stopped" and "no progress"."""
    ctrl = C.default_controller()
    laws = ["nf", "pbvs", "pbvs-ekf"]
    result = C.compare(ctrl, 30, seed=3, laws=laws, perturbations=["none"], progress=False)
    for plant in C.SERVO_PLANTS:
        medians = []
        for law in ("nf", "pbvs"):
            res = C.make_loop(ctrl, law, plant, "none", C.Limits(3000.0)).run(result.starts[plant])
            ok = res[:, 0] == C.REASONS.index("converged")
            medians.append(np.median(res[ok, 1]))
        expected = 50 * min(medians)
        assert result.limits[plant] == C.Limits(expected, 1.0, 0.1 * expected, 0.2 * expected)
        row = result.outcomes[("nf", plant, "none")]
        assert np.all(row[:, 1] <= expected)
    given = C.compare(ctrl, 5, seed=3, laws=["nf"], perturbations=["none"], progress=False, time_limit=2.0)
    assert set(given.limits.values()) == {C.Limits(2.0, 1.0, 0.2, 0.4)}
    assert "time limit" in set(given.reasons(("nf", "first-order", "none")))   # nf needs about 4 s
    for bad, word in (({"time_limit": 0}, "time_limit"), ({"time_limit": np.inf}, "time_limit"),
                      ({"settle": -1}, "settle"), ({"laws": ["lqr"]}, "laws"), ({"perturbations": ["hail"]},
                                                                                 "perturbations")):
        with pytest.raises(ValueError, match=word):
            C.compare(ctrl, 5, progress=False, **bad)


def test_runs_that_cannot_change_end_with_their_own_reason():
    """"stopped": the servo waited, the body at rest, for the stop bound before the end; "no progress":
    over the last progress window the least pose error did not fall, or fell at a rate that reaches the
    tolerance only after the time limit.  Both counted as failures, with their own columns."""
    ctrl = C.default_controller()
    limits = C.Limits.of(100.0)
    seen = set()
    for law, pert in (("nf-ekf", "noise 0.01"), ("pbvs", "noise 0.01")):
        loop = C.make_loop(ctrl, law, "first-order", pert, limits)
        starts = C.compare(ctrl, 60, seed=4, laws=[law], plants=["first-order"], perturbations=["none"],
                           progress=False, time_limit=100.0).starts["first-order"]
        res = loop.run(starts)
        tol = loop.options["tol"]
        for i in np.flatnonzero(res[:, 0] >= C.REASONS.index("stopped"))[:2]:
            why = C.REASONS[int(res[i, 0])]
            seen.add(why)
            tr, err = _error(loop, starts[i])
            assert tr.reason == why and not tr.converged and tr.t[-1] == res[i, 1]
            if why == "stopped":
                resting = tr.t >= tr.t[-1] - limits.stop_after
                assert np.all(tr.u[resting] == 0) and np.ptp(tr.q[resting], axis=0).max() == 0
            else:                  # the last window: the least error did not fall, or too slowly to make it
                best, start = np.minimum.accumulate(err), 0
                for k in range(len(tr.t)):
                    if tr.t[k] - tr.t[start] >= limits.progress_window and k < len(tr.t) - 1:
                        start = k
                window = tr.t[-1] - tr.t[start]
                fall, need = best[start] - best[-1], best[-1] - tol
                assert window >= limits.progress_window
                assert fall == 0 or (need > 0 and tr.t[-1] + limits.progress_window * need / fall > limits.t_max)
    assert seen == {"stopped", "no progress"}
    row = C.Comparison({}, {("x", "first-order", "p"): np.array([[C.REASONS.index(r)] + [1.0] * (len(C.RESULTS) - 1)
                                                                   for r in ("converged", "stopped", "no progress",
                                                                             "no progress")])}).row(("x", "first-order",
                                                                                                     "p"))
    assert (row["success_rate"], row["stopped_rate"], row["no_progress_rate"]) == (0.25, 0.25, 0.5)


def test_every_end_reason_is_documented():
    """Every reason of the registry is named where reasons are listed for users."""
    from pathlib import Path

    page = (Path(__file__).resolve().parents[1] / "docs" / "quickstart.md").read_text()   # the README's, once
    for reason in C.REASONS:
        assert f'"{reason}"' in page, reason
    assert {"stopped_rate", "no_progress_rate", "time_limit_rate"} <= set(C.COLUMNS)


def test_compare_shows_its_progress_when_asked_and_only_then(capsys):
    """compare(ctrl, 2000) runs for minutes: progress=True draws its bar into a log too; None (the default)
    only on a terminal or in a notebook, so never into a capture."""
    ctrl = C.default_controller()
    kw = dict(laws=["nf"], perturbations=["none"], seed=1)
    C.compare(ctrl, 3, **kw)
    assert capsys.readouterr().err == ""
    C.compare(ctrl, 3, progress=True, **kw)
    err = capsys.readouterr().err.splitlines()
    assert err and err[-1].startswith("compare [") and err[-1].endswith("] 6/6")     # 3 starts x 2 plants


def _compare(*args):
    return subprocess.run([sys.executable, "-m", "navservo.cli", "compare", *map(str, args)], capture_output=True,
                          text=True)


@pytest.mark.parametrize("text, match", [
    ("[body]\npolygon = [[0, 0], [1, 0], [0.5, 0.8]]\n", "body.polygon: the comparison runs a single edge"),
    ('[controller]\nmetric = "euclid"\n', "controller.metric: expected one of identity, image"),
    ("[controller]\nk = 3.0\n", "k: must exceed 7/2"),
    ("[camera]\nfocal = 2.0\n", "camera.focal: unknown key"),
])
def test_compare_from_a_bad_config_names_the_key(tmp_path, text, match):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(text)
    with pytest.raises(config.ConfigError, match=match):
        config.load_problem(cfg)
    run = _compare(cfg, "--n", 5, "--out", tmp_path / "out", "--quiet")
    assert run.returncode == 2 and "bad.toml" in run.stderr and not (tmp_path / "out").exists()


@pytest.mark.slow
def test_compare_from_a_config_runs_its_problem(tmp_path):
    cfg = tmp_path / "edge.toml"
    cfg.write_text("[camera]\nfocal_length = 2.0\nhalf_angle = 0.5\n[body]\nfeatures = [-0.4, 0.1, 0.3]\n"
                   "[goal]\npose = [0.3, 0.5, 2.5]\n[start]\npose = [0.0, 0.5, 3.0]\n")
    controller, ignored = config.load_problem(cfg)
    assert controller.camera.focal_length == 2.0 and ignored == ["start"]
    run = _compare(cfg, "--n", 10, "--out", tmp_path / "out", "--quiet")
    assert run.returncode == 0, run.stderr
    assert "ignoring [start]" in run.stderr
    assert "Problem: Camera(focal_length=2.0" in (tmp_path / "out" / "comparison.md").read_text()
    rows = (tmp_path / "out" / "comparison.csv").read_text().splitlines()
    assert rows[1].startswith("nf,first-order,none,10,") and any(r.startswith("nf-paper,") for r in rows)


def test_a_camera_loop_of_the_second_order_base_is_refused_not_run(ctrl_image):
    """The camera loop runs the kinematic unicycle (its true plant reads the true mount); the second-order base,
    which it does not serve, is refused by the servo before any run (the unicycle's loop was a segfault once)."""
    import dataclasses

    loop = C.make_loop(ctrl_image, "nf", "first-order")
    x0 = np.zeros((1, 7))
    x0[0, :3] = (0.1, 0.3, 4.0)
    with pytest.raises(ValueError, match="servo: law, metric, plant: .*does not drive the plant"):
        dataclasses.replace(loop, servo=dict(loop.servo, plant="unicycle-second-order")).run(x0)


def test_the_unicycle_comparison_runs_the_laws_that_drive_it():
    """compare(plants=["unicycle"]) runs nf, nf-down, ibvs-current and polar (single frame and filtered) under the
    unicycle's perturbations too; nf and nf-down never leave the view without noise, and polar counts its
    reversals; the default comparison of the fully actuated plants has neither polar nor those perturbations."""
    ctrl = C.default_controller()
    perts = ["none", "30 Hz", "mount 2 deg", "speed gain +10%"]
    result = C.compare(ctrl, 12, plants=["unicycle"], perturbations=perts, time_limit=40.0, progress=False)
    laws = ["nf", "ibvs-current", "polar", "nf-down", "nf-ekf", "ibvs-current-ekf", "polar-ekf", "nf-down-ekf"]
    assert set(result.outcomes) == {(law, "unicycle", p) for law in laws for p in perts}
    rows = {(r["controller"], r["perturbation"]): r for r in result.table()}
    assert all(rows[(law, p)]["left_view_rate"] == 0 for law in ("nf", "nf-down") for p in perts)
    assert rows[("polar", "none")]["left_view_rate"] > 0.3       # it turns the camera away from the landmark
    planar = C.compare(ctrl, 2, perturbations=["none"], time_limit=5.0, progress=False)
    assert {law for law, _, _ in planar.outcomes} == {law for law in C.VARIANTS
                                                      if not law.startswith(("polar", "nf-down"))}
    with pytest.raises(ValueError, match="laws: 'polar' drives none of the plants first-order"):
        C.compare(ctrl, 2, laws=["polar"], plants=["first-order"])
    with pytest.raises(ValueError, match="perturbation: 'mount 2 deg' perturbs a unicycle, not the first-order"):
        C.make_loop(ctrl, "nf", "first-order", "mount 2 deg")
    with pytest.raises(ValueError, match="law: 'pbvs' does not drive the unicycle plant"):
        C.make_loop(ctrl, "pbvs", "unicycle")
    with pytest.raises(ValueError, match="plants: must be one of"):
        C.compare(ctrl, 2, plants=["unicycle-second-order"])


def test_the_comparison_refuses_what_would_run_nothing():
    """A perturbation of none of the plants (the unicycle's on a fully actuated one), or no plant, is refused
    naming the parameter (they once returned an empty comparison, or named the laws); a single plant's name is
    one plant, not its letters."""
    ctrl = C.default_controller()
    with pytest.raises(ValueError, match="perturbations: 'mount 2 deg' perturbs a unicycle, none of the plants "
                                         "first-order"):
        C.compare(ctrl, 2, plants=["first-order"], perturbations=["none", "mount 2 deg"], time_limit=1.0)
    with pytest.raises(ValueError, match="plants: give at least one plant"):
        C.compare(ctrl, 2, plants=[], laws=["nf"], time_limit=1.0)
    result = C.compare(ctrl, 1, plants="unicycle", laws=["polar"], perturbations=["none"], time_limit=1.0,
                       progress=False)
    assert set(result.outcomes) == {("polar", "unicycle", "none")}
    twice = C.compare(ctrl, 1, plants=["unicycle", "unicycle"], laws=["polar"], perturbations=["none"],
                      time_limit=1.0, progress=False)         # `--plant unicycle --plant unicycle`: one plant
    np.testing.assert_array_equal(twice.starts["unicycle"], result.starts["unicycle"])


@pytest.mark.parametrize("q0", [(0.0, 0.0, 2.5), (0.0, 0.2, 2.4)])
def test_the_polar_law_backs_up_to_a_goal_behind_the_base(q0):
    """From a base past its goal pose (the goal behind it, in view), the continuous polar law backs up to the goal
    pose (it once turned the base around while reversing and lost the landmark)."""
    ctrl = C.default_controller()
    loop = C.make_loop(ctrl, "polar", "unicycle", "none", C.Limits.of(30.0))
    tr = loop.trajectory(np.array([*q0, 0.0, 0.0, 0.0, 7.0]))
    assert tr.reason == "converged" and tr.u[1, 0] < 0, (tr.reason, tr.q[-1])


@pytest.mark.parametrize("mount, speed", [(0.0, 1.1), (float(np.radians(2.0)), 1.0)])
def test_the_true_unicycle_runs_its_own_mount_and_wheels(mount, speed):
    """Under "speed gain" and "mount" the base the camera rides on runs speed x the commanded (v, omega) with its
    camera turned by mount on the mount, unknown to the law: each recorded frame is the exact arc of the last
    command so perturbed from the frame before (navservo.unicycle.hold)."""
    ctrl = C.default_controller()
    pert = C.Perturbation("test", rate=30.0, mount=mount, speed=speed)
    loop = C.make_loop(ctrl, "polar", "unicycle", pert, C.Limits.of(5.0))
    x0 = np.array([0.0, 0.1, 4.0, 0, 0, 0, 7.0])
    tr = loop.trajectory(x0)
    assert tr.u.shape[1] == 2 and len(tr.t) > 60
    for i in range(1, 60):
        expected = nv.unicycle.hold(tr.q[i - 1], speed * tr.u[i], 1 / 30, mount=(mount, 0.0, 0.0))
        np.testing.assert_allclose(tr.q[i], expected, rtol=0, atol=1e-12)
    signs = np.sign(tr.u[1:, 0])
    signs = signs[signs != 0]
    reversals = loop.run(x0[None])[0, C.RESULTS.index("reversals")]
    assert reversals == np.count_nonzero(np.diff(signs)), (reversals, signs)


def test_the_report_lists_the_laws_that_ran():
    """The report's table of laws has the laws of its rows only: the unicycle's four, or the fully actuated
    plants' six (it once listed polar for a planar comparison, and the planar laws for the unicycle's)."""
    ctrl = C.default_controller()
    for plants, laws in ((["unicycle"], ["nf", "ibvs-current", "polar", "nf-down"]),
                         (["first-order"], ["nf", "nf-paper", "ibvs-current", "ibvs-desired", "ibvs-mean", "pbvs"])):
        result = C.compare(ctrl, 1, plants=plants, perturbations=["none"], time_limit=0.5, progress=False)
        md = C.report(ctrl, result)
        assert [name for name in C.LAWS if f"\n| {name} | " in md.split("| controller |")[0]] == laws, plants


def test_a_mixed_table_gives_reversals_for_the_unicycle_only():
    """With the unicycle among the plants, the Markdown table's reversals column is "-" for the fully actuated
    rows (it once said a converging first-order body reversed 0 times)."""
    ctrl = C.default_controller()
    result = C.compare(ctrl, 2, plants=["first-order", "unicycle"], laws=["ibvs-current"], perturbations=["none"],
                       time_limit=20.0, progress=False)
    assert result.row(("ibvs-current", "first-order", "none"))["success_rate"] > 0
    rows = {line.split(" | ")[1]: line for line in result.to_markdown().splitlines()[2:]}
    assert rows["first-order"].endswith("| - |") and not rows["unicycle"].endswith("| - |"), rows


def test_the_unicycle_comparison_takes_its_camera_and_mount(tmp_path):
    """compare(camera=, mount=) and `navservo compare CONFIG --plant unicycle` ([plant] camera and mount) run the
    law on that model of the base, the true camera turned further by the perturbation's mount; a camera or mount
    for a fully actuated plant is refused naming it."""
    ctrl = C.default_controller()
    loop = C.make_loop(ctrl, "nf", "unicycle", "mount 2 deg", camera="fixed", mount=(0.1, 0.0, -0.2))
    assert (loop.servo["camera"], loop.servo["mount_theta"], loop.servo["mount_y"]) == ("fixed", 0.1, -0.2)
    assert loop.loop["true_mount_theta"] == 0.1 + np.radians(2.0) and loop.loop["true_mount_y"] == -0.2
    with pytest.raises(ValueError, match="camera: applies to the unicycle only"):
        C.compare(ctrl, 2, plants=["first-order"], camera="fixed")
    with pytest.raises(ValueError, match="mount: must be finite"):
        C.compare(ctrl, 2, plants=["unicycle"], mount=(0.0, np.nan, 0.0))
    path = tmp_path / "base.toml"
    path.write_text('[plant]\nkind = "unicycle"\ncamera = "fixed"\nmount = [0.1, 0.0, -0.2]\n')
    r = subprocess.run([sys.executable, "-m", "navservo.cli", "compare", str(path), "--plant", "unicycle", "--n", "2",
                        "--time-limit", "3", "--quiet", "--out", str(tmp_path / "out")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "ignoring" not in r.stderr
    md = (tmp_path / "out" / "comparison.md").read_text()
    assert "The unicycle: a differential-drive base, camera fixed, mount (0.1, 0, -0.2)" in md
    assert '"mount 2 deg": the true body turned 2 degrees further on the base' in md     # its mount is the body's
    assert "| polar | unicycle | none | 2 |" in md and "median reversals" in md
