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


def test_an_outline_runs_round_the_footprint():
    from envs.layout import Body, SceneLayout

    mod = _module()
    for body in (
        Body("crate", 1.0, 2.0, 0.6, "box", (1.2, 0.4, 1.0)),
        Body("pillar", -1.0, 0.5, 0.0, "cylinder", (0.3, 2.0)),
    ):
        pts = mod.outline(body, spacing=0.05)
        lay = SceneLayout(
            "office", (-5, 5, -5, 5), "carpet", (0, 0, 0, 1), (body,), (), (), (0, 0, 0), (1, 0)
        )
        np.testing.assert_allclose(lay.footprints().sdf(pts), 0.0, atol=1e-9)
        gaps = np.linalg.norm(np.diff(np.vstack([pts, pts[:1]]), axis=0), axis=1)
        assert gaps.max() <= 0.05 + 1e-9  # closed, no stretch left out


def test_a_wall_hides_what_lies_behind_it_but_not_itself():
    from envs.layout import Body, SceneLayout

    mod = _module()
    wall = Body("wall", 3.0, 0.0, 0.0, "box", (0.2, 4.0, 2.0))
    lay = SceneLayout("office", (-5, 9, -5, 5), "carpet", (0, 0, 0, 1), (wall,), (), (), (0, 0, 0), (1, 0))
    pts = np.array([[2.9, 0.0], [5.0, 0.0], [5.0, 3.5], [-2.0, 0.0], [mod.MAP_RANGE + 1.0, 0.0]])
    own = np.array([0, -1, -1, -1, -1])
    seen = mod.seen_points(pts, np.zeros(2), 0.0, lay.footprints(), own)
    # the wall's own face; behind it; beside it (the line of sight passes the wall's end);
    # behind the robot; beyond the range
    assert seen.tolist() == [True, False, True, False, False]
    # the wall's far face is hidden by the wall itself (its interior lies in between)
    assert not mod.seen_points(np.array([[3.1, 0.0]]), np.zeros(2), 0.0, lay.footprints(), np.array([-1]))[0]


def test_the_camera_map_rung_knows_only_what_it_has_seen_and_finds_its_way():
    from floors import open_floor

    from envs.layout import Body
    from envs.nav_env import RecastNavEnv

    mod = _module()
    walls = (
        Body("wall", 4.0, -2.75, 0.0, "box", (0.2, 4.5, 2.0), name="wall_1"),
        Body("wall", 4.0, 3.25, 0.0, "box", (0.2, 3.5, 2.0), name="wall_2"),
        Body("crate", 6.5, -1.5, 0.0, "box", (0.6, 0.6, 1.0), name="crate_1"),  # behind wall_1
        Body("crate", -1.5, 0.0, 0.0, "box", (0.6, 0.6, 1.0), name="crate_2"),  # behind the robot
    )  # a 1.0 m gap at y = 0..1
    env = RecastNavEnv("office")
    obs, info = env.reset(options={"layout": open_floor(goal=(9.0, 0.0), bodies=walls)})
    m = mod.CameraMap()
    m.reset(obs, info, env)
    assert m._known.tolist() == [True, True, False, False]
    assert len(m.fp.boxes) == 2  # the planner's map holds the two walls only
    metrics, known = None, m._known.copy()
    for _ in range(400):
        obs, _, term, trunc, info = env.step(m.act(obs, info))
        known |= m._known
        if term or trunc:
            metrics = info["episode_metrics"]
            break
    env.close()
    assert metrics is not None and metrics["success"] and not metrics["collision"]
    assert known[2] and not known[3]  # the crate came into view through the gap; the other never


def test_the_foresight_rungs_each_keep_one_kind_of_crowd_foresight():
    mod = _module()
    horizon, future = mod.RUNGS["expert_model_horizon"](), mod.RUNGS["expert_cv_future"]()
    assert horizon.name == "expert_model_horizon" and future.name == "expert_cv_future"
    assert horizon.p.simulate_people and horizon.p.w_future == 0.0
    assert not future.p.simulate_people and future.p.w_future > 0.0


def test_the_route_blind_prediction_walks_straight_where_the_route_turns():
    from envs.geometry import Footprints
    from envs.layout import Pedestrian
    from envs.pedestrians import Crowd

    mod = _module()
    # A person walking +x who turns to +y at (2, 0), and one who stands.
    crowd = Crowd(
        (
            Pedestrian(((0.0, 0.0), (2.0, 0.0), (2.0, 5.0)), speed=1.0, ignores_robot=True),
            Pedestrian(((5.0, 5.0),)),
        ),
        Footprints.empty(),
    )
    for _ in range(10):  # 1 s: walking at about 1 m/s along +x
        crowd.step(0.1, np.array([-5.0, -5.0]), np.zeros(2))
    before = (crowd.pos.copy(), crowd.vel.copy(), crowd.target.copy(), crowd.direction.copy())
    true = crowd.predict(30, 0.1, np.array([-5.0, -5.0]))
    blind = mod.predict_route_blind(crowd, 30, 0.1, np.array([-5.0, -5.0]))
    assert true[-1, 0, 1] > 1.0  # the route turned
    assert abs(blind[-1, 0, 1]) < 0.1 and blind[-1, 0, 0] > 3.0  # straight on along +x
    np.testing.assert_allclose(blind[:, 1], np.broadcast_to(crowd.pos[1], (30, 2)))  # standing stays
    after = (crowd.pos, crowd.vel, crowd.target, crowd.direction)
    for b, a in zip(before, after, strict=True):  # the crowd itself is untouched
        np.testing.assert_array_equal(a, b)
    assert mod.RUNGS["expert_model_route_blind"]().name == "expert_model_route_blind"


def test_the_no_turnback_prediction_follows_the_route_but_walks_on_past_its_end():
    from envs.geometry import Footprints
    from envs.layout import Pedestrian
    from envs.pedestrians import Crowd

    mod = _module()
    # A looping person walking +x, turning to +y at (2, 0); the route ends at (2, 2).
    crowd = Crowd(
        (Pedestrian(((0.0, 0.0), (2.0, 0.0), (2.0, 2.0)), speed=1.0, ignores_robot=True, loop=True),),
        Footprints.empty(),
    )
    far = np.array([-5.0, -5.0])
    for _ in range(10):
        crowd.step(0.1, far, np.zeros(2))
    true = crowd.predict(50, 0.1, far)
    ahead = mod.predict_no_turnback(crowd, 50, 0.1, far)
    np.testing.assert_allclose(ahead[:15], true[:15], atol=1e-9)  # the same up to the route's end
    assert ahead[:, 0, 1].max() > 1.5 and true[:, 0, 1].max() > 1.5  # both take the turn
    assert true[-1, 0, 1] < 1.5  # the crowd turns back at (2, 2)
    assert ahead[-1, 0, 1] > 3.0 and abs(ahead[-1, 0, 0] - 2.0) < 0.2  # walks on along +y
    assert mod.RUNGS["expert_model_no_turnback"]().name == "expert_model_no_turnback"


def test_the_slow_rung_drives_the_camera_map_planner_no_faster_than_its_top_speed():
    from floors import open_floor

    from envs.nav_env import RecastNavEnv

    mod = _module()
    m = mod.RUNGS["expert_cv_camera_map_slow"]()
    assert m.name == "expert_cv_camera_map_slow" and isinstance(m, mod.CameraMap)
    assert max(m.p.speeds) == 0.6 and min(m.p.speeds) == 0.0
    env = RecastNavEnv("office")
    obs, info = env.reset(options={"layout": open_floor(goal=(6.0, 0.0))})
    m.reset(obs, info, env)
    top = 0.0
    for _ in range(300):
        obs, _, term, trunc, info = env.step(m.act(obs, info))
        top = max(top, env.state.v)
        if term or trunc:
            break
    env.close()
    assert info["episode_metrics"]["success"] and 0.5 < top <= 0.6 + 1e-6


def test_the_slow_near_rung_slows_only_while_a_person_is_near():
    from floors import open_floor

    from envs.layout import Pedestrian
    from envs.nav_env import RecastNavEnv

    mod = _module()
    m = mod.RUNGS["expert_cv_camera_map_slow_near"]()
    assert m.name == "expert_cv_camera_map_slow_near" and max(m.p.speeds) == 1.0
    person = Pedestrian(((5.0, 0.8), (5.0, 0.81)), 0.01, ignores_robot=False, loop=False)
    env = RecastNavEnv("office")
    obs, info = env.reset(options={"layout": open_floor(goal=(9.0, 0.0), pedestrians=(person,))})
    m.reset(obs, info, env)
    trace = []  # (a person within NEAR_PERSON when the command was chosen, the speed after it)
    for _ in range(300):
        gap = float(np.hypot(env.state.x - env.crowd.pos[0, 0], env.state.y - env.crowd.pos[0, 1]))
        obs, _, term, trunc, info = env.step(m.act(obs, info))
        trace.append((gap < mod.NEAR_PERSON, env.state.v))
        if term or trunc:
            break
    env.close()
    assert info["episode_metrics"]["success"]
    # once near for 4 steps (braking from 1 m/s to 0.6 takes about 3), no faster than 0.6
    settled = [v for k, (near, v) in enumerate(trace) if k >= 4 and all(n for n, _ in trace[k - 4 : k + 1])]
    assert settled and max(settled) <= 0.6 + 1e-6
    assert max(v for near, v in trace if not near) > 0.9


def test_the_rules_rung_waits_for_the_first_answer_then_turns_on_the_spot_towards_a_route_behind():
    from floors import open_floor

    from envs.nav_env import RecastNavEnv

    mod = _module()
    m = mod.RUNGS["expert_cv_camera_map_rules"]()
    assert m.name == "expert_cv_camera_map_rules" and m.rotate and m.first_wait
    assert not mod.RUNGS["expert_cv_camera_map_rotate"]().first_wait
    assert not mod.RUNGS["expert_cv_camera_map_first_wait"]().rotate
    env = RecastNavEnv("office")
    # the goal 5 m behind the robot, which faces +x
    obs, info = env.reset(options={"layout": open_floor(goal=(-1.5, 0.0), start=(3.5, 0.0, 0.0))})
    m.reset(obs, info, env)
    trace = []  # (command, bearing of the route point before it)
    for _ in range(300):
        bearing = m.route_bearing()
        cmd = m.act(obs, info)
        trace.append((float(cmd[0]), float(cmd[1]), bearing))
        obs, _, term, trunc, info = env.step(cmd)
        if term or trunc:
            break
    env.close()
    assert info["episode_metrics"]["success"]
    wait = round(mod.FIRST_ANSWER / m.p.dt)
    assert all(v == 0.0 and w == 0.0 for v, w, _ in trace[:wait])
    assert abs(abs(trace[wait][2]) - math.pi) < 0.3  # the route starts straight behind
    turning = [k for k, (_, _, b) in enumerate(trace) if k >= wait and abs(b) > mod.VIEW_LIMIT]
    assert turning and turning == list(range(wait, wait + len(turning)))  # one turn, then on
    assert all(v == 0.0 and abs(abs(w) - mod.ROTATE_SPEED) < 1e-6 for v, w, _ in (trace[k] for k in turning))
    # without the rules the same rung moves from its first step
    plain = mod.RUNGS["expert_cv_camera_map"]()
    env = RecastNavEnv("office")
    obs, info = env.reset(options={"layout": open_floor(goal=(-1.5, 0.0), start=(3.5, 0.0, 0.0))})
    plain.reset(obs, info, env)
    first = plain.act(obs, info)
    env.close()
    assert first[0] != 0.0 or first[1] != 0.0


def test_the_occluded_camera_rung_sees_no_one_through_a_wall_but_someone_half_behind_a_door_frame():
    from floors import open_floor

    from envs.layout import Body
    from envs.nav_env import RecastNavEnv

    mod = _module()
    wall = Body("wall", 3.0, -1.0, 0.0, "box", (0.2, 4.0, 2.0), name="wall_1")  # y from -3 to 1
    env = RecastNavEnv("office")
    obs, info = env.reset(options={"layout": open_floor(goal=(9.0, 0.0), bodies=(wall,))})
    m = mod.CameraMapOccluded()
    m.reset(obs, info, env)
    state = SimpleNamespace(x=0.0, y=0.0, yaw=0.0)
    # behind the wall; in the open; behind the wall's end by less than PERSON_SIDE; behind the robot
    crowd = _Crowd([[5.0, -1.0], [5.0, 2.5], [5.0, 1.64], [-2.0, 0.0]], np.zeros((4, 2)))
    assert m._visible(crowd, state).tolist() == [False, True, True, False]
    crowd.pos[2, 1] = 1.4  # now the wall hides the side points too
    assert not m._visible(crowd, state)[2]
    crowd.pos[2, 1] = 1.64
    plain = mod.RUNGS["expert_cv_camera_map"]()
    assert plain._visible(crowd, state).tolist() == [True, True, True, False]  # no occlusion test
    env.close()
