import dataclasses
import json

import pytest
from judge_scenes import Thing

from recast_policy.judge import (
    JUDGES,
    Judge,
    JudgeError,
    JudgeRequest,
    LatencyModel,
    OracleJudge,
    RecordingJudge,
    ReplayJudge,
    make_judge,
)


@pytest.fixture
def frames(scene):
    frame, dets = scene([Thing("bench", 3.0, 0.8), Thing("bench", 3.0, -0.8), Thing("chair", 4.0, 2.0)])
    return [(dataclasses.replace(frame, step=s), dets) for s in (0, 10, 25)]


def test_record_then_replay_gives_the_same_answers(tmp_path, frames):
    path = tmp_path / "rec" / "answers.jsonl"
    rec = make_judge("oracle", seed=4, record_to=path)
    assert isinstance(rec, RecordingJudge) and isinstance(rec, LatencyModel)  # latency passes through
    rec.set_episode("office-4")
    live = [rec.judge(JudgeRequest(f, d)) for f, d in frames]
    lines = [json.loads(x) for x in path.read_text().splitlines()]
    assert [x["step"] for x in lines] == [0, 10, 25] and all(x["episode"] == "office-4" for x in lines)
    assert all(x["n_objects"] == 3 and x["latency_s"] >= 0 for x in lines)

    replay = make_judge("replay", path=path, episode="office-4")
    assert isinstance(replay, Judge) and not isinstance(replay, LatencyModel) and len(replay) == 3
    assert [replay.judge(JudgeRequest(f, d)) for f, d in frames] == live
    # Another step gets the latest answer recorded before it; none before the first is an error.
    f, d = frames[1]
    assert replay.judge(JudgeRequest(dataclasses.replace(f, step=17), d)) == live[1]
    assert replay.judge(JudgeRequest(dataclasses.replace(f, step=999), d)) == live[2]
    with pytest.raises(JudgeError, match="no answer recorded"):
        ReplayJudge(path, episode="other").judge(JudgeRequest(f, d))
    # Fewer detections at replay time: verdicts on the missing marks are dropped.
    short = replay.judge(JudgeRequest(frames[0][0], d[:1]))
    assert all(o.index == 0 for o in short.objects) and short.gaps == ()


def test_sequential_mode_and_malformed_lines(tmp_path, frames):
    path = tmp_path / "a.jsonl"
    rec = RecordingJudge(OracleJudge(seed=1), path)
    live = [rec.judge(JudgeRequest(f, d)) for f, d in frames[:2]]
    with path.open("a") as fh:
        fh.write("not json\n\n[1, 2]\n" + json.dumps({"step": 3, "answer": "nope"}) + "\n")
        fh.write(json.dumps({"step": 40, "answer": {"nothing": 1}}) + "\n")
    seq = ReplayJudge(path, mode="sequential")
    assert len(seq) == 3
    f, d = frames[2]  # the step does not matter in sequential mode
    assert [seq.judge(JudgeRequest(f, d)) for _ in range(2)] == live
    with pytest.raises(JudgeError):  # the unusable answer at step 40: a parse error
        seq.judge(JudgeRequest(f, d))
    with pytest.raises(JudgeError, match="replayed"):
        seq.judge(JudgeRequest(f, d))
    with pytest.raises(ValueError, match="mode"):
        ReplayJudge(path, mode="random")
    with pytest.raises(FileNotFoundError):
        ReplayJudge(tmp_path / "missing.jsonl")


def test_factory():
    assert JUDGES == ("oracle", "openai", "replay")
    j = make_judge("Oracle", seed=3, noise={"drop_rate": 0.5}, latency_delta=[1, 2], min_pixels=10)
    assert isinstance(j, OracleJudge) and isinstance(j, Judge) and j.seed == 3
    assert j.config.noise.drop_rate == 0.5 and j.config.latency_delta == (1, 2) and j.config.min_pixels == 10
    assert make_judge("oracle", noise="off").config.noise.heading_sigma == 0.0
    for bad in (
        lambda: make_judge("gpt"),
        lambda: make_judge("oracle", colour="red"),
        lambda: make_judge("oracle", noise={"drop": 1}),
        lambda: make_judge("oracle", noise=3),
        lambda: make_judge("replay"),
        lambda: make_judge("replay", path="x", speed=2),
    ):
        with pytest.raises(ValueError):
            bad()
