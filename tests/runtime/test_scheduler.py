import dataclasses
import logging
import random
import threading
import time

import numpy as np
import pytest

from recast_policy.judge import JudgeAnswer, JudgeError, JudgeRequest, OracleJudge
from recast_policy.perception import Detection, Frame
from recast_policy.runtime.scheduler import (
    JudgeScheduler,
    SchedulerConfig,
    SimulatedClock,
    WallClock,
)


def _frame(delta: int, size: int = 8, **kw) -> Frame:
    return Frame(
        rgb=np.zeros((size, size, 3), np.uint8),
        depth=np.ones((size, size), np.float32),
        pose=np.zeros(3),
        goal=np.array([5.0, 0.0]),
        step=5 * delta,
        **kw,
    )


class FakeJudge:
    """Answers with a known latency per query (Δ), failing on chosen calls."""

    def __init__(self, latencies=(3,), fail_calls=(), sleep_s=0.0):
        self.latencies = list(latencies)
        self.fail_calls = set(fail_calls)
        self.sleep_s = sleep_s
        self.calls: list[JudgeRequest] = []
        self.lock = threading.Lock()

    def sample_latency(self, rng):
        n = len(self.calls)  # called just before the judge runs
        return self.latencies[min(n, len(self.latencies) - 1)]

    def judge(self, request):
        with self.lock:
            k = len(self.calls)
            self.calls.append(request)
        if self.sleep_s:
            time.sleep(self.sleep_s() if callable(self.sleep_s) else self.sleep_s)
        if k in self.fail_calls:
            raise JudgeError(f"call {k} fails")
        return JudgeAnswer()


def _run(sched, deltas, dets=()):
    return [sched.tick(_frame(d), dets) for d in deltas]


def test_hold_until_the_first_answer_then_pivot_and_lag():
    judge = FakeJudge(latencies=[3])
    sched = JudgeScheduler.simulated(judge, seed=0)
    states = _run(sched, range(10))
    for s in states[:3]:
        assert s.pivot is None and s.hold and s.speed_scale == 0.0 and s.lag is None and s.lag_token is None
        assert s.in_flight
    s3 = states[3]
    assert s3.new_pivot and s3.pivot.delta_index == 0 and s3.pivot.answered_delta == 3
    assert s3.lag == 3 and s3.lag_token == 3 and s3.speed_scale == 1.0 and not s3.hold
    # A new query was issued on the newest frame the moment the answer arrived.
    assert [r.frame.step // 5 for r in judge.calls] == [0, 3, 6, 9]
    assert [s.lag for s in states[3:]] == [3, 4, 5, 3, 4, 5, 3]
    assert [s.new_pivot for s in states[3:]] == [True, False, False, True, False, False, True]
    assert states[-1].counters.issued == 4 and states[-1].counters.answered == 3


def test_asked_is_the_frame_in_flight():
    sched = JudgeScheduler.simulated(FakeJudge(latencies=[3]), seed=0)
    assert sched.asked is None
    asked = []
    for d in range(7):
        sched.tick(_frame(d))
        asked.append(sched.asked.step // 5)
    assert asked == [0, 0, 0, 3, 3, 3, 6]  # asked anew the tick each answer arrives
    sched.reset(1)
    assert sched.asked is None


def test_lag_token_is_clamped_and_the_true_lag_kept():
    s = _run(JudgeScheduler.simulated(FakeJudge([1]), seed=0), range(4))
    assert (s[1].lag, s[1].lag_token) == (1, 2)
    s = _run(JudgeScheduler.simulated(FakeJudge([8]), seed=0), range(10))
    assert (s[8].lag, s[8].lag_token) == (8, 6) and (s[9].lag, s[9].lag_token) == (9, 6)
    cfg = SchedulerConfig(lag_token_range=(1, 3))
    s = _run(JudgeScheduler.simulated(FakeJudge([5]), seed=0, config=cfg), range(6))
    assert s[5].lag_token == 3


def test_one_query_in_flight():
    judge = FakeJudge(latencies=[2, 5, 1, 4])
    sched = JudgeScheduler.simulated(judge, seed=0)
    states = _run(sched, range(30))
    for s in states:
        c = s.counters
        assert c.issued == c.answered + c.failed + int(s.in_flight)
        assert c.issued - c.answered - c.failed <= 1
    assert len(judge.calls) == states[-1].counters.issued


def test_slow_to_a_stop_when_the_pivot_is_too_old(caplog):
    # Answer 1 after 2 Δ, answer 2 after 12 Δ (older than max_age), then quick again.
    judge = FakeJudge(latencies=[2, 12, 2])
    sched = JudgeScheduler.simulated(judge, seed=0, config=SchedulerConfig(max_age=10, stop_ramp=2))
    with caplog.at_level(logging.WARNING):
        states = _run(sched, range(18))
    speed = {s.delta_index: s.speed_scale for s in states}
    assert [speed[d] for d in range(2, 11)] == [1.0] * 9  # pivot Δ0, lag 2..10
    assert speed[11] == 0.5 and speed[12] == 0.0 and states[12].hold
    assert states[14].new_pivot and states[14].lag == 12 and speed[14] == 0.0  # still stale
    assert states[16].lag == 2 and speed[16] == 1.0 and not states[16].hold
    assert "slowing to a stop" in caplog.text
    s = _run(
        JudgeScheduler.simulated(FakeJudge([2, 12]), seed=0, config=SchedulerConfig(stop_ramp=0)), range(12)
    )
    assert s[10].speed_scale == 1.0 and s[11].speed_scale == 0.0


def test_failures_are_counted_and_retried():
    judge = FakeJudge(latencies=[2], fail_calls={1, 2})
    sched = JudgeScheduler.simulated(judge, seed=0)
    states = _run(sched, range(12))
    c = states[-1].counters
    assert c.failed == 2 and c.retries == 2
    assert states[4].pivot.delta_index == 0 and not states[4].new_pivot  # failed: pivot kept
    assert states[8].new_pivot and states[8].pivot.delta_index == 6  # the second retry succeeded
    assert [r.frame.step // 5 for r in judge.calls][:4] == [0, 2, 4, 6]
    assert c.issued == c.answered + c.failed + 1


def test_simulated_latency_is_deterministic_from_the_seed():
    def lags(seed, sleep=None):
        judge = OracleJudge(seed=seed)
        sched = JudgeScheduler.simulated(judge, seed=seed)
        out = []
        for d in range(40):
            if sleep:
                time.sleep(sleep())
            out.append(sched.tick(_frame(d, size=16)).lag)
        return out

    a = lags(7)
    assert a == lags(7, sleep=lambda: random.random() * 0.002)  # machine speed does not matter
    assert a != lags(8)
    clock = SimulatedClock(seed=3)
    draws = [clock.latency(FakeJudgeNoModel(), q) for q in range(300)]
    assert set(draws) == {2, 3, 4, 5, 6} and draws == [
        clock.latency(FakeJudgeNoModel(), q) for q in range(300)
    ]
    oracle = [clock.latency(OracleJudge(), q) for q in range(300)]
    assert set(oracle) == {2, 3, 4, 5, 6}
    with pytest.raises(ValueError):
        SimulatedClock(latency_delta=(0, 2))


class FakeJudgeNoModel:
    def judge(self, request):
        return JudgeAnswer()


def test_detections_are_detected_only_when_a_query_is_issued():
    seen = []

    def detect(frame):
        seen.append(frame.step // 5)
        return [Detection("chair", (0, 0, 2, 2))]

    sched = JudgeScheduler.simulated(FakeJudge([3]), seed=0)
    states = [sched.tick(_frame(d), detect) for d in range(7)]
    assert seen == [0, 3, 6]
    assert states[3].pivot.detections == (Detection("chair", (0, 0, 2, 2)),)


def test_reset_and_time_order():
    sched = JudgeScheduler.simulated(FakeJudge([1]), seed=0)
    _run(sched, range(5))
    with pytest.raises(ValueError, match="reset"):
        sched.tick(_frame(2))
    sched.reset(seed=5)
    assert sched.pivot is None and sched.counters.issued == 0
    s = _run(sched, range(3))
    assert s[0].hold and s[1].pivot.delta_index == 0
    with pytest.raises(ValueError, match="lag_token_range"):
        SchedulerConfig(lag_token_range=(3, 2))
    for name, bad in (("max_age", 0), ("stop_ramp", -1), ("steps_per_delta", 0)):
        with pytest.raises(ValueError, match=rf"SchedulerConfig\.{name} must be .*, got {bad}"):
            SchedulerConfig(**{name: bad})
    with pytest.raises(TypeError):
        JudgeScheduler(object(), SimulatedClock())


def test_wall_clock_with_a_worker_thread():
    judge = FakeJudge(sleep_s=0.06, fail_calls={1})
    sched = JudgeScheduler.threaded(judge)
    states = []
    t0 = time.monotonic()
    d = 0
    while time.monotonic() - t0 < 5.0 and sum(s.new_pivot for s in states) < 3:
        states.append(sched.tick(_frame(d)))
        d += 1
        time.sleep(0.02)
    sched.close()
    assert states[0].hold and states[0].in_flight
    pivots = [s for s in states if s.new_pivot]
    assert len(pivots) == 3
    assert all(s.lag >= 1 for s in states if s.lag is not None)
    c = states[-1].counters
    assert c.failed == 1 and c.retries == 1 and c.answered == 3
    assert all(p.pivot.elapsed_s >= 0.05 for p in pivots)
    assert c.issued == c.answered + c.failed + int(states[-1].in_flight)


def test_wall_clock_abandons_a_hung_query():
    # The timeout runs on a fake clock, so the test does not race the machine's load: the
    # first query hangs on an event until the test releases it, the clock is moved past the
    # timeout by hand, and the retry's answer may take as long as the machine needs.
    release = threading.Event()

    class HangingFirst(FakeJudge):
        def judge(self, request):
            if not self.calls:
                self.calls.append(request)
                release.wait(5.0)
                return JudgeAnswer()
            return super().judge(request)

    judge = HangingFirst()
    clock = [0.0]
    sched = JudgeScheduler(judge, WallClock(query_timeout_s=0.1, now=lambda: clock[0]))
    first = sched.tick(_frame(0))
    assert first.hold and first.in_flight
    for d in range(1, 4):  # still within the timeout on the fake clock: nothing is abandoned
        assert not sched.tick(_frame(d)).new_pivot
    assert sched.counters.failed == 0
    clock[0] = 0.2  # past the timeout: the hung query is reported failed and retried
    states = [sched.tick(_frame(4))]
    assert sched.counters.failed == 1 and sched.counters.retries == 1
    for d in range(5, 1000):
        states.append(sched.tick(_frame(d)))
        if states[-1].new_pivot:
            break
        time.sleep(0.01)
    assert states[-1].new_pivot
    assert states[-1].pivot.frame.step > 0  # the answer of the retry, not of the hung query
    release.set()  # the hung query now answers late: its answer is discarded
    threads = list(sched.clock._threads)  # the hung query's and the next query's, if issued
    assert any(t.name == "recast-judge-0" for t in threads)
    for t in threads:
        t.join(5.0)
    assert not any(t.is_alive() for t in threads)
    outcomes = [sched.clock.poll(99) for _ in range(3)]
    assert all(o is None or o.query.query_id != 0 for o in outcomes)
    assert outcomes[-1] is None
    sched.close()


def test_bad_frames_through_the_oracle():
    frame = dataclasses.replace(
        _frame(0, size=224),
        sim={
            "segmentation": np.zeros((224, 224), np.int32),
            "instance_labels": {0: "carpet", 5: "chair"},
            "terrain_labels": ["carpet"],
            "visible_objects": [
                {"id": 5, "label": "chair", "name": "", "box": [10, 10, 60, 90], "pixels": 900}
            ],
        },
    )
    dets = [Detection("chair", (10, 10, 60, 90))]
    bad = [
        dataclasses.replace(frame, rgb=np.zeros_like(frame.rgb)),
        dataclasses.replace(frame, rgb=np.full_like(frame.rgb, 255)),
        dataclasses.replace(frame, depth=np.full_like(frame.depth, np.nan)),
        dataclasses.replace(frame, instruction="y" * 10_000),
        dataclasses.replace(frame, sim={}),
    ]
    sched = JudgeScheduler.simulated(OracleJudge(seed=2), seed=2)
    for d in range(30):
        f = dataclasses.replace(bad[d % len(bad)], step=5 * d)
        s = sched.tick(f, dets if d % 2 else [Detection("person", (0, 0, 5, 5))] * 200)
    assert s.counters.failed == 0 and s.counters.answered >= 4
    assert all(0 <= z <= 10 for z in s.pivot.answer.zone_scores)
