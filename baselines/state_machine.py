"""Explicit mission state machines: an Enum of states, a transition table, a log.

Batched: one machine tracks B envs. ``fire(cause, mask, t)`` moves every env in ``mask`` whose
current state has an entry for ``cause`` in the table, and logs ``(env, t, from, to, cause)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np


@dataclass(frozen=True)
class TransitionRecord:
    """One logged transition."""

    env: int
    t: float
    source: str
    target: str
    cause: str


class StateMachine:
    """States of B envs under a fixed transition table ``{(state, cause): next_state}``."""

    def __init__(self, states: type[IntEnum], table: dict, initial: IntEnum, batch: int) -> None:
        self.states = states
        self.table = dict(table)
        self.initial = initial
        self.state = np.full(batch, int(initial))
        self.log: list[TransitionRecord] = []

    def resize(self, batch: int) -> None:
        """Track ``batch`` envs, all in the initial state."""
        self.state = np.full(batch, int(self.initial))

    def reset(self, mask: np.ndarray) -> None:
        """Put the envs in ``mask`` back in the initial state."""
        self.state[mask] = int(self.initial)

    def is_in(self, state: IntEnum) -> np.ndarray:
        """Boolean mask of envs in ``state``."""
        return self.state == int(state)

    def fire(self, cause: str, mask: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Apply ``cause`` where ``mask`` holds and the table allows; returns who moved."""
        moved = np.zeros(len(self.state), bool)
        # Most steps nothing fires, and the table need not be walked (a count: ndarray.any's
        # wrapper costs more than the test on one env).
        if not np.count_nonzero(mask):
            return moved
        # Each env moves at most once, from the state it was in: with (A, c) -> B and (B, c) -> C
        # in the table, an env in A goes to B, not on to C within the same fire.
        current = self.state.copy()
        for (source, c), target in self.table.items():
            if c != cause:
                continue
            hit = mask & (current == int(source))
            if not np.count_nonzero(hit):  # the cause holds, but no env is in its source state
                continue
            for env in np.flatnonzero(hit):
                self.log.append(
                    TransitionRecord(int(env), float(t[env]), source.name, target.name, cause)
                )
            self.state[hit] = int(target)
            moved |= hit
        return moved
