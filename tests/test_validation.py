"""The shared input checks (an_envs/_validation.py), through the calls a user makes."""

import numpy as np
import pytest

from an_envs import ClusterSetpoint, ClusterSim
from an_envs.sim import MAX_SETPOINT, MAX_SUBSTEPS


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


def test_a_setpoint_beyond_the_bound_is_refused_by_name_and_changes_nothing():
    # A setpoint of 1e308 everywhere is finite, but eq 8's J^-1 sums of it overflowed into a
    # FloatingPointError that named no value.
    sim, R = _start(2)
    sim.reset(R)
    C = sim.kin.forward(R)
    state, stream = sim.state.pos.copy(), sim.rng.bit_generator.state
    refused = r"setpoint.position has an entry 1e\+308 at index \(0, 0\): .* within \+-1e\+12"
    with pytest.raises(ValueError, match=refused):
        sim.step(ClusterSetpoint(np.full_like(C, 1e308)))
    velocity = np.zeros_like(C)
    velocity[1, 2] = -2 * MAX_SETPOINT
    with pytest.raises(ValueError, match=r"setpoint.velocity has an entry -2000000000000.0 at "
                                         r"index \(1, 2\)"):  # fmt: skip
        sim.step(ClusterSetpoint(C, velocity, np.ones(16, bool)))
    np.testing.assert_array_equal(sim.state.pos, state)
    assert sim.rng.bit_generator.state == stream and sim.t[0] == 0.0
    far = C.copy()
    far[0, 0] = MAX_SETPOINT  # the bound itself flies, saturated
    sim.step(ClusterSetpoint(far))
    assert np.isfinite(sim.state.pos).all()
