import json

import numpy as np
import pytest
from floors import open_floor
from script_module import load_script

from envs.layout import Pedestrian
from envs.protocol import EpisodeSpec


def test_a_head_on_walker_is_traced_and_drawn_with_the_collision():
    mod = load_script("fig_trace")
    walker = Pedestrian(((5.0, 0.0), (-2.0, 0.0)), speed=1.2, ignores_robot=True)
    layout = open_floor(goal=(9.0, 0.0), pedestrians=(walker,))
    spec = EpisodeSpec("test", 0, "office", 0, 0, None)
    trace = mod.trace_episode(spec, layout, seconds=6.0)
    robot, people = trace["robot"], trace["people"]
    assert robot.shape == (60, 4) and people.shape == (60, 1, 2)
    assert robot[-1, 0] == pytest.approx(6.0) and trace["seconds"] == pytest.approx(6.0)
    assert trace["plans"][0]["status"] and trace["plans"][0]["t"] == 0.0
    assert people[-1, 0, 0] < people[0, 0, 0] - 3.0  # the walker walked toward the start
    hits = [c for c in trace["collisions"] if c["kind"] == "person"]
    assert hits, "a head-on walker who ignores the robot meets it within 6 s"
    whole, cropped = mod.draw_trace(trace, crop=0.0), mod.draw_trace(trace, crop=3.0)
    assert whole.shape == (mod.SIZE, mod.SIZE, 3) and whole.dtype == np.uint8
    assert cropped.shape[0] < whole.shape[0] and cropped.shape[2] == 3
    # the collision's ring is drawn in red where the collision began
    ring = (whole[..., 0] > 200) & (whole[..., 1] < 40) & (whole[..., 2] < 40)
    assert ring.sum() > 20
    with pytest.raises(ValueError, match="crop"):
        mod.draw_trace(trace, crop=-1.0)
    with pytest.raises(ValueError, match="seconds"):
        mod.trace_episode(spec, layout, seconds=0.0)


def test_the_script_writes_the_picture_and_its_record_and_refuses_an_unknown_episode(tmp_path, capsys):
    mod = load_script("fig_trace")
    out = tmp_path / "t.png"
    record = mod.main(["--family=office", "--index=0", "--seconds=1", "--no-people", f"--out={out}"])
    assert out.stat().st_size > 1000
    saved = json.loads(out.with_suffix(".json").read_text())
    assert saved == json.loads(json.dumps(record)) and saved["no_people"] and saved["seconds"] == 1.0
    assert len(saved["robot"]) == 2 and saved["collisions"] == []
    with pytest.raises(SystemExit) as e:
        mod.main(["--family=office", "--index=99", f"--out={tmp_path / 'x.png'}"])
    assert e.value.code == 2 and "has no episode office 99" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        mod.main(["--family=office", "--index=0", "--seconds=0", f"--out={tmp_path / 'x.png'}"])
    assert "--seconds must be > 0" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        mod.main(["--family=office", "--index=0", f"--out={tmp_path / 'x.json'}"])
    assert "--out must name a .png file" in capsys.readouterr().err
