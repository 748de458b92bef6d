"""The order the parallel report runs its jobs in: dependencies first, the longest critical path first.

A job is a shared computation (:mod:`synth.report.shared`) or a section; it
may need other jobs (a section's ``NEEDS``, a shared computation's
``SHARED_NEEDS``) and starts when all of them are done.  Every job is one
CPU-bound process, and at most ``slots`` run at once.  Among the jobs that
are ready, the one with the longest critical path (its own cost plus the
longest chain of jobs that wait for it, :func:`critical_path_lengths`) starts
first.  :func:`estimate_schedule` plays the same policy with given costs (CPU
seconds) and no load, which is what the report's wall time is on that many
idle cores.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Mapping, Sequence

from ..errors import SynthError

__all__ = ["Scheduler", "ScheduleEstimate", "critical_path_lengths", "estimate_schedule"]


def _check(deps: Mapping[str, Sequence[str]]) -> None:
    for job, needs in deps.items():
        missing = [d for d in needs if d not in deps]
        if missing:
            raise SynthError(f"job {job!r} needs {missing}, which are not jobs of the report")
    seen: dict[str, int] = {}

    def visit(job: str, path: tuple[str, ...]) -> None:
        if seen.get(job) == 2:
            return
        if seen.get(job) == 1:
            raise SynthError(f"the report's jobs depend on each other in a cycle: {' -> '.join(path + (job,))}")
        seen[job] = 1
        for d in deps[job]:
            visit(d, path + (job,))
        seen[job] = 2

    for job in deps:
        visit(job, ())


def critical_path_lengths(deps: Mapping[str, Sequence[str]], cost: Callable[[str], float]) -> dict[str, float]:
    """Each job's cost plus the longest chain of costs of the jobs that (transitively) wait for it.

    Parameters
    ----------
    deps : mapping
        Job -> the jobs it needs (all of them keys of ``deps``).
    cost : callable
        ``cost(job)``: its CPU seconds.

    Returns
    -------
    dict
        Job -> length of the longest dependency chain that starts with it (seconds).

    Raises
    ------
    SynthError
        When a job needs a job that is not in ``deps``, or the dependencies form a cycle.
    """
    _check(deps)
    waiting: dict[str, list[str]] = {job: [] for job in deps}
    for job, needs in deps.items():
        for d in needs:
            waiting[d].append(job)
    out: dict[str, float] = {}

    def length(job: str) -> float:
        if job not in out:
            out[job] = cost(job) + max((length(w) for w in waiting[job]), default=0.0)
        return out[job]

    for job in deps:
        length(job)
    return out


class Scheduler:
    """Which jobs to start now: those whose needs are done, longest critical path first, at most ``slots``.

    Parameters
    ----------
    deps : mapping
        Job -> the jobs it needs.
    cost : callable
        ``cost(job)``: its estimated CPU seconds (sets the priorities only).
    slots : int
        Jobs running at once (each job is one CPU-bound process).
    """

    def __init__(self, deps: Mapping[str, Sequence[str]], cost: Callable[[str], float], slots: int):
        if slots < 1:
            raise SynthError(f"a schedule needs at least one slot, got {slots}")
        self.deps = {job: tuple(needs) for job, needs in deps.items()}
        self.priority = critical_path_lengths(self.deps, cost)
        self.slots = slots
        order = {job: i for i, job in enumerate(self.deps)}
        self._key = lambda job: (-self.priority[job], order[job])
        self.done: set[str] = set()
        self.running: set[str] = set()

    def start(self) -> list[str]:
        """The jobs to start now (marked running), in priority order; empty when no slot is free."""
        ready = sorted((job for job, needs in self.deps.items()
                        if job not in self.done and job not in self.running and all(d in self.done for d in needs)),
                       key=self._key)
        chosen = ready[:max(0, self.slots - len(self.running))]
        self.running.update(chosen)
        return chosen

    def finish(self, job: str) -> None:
        """Mark the running job ``job`` done.

        Parameters
        ----------
        job : str
            A job returned by :meth:`start`.
        """
        self.running.remove(job)
        self.done.add(job)

    @property
    def finished(self) -> bool:
        """Every job is done."""
        return len(self.done) == len(self.deps)


@dataclass(frozen=True, kw_only=True)
class ScheduleEstimate:
    """The schedule :class:`Scheduler` makes with given job costs on idle cores.

    Attributes
    ----------
    makespan : float
        Time until the last job ends (the report's wall time on ``slots`` idle cores, in the
        units of the costs).
    critical_path : float
        Length of the longest dependency chain (no schedule ends sooner).
    total : float
        Sum of the costs (``total / slots`` is the other lower bound).
    slots : int
    starts : dict
        Job -> (start, end).
    """

    makespan: float
    critical_path: float
    total: float
    slots: int
    starts: dict

    def to_dict(self) -> dict:
        return {"makespan": self.makespan, "critical_path": self.critical_path, "total": self.total,
                "slots": self.slots, "starts": {k: list(v) for k, v in self.starts.items()}}


def estimate_schedule(deps: Mapping[str, Sequence[str]], cost: Mapping[str, float], slots: int) -> ScheduleEstimate:
    """Play :class:`Scheduler` with known costs: when each job starts and ends on ``slots`` idle cores.

    Parameters
    ----------
    deps : mapping
        Job -> the jobs it needs.
    cost : mapping
        Job -> its CPU seconds (for example ``report.json``'s ``_cpu_s``).
    slots : int
        Cores (jobs at once).

    Returns
    -------
    ScheduleEstimate
    """
    sched = Scheduler(deps, lambda job: cost[job], slots)
    now, end, starts = 0.0, {}, {}
    while not sched.finished:
        for job in sched.start():
            starts[job] = (now, now + cost[job])
            end[job] = now + cost[job]
        job = min(sched.running, key=lambda j: (end[j], j))
        now = end.pop(job)
        sched.finish(job)
    paths = critical_path_lengths(deps, lambda job: cost[job])
    return ScheduleEstimate(makespan=now, critical_path=max(paths.values(), default=0.0),
                            total=sum(cost[j] for j in deps), slots=slots, starts=starts)
