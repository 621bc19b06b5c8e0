"""Grouping the arms' contact states into steps.

Two drivers are never in step: their stamps for one physical step differ by a
skew, and a real cell's clocks start anywhere. So a step is one state per
needed source (each arm of the group, and the object odometry when that is the
state source), their stamps within `tolerance` of each other; states are only
ever compared with each other, never with a clock. The step formed is the
newest complete one: the newest state of the source that lags most, with each
other source's state nearest to it. States older than a step formed are
dropped and counted (in realtime a source that lags behind is caught up, never
waited for). In lockstep with the bridge one state per source is pending at a
time, so the grouping is the same every run.

A source no step needs (an arm outside the group) keeps its newest state aside:
when its join request lands between its state of a step and the others' (topics
from different processes arrive in any order), that state still completes the
others' step, instead of the step being lost and every arm timing out on it. It
never forms a step of its own: a step needs a state that came after the request.

A source that is gone (a lost arm, docs/modes.md) is forgotten: its pending states
are dropped, and the steps are formed without it once it is no longer needed. How
far a source's newest stamp lags the others' (`lag_ns`) is how a coordinator tells a
source that stopped from one that is merely late.
"""

from __future__ import annotations

from collections import deque
from typing import Any

MAX_PENDING = 256  # per source: how far one arm may lag another (in states) and still be paired


class StepSync:
    def __init__(self, tolerance_ns: int):
        if tolerance_ns < 0:
            raise ValueError("tolerance must be >= 0")
        self.tolerance_ns = tolerance_ns
        self._pending: dict[str, deque[tuple[int, Any]]] = {}
        self.last_used: dict[str, int] = {}  # per source: stamp of its state in the last step formed
        self.origin: dict[str, int] = {}  # per source: the first stamp seen (the start of the run)
        self.dropped: dict[str, int] = {}  # per source: states that could not join a step
        self._idle: dict[str, tuple[int, Any]] = {}  # a source no step needed: its newest state
        self.newest: dict[str, int] = {}  # per source: the newest stamp received (needed or not)

    def add(self, source: str, ns: int, value: Any, needed: bool) -> None:
        """A source's state. ValueError if it is not newer than the last one used or
        received; of a source no step needs now only the newest is kept aside."""
        self.origin.setdefault(source, ns)
        q = self._pending.setdefault(source, deque())
        if not needed:
            q.clear()
            self._idle[source] = (ns, value)
            self.newest[source] = ns
            return
        self._idle.pop(source, None)  # its own state now: the one kept aside is superseded
        last = self.last_used.get(source)
        if last is not None and ns <= last:
            raise ValueError(f"stamped {ns} ns, not newer than the {last} ns of the last step")
        if q and ns <= q[-1][0]:
            raise ValueError(f"stamped {ns} ns, not newer than the {q[-1][0]} ns received before")
        q.append((ns, value))
        self.newest[source] = ns
        if len(q) > MAX_PENDING:
            q.popleft()
            self.dropped[source] = self.dropped.get(source, 0) + 1

    def forget(self, source: str) -> None:
        """A source that is gone: its pending states (and any kept aside) are dropped,
        uncounted; a state it sends later is taken as any other's."""
        self._pending.pop(source, None)
        self._idle.pop(source, None)

    def lag_ns(self, sources: list[str]) -> dict[str, int]:
        """Per source of `sources`: how far its newest stamp lags the newest of the
        others' (0 for the newest); a source that has sent nothing yet lags from the
        earliest first stamp among them. Empty with fewer than two sources heard."""
        heard = [self.newest[s] for s in sources if s in self.newest]
        if len(sources) < 2 or not heard:
            return {}
        top = max(heard)
        start = min(self.origin[s] for s in sources if s in self.origin)
        return {s: top - self.newest.get(s, start) for s in sources}

    def next_step(self, needed: list[str]) -> dict[str, tuple[int, Any]] | None:
        """The newest complete step over `needed`, removed from the queues (older
        states with it, counted as dropped); None while one of them has not reported
        or no set of states lies within the tolerance."""
        if not needed:
            return None
        queues, fillers = {}, {}
        for s in needed:
            q = self._pending.get(s)
            if q:
                queues[s] = q
            elif s in self._idle:
                fillers[s] = self._idle[s]  # a joiner's state from just before its request
            else:
                return None
        if not queues:
            return None
        slow = min(queues, key=lambda s: queues[s][-1][0])  # the source whose newest state is the oldest
        tol = self.tolerance_ns
        q_slow = queues[slow]
        for i in range(len(q_slow) - 1, -1, -1):
            ref = q_slow[i][0]
            pick = {slow: i}
            for s in queues:
                if s != slow:
                    j = _nearest(queues[s], ref)
                    if abs(queues[s][j][0] - ref) > tol:
                        break
                    pick[s] = j
            else:
                stamps = [queues[s][j][0] for s, j in pick.items()] + [ns for ns, _ in fillers.values()]
                if max(stamps) - min(stamps) > tol:
                    continue
                step = {}
                for s, j in pick.items():
                    q = queues[s]
                    for _ in range(j):  # older than the state used: never part of a step now
                        q.popleft()
                        self.dropped[s] = self.dropped.get(s, 0) + 1
                    step[s] = q.popleft()
                for s, state in fillers.items():
                    step[s] = state
                    del self._idle[s]
                for s, (ns, _) in step.items():
                    self.last_used[s] = ns
                return step
        return None


def _nearest(q: deque[tuple[int, Any]], ns: int) -> int:
    """Index of the state of `q` (stamp order) whose stamp is nearest `ns`."""
    j = len(q) - 1
    while j > 0 and q[j - 1][0] >= ns:  # from the newest back: a lagging source is near the end
        j -= 1
    if j > 0 and abs(q[j - 1][0] - ns) < abs(q[j][0] - ns):
        j -= 1
    return j
