"""The OpenAI-compatible judge against a local HTTP server started by the test.

The server's behaviour is chosen by the request's model name: good, prose, malformed, slow,
flaky (HTTP 500 twice per query, then good), ratelimit (HTTP 429 with Retry-After once),
refused (HTTP 401), no-json-mode (HTTP 400 while
`response_format` is sent), envelope (a body that is not JSON), heading-down (HTTP 500 for the
heading query only).
"""

from __future__ import annotations

import base64
import contextlib
import json
import threading
import time
from collections import Counter
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import cv2
import numpy as np
import pytest
from judge_scenes import Thing

from recast_policy.judge import (
    JudgeParseError,
    JudgeRequest,
    JudgeRequestError,
    OpenAIJudge,
    OpenAIJudgeConfig,
    make_judge,
    openai_compat,
)

TRAV = {
    "surfaces": [{"label": "carpet", "score": 0.9}],
    "objects": [{"index": 0, "label": "chair", "score": 0.1, "obstacle": True, "radius": 0.0}],
}
HEADING = {"zones": [1, 2, 3, 9, 3, 2, 1]}
GAPS = {"gaps": [[0, 1]]}


def _query_of(body: dict) -> str:
    text = body["messages"][1]["content"][0]["text"]
    if '"zones"' in text:
        return "heading"
    if '"gaps"' in text:
        return "gaps"
    return "traversability"


class _Server:
    def __init__(self):
        self.requests: list[dict] = []
        self.headers: list[dict] = []
        self.counts: Counter = Counter()
        self.lock = threading.Lock()
        outer = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args):  # keep the test output clean
                pass

            def do_POST(self):
                body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
                q = _query_of(body)
                model = body["model"]
                with outer.lock:
                    outer.requests.append(body)
                    outer.headers.append(dict(self.headers))
                    outer.counts[(model, q)] += 1
                    n = outer.counts[(model, q)]
                with contextlib.suppress(BrokenPipeError, ConnectionResetError):
                    outer.respond(self, model, q, n, body)

        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.httpd.daemon_threads = True
        self.httpd.block_on_close = False
        self.url = f"http://127.0.0.1:{self.httpd.server_address[1]}/v1"
        self.thread = threading.Thread(target=self.httpd.serve_forever, args=(0.05,), daemon=True)
        self.thread.start()

    @staticmethod
    def _send(h, code: int, payload: bytes, ctype: str = "application/json", extra: dict | None = None):
        h.send_response(code)
        for k, v in (extra or {}).items():
            h.send_header(k, v)
        h.send_header("Content-Type", ctype)
        h.send_header("Content-Length", str(len(payload)))
        h.end_headers()
        h.wfile.write(payload)

    def _reply(self, h, content: str):
        env = {"id": "x", "choices": [{"index": 0, "message": {"role": "assistant", "content": content}}]}
        self._send(h, 200, json.dumps(env).encode())

    def respond(self, h, model: str, q: str, n: int, body: dict):
        good = {"traversability": TRAV, "heading": HEADING, "gaps": GAPS}[q]
        if model == "good":
            self._reply(h, json.dumps(good))
        elif model == "prose":
            self._reply(h, f"Looking at the image...\n```json\n{json.dumps(good)}\n```\nDone.")
        elif model == "malformed":
            self._reply(h, "I am sorry, I cannot help with that.")
        elif model == "slow":
            time.sleep(1.0)
            self._reply(h, json.dumps(good))
        elif model.startswith("flaky"):
            if n <= 2:
                self._send(h, 500, b'{"error": "overloaded"}')
            else:
                self._reply(h, json.dumps(good))
        elif model.startswith("ratelimit"):
            if n == 1:
                self._send(h, 429, b'{"error": "slow down"}', extra={"Retry-After": "0.3"})
            else:
                self._reply(h, json.dumps(good))
        elif model == "refused":
            self._send(h, 401, b'{"error": "bad key"}')
        elif model == "no-json-mode":
            if "response_format" in body:
                self._send(h, 400, b'{"error": "response_format is not supported"}')
            else:
                self._reply(h, json.dumps(good))
        elif model == "envelope":
            self._send(h, 200, b"<html>gateway error</html>", "text/html")
        elif model == "heading-down":
            if q == "heading":
                self._send(h, 503, b"{}")
            else:
                self._reply(h, json.dumps(good))
        else:
            self._send(h, 404, b"{}")

    def close(self):
        self.httpd.shutdown()
        self.httpd.server_close()


@pytest.fixture(scope="module")
def server():
    s = _Server()
    yield s
    s.close()


@pytest.fixture
def request_(scene):
    frame, dets = scene(
        [Thing("chair", 3.0, 0.8), Thing("bench", 3.0, -0.8)], instruction="Pass between them."
    )
    return JudgeRequest(frame, dets)


def _judge(server, model, **kw):
    cfg = dict(base_url=server.url, model=model, api_key="sk-test", timeout_s=2.0, backoff_s=0.01)
    cfg.update(kw)
    return OpenAIJudge(OpenAIJudgeConfig(**cfg))


def test_good_answer_and_request_shape(server, request_):
    a = _judge(server, "good").judge(request_)
    assert [(s.label, s.score) for s in a.surfaces] == [("carpet", 0.9)]
    assert [(o.index, o.score) for o in a.objects] == [(0, 0.1)]
    assert a.zone_scores == (1, 2, 3, 9, 3, 2, 1) and a.gaps == ((0, 1),) and a.defaulted == frozenset()
    assert set(a.raw) == {"traversability", "heading", "gaps"}
    bodies = [b for b in server.requests if b["model"] == "good"]
    assert len(bodies) == 3 and {_query_of(b) for b in bodies} == {"traversability", "heading", "gaps"}
    headers = [h for h, b2 in zip(server.headers, server.requests, strict=True) if b2["model"] == "good"]
    for b, hdr in zip(bodies, headers, strict=True):
        assert b["response_format"] == {"type": "json_object"} and b["temperature"] == 0.0
        assert hdr["Authorization"] == "Bearer sk-test"
        url = b["messages"][1]["content"][1]["image_url"]["url"]
        assert url.startswith("data:image/jpeg;base64,")
        img = cv2.imdecode(np.frombuffer(base64.b64decode(url.split(",", 1)[1]), np.uint8), cv2.IMREAD_COLOR)
        assert img.shape == (448, 448, 3)
        assert b["messages"][0]["role"] == "system"
    # Sequential mode gives the same answer.
    assert _judge(server, "good", parallel=False).judge(request_) == a


def test_prose_and_fences_are_parsed(server, request_):
    assert _judge(server, "prose").judge(request_).zone_scores == (1, 2, 3, 9, 3, 2, 1)


def test_malformed_content_raises_the_parse_error(server, request_):
    with pytest.raises(JudgeParseError):
        _judge(server, "malformed").judge(request_)


@pytest.fixture
def pauses(monkeypatch):
    """The retry pauses `complete` asks for, recorded instead of slept."""
    got: list[float] = []
    monkeypatch.setattr(openai_compat, "_sleep", got.append)
    return got


def test_slow_server_times_out_after_bounded_retries(server, request_, pauses):
    judge = _judge(server, "slow", timeout_s=0.2, max_retries=1, parallel=False)
    with pytest.raises(JudgeRequestError, match=r"after 2 attempts: (TimeoutError|URLError): .*timed out"):
        judge.complete(build_prompt(request_))
    assert pauses == [0.01]
    assert server.counts[("slow", "traversability")] == 2
    assert judge.stats == {"requests": 2, "retries": 1, "failures": 1}


def build_prompt(request):
    from recast_policy.judge import build_prompts

    return build_prompts(request).traversability


def test_http_500_is_retried(server, request_):
    judge = _judge(server, "flaky", max_retries=2)
    a = judge.judge(request_)
    assert a.defaulted == frozenset() and a.gaps == ((0, 1),)
    assert all(server.counts[("flaky", q)] == 3 for q in ("traversability", "heading", "gaps"))
    assert judge.stats["retries"] == 6
    # With fewer retries than failures, the query fails.
    with pytest.raises(JudgeRequestError, match="HTTP 500"):
        _judge(server, "flaky-again", max_retries=0).judge(request_)


def test_retry_after_is_honoured_and_capped(server, request_, pauses):
    prompt = build_prompt(request_)
    _judge(server, "ratelimit-a").complete(prompt)
    assert pauses == [0.3]  # max(backoff 0.01, Retry-After 0.3), under max_backoff_s 8
    pauses.clear()
    _judge(server, "ratelimit-b", max_backoff_s=0.05).complete(prompt)
    assert pauses == [0.05]  # Retry-After 0.3 capped at max_backoff_s


def test_refusal_fails_at_once_and_bad_envelope_is_retried(server, request_):
    with pytest.raises(JudgeRequestError, match="HTTP 401"):
        _judge(server, "refused", max_retries=3).judge(request_)
    assert server.counts[("refused", "traversability")] == 1
    with pytest.raises(JudgeRequestError, match="malformed response"):
        _judge(server, "envelope", max_retries=1).judge(request_)
    assert server.counts[("envelope", "traversability")] == 2


def test_json_mode_is_dropped_when_the_server_rejects_it(server, request_):
    judge = _judge(server, "no-json-mode", parallel=False)
    a = judge.judge(request_)
    assert a.defaulted == frozenset()
    assert server.counts[("no-json-mode", "traversability")] == 2  # the first asked with it
    assert server.counts[("no-json-mode", "heading")] == 1


def test_a_failed_heading_query_falls_back(server, request_):
    a = _judge(server, "heading-down", max_retries=1).judge(request_)
    assert a.defaulted == {"heading"} and a.zone_scores == (10.0,) * 7
    assert a.objects and a.gaps == ((0, 1),)


def test_config_from_environment(server, request_, monkeypatch):
    monkeypatch.setenv("RECAST_VLM_BASE_URL", server.url)
    monkeypatch.setenv("RECAST_VLM_MODEL", "good")
    monkeypatch.delenv("RECAST_VLM_API_KEY", raising=False)
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    judge = make_judge("openai", timeout_s=2.0)
    assert judge.config.base_url == server.url and judge.config.api_key is None
    n = len(server.requests)
    assert judge.judge(request_).gaps == ((0, 1),)
    assert all("Authorization" not in h for h in server.headers[n:])  # no key: no header
    monkeypatch.delenv("RECAST_VLM_MODEL")
    monkeypatch.delenv("OPENAI_MODEL", raising=False)
    with pytest.raises(ValueError, match="model"):
        make_judge("openai")
    with pytest.raises(ValueError, match="unknown openai judge settings"):
        make_judge("openai", model="m", temperture=0.0)


def test_answers_on_unmarked_objects_are_dropped():
    from recast_policy.judge.answer import JudgeAnswer
    from recast_policy.judge.openai_compat import _restrict

    a = JudgeAnswer(gaps=((0, 1), (1, 3)), through=(1, 3), named=(1, 3))
    got = _restrict(a, {0, 1})
    assert got.gaps == ((0, 1),) and got.through is None and got.named == (1,)
    assert _restrict(a, {0, 1, 3}) is a


@pytest.mark.parametrize(
    ("field", "bad", "rule"),
    [
        ("timeout_s", 0.0, "must be > 0"),
        ("max_retries", -1, "must be >= 0"),
        ("backoff_s", -0.5, "must be >= 0"),
        ("max_backoff_s", -1.0, "must be >= 0"),
        ("max_tokens", 0, "must be > 0"),
        ("image_size", 0, "must be > 0"),
        ("image_format", "gif", "must be 'jpeg' or 'png'"),
    ],
)
def test_config_settings_are_checked_one_by_one(field, bad, rule):
    with pytest.raises(ValueError, match=rf"OpenAIJudgeConfig\.{field} {rule}, got {bad!r}"):
        OpenAIJudgeConfig(model="m", **{field: bad}).resolved()


def test_config_accepts_the_formats_encode_image_accepts():
    for fmt in ("jpeg", "png", "jpg", "PNG"):
        assert OpenAIJudgeConfig(model="m", image_format=fmt).resolved().image_format == fmt
