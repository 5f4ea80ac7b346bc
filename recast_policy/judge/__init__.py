"""The judge: the paper's three VLM queries (four judgments) on a pivot frame.

A judge takes a `JudgeRequest` (a frame, its numbered detections, the guide vocabulary) and
returns a `JudgeAnswer`: surface scores (M^T), object verdicts (M^C), seven heading zone
scores (M^H) and passable gap pairs (M^P). Backends: `oracle` (simulator data, with a noise
model and a latency in Δ), `openai` (any OpenAI-compatible endpoint with image input) and
`replay` (recorded answers); `make_judge(name, **cfg)` builds any of them. `convert` turns an
answer into the AC map core's tensors.
"""

from recast_policy.judge.answer import (
    MAX_ZONE_SCORE,
    NEUTRAL_ZONE_SCORE,
    NUM_ZONES,
    JudgeAnswer,
    ObjectVerdict,
    SurfaceVerdict,
)
from recast_policy.judge.base import (
    Judge,
    JudgeError,
    JudgeParseError,
    JudgeRequest,
    JudgeRequestError,
    LatencyModel,
)
from recast_policy.judge.convert import (
    ACMapInputs,
    gap_pairs,
    label_scores,
    object_set,
    to_acmap_inputs,
    zone_scores,
)
from recast_policy.judge.factory import JUDGES, make_judge
from recast_policy.judge.openai_compat import OpenAIJudge, OpenAIJudgeConfig
from recast_policy.judge.oracle import OracleConfig, OracleJudge, OracleNoise
from recast_policy.judge.parse import (
    answer_from_dict,
    extract_json,
    parse_answer,
    parse_gaps,
    parse_heading,
    parse_traversability,
)
from recast_policy.judge.prompts import Prompt, QueryPrompts, build_prompts
from recast_policy.judge.replay import RecordingJudge, ReplayJudge
from recast_policy.judge.vocabulary import (
    DEFAULT_GUIDE,
    SAFETY_LABELS,
    GuideVocabulary,
    object_class_score,
    terrain_class_score,
)

__all__ = [
    "DEFAULT_GUIDE",
    "JUDGES",
    "MAX_ZONE_SCORE",
    "NEUTRAL_ZONE_SCORE",
    "NUM_ZONES",
    "SAFETY_LABELS",
    "ACMapInputs",
    "GuideVocabulary",
    "Judge",
    "JudgeAnswer",
    "JudgeError",
    "JudgeParseError",
    "JudgeRequest",
    "JudgeRequestError",
    "LatencyModel",
    "ObjectVerdict",
    "OpenAIJudge",
    "OpenAIJudgeConfig",
    "OracleConfig",
    "OracleJudge",
    "OracleNoise",
    "Prompt",
    "QueryPrompts",
    "RecordingJudge",
    "ReplayJudge",
    "SurfaceVerdict",
    "answer_from_dict",
    "build_prompts",
    "extract_json",
    "gap_pairs",
    "label_scores",
    "make_judge",
    "object_class_score",
    "object_set",
    "parse_answer",
    "parse_gaps",
    "parse_heading",
    "parse_traversability",
    "terrain_class_score",
    "to_acmap_inputs",
    "zone_scores",
]
