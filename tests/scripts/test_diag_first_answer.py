from floors import open_floor
from script_module import load_script

from envs.nav_env import RecastNavEnv
from recast_policy.runtime.method import RecastMPCMethod


def _first_answer_step(method) -> int:
    env = RecastNavEnv("office")
    obs, info = env.reset(seed=3, options={"layout": open_floor(goal=(9.0, 0.0))})
    method.reset(obs, info, env)
    try:
        for step in range(100):
            action = method.act(obs, info)
            if method.nav.scheduler.pivot is not None:
                return step
            obs, _, _, _, info = env.step(action)
    finally:
        env.close()
    raise AssertionError("no answer in 10 s")


def test_only_the_first_query_is_answered_after_one_delta():
    mod = load_script("diag_first_answer")
    base = RecastMPCMethod()
    fast = mod.FastFirstAnswerMPC()
    assert _first_answer_step(fast) == 5  # 1 Delta = 5 env steps
    assert _first_answer_step(base) >= 10  # the oracle's own draw: 2-6 Delta
    clock, plain = fast.nav.scheduler.clock, base.nav.scheduler.clock
    assert isinstance(clock, mod.FastFirstClock) and clock.seed == plain.seed
    judge = fast.nav.scheduler.judge
    assert clock.latency(judge, 0) == mod.FIRST_LATENCY
    assert [clock.latency(judge, k) for k in range(1, 6)] == [plain.latency(judge, k) for k in range(1, 6)]


def test_the_privileged_true_map_and_crowd_model_variant_also_gets_its_first_answer_after_one_delta():
    mod = load_script("diag_first_answer")
    fast = mod.TrueMapModelPeopleFastFirstMPC()
    assert _first_answer_step(fast) == 5
    assert isinstance(fast.nav.scheduler.clock, mod.FastFirstClock)
    assert fast.name == "mpc_true_map_model_people_first_answer_fast" and fast.privileged
