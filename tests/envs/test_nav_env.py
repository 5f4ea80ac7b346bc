import dataclasses
import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import envs
from envs.layout import Body, SceneLayout
from envs.nav_env import timeout_seconds
from envs.scenes import FAMILIES, generate


@pytest.mark.parametrize("env_id", [*envs.ENV_IDS.values(), *envs.ENV_IDS_V1.values()])
def test_gymnasium_checker_passes(env_id):
    env = gym.make(env_id).unwrapped
    check_env(env, skip_render_check=True)
    env.close()


def test_torchrl_spec_check_passes():
    from torchrl.envs import GymWrapper
    from torchrl.envs.utils import check_env_specs

    for env_id in envs.ENV_IDS.values():
        env = GymWrapper(gym.make(env_id).unwrapped)
        check_env_specs(env, seed=3)
        env.close()


def rollout(env_id: str, seed: int, steps: int = 15):
    env = gym.make(env_id).unwrapped
    obs, info = env.reset(seed=seed)
    frames = [obs["rgb"].copy()]
    poses = []
    for k in range(steps):
        obs, _, term, trunc, info = env.step(np.array([0.6, 0.4 * math.sin(k / 3)], np.float32))
        frames.append(obs["rgb"].copy())
        poses.append(obs["pose"].copy())
        if term or trunc:
            break
    people = [p[:2] for p in info["people"]]
    env.close()
    return np.stack(frames), np.stack(poses), people, env.layout.digest()


def test_same_seed_same_episode_and_different_seed_differs():
    a = rollout("recast_nav/Outdoor-v0", 12)
    b = rollout("recast_nav/Outdoor-v0", 12)
    assert a[3] == b[3]
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1]) and np.allclose(a[2], b[2])
    assert rollout("recast_nav/Outdoor-v0", 13)[3] != a[3]


def test_bad_actions_are_rejected_or_clipped_without_corrupting_state():
    env = gym.make("recast_nav/Office-v0").unwrapped
    env.reset(seed=1)
    before = dataclasses.asdict(env.state)
    for bad in (np.array([np.nan, 0.0]), np.array([0.0, np.inf]), np.zeros(3)):
        with pytest.raises(ValueError, match="action"):
            env.step(bad)
    assert dataclasses.asdict(env.state) == before
    env.step(np.array([100.0, -100.0]))  # clipped to the box, then rate-limited
    assert (
        env.state.v <= env.limits.a_max * 0.1 + 1e-9 and abs(env.state.w) <= env.limits.alpha_max * 0.1 + 1e-9
    )
    env.close()


def test_invalid_names_list_the_valid_ones():
    with pytest.raises(ValueError, match="hospital, office, outdoor, warehouse"):
        envs.RecastNavEnv(family="moon")
    with pytest.raises(ValueError, match="valid"):
        generate("office", 1, "dance")
    assert set(FAMILIES) == {"hospital", "office", "warehouse", "outdoor"}


def wall_scenario() -> SceneLayout:
    wall = Body("wall", 3.0, 0.0, 0.0, "box", (0.2, 4.0, 2.0), name="wall_1")
    return SceneLayout(
        "office",
        (-1.0, 12.0, -5.0, 5.0),
        "carpet",
        (0.5, 0.3, 0.3, 1),
        (wall,),
        (),
        (),
        (0.0, 0.0, 0.0),
        (10.0, 0.0),
    )


def test_motion_into_an_obstacle_is_blocked_and_sustained_contact_is_a_collision():
    env = gym.make("recast_nav/Office-v0").unwrapped
    env.reset(options={"layout": wall_scenario()})
    info = {}
    for _ in range(60):
        _, _, term, _, info = env.step(np.array([1.0, 0.0], np.float32))
    assert env.state.x < 3.0 - 0.1 - 0.45 + 0.05  # front disc stops at the wall face
    assert info["in_contact"] and info["collision"]
    assert not term
    env.close()


def test_observation_contract_and_scenario_api():
    env = gym.make("recast_nav/Warehouse-v0", render_mode="rgb_array").unwrapped
    obs, info = env.reset(options={"layout": wall_scenario()})
    assert obs["rgb"].shape == (224, 224, 3) and obs["depth"].dtype == np.float32
    assert obs["segmentation"].dtype == np.int32 and obs["goal"].tolist() == [10.0, 0.0]
    assert {"camera", "instance_labels", "visible_objects", "people", "constraint"} <= set(info)
    wall = [o for o in info["visible_objects"] if o["label"] == "wall"]
    assert wall and wall[0]["pixels"] >= 30
    # The wall is 3 m ahead: its pixels' depth along the optical axis is about 2.7 m / cos(pitch) or less.
    seg = obs["segmentation"]
    d = obs["depth"][seg == wall[0]["id"]]
    assert 2.0 < float(np.median(d)) < 4.0
    assert env.render().shape[2] == 3
    env.close()


def test_generated_layouts_respect_the_protocol_bounds():
    for fam in FAMILIES:
        lay = generate(fam, 5)
        d0 = math.dist(lay.start[:2], lay.goal)
        assert 8.0 <= d0 <= 16.0
        if lay.pedestrians:
            assert sum(p.ignores_robot for p in lay.pedestrians) >= math.ceil(0.3 * len(lay.pedestrians))


def test_sensor_noise_is_off_by_default_and_seeded_when_on():
    def depth(noise):
        kw = {} if noise is None else {"depth_noise": noise, "odom_drift": noise}
        env = envs.RecastNavEnv("outdoor", **kw)
        obs, _ = env.reset(seed=4)
        obs, *_ = env.step(np.array([0.5, 0.0], np.float32))
        env.close()
        return obs["depth"], obs["pose"], env.state

    clean, pose, state = depth(0.0)
    default, default_pose, _ = depth(None)  # the defaults: no noise
    assert np.array_equal(default, clean) and np.array_equal(default_pose, pose)
    a, pa, _ = depth(0.02)
    b, pb, _ = depth(0.02)
    assert np.array_equal(a, b) and np.array_equal(pa, pb)
    assert not np.array_equal(a, clean)
    assert np.allclose(pose, [state.x, state.y, state.yaw])


def test_ground_is_drawn_exactly_with_its_terrain_and_hidden_people_never_show():
    from envs.layout import Pedestrian, TerrainPatch
    from envs.world import GROUND_ID, TERRAIN_ID_BASE, pixel_rays

    grass = TerrainPatch("grass", 1.5, -1.0, 1.0, 1.0, color=(0.1, 0.6, 0.1, 1))
    far_person = Pedestrian(((2.0, 1.0), (2.0, 1.5)), 1.0, delay=1000.0)  # in view, not yet walking: hidden
    lay = dataclasses.replace(wall_scenario(), terrain=(grass,), pedestrians=(far_person,))
    env = gym.make("recast_nav/Office-v0").unwrapped
    obs, info = env.reset(options={"layout": lay})
    seg, depth = obs["segmentation"], obs["depth"]
    labels = info["instance_labels"]
    assert labels[GROUND_ID] == "carpet" and labels[TERRAIN_ID_BASE] == "grass"
    rays = pixel_rays(info["camera"])
    ground = (seg == GROUND_ID) | (seg == TERRAIN_ID_BASE)
    assert ground.mean() > 0.3 and (seg == TERRAIN_ID_BASE).sum() > 30
    # Exact plane z = 0: optical depth = mount height / -ray_z, and the grass is where it lies.
    np.testing.assert_allclose(depth[ground], info["camera"]["mount_height"] / -rays[ground][:, 2], rtol=1e-5)
    hit = depth[..., None] * rays + np.array([info["camera"]["mount_x"], 0.0, info["camera"]["mount_height"]])
    np.testing.assert_allclose(hit[ground][:, 2], 0.0, atol=1e-4)
    on_grass = hit[seg == TERRAIN_ID_BASE]
    assert (np.abs(on_grass[:, 0] - 1.5) <= 0.5 + 0.05).all() and (np.abs(on_grass[:, 1] + 1.0) <= 0.55).all()
    # Sky only where the ray meets the ground beyond the far plane (or never).
    cam = info["camera"]
    assert (-rays[seg == -1][:, 2] * cam["far"] <= cam["mount_height"] + 1e-6).all()
    assert not any(o["label"] == "person" for o in info["visible_objects"])
    env.close()


@pytest.mark.parametrize("bad", [0, -3, 2.5, "30", True, None])
def test_min_object_pixels_must_be_a_positive_int(bad):
    with pytest.raises(ValueError, match=r"RecastNavEnv\.min_object_pixels must be an int >= 1, got "):
        envs.RecastNavEnv("office", min_object_pixels=bad)


def test_min_object_pixels_accepts_numpy_ints():
    env = envs.RecastNavEnv("office", min_object_pixels=np.int64(5))
    assert env.min_object_pixels == 5 and type(env.min_object_pixels) is int
    env.close()


@pytest.mark.parametrize("field", ["depth_noise", "odom_drift"])
@pytest.mark.parametrize("bad", [-0.01, math.nan, math.inf])
def test_sensor_noise_must_be_finite_and_non_negative(field, bad):
    with pytest.raises(ValueError, match=rf"RecastNavEnv\.{field} must be finite and >= 0, got {bad!r}"):
        envs.RecastNavEnv("office", **{field: bad})


def open_scenario(goal: tuple[float, float], bodies: tuple[Body, ...] = ()) -> SceneLayout:
    return SceneLayout(
        "office", (-1.0, 12.0, -5.0, 5.0), "carpet", (0.5, 0.3, 0.3, 1), bodies, (), (), (0.0, 0.0, 0.0), goal
    )


def test_non_square_camera_renders_what_its_intrinsics_say():
    from envs.world import EgoCamera, pixel_rays

    cam = EgoCamera(width=224, height=112)
    env = envs.RecastNavEnv("office", camera=cam)
    obs, info = env.reset(options={"layout": wall_scenario()})
    env.close()
    assert obs["depth"].shape == (112, 224)
    wall = next(o["id"] for o in info["visible_objects"] if o["label"] == "wall")
    rays = pixel_rays(info["camera"])
    on_wall = obs["segmentation"] == wall
    assert on_wall.sum() > 1000
    # Every wall pixel's ray meets the wall's face (x = 2.9 m) at the depth the render gives it.
    predicted = (2.9 - info["camera"]["mount_x"]) / rays[..., 0]
    err = np.abs(obs["depth"] - predicted)[on_wall]
    assert float(np.median(err)) < 0.02, float(np.median(err))


def test_reset_refuses_unknown_options_and_bad_layouts_and_keeps_the_last_episode():
    env = envs.RecastNavEnv("office")
    env.reset(options={"layout": wall_scenario()})
    env.step(np.array([0.5, 0.0], np.float32))
    before = (env.layout, dataclasses.asdict(env.state), env.steps)
    with pytest.raises(ValueError, match=r"unknown key\(s\) \['layuot'\]"):
        env.reset(options={"layuot": wall_scenario()})
    inside = dataclasses.replace(wall_scenario(), start=(3.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="overlaps a body"):
        env.reset(options={"layout": inside})
    with pytest.raises(ValueError, match="must be finite"):
        env.reset(options={"layout": dataclasses.replace(wall_scenario(), goal=(math.nan, 0.0))})
    assert (env.layout, dataclasses.asdict(env.state), env.steps) == before
    env.step(np.array([0.5, 0.0], np.float32))  # the last episode goes on
    assert env.steps == before[2] + 1
    env.close()
    with pytest.raises(RuntimeError, match="closed"):
        env.step(np.array([0.5, 0.0], np.float32))


def test_a_refused_reset_does_not_reseed_the_generator_and_bad_parameters_are_named():
    from envs.pedestrians import SocialForceParams

    def next_layout(refuse_first: bool) -> str:
        env = envs.RecastNavEnv("office")
        env.reset(seed=3)
        if refuse_first:
            inside = dataclasses.replace(wall_scenario(), start=(3.0, 0.0, 0.0))
            with pytest.raises(ValueError, match="overlaps a body"):
                env.reset(seed=5, options={"layout": inside})
        env.reset()
        env.close()
        return env.layout.digest()

    assert next_layout(True) == next_layout(False)
    with pytest.raises(ValueError, match="pedestrians must be a SocialForceParams, got int"):
        envs.RecastNavEnv("office", pedestrians=1)
    env = envs.RecastNavEnv("office", pedestrians=SocialForceParams(revision=1))
    assert env.pedestrian_params.revision == 1


def test_a_scenario_noise_follows_the_reset_seed():
    def depth(seed):
        env = envs.RecastNavEnv("office", depth_noise=0.05)
        obs, _ = env.reset(seed=seed, options={"layout": wall_scenario()})
        env.close()
        return obs["depth"]

    assert np.array_equal(depth(1), depth(1))
    assert not np.array_equal(depth(1), depth(2))


def test_success_ends_the_episode_with_its_spl_and_ne_and_a_later_step_warns_once(caplog):
    env = envs.RecastNavEnv("office")
    env.reset(options={"layout": open_scenario((3.0, 0.0))})
    term = False
    while not term:
        _, _, term, trunc, info = env.step(np.array([1.0, 0.0], np.float32))
        assert not trunc
    m = info["episode_metrics"]
    x = env.state.x
    assert m["success"] and 3.0 - x <= 1.5 < 3.0 - x + 0.1 + 1e-9  # the first step within 1.5 m
    assert m["NE"] == pytest.approx(3.0 - x)
    assert m["d0"] == pytest.approx(3.0) and m["path_length"] == pytest.approx(x)
    assert m["SPL"] == pytest.approx(3.0 / max(3.0, x))  # a straight path shorter than d0: SPL 1
    assert m["clean_success"] and m["compliant"] is None and not m["collision"]
    with caplog.at_level("WARNING", logger="envs.nav_env"):
        env.step(np.array([0.0, 0.0], np.float32))
        env.step(np.array([0.0, 0.0], np.float32))
    assert sum("after the episode ended (terminated" in r.getMessage() for r in caplog.records) == 1
    env.close()


def test_a_robot_that_never_arrives_is_truncated_exactly_at_the_timeout():
    env = envs.RecastNavEnv("office")
    env.reset(options={"layout": open_scenario((3.0, 0.0))})
    want = math.ceil(timeout_seconds(3.0) / 0.1)  # 20 s + 3 d0 / v_max: 290 steps
    assert env.max_steps == want == 290
    for k in range(1, want + 1):
        _, _, term, trunc, info = env.step(np.array([0.0, 0.0], np.float32))
        assert not term and trunc == (k == want)
    m = info["episode_metrics"]
    assert not m["success"] and m["SPL"] == 0.0 and m["NE"] == pytest.approx(3.0)
    assert m["time"] == pytest.approx(29.0) and not m["clean_success"]
    env.close()
