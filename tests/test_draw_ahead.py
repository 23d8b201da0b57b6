"""A large NumPy batch draws its normals on another thread, with BLAS on one: the same bits."""

import multiprocessing
import sys

import numpy as np
import pytest
from test_sim import assert_same, mission_like, snapshot
from threadpoolctl import ThreadpoolController

from an_envs import draw_ahead
from an_envs.sensors import SensorConfig
from an_envs.sim import ClusterSim

# draw_ahead.MIN_BATCH clusters draw ahead; 8 do not.
BIG, SMALL = 512, 8


def counting_draws_ahead(monkeypatch) -> list:
    """Record every DrawAhead the simulator starts (its count of normals)."""
    started = []
    real = draw_ahead.DrawAhead.__init__

    def init(self, rng, count):
        started.append(count)
        real(self, rng, count)

    monkeypatch.setattr(draw_ahead.DrawAhead, "__init__", init)
    return started


def flight(sim, steps, partial_reset_at):
    """:func:`test_sim.mission_like`, a third of the clusters restarted out of phase midway."""
    R0 = sim.kin.inverse(sim.kin.nominal(position=(0.0, 0.0, 60.0)))
    sim.reset(R0)
    trace = mission_like(sim, partial_reset_at)
    sim.reset(R0, mask=np.arange(sim.batch_size) % 3 == 0)
    return trace + mission_like(sim, steps - partial_reset_at), sim.rng.bit_generator.state


# Noiseless samples (GPS, compass and scalar sigma 0) draw no sample normals; the rates and the
# gusts still draw, ahead.
@pytest.mark.parametrize("sensors", [None, SensorConfig(gps_sigma=0.0, yaw_sigma=0.0,
                                                        scalar_sigma=0.0)])  # fmt: skip
def test_a_batch_flies_the_same_bits_with_its_normals_drawn_ahead_or_not(monkeypatch, sensors):
    started = counting_draws_ahead(monkeypatch)
    ahead = flight(ClusterSim("tetrahedron", "plume_1", batch_size=BIG, rng=3, sensors=sensors),
                   24, 13)  # fmt: skip
    steps_ahead = len(started)
    monkeypatch.setenv("AN_ENVS_DRAW_THREAD", "0")
    here = ClusterSim("tetrahedron", "plume_1", batch_size=BIG, rng=3, sensors=sensors)
    assert not here._draws_ahead
    here_flight = flight(here, 24, 13)
    assert steps_ahead == 24 and len(started) == 24  # every step drew ahead, then none did
    # In phase, then out of phase (the partial reset): the counts differ by the sampling rows,
    # which draw nothing when the samples are noiseless.
    assert len(set(started)) >= (3 if sensors is None else 1)
    for a, b in zip(ahead[0], here_flight[0]):
        for x, y in zip(a, b):
            np.testing.assert_array_equal(x, y)
    assert ahead[1] == here_flight[1]


def test_a_small_batch_and_numbas_batches_draw_on_the_calling_thread(monkeypatch):
    started = counting_draws_ahead(monkeypatch)
    small = ClusterSim("tetrahedron", "plume_1", batch_size=SMALL, rng=3)
    assert not small._draws_ahead  # not even on a step on which every cluster samples
    flight(small, 12, 5)
    assert started == []
    pytest.importorskip("numba")
    assert not ClusterSim("tetrahedron", batch_size=BIG, backend="numba")._draws_ahead


def test_a_step_rejected_after_its_draw_began_changes_nothing_not_even_the_stream(monkeypatch):
    started = counting_draws_ahead(monkeypatch)
    calls = {"n": 0}

    def flaky(p, t):  # fine for the reset and its sample, NaN at the next sample
        calls["n"] += 1
        return np.full(p.shape[:-1], np.nan if calls["n"] > 1 else 1.0)

    sim = ClusterSim("tetrahedron", flaky, batch_size=BIG, rng=0)
    sim.reset(sim.kin.inverse(sim.kin.nominal()))
    for _ in range(9):  # up to the step before the next 1 Hz sample
        sim.step()
    before = snapshot(sim)
    n_started = len(started)
    with pytest.raises(ValueError, match="non-finite"):
        sim.step()
    assert len(started) == n_started + 1  # the draw had begun when the field failed
    assert_same(before, snapshot(sim))


def test_normals_are_handed_out_in_order_and_a_miscount_is_an_error():
    flat = np.random.default_rng(1).standard_normal(20)
    normals = draw_ahead.Normals(flat)
    np.testing.assert_array_equal(normals.standard_normal((2, 3)), flat[:6].reshape(2, 3))
    np.testing.assert_array_equal(normals.standard_normal(4), flat[6:10])
    with pytest.raises(RuntimeError, match="took 10 of the 20"):
        normals.finish()
    with pytest.raises(RuntimeError, match="more normals than were drawn ahead"):
        normals.standard_normal((3, 4))
    exact = draw_ahead.Normals(flat)
    exact.standard_normal((4, 5))
    exact.finish()


def blas_threads() -> list[int]:
    return [lib["num_threads"] for lib in ThreadpoolController().select(user_api="blas").info()]


@pytest.mark.parametrize("batch", [BIG, SMALL])
def test_a_batch_steps_and_resets_with_one_blas_thread_and_puts_the_count_back(batch):
    # The products of a batch's gust filters would otherwise take other last bits on another
    # count of OpenBLAS threads (docs/paper-notes.md, "Same seed, another thread count").
    seen = []

    def field(p, t):  # read inside the reset and the sampling steps
        seen.append(blas_threads())
        return np.ones(p.shape[:-1])

    controller = ThreadpoolController()
    with controller.limit(limits=2, user_api="blas"):
        outside = blas_threads()
        assert 2 in outside
        sim = ClusterSim("tetrahedron", field, batch_size=batch, rng=0)
        sim.reset(sim.kin.inverse(sim.kin.nominal()))
        for _ in range(10):
            sim.step()
        assert blas_threads() == outside
    assert len(seen) == 2  # the reset's sample and the 1 Hz sample
    assert all(counts == [1] * len(outside) for counts in seen)


def test_one_cluster_never_limits_blas():
    seen = []

    def field(p, t):
        seen.append(blas_threads())
        return np.ones(p.shape[:-1])

    with ThreadpoolController().limit(limits=2, user_api="blas"):
        outside = blas_threads()
        sim = ClusterSim("tetrahedron", field, rng=0)
        sim.reset(sim.kin.inverse(sim.kin.nominal()))
    assert seen == [outside]


def _child_steps(sim, queue):
    sim.step()
    queue.put((sim.state.pos, sim.rng.bit_generator.state))


@pytest.mark.skipif(sys.platform != "linux", reason="fork is Linux's default start method")
def test_a_forked_child_draws_ahead_on_a_worker_of_its_own():
    # The parent's worker thread is not running in a forked child: submitting to it there
    # would wait for ever.
    sim = ClusterSim("tetrahedron", "seek_static", batch_size=BIG, rng=4)
    sim.reset(sim.kin.inverse(sim.kin.nominal()))
    sim.step()  # the parent's worker now exists
    ctx = multiprocessing.get_context("fork")
    queue = ctx.Queue()
    child = ctx.Process(target=_child_steps, args=(sim, queue))
    child.start()
    try:
        pos, stream = queue.get(timeout=60)
    finally:
        child.join(timeout=30)
        if child.is_alive():
            child.kill()
    sim.step()
    np.testing.assert_array_equal(pos, sim.state.pos)
    assert stream == sim.rng.bit_generator.state
