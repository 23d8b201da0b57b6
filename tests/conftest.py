import dataclasses

import numpy as np
import pytest

from an_envs.cluster import Prism, Tetrahedron


@pytest.fixture(params=["tetrahedron", "prism"])
def kin(request):
    return Tetrahedron() if request.param == "tetrahedron" else Prism()


def wrapped(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def random_cluster(kin, rng, batch=16):
    """Cluster poses scattered around the nominal shape (lengths +-20 %, angles +-0.15 rad)."""
    C0 = kin.nominal(position=(50.0, -20.0, 120.0), attitude=(0.1, -0.15, 0.7))
    noise = np.where(
        kin.angle_mask,
        rng.uniform(-0.15, 0.15, (batch, kin.dim)),
        rng.uniform(-0.2, 0.2, (batch, kin.dim)) * np.abs(C0).clip(min=1.0),
    )
    return C0 + noise


def axes_box(ax) -> tuple[np.ndarray, np.ndarray]:
    """The 3D matplotlib ``ax``'s limits as ``(lo, hi)`` corners."""
    lims = (ax.get_xlim(), ax.get_ylim(), ax.get_zlim())
    return np.array([lim[0] for lim in lims]), np.array([lim[1] for lim in lims])


def assert_lines_inside_limits(ax) -> None:
    """Every finite point of every line on the 3D ``ax`` lies inside its axis limits."""
    lo, hi = axes_box(ax)
    for line in ax.lines:
        points = np.column_stack([np.asarray(v, float) for v in line.get_data_3d()])
        points = points[np.isfinite(points).all(axis=1)]
        assert ((points >= lo - 1e-6) & (points <= hi + 1e-6)).all(), line.get_label()


def rows_of(truth):
    """A batched :class:`~an_envs.envs.tasks.Truth`'s clusters, each a batch of one (copies)."""
    from an_envs.envs.tasks import Truth

    return [Truth(*(np.array(x[i : i + 1]) for x in dataclasses.astuple(truth)))
            for i in range(len(truth.t))]  # fmt: skip


def assert_judged_alone_as_in_batch(batch, alone, truths, steps, dt, state) -> set[int]:
    """Judge the same truths with ``batch``, a task bound to B clusters, and ``alone``, B tasks
    bound to one each, as a single env judges (``evaluate_one``): every cluster's reward,
    success, phase and info alone must be its batch row's, bit for bit, as the row's numbers
    (a float, a bool, a NumPy integer and NumPy scalars of the row's dtypes), and its ``state``
    attributes the batch's row, dtype for dtype.

    ``truths(k)`` is step ``k``'s batched truth. Returns the phases the batch judged.
    """
    prev = truths(0)
    prev_rows, seen = rows_of(prev), set()
    for k in range(1, steps):
        now = truths(k)
        rows = rows_of(now)
        reward, info, success, phase = batch.evaluate(now, prev, dt)
        for i, task in enumerate(alone):
            r1, info1, s1, p1 = task.evaluate_one(rows[i], prev_rows[i], dt)
            assert sorted(info1) == sorted(info)
            assert type(r1) is float and type(s1) is bool, (k, i)
            numbers = [(np.float64(r1), reward), (np.bool_(s1), success), (p1, phase)]
            numbers += [(info1[key], info[key]) for key in info]
            for one, whole in numbers:
                assert type(one) is type(whole[i]), (k, i)
                assert one.tobytes() == whole[i].tobytes(), (k, i)
            for name in state:
                one, whole = getattr(task, name), getattr(batch, name)
                assert one.dtype == whole.dtype, (k, i)
                assert one.tobytes() == whole[i : i + 1].tobytes(), (k, i)
        seen.update(phase.tolist())
        prev, prev_rows = now, rows
    return seen
