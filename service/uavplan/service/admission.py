"""Admission control: a fixed number of solver threads and a short queue in front of them.

A request takes its :class:`Seat` (a slot or a place in the queue) as it arrives, before its
body is parsed, so one that finds every slot busy and the queue full is refused at once
(:class:`Overloaded`, 429 with ``Retry-After``) instead of burning its budget in a queue, and
without the cost of validating a body that will not be planned. A queued request whose budget
runs out before a slot frees is taken off the queue and refused (:class:`BudgetSpentQueueing`)
when its budget ends, not later. A slot is a thread of the pool's own executor, so a solve that
the service has stopped waiting for (the backstop timeout) still holds its slot until it really
returns: never more solves run at once than there are slots.

Runs on asyncio (uvicorn's loop): a finishing thread wakes its waiter through the loop.
"""

from __future__ import annotations

import asyncio
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from typing import TypeVar

import anyio

T = TypeVar("T")

#: The budget a job gets when none is left, ms: the planner then gives its own deadline answer.
MIN_BUDGET_MS = 0.001


class Overloaded(Exception):
    """Every slot is busy and the queue is full."""


class BudgetSpentQueueing(Exception):
    """The request's budget ran out while it waited for a slot."""

    def __init__(self, waited_s: float) -> None:
        super().__init__(f"waited {waited_s * 1e3:.0f} ms for a solver slot; the time budget ran out")
        self.waited_s = waited_s


class Abandoned(Exception):
    """The solve outlived the backstop; it keeps its slot until it returns."""


@dataclass
class Timing:
    """Where a request's time went: waiting for a solver slot, then solving."""

    queued_s: float = 0.0
    solved_s: float = 0.0
    #: Every slot was busy when it came: it waited behind other solves.
    had_to_queue: bool = False


class Seat:
    """A request's place among the pool's slots and queue, from its arrival until its job
    returns. Used as a context manager: a request that ends before it hands its seat to a job
    (a body refused as invalid, say) gives it back on leaving."""

    def __init__(self, pool: SolverPool) -> None:
        self._pool = pool
        #: Every slot was busy when it came: its job waits behind other solves.
        self.must_queue = pool._admit()
        self._held = True

    def hand_over(self, future: Future[T]) -> None:
        """From now on ``future``'s end gives the seat back."""
        self._held = False
        future.add_done_callback(self._pool._release)

    def __enter__(self) -> Seat:
        return self

    def __exit__(self, *_: object) -> None:
        if self._held:
            self._held = False
            self._pool._release(None)


class SolverPool:
    """``slots`` solver threads and at most ``queue`` requests waiting for one."""

    def __init__(self, slots: int, queue: int) -> None:
        self.slots, self.queue = slots, queue
        self._executor = ThreadPoolExecutor(max_workers=slots, thread_name_prefix="uavplan-solver")
        self._lock = threading.Lock()
        self._admitted = 0  # seats taken and not given back: parsing, queued or running
        self._running = 0

    def running(self) -> int:
        return self._running

    def queued(self) -> int:
        return max(self._admitted - self._running, 0)

    def shutdown(self) -> None:
        self._executor.shutdown(wait=False, cancel_futures=True)

    def _admit(self) -> bool:
        """Counts the request in; whether it must queue (every slot busy)."""
        with self._lock:
            if self._admitted >= self.slots + self.queue:
                raise Overloaded
            self._admitted += 1
            return self._admitted > self.slots

    def seat(self) -> Seat:
        """A seat for a request arriving now; :class:`Overloaded` when none is free."""
        return Seat(self)

    def _release(self, _: Future[T] | None) -> None:
        with self._lock:
            self._admitted -= 1

    def _work(
        self,
        job: Callable[[float], T],
        *,
        arrived: float,
        budget_s: float,
        must_queue: bool,
        timing: Timing,
        on_start: Callable[[], None] = lambda: None,
    ) -> Callable[[], T]:
        """``job`` as the executor runs it: counted as running, given what is left of its budget
        (:class:`BudgetSpentQueueing` when it waited the whole budget away)."""
        submitted = time.perf_counter()

        def work() -> T:
            began = time.perf_counter()
            timing.queued_s = max(timing.queued_s, began - submitted)
            with self._lock:
                self._running += 1
            try:
                on_start()
                remaining_s = budget_s - (began - arrived)
                if remaining_s <= 0 and must_queue:
                    raise BudgetSpentQueueing(began - submitted)
                return job(max(remaining_s * 1e3, MIN_BUDGET_MS))
            finally:
                timing.solved_s += time.perf_counter() - began
                with self._lock:
                    self._running -= 1

        return work

    async def run_batch(
        self,
        jobs: Sequence[tuple[Callable[[float], T], float]],
        *,
        seat: Seat,
        arrived: float,
        backstop_s: float,
        timing: Timing,
    ) -> list[T | Exception]:
        """Each ``(job, budget_s)`` on the solver threads, in one request's ``seat``. Its jobs share
        the executor's threads with every other solve, so never more than ``slots`` run at once,
        and each job's budget counts from ``arrived``: a job gets what is left of it when it
        starts, and one that waited behind the others until none was left is
        :class:`BudgetSpentQueueing`. A job's exception is its result, in place;
        jobs not done after ``backstop_s`` are :class:`Abandoned` (and dropped if not started).
        ``timing`` sums the solving time and keeps the longest wait."""
        if not jobs:
            return []
        timing.had_to_queue = seat.must_queue
        loop = asyncio.get_running_loop()
        all_done = asyncio.Event()
        left = len(jobs)
        lock = threading.Lock()

        last_done: Future[None] = Future()
        seat.hand_over(last_done)  # the batch holds its seat until its last job returns

        def one_done(_: Future[T]) -> None:
            nonlocal left
            with lock:
                left -= 1
                last = left == 0
            if last:
                last_done.set_result(None)
                _call_soon(loop, all_done.set)

        futures = []
        free = max(self.slots - self._running, 0)
        for i, (job, budget_s) in enumerate(jobs):
            # Jobs beyond the free threads wait behind the others; one whose whole budget goes
            # waiting is refused (BudgetSpentQueueing), as a queued request is.
            must_queue = i >= free
            work = self._work(job, arrived=arrived, budget_s=budget_s, must_queue=must_queue, timing=timing)
            future = self._executor.submit(work)
            future.add_done_callback(one_done)
            futures.append(future)
        with anyio.move_on_after(backstop_s):
            await all_done.wait()
        for f in futures:
            f.cancel()
        return [_result_of(f) for f in futures]

    async def run(
        self,
        job: Callable[[float], T],
        *,
        seat: Seat,
        arrived: float,
        budget_s: float,
        backstop_s: float,
        timing: Timing,
    ) -> T:
        """``job(remaining_budget_ms)`` on a solver thread in the request's ``seat``, which the
        job gives back when it returns; the budget counted from ``arrived``
        (``time.perf_counter()``); :class:`Abandoned` after ``backstop_s`` of solving. ``timing``
        is filled in as the request goes, whatever the outcome.

        A budget the request itself used up before it was queued (reading and validating it)
        still reaches the job, as a token budget: the planner then answers its own deadline."""
        must_queue = timing.had_to_queue = seat.must_queue
        submitted = time.perf_counter()
        loop = asyncio.get_running_loop()
        started = asyncio.Event()
        work = self._work(
            job,
            arrived=arrived,
            budget_s=budget_s,
            must_queue=must_queue,
            timing=timing,
            on_start=lambda: _call_soon(loop, started.set),
        )
        future = self._executor.submit(work)
        seat.hand_over(future)
        try:
            if must_queue:
                with anyio.move_on_after(max(budget_s - (time.perf_counter() - arrived), 0.0)):
                    await started.wait()
                if not started.is_set() and future.cancel():
                    raise BudgetSpentQueueing(time.perf_counter() - submitted)
            with anyio.fail_after(backstop_s):
                return await asyncio.wrap_future(future)
        except TimeoutError:
            raise Abandoned from None
        finally:
            # A queued job nobody waits for any more is dropped; a running one runs on, in its slot.
            future.cancel()


def _result_of(future: Future[T]) -> T | Exception:
    """A finished job's value or exception; :class:`Abandoned` for one that did not finish."""
    if not future.done() or future.cancelled():
        return Abandoned()
    error = future.exception()
    if error is None:
        return future.result()
    return error if isinstance(error, Exception) else RuntimeError(f"planner panic: {error}")


def _call_soon(loop: asyncio.AbstractEventLoop, fn: Callable[[], object]) -> None:
    try:
        loop.call_soon_threadsafe(fn)
    except RuntimeError:  # the loop closed (shutdown): nobody is waiting any more
        pass
