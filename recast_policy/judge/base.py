"""The judge interface every backend implements, its request, and its error types."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from recast_policy.judge.answer import JudgeAnswer
from recast_policy.judge.vocabulary import DEFAULT_GUIDE, GuideVocabulary
from recast_policy.perception import Detection, Frame

__all__ = [
    "Judge",
    "JudgeError",
    "JudgeParseError",
    "JudgeRequest",
    "JudgeRequestError",
    "LatencyModel",
]


class JudgeError(RuntimeError):
    """A judge could not answer (the scheduler counts the query as failed and retries)."""


class JudgeParseError(JudgeError, ValueError):
    """A judge's reply held nothing usable: no JSON, or JSON with none of the query's fields.

    The one error type the parsers raise; everything else in a reply is clamped, dropped or
    defaulted (see `recast_policy.judge.parse`).
    """


class JudgeRequestError(JudgeError):
    """A remote judge failed after its bounded retries (HTTP error, timeout, bad envelope)."""


@dataclass(frozen=True)
class JudgeRequest:
    """What a judge sees: one frame, its numbered detections and the guide vocabulary.

    Attributes:
        frame: the frame to judge (its instruction and goal are part of the query).
        detections: the frame's detected objects; `detections[k]` is mark number k (its
            `index` field is ignored: position is identity).
        guide: objects and terrain the traversability query tells the judge to watch for.
    """

    frame: Frame
    detections: Sequence[Detection] = ()
    guide: GuideVocabulary = field(default=DEFAULT_GUIDE)


@runtime_checkable
class Judge(Protocol):
    """A VLM (or a stand-in) answering the three queries on one frame, synchronously.

    Raises `JudgeError` (or a subclass) when it cannot answer; latency is the scheduler's
    concern (`recast_policy.runtime.scheduler`).
    """

    def judge(self, request: JudgeRequest) -> JudgeAnswer: ...


@runtime_checkable
class LatencyModel(Protocol):
    """A judge that knows how long it would take, in Δ (0.5 s), for the simulated clock
    (None: no opinion; the clock's default distribution applies)."""

    def sample_latency(self, rng: np.random.Generator) -> int | None: ...
