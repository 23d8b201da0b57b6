"""The shared input checks (an_envs/_validation.py), through the calls a user makes."""

import numpy as np
import pytest

from an_envs import ClusterSim
from an_envs.sim import MAX_SUBSTEPS


def _start(batch_size):
    sim = ClusterSim("tetrahedron", "seek_static", batch_size=batch_size, rng=0)
    R = sim.kin.inverse(sim.kin.nominal(position=(0.0, 0.0, 100.0)))
    return sim, np.tile(R, (batch_size, 1))


def test_a_non_finite_error_names_the_first_bad_entry_and_changes_nothing():
    # The first in C order, whatever the others are: what a user looks for first.
    sim, R = _start(2)
    sim.reset(R)
    before = sim.state.pos.copy()
    bad = R.copy()
    bad[0, 12], bad[1, 5], bad[1, 9] = -np.inf, np.nan, np.inf
    with pytest.raises(ValueError, match=r"R0 has a non-finite entry -inf at index \(0, 12\)"):
        sim.reset(bad)
    bad[0, 12] = 1.0
    with pytest.raises(ValueError, match=r"R0 has a non-finite entry nan at index \(1, 5\)"):
        sim.reset(bad)
    np.testing.assert_array_equal(sim.state.pos, before)


def test_a_bounded_count_takes_its_bound_and_refuses_one_more():
    assert ClusterSim("tetrahedron", "seek_static", substeps=MAX_SUBSTEPS).substeps == MAX_SUBSTEPS
    with pytest.raises(ValueError, match=f"substeps must be a positive integer at most 1,000, "
                                         f"got {MAX_SUBSTEPS + 1}"):  # fmt: skip
        ClusterSim("tetrahedron", "seek_static", substeps=MAX_SUBSTEPS + 1)
