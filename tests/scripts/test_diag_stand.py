import json

import numpy as np
import pytest
from floors import open_floor
from script_module import load_script

from envs.layout import Pedestrian
from envs.nav_env import RecastNavEnv


def _module():
    return load_script("diag_stand")


def _record(family: str, *onsets: float, static: float | None = None) -> dict:
    cols = [{"t": t, "kind": "person", "where": [0.0, 0.0], "person": 0} for t in onsets]
    if static is not None:
        cols.append({"t": static, "kind": "static", "where": [0.0, 0.0]})
    return {"family": family, "collisions": cols}


def test_the_rate_by_time_counts_each_episodes_first_collision_with_a_person_before_each_time():
    mod = _module()
    recs = [
        _record("office", 12.0, 5.0),
        _record("office"),
        _record("hospital", 25.0),
        _record("hospital", static=1.0),
    ]
    assert mod.first_person_collision(recs[0]) == 5.0 and mod.first_person_collision(recs[3]) is None
    assert mod.collision_rate_by_time(recs, (5.0, 10.0, 30.0)) == {5.0: 0.0, 10.0: 25.0, 30.0: 50.0}
    with pytest.raises(ValueError, match="no episode"):
        mod.collision_rate_by_time([], (10.0,))
    with pytest.raises(ValueError, match="> 0"):
        mod.collision_rate_by_time(recs, (0.0,))


def test_the_summary_reads_a_run_and_refuses_a_missing_or_empty_one(tmp_path, capsys):
    mod = _module()
    run = tmp_path / "run"
    run.mkdir()
    recs = [_record("office", 12.0), _record("hospital")]
    (run / "episodes.jsonl").write_text("".join(json.dumps(r) + "\n" for r in recs))
    out = mod.main(["--summarise", str(run), "--at", "10", "20", "--out", str(tmp_path / "s.json")])
    assert out["overall"] == {10.0: 0.0, 20.0: 50.0} and out["per_scene"]["office"][20.0] == 100.0
    assert "| all | 0.0 | 50.0 |" in capsys.readouterr().out
    assert json.loads((tmp_path / "s.json").read_text())["episodes"] == 2
    with pytest.raises(SystemExit, match="no episode records"):
        mod.main(["--summarise", str(tmp_path / "nowhere")])
    (run / "episodes.jsonl").write_text("")
    with pytest.raises(SystemExit, match="holds no episode records"):
        mod.main(["--summarise", str(run)])


def test_a_standing_robot_never_moves_and_is_walked_into_by_someone_who_ignores_it():
    mod = _module()
    walker = Pedestrian(((3.0, 0.0), (-3.0, 0.0)), speed=1.0, ignores_robot=True, loop=False)
    env = RecastNavEnv("office")
    obs, info = env.reset(options={"layout": open_floor(goal=(9.0, 0.0), pedestrians=(walker,))})
    m = mod.StandMethod()
    m.reset(obs, info, env)
    x0 = (env.state.x, env.state.y)
    for _ in range(80):
        obs, *_, info = env.step(m.act(obs, info))
        assert not np.any(m.act(obs, info))
    env.close()
    assert np.hypot(env.state.x - x0[0], env.state.y - x0[1]) < 1e-6
    kinds = [c["kind"] for c in env.monitor.collisions]
    assert "person" in kinds
