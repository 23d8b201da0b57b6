"""A batch step's normals, drawn on a second thread while its physics runs on the first.

A NumPy step of many clusters spends a fifth of its time drawing normals (the gust filters' of
eq 3 and the sensors'), and none of that draw depends on the step's physics: the count is known
when the step starts. NumPy's generator lets the GIL go while it fills an array, and so do
NumPy's ufuncs on large arrays, so the draw can run on the machine's other core while eq 8 and
eq 2 run on this one.

The stream does not change. One draw of the step's whole count takes the same normals, in the
same order, as the draws the step would otherwise take one after the other (the numba backend's
period already draws them in one call); :class:`Normals` hands them out in that order and checks
that the step took exactly what was drawn. Nothing else touches the generator until the step
has the result. A step rejected after the draw began waits for it and puts the generator's state
back, so a rejected step still leaves the stream as it was.

One worker thread serves the process, created on first use and forgotten in a forked child
(whose copy of it would not run). ``AN_ENVS_DRAW_THREAD=0`` in the environment, read when a
simulator is built, keeps every draw on the calling thread (for a process that already has a
job for each core, such as one of N subprocess envs on N cores).
"""

from __future__ import annotations

import math
import os
from concurrent.futures import Future, ThreadPoolExecutor

import numpy as np

#: Fewest clusters in a batch that draws ahead. The worker can start its draw, and hand it back,
#: only when this thread lets the GIL go, which NumPy's ufuncs do only on arrays of more than
#: 500 elements; a batch's per-cluster arrays have B. Below it the worker waits for the step to
#: ask for its normals, and the hand-off is cost alone: 0.87x-0.95x for 64-128 tetrahedra and
#: 0.99x-1.01x for 64-256 prisms, against 1.07x and 1.12x at 512
#: (``examples/draw_ahead_ab.py --every-size``).
MIN_BATCH = 512

_worker: ThreadPoolExecutor | None = None


def _forget_worker() -> None:
    global _worker
    _worker = None


if hasattr(os, "register_at_fork"):  # a forked child has no thread behind the parent's worker
    os.register_at_fork(after_in_child=_forget_worker)


def enabled() -> bool:
    """Whether this process draws a large batch's normals on the worker thread."""
    return os.environ.get("AN_ENVS_DRAW_THREAD", "1").strip() != "0"


def _pool() -> ThreadPoolExecutor:
    global _worker
    if _worker is None:
        _worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix="an_envs-draws")
    return _worker


class Normals:
    """Normals drawn ahead, handed out as consecutive calls of ``standard_normal`` would draw them.

    Stands in for the generator where a step draws its normals (:meth:`WindField.step
    <an_envs.wind.WindField.step>`, :meth:`Sensors.rate_noise
    <an_envs.sensors.Sensors.rate_noise>`, :meth:`Sensors.sample_noise
    <an_envs.sensors.Sensors.sample_noise>`).
    """

    def __init__(self, flat: np.ndarray) -> None:
        self._flat = flat
        self._taken = 0

    def standard_normal(self, shape: int | tuple[int, ...]) -> np.ndarray:
        """The next ``shape`` of the normals, in the order the generator drew them."""
        shape = (shape,) if isinstance(shape, int) else tuple(shape)
        k = math.prod(shape)
        start, self._taken = self._taken, self._taken + k
        if self._taken > self._flat.size:
            raise RuntimeError(
                f"the step took more normals than were drawn ahead ({self._taken} of "
                f"{self._flat.size}): the count drawn ahead no longer matches the step's draws"
            )
        return self._flat[start : self._taken].reshape(shape)

    def finish(self) -> None:
        """Check that the step took every normal drawn for it (else the stream would shift)."""
        if self._taken != self._flat.size:
            raise RuntimeError(
                f"the step took {self._taken} of the {self._flat.size} normals drawn ahead: the "
                "count drawn ahead no longer matches the step's draws"
            )


class DrawAhead:
    """``rng.standard_normal(count)`` started on the worker thread; :meth:`normals` waits for it.

    Use it as a context manager around the rest of the step: an error inside waits for the
    draw and puts the generator back as it was (:meth:`cancel`). Until :meth:`normals` or
    :meth:`cancel` returns, nothing else may draw from ``rng``.
    """

    def __init__(self, rng: np.random.Generator, count: int) -> None:
        self._rng = rng
        self._state = rng.bit_generator.state
        self._future: Future = _pool().submit(rng.standard_normal, count)

    def __enter__(self) -> DrawAhead:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is not None:
            self.cancel()

    def normals(self) -> Normals:
        """The drawn normals (waits for the worker)."""
        return Normals(self._future.result())

    def cancel(self) -> None:
        """Wait for the draw and put the generator back as it was before it."""
        self._future.exception()  # waits; the caller's own error is the one to raise
        self._rng.bit_generator.state = self._state
