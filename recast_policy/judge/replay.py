"""Recorded answers: replay what a real VLM said once, and record answers while running.

A recording is a JSONL file, one answer per line:

    {"episode": "office-3" | null, "step": 25, "n_objects": 6, "instruction": "...",
     "answer": {"surfaces": [...], "objects": [...], "zones": [...], "gaps": [...],
                "defaulted": [...], "raw": {...}}, "latency_s": 1.8 | null}

`RecordingJudge` writes it around any backend; `ReplayJudge` reads it back. Answers are read
through the same parser as a live reply, so a recording made with other detections cannot
yield an out-of-range index (verdicts beyond the request's detections are dropped).
"""

from __future__ import annotations

import json
import logging
import threading
import time
from pathlib import Path
from typing import Literal

import numpy as np

from recast_policy.judge.answer import JudgeAnswer
from recast_policy.judge.base import Judge, JudgeError, JudgeParseError, JudgeRequest, LatencyModel
from recast_policy.judge.parse import answer_from_dict

__all__ = ["RecordingJudge", "ReplayJudge"]

log = logging.getLogger(__name__)

ReplayMode = Literal["step", "sequential"]


class ReplayJudge:
    """Answers read from a JSONL recording.

    Args:
        path: the recording.
        episode: only lines of this episode (None: lines of every episode; mixing episodes
            with mode="step" is ambiguous, so pass one when the file holds several).
        mode: "step": the answer recorded at the request frame's step, else the latest one
            recorded before it (a replay whose queries land on other steps still gets the
            answer the model gave most recently); "sequential": the file's answers in order.

    Raises:
        FileNotFoundError: no such file. Malformed lines are skipped with a warning.
    """

    def __init__(self, path: str | Path, *, episode: str | None = None, mode: ReplayMode = "step"):
        if mode not in ("step", "sequential"):
            raise ValueError(f"mode must be 'step' or 'sequential', got {mode!r}")
        self.path = Path(path)
        self.mode = mode
        self.episode = episode
        self.records: list[dict] = []
        bad = 0
        with self.path.open(encoding="utf-8") as fh:
            for line in fh:
                if not line.strip():
                    continue
                try:
                    rec = json.loads(line)
                except (ValueError, RecursionError):
                    bad += 1
                    continue
                if not isinstance(rec, dict) or not isinstance(rec.get("answer"), dict):
                    bad += 1
                    continue
                if episode is not None and rec.get("episode") != episode:
                    continue
                self.records.append(rec)
        if bad:
            log.warning("%s: skipped %d malformed lines", self.path, bad)
        steps = [(int(r.get("step", 0)), n) for n, r in enumerate(self.records)]
        self._by_step = sorted(steps)
        self._next = 0
        self._lock = threading.Lock()

    def __len__(self) -> int:
        return len(self.records)

    def _pick(self, step: int) -> dict:
        if self.mode == "sequential":
            with self._lock:
                if self._next >= len(self.records):
                    raise JudgeError(f"{self.path}: all {len(self.records)} recorded answers replayed")
                rec = self.records[self._next]
                self._next += 1
            return rec
        best = None
        for s, n in self._by_step:
            if s > step:
                break
            best = n  # the last record at the largest step <= `step`
        if best is None:
            raise JudgeError(f"{self.path}: no answer recorded at or before step {step}")
        return self.records[best]

    def judge(self, request: JudgeRequest) -> JudgeAnswer:
        """The recorded answer for `request.frame.step` (see `mode`).

        Raises:
            JudgeError: no recorded answer fits; `JudgeParseError` if it is unusable.
        """
        rec = self._pick(int(request.frame.step))
        try:
            return answer_from_dict(rec["answer"], len(request.detections))
        except JudgeParseError as err:
            raise JudgeParseError(f"{self.path} step {rec.get('step')}: {err}") from err


class RecordingJudge:
    """Any judge, with every answer appended to a JSONL recording (thread-safe).

    Failed queries are not recorded. `episode` labels the lines (set it per episode with
    `set_episode`), so one file can hold a whole evaluation.
    """

    def __init__(self, inner: Judge, path: str | Path, *, episode: str | None = None):
        self.inner = inner
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.episode = episode
        self._lock = threading.Lock()

    def set_episode(self, episode: str | None) -> None:
        self.episode = episode

    def sample_latency(self, rng: np.random.Generator) -> int | None:
        """The inner judge's simulated latency (Δ), None when it has no latency model."""
        return self.inner.sample_latency(rng) if isinstance(self.inner, LatencyModel) else None

    def judge(self, request: JudgeRequest) -> JudgeAnswer:
        t0 = time.monotonic()
        answer = self.inner.judge(request)
        rec = {
            "episode": self.episode,
            "step": int(request.frame.step),
            "n_objects": len(request.detections),
            "instruction": request.frame.instruction,
            "answer": answer.to_dict(),
            "latency_s": round(time.monotonic() - t0, 4),
        }
        line = json.dumps(rec, allow_nan=False)
        with self._lock, self.path.open("a", encoding="utf-8") as fh:
            fh.write(line + "\n")
        return answer
