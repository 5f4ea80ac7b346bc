"""`make_judge`: one entry point for every judge backend."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from recast_policy.judge.base import Judge
from recast_policy.judge.openai_compat import OpenAIJudge, OpenAIJudgeConfig
from recast_policy.judge.oracle import OracleConfig, OracleJudge, OracleNoise
from recast_policy.judge.replay import RecordingJudge, ReplayJudge

__all__ = ["JUDGES", "make_judge"]

JUDGES: tuple[str, ...] = ("oracle", "openai", "replay")


def _fields(cls: type) -> set[str]:
    return {f.name for f in dataclasses.fields(cls)}


def _check(name: str, cfg: Mapping[str, Any], allowed: set[str]) -> None:
    unknown = sorted(set(cfg) - allowed)
    if unknown:
        raise ValueError(f"unknown {name} judge settings {unknown}; valid: {sorted(allowed)}")


def make_judge(name: str, *, record_to: str | Path | None = None, **cfg: Any) -> Judge:
    """Build a judge by name.

    * "oracle": `seed` (int, the episode seed), `noise` (an `OracleNoise`, a dict of its
      fields, or "off"), and any `OracleConfig` field.
    * "openai": any `OpenAIJudgeConfig` field (base_url, model, api_key, timeout_s, ...).
    * "replay": `path`, `episode`, `mode` (see `ReplayJudge`).

    `record_to` wraps the judge in a `RecordingJudge` writing that JSONL file.

    Raises:
        ValueError: unknown name or setting.
    """
    key = str(name).strip().lower()
    judge: Judge
    if key == "oracle":
        seed = int(cfg.pop("seed", 0))
        noise = cfg.pop("noise", None)
        if noise == "off":
            noise = OracleNoise.off()
        elif isinstance(noise, Mapping):
            _check("oracle noise", noise, _fields(OracleNoise))
            noise = OracleNoise(**noise)
        elif noise is not None and not isinstance(noise, OracleNoise):
            raise ValueError(f"noise must be an OracleNoise, a dict or 'off', got {noise!r}")
        _check("oracle", cfg, _fields(OracleConfig) - {"noise"} | {"seed"})
        if "latency_delta" in cfg:
            cfg["latency_delta"] = tuple(int(v) for v in cfg["latency_delta"])
        config = OracleConfig(**cfg) if noise is None else OracleConfig(noise=noise, **cfg)
        judge = OracleJudge(config, seed=seed)
    elif key == "openai":
        _check("openai", cfg, _fields(OpenAIJudgeConfig))
        judge = OpenAIJudge(OpenAIJudgeConfig(**cfg))
    elif key == "replay":
        _check("replay", cfg, {"path", "episode", "mode"})
        if "path" not in cfg:
            raise ValueError("the replay judge needs path=<recording.jsonl>")
        judge = ReplayJudge(cfg.pop("path"), **cfg)
    else:
        raise ValueError(f"unknown judge {name!r}; valid: {', '.join(JUDGES)}")
    if record_to is not None:
        judge = RecordingJudge(judge, record_to)
    return judge
