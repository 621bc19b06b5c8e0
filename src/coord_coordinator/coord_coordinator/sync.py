"""Grouping the arms' contact states into steps.

Two drivers are never in step: their stamps for one physical step differ by a
skew, and a real cell's clocks start anywhere. So a step is one state per
needed source (each arm of the group, and the object odometry when that is the
state source), their stamps within `tolerance` of each other; states are only
ever compared with each other, never with a clock. A state that can no longer
become part of a step (every other source has moved past it) is dropped and
counted. In lockstep with the bridge the grouping is the same every run.
"""

from __future__ import annotations

from collections import deque
from typing import Any

MAX_PENDING = 16  # per source: a lagging source beyond this loses its oldest states


class StepSync:
    def __init__(self, tolerance_ns: int):
        if tolerance_ns < 0:
            raise ValueError("tolerance must be >= 0")
        self.tolerance_ns = tolerance_ns
        self._pending: dict[str, deque[tuple[int, Any]]] = {}
        self.last_used: dict[str, int] = {}  # per source: stamp of its state in the last step formed
        self.origin: dict[str, int] = {}  # per source: the first stamp seen (the start of the run)
        self.dropped: dict[str, int] = {}  # per source: states that could not join a step

    def add(self, source: str, ns: int, value: Any, needed: bool) -> None:
        """A source's state. ValueError if it is not newer than the last one used or
        received; a source no step needs now is not kept (a state from before a join
        request never forms a step)."""
        self.origin.setdefault(source, ns)
        q = self._pending.setdefault(source, deque())
        if not needed:
            q.clear()
            return
        last = self.last_used.get(source)
        if last is not None and ns <= last:
            raise ValueError(f"stamped {ns} ns, not newer than the {last} ns of the last step")
        if q and ns <= q[-1][0]:
            raise ValueError(f"stamped {ns} ns, not newer than the {q[-1][0]} ns received before")
        q.append((ns, value))
        if len(q) > MAX_PENDING:
            q.popleft()
            self.dropped[source] = self.dropped.get(source, 0) + 1

    def next_step(self, needed: list[str]) -> dict[str, tuple[int, Any]] | None:
        """The oldest complete step over `needed`, removed from the queues; None while
        one of them has not reported. States left behind are dropped (counted)."""
        if not needed:
            return None
        while True:
            heads = {}
            for s in needed:
                q = self._pending.get(s)
                if not q:
                    return None
                heads[s] = q[0][0]
            lo, hi = min(heads.values()), max(heads.values())
            if hi - lo <= self.tolerance_ns:
                step = {s: self._pending[s].popleft() for s in needed}
                for s, (ns, _) in step.items():
                    self.last_used[s] = ns
                return step
            for s, ns in heads.items():  # nobody else will ever report this close to them
                if ns < hi - self.tolerance_ns:
                    self._pending[s].popleft()
                    self.dropped[s] = self.dropped.get(s, 0) + 1
