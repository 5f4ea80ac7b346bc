import math
from types import SimpleNamespace

import numpy as np
from script_module import load_script


def _module():
    return load_script("diag_expert_ladder")


class _Crowd:
    def __init__(self, pos, vel, started=None, ignores=None):
        n = len(pos)
        self.pos, self.vel = np.asarray(pos, float), np.asarray(vel, float)
        self.heading = np.zeros(n)
        self.started = np.ones(n, bool) if started is None else np.asarray(started)
        self.ignores = np.zeros(n, bool) if ignores is None else np.asarray(ignores)
        self.extra = "crowd's own"

    def __len__(self):
        return len(self.pos)


def test_the_view_takes_everyone_to_ignore_the_robot_and_keeps_the_rest():
    mod = _module()
    crowd = _Crowd([[1.0, 0.0], [2.0, 1.0]], [[0.0, 0.0], [1.0, 0.0]], started=[True, False])
    view = mod.PeopleView(crowd)
    assert view.ignores.tolist() == [True, True] and view.started.tolist() == [True, False]
    assert len(view) == 2 and view.extra == "crowd's own"
    view.started[0] = False
    assert crowd.started[0]  # a copy: the simulator's own state is never changed


def test_in_view_is_the_forward_cone_within_range():
    mod = _module()
    pts = np.array([[3.0, 0.0], [3.0, 2.9], [3.0, 3.1], [-1.0, 0.0], [mod.RANGE + 0.5, 0.0]])
    assert mod.in_view(pts, (0.0, 0.0, 0.0)).tolist() == [True, True, False, False, False]
    # turned to face +y: the point ahead is now the one at (0, 3)
    assert mod.in_view(np.array([[0.0, 3.0], [3.0, 0.0]]), (0.0, 0.0, math.pi / 2)).tolist() == [True, False]


def test_the_camera_rung_keeps_a_person_out_of_sight_at_constant_velocity_for_the_memory():
    mod = _module()
    m = mod.CameraPeople()
    m._clock, m._seen = 0.0, {}
    crowd = _Crowd([[3.0, 0.0], [0.0, 3.0]], [[0.0, 1.0], [0.0, 0.0]])
    m._raw = SimpleNamespace(crowd=crowd, state=SimpleNamespace(x=0.0, y=0.0, yaw=0.0))
    view = m.people_view()
    assert view.started.tolist() == [True, False]  # the one at the robot's side is never seen
    np.testing.assert_allclose(view.pos[0], [3.0, 0.0])
    crowd.pos = np.array([[3.0, 5.0], [0.0, 3.0]])  # walked out of view
    steps = round(mod.MEMORY / m.p.dt)
    for k in range(1, steps + 1):
        view = m.people_view()
        assert view.started[0]
        np.testing.assert_allclose(view.pos[0], [3.0, k * m.p.dt], atol=1e-9)
    assert not m.people_view().started[0]  # forgotten after MEMORY seconds
