"""Input validation (_checks): every public constructor and function taking parameters gives a
documented error or a valid object for random values, shapes and types."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import navservo as nv
from conftest import VALUES
from navservo import _checks
from navservo.options import Options

ANY = st.one_of(VALUES, st.complex_numbers(), st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
                st.lists(st.lists(st.floats(-10, 10), min_size=2, max_size=2), min_size=3, max_size=5))


def _keyword(fn, key, *args, **fixed):
    """fn(*args, **fixed) with the keyword ``key`` left to the random value."""
    return lambda v: fn(*args, **{**fixed, key: v})


def _constructors(camera, edge, ctrl, hybrid):
    """Every public constructor and function that takes parameters rather than a state, each with one
    argument to be replaced by a random value (a state's functions are tested above)."""
    poly = hybrid.polygon
    calls = {
        **{f"Camera({k})": _keyword(nv.Camera, k) for k in ("focal_length", "half_angle", "world_in_camera")},
        **{f"Edge({k})": _keyword(nv.Edge, k) for k in ("features", "frame")},
        "Polygon(vertices)": lambda v: nv.Polygon(v),
        "Polygon.facing_pose(edge)": lambda v: poly.facing_pose(v),
        "Polygon.facing_pose(distance)": lambda v: poly.facing_pose(0, v),
        "EdgeController(camera)": lambda v: nv.EdgeController(v, edge),
        **{f"EdgeController({k})": _keyword(nv.EdgeController, k, camera, edge)
           for k in ("goal", "k", "gain", "inertia", "metric", "blowup")},
        **{f"HybridController({k})": _keyword(nv.HybridController, k, camera, poly, goal=hybrid.goal,
                                              goal_edge=hybrid.goal_edge)
           for k in ("goal", "goal_edge", "k", "margin", "metric")},
        **{f"Options({f.name})": _keyword(Options, f.name) for f in __import__("dataclasses").fields(Options)},
        "simulate(rate)": _keyword(nv.simulate, "rate", ctrl, ctrl.goal + [0.0, 0.1, 0.1], t_max=1.0),
        **{f"monte_carlo({k})": _keyword(nv.monte_carlo, k, ctrl, 2, t_max=0.5, progress=False)
           for k in ("box", "seed")},
        **{f"ImageServo({k})": _keyword(nv.ImageServo, k, ctrl, rate=30.0)
           for k in ("rate", "delay", "noise", "estimator", "law", "plant", "damping", "vmax", "substeps")},
        "ImageServo.step(t)": lambda v: nv.ImageServo(ctrl, 30.0).step(ctrl.goal_image, v),
    }
    return calls


@settings(max_examples=30, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(ANY)
def test_every_public_constructor_gives_a_documented_error_or_a_valid_object(ctrl_image, demo_hybrid, value):
    """Random values, shapes and types for each parameter of every public constructor and option: a
    ValueError that names a parameter, or an object that works (its repr, and a finite result)."""
    calls = _constructors(ctrl_image.camera, ctrl_image.edge, ctrl_image, demo_hybrid)
    for name, call in calls.items():
        try:
            out = call(value)
        except ValueError as exc:
            assert str(exc) and ":" in str(exc), (name, value, exc)      # "parameter: reason"
            continue
        repr(out)
        if isinstance(out, nv.EdgeController):
            assert np.isfinite(out.phi(out.goal)) and out.phi(out.goal) == 0.0, (name, value)
        elif isinstance(out, nv.Trajectory):
            assert np.all(np.isfinite(out.q)), (name, value)
        elif isinstance(out, np.ndarray):
            assert np.all(np.isfinite(out)), (name, value, out)


def test_a_parameter_error_carries_the_parameter_and_the_reason():
    """Code that must tell parameters apart reads ``parameter``; the message stays "parameter: reason" and the
    error a ValueError, so every caller that catches ValueError still does."""
    from navservo._checks import ParameterError
    with pytest.raises(ParameterError) as info:
        _checks.positive_scalar(-1.0, "gain")
    assert (info.value.parameter, info.value.reason, str(info.value)) == ("gain", "must be positive, got -1.0",
                                                                          "gain: must be positive, got -1.0")
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize("k", [3.5, 3.0, -np.inf, np.inf, np.nan])
def test_the_exponent_must_exceed_seven_halves_and_be_finite(k):
    """k > 7/2 (registry.K_MIN, also C's NAV_K_MIN) is checked in one place, for EdgeController and the config."""
    from navservo import registry
    from navservo._checks import ParameterError
    assert registry.K_MIN == 3.5
    with pytest.raises(ParameterError, match="k: must") as info:
        _checks.exponent(k)
    assert info.value.parameter == "k"
    with pytest.raises(ValueError, match="^k: must"):
        nv.EdgeController(nv.Camera(), nv.Edge(), k=k)
    assert _checks.exponent(np.nextafter(3.5, 4)) > 3.5
