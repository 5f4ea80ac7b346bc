"""Pivot–current scheduling of judge queries (DESIGN.md "Time and lag").

One judge query is in flight at a time. When its answer arrives, the frame it was asked on
becomes the pivot and a new query is issued on the newest frame at once; a failed query is
counted and retried on the newest frame. Per Δ tick (0.5 s, every 5th env step) the runtime
calls `JudgeScheduler.tick(frame, detections)` and reads a `TickState`: the pivot (frame,
detections, answer), its Δ-index, the true lag N = current Δ-index − pivot Δ-index (N >= 1),
the lag token clamped to {2..6}, and a speed scale: 0 (hold still) before the first answer,
1 while the pivot is at most `max_age` Δ old, then ramping to 0 over `stop_ramp` Δ until a
fresh answer arrives.

The scheduler only manages judge calls and pivot state; it builds no maps. When answers
arrive is the clock's business, and the logic above is the same for both clocks:

* `SimulatedClock` (evaluation): the judge runs synchronously when the query is issued and its
  answer is released `L` Δ later, with L drawn from (episode seed, query number), so results
  never depend on machine speed or worker count.
* `WallClock` (real backends): the judge runs on a worker thread; its answer is taken at the
  first tick after it finishes. A query running past `query_timeout_s` is abandoned (counted
  as failed; its late answer is discarded).
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from recast_policy.judge.answer import JudgeAnswer
from recast_policy.judge.base import Judge, JudgeError, JudgeRequest, LatencyModel
from recast_policy.judge.vocabulary import DEFAULT_GUIDE, GuideVocabulary
from recast_policy.perception import Detection, Frame

__all__ = [
    "DELTA_S",
    "STEPS_PER_DELTA",
    "JudgeClock",
    "JudgeOutcome",
    "JudgeQuery",
    "JudgeScheduler",
    "Pivot",
    "SchedulerConfig",
    "SchedulerCounters",
    "SimulatedClock",
    "TickState",
    "WallClock",
]

log = logging.getLogger(__name__)

#: Env steps (0.1 s) per Δ, and Δ in seconds.
STEPS_PER_DELTA = 5
DELTA_S = 0.5

Detections = Sequence[Detection] | Callable[[Frame], Sequence[Detection]]


@dataclass(frozen=True)
class SchedulerConfig:
    """Scheduling settings (DESIGN.md "Time and lag")."""

    max_age: int = 10
    """Pivot age (Δ) beyond which the robot slows to a stop."""
    stop_ramp: int = 2
    """Δ over which the speed scale falls from 1 to 0 once the pivot is older than `max_age`
    (0: stop at once)."""
    lag_token_range: tuple[int, int] = (2, 6)
    """The lag token e_N is clamped to this range at inference (the paper's 1-3 s)."""
    steps_per_delta: int = STEPS_PER_DELTA
    """Env steps per Δ: a frame's Δ-index is its step // steps_per_delta."""

    def __post_init__(self) -> None:
        lo, hi = self.lag_token_range
        if not 1 <= lo <= hi:
            raise ValueError(f"lag_token_range must satisfy 1 <= lo <= hi, got {self.lag_token_range}")
        if self.max_age < 1:
            raise ValueError(f"SchedulerConfig.max_age must be >= 1, got {self.max_age!r}")
        if self.stop_ramp < 0:
            raise ValueError(f"SchedulerConfig.stop_ramp must be >= 0, got {self.stop_ramp!r}")
        if self.steps_per_delta < 1:
            raise ValueError(f"SchedulerConfig.steps_per_delta must be >= 1, got {self.steps_per_delta!r}")


@dataclass(frozen=True)
class Pivot:
    """The newest answered frame.

    Attributes:
        frame: the frame the query was asked on.
        detections: its detections (mark k = detections[k]).
        answer: the judge's answer.
        delta_index: the frame's Δ-index.
        answered_delta: Δ-index of the tick at which the answer was taken.
        query_id: the query's number in this episode (0-based).
        elapsed_s: the judge's own run time in seconds (wall clock; None on the simulated clock).
    """

    frame: Frame
    detections: tuple[Detection, ...]
    answer: JudgeAnswer
    delta_index: int
    answered_delta: int
    query_id: int
    elapsed_s: float | None = None


@dataclass(frozen=True)
class SchedulerCounters:
    """Queries issued (retries included), answered, failed, and issued as a retry."""

    issued: int = 0
    answered: int = 0
    failed: int = 0
    retries: int = 0


@dataclass(frozen=True)
class TickState:
    """What the runtime needs at one Δ tick.

    Attributes:
        delta_index: the current frame's Δ-index.
        pivot: the newest answered frame, None before the first answer.
        new_pivot: the pivot changed at this tick (rebuild the cached pivot maps).
        lag: true N = delta_index - pivot.delta_index (>= 1), None without a pivot.
        lag_token: N clamped to `lag_token_range`, for the decoder's e_N.
        speed_scale: in [0, 1], multiplies the commanded speed (0 before the first answer,
            ramping to 0 once the pivot is older than `max_age`).
        hold: speed_scale == 0: the robot must stand still.
        in_flight: a query is pending after this tick.
        counters: queries issued, answered, failed, retried so far this episode.
    """

    delta_index: int
    pivot: Pivot | None
    new_pivot: bool
    lag: int | None
    lag_token: int | None
    speed_scale: float
    hold: bool
    in_flight: bool
    counters: SchedulerCounters


@dataclass
class JudgeQuery:
    """One issued query: its number in the episode, the request and the frame's Δ-index."""

    query_id: int
    epoch: int
    request: JudgeRequest
    delta_index: int
    retry: bool


@dataclass
class JudgeOutcome:
    """A finished query: an answer or the error it failed with."""

    query: JudgeQuery
    answer: JudgeAnswer | None = None
    error: BaseException | None = None
    elapsed_s: float | None = None


def _run(judge: Judge, q: JudgeQuery, timed: bool) -> JudgeOutcome:
    t0 = time.monotonic()
    try:
        answer = judge.judge(q.request)
        if not isinstance(answer, JudgeAnswer):
            raise JudgeError(f"judge returned {type(answer).__name__}, not a JudgeAnswer")
        out = JudgeOutcome(q, answer=answer)
    except Exception as err:  # any failure of the judge is a failed query, counted and retried
        out = JudgeOutcome(q, error=err)
    if timed:
        out.elapsed_s = time.monotonic() - t0
    return out


class JudgeClock(Protocol):
    """When a submitted query's outcome becomes available."""

    def submit(self, judge: Judge, query: JudgeQuery) -> None: ...

    def poll(self, delta_index: int) -> JudgeOutcome | None: ...

    def reset(self, seed: int | None) -> None: ...

    def close(self) -> None: ...


class SimulatedClock:
    """Latency simulated in Δ, deterministic from the episode seed and the query number.

    The latency comes from the judge when it is a `LatencyModel` (the oracle), else uniform
    over `latency_delta`; it is at least 1 Δ, so N >= 1.
    """

    def __init__(self, seed: int = 0, latency_delta: tuple[int, int] = (2, 6)):
        lo, hi = latency_delta
        if not 1 <= lo <= hi:
            raise ValueError(f"latency_delta must satisfy 1 <= lo <= hi, got {latency_delta}")
        self.latency_delta = (int(lo), int(hi))
        self.seed = int(seed)
        self._pending: tuple[int, JudgeOutcome] | None = None

    def latency(self, judge: Judge, query_id: int) -> int:
        """The latency (Δ) of query `query_id` of this episode."""
        rng = np.random.default_rng([self.seed % 2**63, int(query_id), 0x1A7E])
        lat = judge.sample_latency(rng) if isinstance(judge, LatencyModel) else None
        if lat is None:
            lat = rng.integers(self.latency_delta[0], self.latency_delta[1] + 1)
        return max(1, int(lat))

    def submit(self, judge: Judge, query: JudgeQuery) -> None:
        lat = self.latency(judge, query.query_id)
        self._pending = (query.delta_index + lat, _run(judge, query, timed=False))

    def poll(self, delta_index: int) -> JudgeOutcome | None:
        if self._pending is not None and delta_index >= self._pending[0]:
            out = self._pending[1]
            self._pending = None
            return out
        return None

    def reset(self, seed: int | None) -> None:
        if seed is not None:
            self.seed = int(seed)
        self._pending = None

    def close(self) -> None:
        self._pending = None


class WallClock:
    """The judge on a worker thread; answers arrive when they arrive (real backends).

    Args:
        query_timeout_s: a query still running after this long is abandoned and reported
            failed (its late answer is discarded); None: wait forever.
        now: the clock the timeout is measured on, seconds (`time.monotonic`; a test may
            hand in a fake one).
    """

    def __init__(self, query_timeout_s: float | None = 120.0, now: Callable[[], float] = time.monotonic):
        self.query_timeout_s = query_timeout_s
        self._now = now
        self._done: queue.Queue[JudgeOutcome] = queue.Queue()
        self._current: tuple[JudgeQuery, float] | None = None
        self._threads: list[threading.Thread] = []

    def submit(self, judge: Judge, query: JudgeQuery) -> None:
        def work() -> None:
            self._done.put(_run(judge, query, timed=True))

        t = threading.Thread(target=work, name=f"recast-judge-{query.query_id}", daemon=True)
        self._current = (query, self._now())
        self._threads = [th for th in self._threads if th.is_alive()]
        self._threads.append(t)
        t.start()

    def poll(self, delta_index: int) -> JudgeOutcome | None:
        while True:
            try:
                out = self._done.get_nowait()
            except queue.Empty:
                break
            if self._current is not None and out.query is self._current[0]:
                self._current = None
                return out
            log.debug("discarding the late answer of abandoned query %d", out.query.query_id)
        if self._current is not None and self.query_timeout_s is not None:
            q, t0 = self._current
            if self._now() - t0 > self.query_timeout_s:
                self._current = None
                return JudgeOutcome(
                    q, error=JudgeError(f"query {q.query_id} timed out after {self.query_timeout_s} s")
                )
        return None

    def reset(self, seed: int | None) -> None:
        self._current = None  # whatever is still running belongs to the old episode

    def close(self, timeout_s: float = 1.0) -> None:
        self._current = None
        for t in self._threads:
            t.join(timeout_s)
        self._threads = []


@dataclass
class _State:
    pivot: Pivot | None = None
    in_flight: JudgeQuery | None = None
    last_failed: bool = False
    last_delta: int | None = None
    stale_logged: bool = False
    next_id: int = 0
    counters: SchedulerCounters = field(default_factory=SchedulerCounters)


class JudgeScheduler:
    """One judge query in flight; the newest answer is the pivot (module docstring).

    Args:
        judge: any judge backend.
        clock: `SimulatedClock(seed)` for evaluation, `WallClock()` for real backends.
        config: scheduling settings.
        guide: the guide vocabulary sent with every query.
    """

    def __init__(
        self,
        judge: Judge,
        clock: JudgeClock,
        config: SchedulerConfig | None = None,
        guide: GuideVocabulary = DEFAULT_GUIDE,
    ):
        if not callable(getattr(judge, "judge", None)):
            raise TypeError(f"judge must have a judge(request) method, got {type(judge).__name__}")
        self.judge = judge
        self.clock = clock
        self.config = config or SchedulerConfig()
        self.guide = guide
        self._s = _State()
        self._epoch = 0

    @classmethod
    def simulated(
        cls,
        judge: Judge,
        seed: int,
        config: SchedulerConfig | None = None,
        guide: GuideVocabulary = DEFAULT_GUIDE,
        latency_delta: tuple[int, int] = (2, 6),
    ) -> JudgeScheduler:
        """A scheduler on the simulated clock of episode `seed` (evaluation); `latency_delta`
        applies to judges that are not a `LatencyModel`."""
        return cls(judge, SimulatedClock(seed, latency_delta), config, guide)

    @classmethod
    def threaded(
        cls,
        judge: Judge,
        config: SchedulerConfig | None = None,
        guide: GuideVocabulary = DEFAULT_GUIDE,
        query_timeout_s: float | None = 120.0,
    ) -> JudgeScheduler:
        """A scheduler on the wall clock with a worker thread (real backends)."""
        return cls(judge, WallClock(query_timeout_s), config, guide)

    @property
    def counters(self) -> SchedulerCounters:
        return self._s.counters

    @property
    def pivot(self) -> Pivot | None:
        return self._s.pivot

    @property
    def asked(self) -> Frame | None:
        """The frame of the query in flight (the newest frame the judge was asked on), or None
        while none is in flight."""
        q = self._s.in_flight
        return None if q is None else q.request.frame

    def reset(self, seed: int | None = None) -> None:
        """Start a new episode: no pivot, nothing in flight, counters at 0 (`seed`: the
        simulated clock's new episode seed)."""
        self._epoch += 1
        self._s = _State()
        self.clock.reset(seed)

    def close(self) -> None:
        self.clock.close()

    def _speed(self, lag: int | None) -> float:
        if lag is None:
            return 0.0
        over = lag - self.config.max_age
        if over <= 0:
            return 1.0
        if self.config.stop_ramp == 0:
            return 0.0
        return float(max(0.0, 1.0 - over / self.config.stop_ramp))

    def tick(self, frame: Frame, detections: Detections = ()) -> TickState:
        """Advance to `frame` (call once per Δ, frames in time order).

        Args:
            frame: the newest frame; its Δ-index is frame.step // steps_per_delta.
            detections: its detections, or a function returning them, called only when a
                query is issued on this frame (the pivot's detector run).

        Raises:
            ValueError: the frame is older than the previous tick's (call `reset` between
                episodes).
        """
        s, cfg = self._s, self.config
        d = int(frame.step) // cfg.steps_per_delta
        if s.last_delta is not None and d < s.last_delta:
            raise ValueError(f"frame Δ-index {d} is before the last tick's {s.last_delta}; call reset()")
        s.last_delta = d
        c = s.counters
        new_pivot = False
        out = self.clock.poll(d) if s.in_flight is not None else None
        if out is not None and out.query.epoch == self._epoch:
            s.in_flight = None
            q = out.query
            if out.error is None and out.answer is not None:
                s.pivot = Pivot(
                    frame=q.request.frame,
                    detections=tuple(q.request.detections),
                    answer=out.answer,
                    delta_index=q.delta_index,
                    answered_delta=d,
                    query_id=q.query_id,
                    elapsed_s=out.elapsed_s,
                )
                new_pivot, s.last_failed, s.stale_logged = True, False, False
                c = SchedulerCounters(c.issued, c.answered + 1, c.failed, c.retries)
                log.debug("query %d answered at Δ %d (frame Δ %d)", q.query_id, d, q.delta_index)
            else:
                s.last_failed = True
                c = SchedulerCounters(c.issued, c.answered, c.failed + 1, c.retries)
                err = out.error
                log.warning("judge query %d failed: %s: %s", q.query_id, type(err).__name__, err)
                log.debug("judge query %d failure traceback", q.query_id, exc_info=err)
        if s.in_flight is None:
            dets = detections(frame) if callable(detections) else detections
            q = JudgeQuery(
                s.next_id, self._epoch, JudgeRequest(frame, tuple(dets), self.guide), d, s.last_failed
            )
            s.next_id += 1
            c = SchedulerCounters(c.issued + 1, c.answered, c.failed, c.retries + int(q.retry))
            s.in_flight = q
            self.clock.submit(self.judge, q)
        s.counters = c
        lag = None if s.pivot is None else d - s.pivot.delta_index
        token = None if lag is None else int(np.clip(lag, *cfg.lag_token_range))
        speed = self._speed(lag)
        if lag is not None:
            log.debug("Δ %d: pivot lag N = %d (token %d), speed x%.2f", d, lag, token, speed)
            if lag > cfg.max_age and not s.stale_logged:
                log.warning(
                    "pivot is %d Δ old (max %d): slowing to a stop until an answer arrives", lag, cfg.max_age
                )
                s.stale_logged = True
        return TickState(
            delta_index=d,
            pivot=s.pivot,
            new_pivot=new_pivot,
            lag=lag,
            lag_token=token,
            speed_scale=speed,
            hold=speed == 0.0,
            in_flight=s.in_flight is not None,
            counters=c,
        )
