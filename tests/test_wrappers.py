"""mixed_autonomy_env.wrappers: flat observations, SB3 actions, numeric infos."""

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test

import mixed_autonomy_env
from mixed_autonomy_env.rewards import F_TERMS, L_TERMS
from mixed_autonomy_env.wrappers import (
    BoxAction,
    BoxActionCodec,
    DiscreteAction,
    DiscreteActionCodec,
    FlatObservation,
    GraphFlattener,
    MultiDiscreteAction,
    MultiDiscreteActionCodec,
    NumericInfo,
    ParallelAdapter,
    default_accels,
)

SHORT = {"n_cavs": 2, "episode_seconds": 3.0, "cav_spawn_window": 1.0}


def _gym(config=SHORT):
    return gymnasium.make(mixed_autonomy_env.ENV_ID, config=config)


def test_flat_observation_layout_round_trips():
    env = _gym()
    flattener = GraphFlattener(env.observation_space)
    obs, _ = env.reset(seed=0)
    flat = flattener(obs)
    assert flat.dtype == np.float32 and flat in flattener.space
    for key, part in flattener.layout.items():
        np.testing.assert_array_equal(flat[part], np.ravel(obs[key]).astype(np.float32))
    # Default sizes (route features on): 6105 centralised, 6150 per agent, 6151
    # with agent_mask; 200 fewer with route_features=False.
    assert FlatObservation(_gym(None)).observation_space.shape == (6105,)
    penv = mixed_autonomy_env.parallel_env()
    assert GraphFlattener(penv.observation_space("cav_0")).space.shape == (6150,)
    fixed = mixed_autonomy_env.parallel_env(fixed_agents=True)
    per_agent = GraphFlattener(fixed.observation_space("cav_0"))
    assert per_agent.space.shape == (6151,)
    observations, _ = fixed.reset(seed=0)
    vector = per_agent(observations["cav_3"])
    ego = vector[per_agent.layout["ego"]]
    assert ego.sum() == 1.0 and ego[3] == 1.0  # one-hot over the N nodes
    with pytest.raises(ValueError, match="Dict"):
        GraphFlattener(gymnasium.spaces.Box(0, 1, (3,)))


def test_box_codec_mapping():
    codec = BoxActionCodec(2, -5.0, 3.0)
    assert codec.space.shape == (8,)
    lane, accel = codec.decode([-1, 1, 0, 1, 0, 0.2, 0.1, -3])
    np.testing.assert_allclose(accel, [-5.0, 3.0])
    np.testing.assert_array_equal(lane, [1, 0])  # argmax of the lane scores
    _, accel = codec.decode([0.25, 7, 0, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(accel, [0.0, 3.0])  # u = 0.25 is 0; u clipped
    for lanes in ([0, 2], [1, 1]):
        back = codec.decode(codec.encode(np.array(lanes), np.array([-2.0, 1.5])))
        np.testing.assert_array_equal(back[0], lanes)
        np.testing.assert_allclose(back[1], [-2.0, 1.5], rtol=1e-6)
    with pytest.raises(ValueError, match="finite"):
        codec.decode([np.nan] + [0] * 7)
    with pytest.raises(ValueError, match="shape"):
        codec.decode([0.0] * 4)


def test_discrete_codecs_mapping():
    accels = default_accels(-5.0, 3.0)
    assert accels == (-5.0, -2.5, 0.0, 1.5, 3.0)
    multi = MultiDiscreteActionCodec(2, accels, -5.0, 3.0)
    np.testing.assert_array_equal(multi.space.nvec, [3, 5, 3, 5])
    lane, accel = multi.decode(np.array([2, 0, 1, 2]))
    np.testing.assert_array_equal(lane, [2, 1])
    np.testing.assert_allclose(accel, [-5.0, 0.0])
    with pytest.raises(ValueError, match="MultiDiscrete"):
        multi.decode(np.array([3, 0, 1, 2]))
    single = DiscreteActionCodec(2, accels, -5.0, 3.0)
    assert single.space.n == 15**2
    # slot 0: lane 1, accel index 4 -> 9; slot 1: lane 2, accel index 2 -> 12
    lane, accel = single.decode(9 + 15 * 12)
    np.testing.assert_array_equal(lane, [1, 2])
    np.testing.assert_allclose(accel, [3.0, 0.0])
    with pytest.raises(ValueError, match="integer"):
        single.decode(15**2)
    with pytest.raises(ValueError, match="more than"):
        DiscreteActionCodec(6, accels, -5.0, 3.0)
    with pytest.raises(ValueError, match="accels"):
        MultiDiscreteActionCodec(1, (0.0, 4.0), -5.0, 3.0)


@pytest.mark.parametrize("wrapper", [BoxAction, MultiDiscreteAction, DiscreteAction])
def test_gym_wrappers_pass_the_env_checker(wrapper):
    env = NumericInfo(wrapper(FlatObservation(_gym())))
    check_env(env.unwrapped)
    check_env(env, skip_render_check=True)


def test_box_action_reaches_the_simulator():
    env = BoxAction(_gym())
    env.reset(seed=0)
    codec = env.codec
    env.step(codec.encode(np.array([1, 1]), np.array([3.0, 3.0])))
    speed = env.unwrapped.simulator.state.speed[0]
    assert speed == pytest.approx(15.0 + 3.0 * 0.1)


def test_numeric_info_keys_are_fixed_and_numeric():
    env = NumericInfo(_gym())
    _, info = env.reset(seed=0)
    keys = set(info)
    assert {f"reward_terms/L/{n}" for n in L_TERMS} <= keys
    assert {f"reward_terms/F/{n}" for n in F_TERMS} <= keys
    assert "metrics/success_rate" in keys and info["metrics/final"] == 0.0
    env.action_space.seed(0)
    while True:
        *_, terminated, truncated, info = env.step(env.action_space.sample())
        assert set(info) == keys
        for value in info.values():
            assert np.asarray(value).dtype.kind in "biuf"
        if terminated or truncated:
            break
    assert info["metrics/final"] == 1.0
    assert info["metrics/timeout_rate"] + info["metrics/crash_rate"] <= 1.0
    np.testing.assert_array_equal(info["outcome"] >= 1, True)  # on the road or done


@pytest.mark.parametrize("action", [None, "box", "multidiscrete", "discrete"])
@pytest.mark.parametrize("fixed", [True, False])
def test_parallel_adapter_passes_parallel_api_test(action, fixed):
    penv = mixed_autonomy_env.parallel_env(config=SHORT, fixed_agents=fixed)
    parallel_api_test(ParallelAdapter(penv, action=action), num_cycles=60)


def test_parallel_adapter_options():
    penv = mixed_autonomy_env.parallel_env(config=SHORT, fixed_agents=True)
    plain = ParallelAdapter(
        penv, flat_observation=False, action=None, numeric_infos=False
    )
    assert plain.observation_space("cav_0") is penv.observation_space("cav_0")
    observations, infos = plain.reset(seed=0)
    assert isinstance(observations["cav_0"], dict) and "reward_terms" in infos["cav_0"]
    with pytest.raises(ValueError, match="kind"):
        ParallelAdapter(penv, action="beta")
    with pytest.raises(ValueError, match="accels"):
        ParallelAdapter(penv, action="box", accels=(0.0,))


def test_sb3_vec_env_without_monitor_reads_no_foreign_episode_key():
    """SB3 reads info["episode"]["r"] whenever the key exists; it is not ours."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv

    venv = DummyVecEnv([lambda: BoxAction(FlatObservation(_gym()))])
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=32, n_epochs=1, device="cpu")
    model.learn(total_timesteps=64)
    assert model.num_timesteps == 64


def test_sb3_dqn_through_the_discrete_adapter():
    from stable_baselines3 import DQN

    env = DiscreteAction(FlatObservation(_gym({**SHORT, "n_cavs": 1})))
    assert env.action_space.n == 15
    model = DQN(
        "MlpPolicy",
        env,
        buffer_size=200,
        learning_starts=50,
        policy_kwargs={"net_arch": [32]},
        device="cpu",
    )
    model.learn(total_timesteps=100)
    assert model.num_timesteps == 100
