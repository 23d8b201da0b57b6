"""BLAS on one thread while a batch steps or resets, so that its bits do not depend on the cores.

A batch's gust filters (eq 3) are matrix products, ``(5 B, m) @ (m, m)`` and the like, which
NumPy hands to its BLAS. OpenBLAS splits a product this size over its threads, one per core, and
the rows at the edge of each thread's share go through another kernel: the same seed then flew a
300-cluster batch to other bits with OpenBLAS on one thread than on two (``trajectory_hash.py``,
and so on any machine with another count of cores, or under ``OPENBLAS_NUM_THREADS``). The
threads gain these thin products little, if anything (one thread against two stayed at the
edge of the machine's noise: docs/performance.md), and after each product OpenBLAS keeps its
other thread spinning on the other core, where it delays the step's normals drawn ahead
(:mod:`an_envs.draw_ahead`) by about a scheduler's time slice.

So a batch's step and reset run with every BLAS library on one thread, as scikit-learn does
around its own threaded loops (with ``threadpoolctl``, which finds the libraries NumPy and SciPy
loaded), and put back the counts they found. The limit is process-wide while it holds: another
thread's product in those milliseconds runs on one thread too. One cluster's products are far
too small for BLAS to split, so a single env never sets it.
"""

from __future__ import annotations

_controllers: list | None = None


def _blas_controllers() -> list:
    """The controller of each BLAS library loaded, from threadpoolctl (found once per process)."""
    global _controllers
    if _controllers is None:
        from threadpoolctl import ThreadpoolController

        _controllers = list(ThreadpoolController().select(user_api="blas").lib_controllers)
    return _controllers


class OneBlasThread:
    """Context manager: every BLAS library on one thread inside, its own count restored after.

    Reentrant (an inner one finds one thread and puts back one).
    """

    __slots__ = ("_before",)

    def __enter__(self) -> OneBlasThread:
        controllers = _blas_controllers()
        self._before = [c.get_num_threads() for c in controllers]
        for c, before in zip(controllers, self._before):
            if before != 1:
                c.set_num_threads(1)
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        for c, before in zip(_blas_controllers(), self._before):
            if before != 1:
                c.set_num_threads(before)
