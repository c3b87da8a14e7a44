"""Angle wrapping (the paper's Algorithm 1) and multi-turn equivalents inside joint limits."""

from __future__ import annotations

import numpy as np

from kr5sim import equivalent_in_limits, wrap_angle


def test_wrap_angle_into_half_open_interval() -> None:
    """Angles map into (-pi, pi]: pi stays, -pi becomes pi, multiples of 2 pi vanish."""
    got = wrap_angle([np.pi, -np.pi, 3 * np.pi, 2 * np.pi, -0.5, 7.0])
    np.testing.assert_allclose(got, [np.pi, np.pi, np.pi, 0.0, -0.5, 7.0 - 2 * np.pi], atol=1e-15)
    rng = np.random.default_rng(0)
    x = rng.uniform(-50, 50, 10000)
    w = wrap_angle(x)
    assert np.all((w > -np.pi) & (w <= np.pi))
    np.testing.assert_allclose(np.cos(w), np.cos(x), atol=1e-12)
    np.testing.assert_allclose(np.sin(w), np.sin(x), atol=1e-12)


def test_equivalent_nearest_reference_inside_wide_range() -> None:
    """For a +-350 deg joint the equivalent nearest the reference is chosen, if inside the range."""
    lo, hi = np.deg2rad(-350), np.deg2rad(350)
    cases = [(-170, 175, 190), (170, -175, -190), (10, 340, 10), (0, 349, 360 - 360)]
    for theta, ref, want in cases:
        got, ok = equivalent_in_limits(np.deg2rad(theta), lo, hi, np.deg2rad(ref))
        assert ok
        assert np.rad2deg(got) == np.float64(want) or abs(np.rad2deg(got) - want) < 1e-9


def test_equivalent_without_reference_is_algorithm_1_then_shifted_into_range() -> None:
    """Without a reference: the wrapped angle, moved one turn when outside (A2 at -180 -> +180)."""
    got, ok = equivalent_in_limits(-np.pi, np.deg2rad(-65), np.pi)
    assert ok and got == np.pi
    got, ok = equivalent_in_limits(np.deg2rad(200), np.deg2rad(-155), np.deg2rad(155))
    assert not ok
    got, ok = equivalent_in_limits(np.nan, -1.0, 1.0)
    assert not ok and np.isnan(got)
