"""A judge behind any OpenAI-compatible chat-completions endpoint with image input.

Works with vLLM (`vllm serve <model>`), Ollama (`http://localhost:11434/v1`), Gemini's
OpenAI-compatible endpoint (`https://generativelanguage.googleapis.com/v1beta/openai`) and
OpenAI itself. The three queries are sent as three requests (concurrently by default), each
with the set-of-marks image as a base64 data URL and a request for JSON output.

Configuration comes from `OpenAIJudgeConfig` fields, else the environment:
`RECAST_VLM_BASE_URL` / `OPENAI_BASE_URL`, `RECAST_VLM_MODEL` / `OPENAI_MODEL`,
`RECAST_VLM_API_KEY` / `OPENAI_API_KEY` (no key is sent when none is set, for local servers).

Failures: timeouts, connection errors, HTTP 408/429/5xx and malformed envelopes are retried
`max_retries` times with exponential backoff (honouring a Retry-After header, capped); other
HTTP errors fail at once. A server that rejects `response_format` (HTTP 400 naming it) is asked
again without it. A traversability query that still fails raises `JudgeRequestError`; its
reply being garbage raises `JudgeParseError`; a failed heading or gap query falls back to its
default (see `recast_policy.judge.parse`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import http.client
import json
import logging
import os
import threading
import time
import urllib.error
import urllib.request
from collections.abc import Mapping
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

from recast_policy.acmap.config import CameraConfig
from recast_policy.judge.answer import JudgeAnswer
from recast_policy.judge.base import JudgeRequest, JudgeRequestError
from recast_policy.judge.marks import MAX_MARKS, encode_image
from recast_policy.judge.parse import parse_answer
from recast_policy.judge.prompts import MAX_INSTRUCTION_CHARS, Prompt, build_prompts

__all__ = ["OpenAIJudge", "OpenAIJudgeConfig", "chat_message"]

log = logging.getLogger(__name__)

DEFAULT_BASE_URL = "https://api.openai.com/v1"
_RETRY_STATUS = frozenset({408, 409, 425, 429, 500, 502, 503, 504})
_MAX_BODY = 4_000_000
#: The pause between retries; a seam so tests can record the pauses instead of waiting.
_sleep = time.sleep


def _env(*names: str) -> str | None:
    for n in names:
        v = os.environ.get(n)
        if v:
            return v
    return None


@dataclass(frozen=True)
class OpenAIJudgeConfig:
    """Settings of the OpenAI-compatible judge (None: read from the environment)."""

    base_url: str | None = None
    """Endpoint root, e.g. "http://localhost:8000/v1" (default: env, else OpenAI's)."""
    model: str | None = None
    """Model name as the server knows it (required: here or in the environment)."""
    api_key: str | None = None
    """Bearer token (default: env; none for local servers)."""
    timeout_s: float = 30.0
    """Socket timeout of one request attempt, seconds."""
    max_retries: int = 2
    """Retries after the first attempt (so at most 1 + max_retries attempts per query)."""
    backoff_s: float = 1.0
    """First retry delay; it doubles with each retry."""
    max_backoff_s: float = 8.0
    """Cap of a retry delay, Retry-After included."""
    temperature: float = 0.0
    max_tokens: int = 1024
    json_mode: bool = True
    """Ask for `response_format: {"type": "json_object"}`."""
    parallel: bool = True
    """Send the three queries at once (latency of the slowest, not their sum)."""
    image_format: str = "jpeg"
    """"jpeg" or "png" data URLs."""
    image_size: int = 448
    """Long side of the image sent, pixels (the frame is upscaled before marks are drawn)."""
    max_marks: int = MAX_MARKS
    max_instruction_chars: int = MAX_INSTRUCTION_CHARS
    camera: CameraConfig | None = None
    """The robot's camera, for the goal's zone in the heading query (default: from the frame's
    `sim["camera"]`, else `CameraConfig()` at the frame's size)."""
    extra_headers: Mapping[str, str] = field(default_factory=dict)
    extra_body: Mapping[str, Any] = field(default_factory=dict)
    """Merged into every request body (e.g. vLLM's `guided_json`, Gemini's `reasoning_effort`)."""

    def resolved(self) -> OpenAIJudgeConfig:
        """This config with environment defaults filled in.

        Raises:
            ValueError: no model is configured, or a setting is out of range.
        """
        base = self.base_url or _env("RECAST_VLM_BASE_URL", "OPENAI_BASE_URL") or DEFAULT_BASE_URL
        model = self.model or _env("RECAST_VLM_MODEL", "OPENAI_MODEL")
        key = self.api_key if self.api_key is not None else _env("RECAST_VLM_API_KEY", "OPENAI_API_KEY")
        if not model:
            raise ValueError("the openai judge needs a model: pass model=... or set RECAST_VLM_MODEL")
        if not self.timeout_s > 0:
            raise ValueError(f"OpenAIJudgeConfig.timeout_s must be > 0, got {self.timeout_s!r}")
        if not self.max_retries >= 0:
            raise ValueError(f"OpenAIJudgeConfig.max_retries must be >= 0, got {self.max_retries!r}")
        if not self.backoff_s >= 0:
            raise ValueError(f"OpenAIJudgeConfig.backoff_s must be >= 0, got {self.backoff_s!r}")
        if not self.max_backoff_s >= 0:
            raise ValueError(f"OpenAIJudgeConfig.max_backoff_s must be >= 0, got {self.max_backoff_s!r}")
        if not self.max_tokens > 0:
            raise ValueError(f"OpenAIJudgeConfig.max_tokens must be > 0, got {self.max_tokens!r}")
        if not self.image_size > 0:
            raise ValueError(f"OpenAIJudgeConfig.image_size must be > 0, got {self.image_size!r}")
        # "jpg" and any case are what `encode_image` accepts as well.
        if not (isinstance(self.image_format, str) and self.image_format.lower() in ("jpeg", "jpg", "png")):
            raise ValueError(
                f"OpenAIJudgeConfig.image_format must be 'jpeg' or 'png', got {self.image_format!r}"
            )
        return dataclasses.replace(self, base_url=base.rstrip("/"), model=model, api_key=key)


def chat_message(prompt: Prompt, image_format: str = "jpeg") -> list[dict[str, Any]]:
    """The chat `messages` of one query: a system message and a user text + image message."""
    return [
        {"role": "system", "content": prompt.system},
        {
            "role": "user",
            "content": [
                {"type": "text", "text": prompt.text},
                {"type": "image_url", "image_url": {"url": encode_image(prompt.image, image_format)}},
            ],
        },
    ]


def _content(envelope: Any) -> str:
    """The reply text of a chat-completions response body; raises ValueError if malformed."""
    if not isinstance(envelope, Mapping):
        raise ValueError("response is not a JSON object")
    choices = envelope.get("choices")
    if not isinstance(choices, list) or not choices or not isinstance(choices[0], Mapping):
        raise ValueError(f"response has no choices: {str(envelope)[:200]}")
    msg = choices[0].get("message")
    if not isinstance(msg, Mapping):
        raise ValueError("response choice has no message")
    content = msg.get("content")
    if isinstance(content, list):  # content parts
        content = "".join(str(p.get("text", "")) for p in content if isinstance(p, Mapping))
    return content if isinstance(content, str) else ""


class OpenAIJudge:
    """The three queries through an OpenAI-compatible chat-completions API (module docstring)."""

    def __init__(self, config: OpenAIJudgeConfig | None = None):
        self.config = (config or OpenAIJudgeConfig()).resolved()
        self._json_mode = self.config.json_mode
        self._lock = threading.Lock()
        self.stats = {"requests": 0, "retries": 0, "failures": 0}

    # -- transport --------------------------------------------------------------------------
    def _post(self, body: dict[str, Any]) -> Any:
        cfg = self.config
        headers = {"Content-Type": "application/json", "Accept": "application/json", **cfg.extra_headers}
        if cfg.api_key:
            headers["Authorization"] = f"Bearer {cfg.api_key}"
        req = urllib.request.Request(
            f"{cfg.base_url}/chat/completions", data=json.dumps(body).encode(), headers=headers, method="POST"
        )
        with urllib.request.urlopen(req, timeout=cfg.timeout_s) as resp:
            raw = resp.read(_MAX_BODY + 1)
        if len(raw) > _MAX_BODY:
            raise ValueError(f"response larger than {_MAX_BODY} bytes")
        return json.loads(raw.decode("utf-8", errors="replace"))

    def complete(self, prompt: Prompt) -> str:
        """One query's reply text, with bounded retries.

        Raises:
            JudgeRequestError: every attempt failed, or the server refused the request.
        """
        cfg = self.config
        last = "no attempt"
        attempts = cfg.max_retries + 1
        messages = chat_message(prompt, cfg.image_format)
        k = 0
        while k < attempts:
            body: dict[str, Any] = {
                "model": cfg.model,
                "messages": messages,
                "temperature": cfg.temperature,
                "max_tokens": cfg.max_tokens,
                **cfg.extra_body,
            }
            if self._json_mode:
                body["response_format"] = {"type": "json_object"}
            delay = cfg.backoff_s * 2**k
            with self._lock:
                self.stats["requests"] += 1
            try:
                return _content(self._post(body))
            except urllib.error.HTTPError as err:
                detail = err.read(2000).decode("utf-8", errors="replace") if err.fp is not None else ""
                last = f"HTTP {err.code}: {detail[:200]}"
                if err.code == 400 and self._json_mode and "response_format" in detail:
                    log.warning("%s rejects response_format; asking without it", cfg.base_url)
                    self._json_mode = False
                    continue  # a free retry: the request itself was wrong
                if err.code not in _RETRY_STATUS:
                    with self._lock:
                        self.stats["failures"] += 1
                    raise JudgeRequestError(f"{prompt.query} query refused: {last}") from err
                retry_after = err.headers.get("Retry-After") if err.headers is not None else None
                with contextlib.suppress(ValueError):
                    delay = max(delay, float(retry_after)) if retry_after else delay
            except (
                TimeoutError,
                urllib.error.URLError,
                http.client.HTTPException,
                OSError,
            ) as err:
                last = f"{type(err).__name__}: {err}"
            except ValueError as err:  # malformed envelope (not JSON, no choices)
                last = f"malformed response: {err}"
            k += 1
            if k < attempts:
                with self._lock:
                    self.stats["retries"] += 1
                pause = min(delay, cfg.max_backoff_s)
                log.info(
                    "%s query failed (%s); retry %d/%d in %.2fs",
                    prompt.query,
                    last,
                    k,
                    cfg.max_retries,
                    pause,
                )
                _sleep(pause)
        with self._lock:
            self.stats["failures"] += 1
        raise JudgeRequestError(f"{prompt.query} query failed after {attempts} attempts: {last}")

    # -- the judge --------------------------------------------------------------------------
    def judge(self, request: JudgeRequest) -> JudgeAnswer:
        """Send the three queries and parse the replies (see the module docstring)."""
        cfg = self.config
        prompts = build_prompts(
            request,
            max_marks=cfg.max_marks,
            max_instruction_chars=cfg.max_instruction_chars,
            image_size=cfg.image_size,
            camera=cfg.camera,
        )
        queries = (prompts.traversability, prompts.heading, prompts.gaps)
        if cfg.parallel:
            with ThreadPoolExecutor(max_workers=3, thread_name_prefix="recast-vlm") as pool:
                futures = [pool.submit(self.complete, p) for p in queries]
                results = [_outcome(f.result) for f in futures]
        else:
            results = [_outcome(lambda p=p: self.complete(p)) for p in queries]
        trav, heading, gaps = results
        if isinstance(trav, Exception):
            raise trav
        for name, r in (("heading", heading), ("gaps", gaps)):
            if isinstance(r, Exception):
                log.warning("%s query failed (%s); its default applies", name, r)
        answer = parse_answer(
            trav,
            None if isinstance(heading, Exception) else heading,
            None if isinstance(gaps, Exception) else gaps,
            len(request.detections),
        )
        answer = _restrict(answer, set(prompts.marks))
        raw = {q.query: r for q, r in zip(queries, results, strict=True) if isinstance(r, str)}
        return dataclasses.replace(answer, raw=raw)


def _outcome(fn: Any) -> str | Exception:
    try:
        return fn()
    except JudgeRequestError as err:
        return err


def _restrict(answer: JudgeAnswer, marks: set[int]) -> JudgeAnswer:
    """Drop verdicts and gaps on objects the model was not shown (no mark)."""
    objects = tuple(o for o in answer.objects if o.index in marks)
    gaps = tuple(p for p in answer.gaps if p[0] in marks and p[1] in marks)
    through = answer.through
    if through is not None and not (through[0] in marks and through[1] in marks):
        through = None
    named = tuple(k for k in answer.named if k in marks)
    if (
        len(objects) == len(answer.objects)
        and len(gaps) == len(answer.gaps)
        and through == answer.through
        and named == answer.named
    ):
        return answer
    return dataclasses.replace(answer, objects=objects, gaps=gaps, through=through, named=named)
