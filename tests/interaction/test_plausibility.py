"""The compiled per-tick measurement check of the 6-D laws against the two checks it fuses."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from interaction.validation import PLAUSIBLE_MAGNITUDE, all_plausible, is_rotation, plausible_pose_measurement


def test_compiled_check_equals_is_rotation_and_all_plausible(rng, random_pose) -> None:
    """On proper, scaled, reflected and noisy rotations and on vectors with NaN, Inf, absurd and
    borderline entries, plausible_pose_measurement(R, p, V, W, a) == is_rotation(R) and all_plausible(p, V, W, a)."""
    bad_values = (np.nan, np.inf, -np.inf, 1e150, 0.7 * PLAUSIBLE_MAGNITUDE, 1.01 * PLAUSIBLE_MAGNITUDE)
    outcomes = set()
    for k in range(200):
        T = random_pose(rng)
        R = np.ascontiguousarray(T.rotation)
        if k % 4 == 1:
            R = R * (1.0 + rng.choice((1e-8, 1e-3)))
        elif k % 4 == 2:
            R = -R  # a reflection
        vectors = [T.translation.copy(), rng.normal(size=6), rng.normal(size=6), rng.normal(size=6)]
        if k % 3:
            vectors[k % 4][rng.integers(vectors[k % 4].size)] = bad_values[k % len(bad_values)]
        expected = is_rotation(R) and all_plausible(*vectors)
        assert plausible_pose_measurement(R, *vectors) == expected
        outcomes.add(expected)
    assert outcomes == {True, False}


def test_compiled_check_reads_pinocchio_views() -> None:
    """A pose's rotation and translation straight from pin.SE3 (read-only views or copies) are accepted."""
    T = pin.SE3.Random()
    zeros = np.zeros(6)
    zeros.setflags(write=False)
    assert plausible_pose_measurement(T.rotation, T.translation, np.ones(6), np.ones(6), zeros)
