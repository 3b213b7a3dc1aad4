"""Fixed-agent mode: every cav_i from reset to the end, padded while absent."""

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

import mixed_autonomy_env
from mixed_autonomy_env.envs.fixed import AGENT_MASK_KEY, FixedAgentParallelEnv

# CAV 0 never merges when kept in its lane: it crashes at the end of a short
# acceleration lane (x = 40 m, ~2.7 s), while CAV 1 appears within 2 s.
CONFIG = {
    "n_cavs": 3,
    "episode_seconds": 8.0,
    "cav_spawn_window": 3.0,
    "merge_start": 10.0,
    "merge_end": 40.0,
}
GRAPH_KEYS = ("nodes_L", "adj_L", "nodes_F", "adj_F", "node_mask")


def _fixed(config=CONFIG):
    return mixed_autonomy_env.parallel_env(config=config, fixed_agents=True)


def _keep(accel=0.0):
    return {"lane": 1, "accel": np.array([accel], dtype=np.float32)}


def test_factory_and_flag_validation():
    assert isinstance(_fixed(), FixedAgentParallelEnv)
    plain = mixed_autonomy_env.parallel_env(config=CONFIG)
    assert not isinstance(plain, FixedAgentParallelEnv)
    with pytest.raises(ValueError, match="fixed_agents"):
        mixed_autonomy_env.parallel_env(fixed_agents=1)


def test_parallel_api_test_passes():
    parallel_api_test(_fixed(), num_cycles=200)


def test_padding_flags_and_rewards():
    env = _fixed()
    observations, infos = env.reset(seed=1)
    assert env.agents == env.possible_agents
    for i, agent in enumerate(env.agents):
        obs, info = observations[agent], infos[agent]
        assert obs in env.observation_space(agent)
        assert obs["ego"] == i
        real = info["outcome"] == "driving"
        assert obs[AGENT_MASK_KEY][0] == int(real) == int(not info["padded"])
        assert info["active"] == real
        if not real:
            for key in GRAPH_KEYS:
                assert not obs[key].any()
    seen_padded_after_done = False
    done_at = {}
    steps = 0
    while env.agents:
        observations, rewards, terms, truncs, infos = env.step(
            {agent: _keep() for agent in env.agents}
        )
        steps += 1
        assert set(observations) == set(env.possible_agents)
        for agent in env.possible_agents:
            info = infos[agent]
            if info["outcome"] in ("exited", "missed_exit", "crashed"):
                done_at.setdefault(agent, steps)
                # real in the step the trip ends, padded afterwards
                assert info["padded"] == (steps > done_at[agent])
                assert not info["active"]
                seen_padded_after_done |= info["padded"]
            if info["padded"]:
                assert rewards[agent] == 0.0
                assert observations[agent][AGENT_MASK_KEY][0] == 0
                assert all(v == 0.0 for v in info["reward_terms"].values())
        if env.agents:  # nobody is done until the episode is
            assert not any(terms.values()) and not any(truncs.values())
    assert seen_padded_after_done, "CAV 0 should crash early and stay padded"
    assert all(terms.values()) != all(truncs.values())  # everyone, one way
    assert all("metrics" in infos[a] for a in env.possible_agents)
    with pytest.raises(ValueError, match="episode is over"):
        env.step({})


def test_every_agent_must_act():
    env = _fixed()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="missing"):
        env.step({"cav_0": _keep()})
    bad = {agent: _keep() for agent in env.agents}
    bad["cav_2"] = {"lane": 1, "accel": np.array([np.nan], dtype=np.float32)}
    with pytest.raises(ValueError, match="cav_2"):
        env.step(bad)  # validated even though cav_2 is padded


def _state(env):
    state = env.simulator.state
    return np.concatenate([state.x, state.speed, state.reference_lane])


def test_padded_agents_actions_change_nothing():
    """Wild actions for padded agents: the same simulation as calm ones."""
    a, b = _fixed(), _fixed()
    obs_a, info_a = a.reset(seed=4)
    obs_b, _ = b.reset(seed=4)
    rng = np.random.default_rng(0)
    padded_steps = 0
    while a.agents:
        shared = {
            agent: {
                "lane": int(rng.integers(3)),
                "accel": rng.uniform(-5, 3, 1).astype(np.float32),
            }
            for agent in a.agents
        }
        act_a, act_b = dict(shared), dict(shared)
        for agent in a.agents:
            if not info_a[agent]["active"]:
                padded_steps += 1
                act_a[agent] = {"lane": 0, "accel": np.array([3.0], np.float32)}
                act_b[agent] = {"lane": 2, "accel": np.array([-5.0], np.float32)}
        obs_a, rew_a, term_a, trunc_a, info_a = a.step(act_a)
        obs_b, rew_b, term_b, trunc_b, _ = b.step(act_b)
        np.testing.assert_array_equal(_state(a), _state(b))
        assert rew_a == rew_b and term_a == term_b and trunc_a == trunc_b
        for agent in a.possible_agents:
            for key in GRAPH_KEYS:
                np.testing.assert_array_equal(obs_a[agent][key], obs_b[agent][key])
    assert padded_steps > 20
    assert not b.agents


def test_same_traffic_as_the_default_view():
    fixed, plain = _fixed(), mixed_autonomy_env.parallel_env(config=CONFIG)
    _, info_f = fixed.reset(seed=2)
    plain.reset(seed=2)
    while plain.agents:
        actions = {agent: _keep(1.0) for agent in plain.agents}
        obs_p, rew_p, term_p, trunc_p, _ = plain.step(actions)
        obs_f, rew_f, _, _, info_f = fixed.step(
            {agent: actions.get(agent, _keep(-4.0)) for agent in fixed.agents}
        )
        np.testing.assert_array_equal(_state(plain), _state(fixed))
        for agent, reward in rew_p.items():
            assert rew_f[agent] == reward
            assert not info_f[agent]["padded"]
            np.testing.assert_array_equal(
                obs_f[agent]["nodes_L"], obs_p[agent]["nodes_L"]
            )
        for agent in set(fixed.possible_agents) - set(rew_p):
            assert info_f[agent]["padded"] and rew_f[agent] == 0.0
    assert not fixed.agents
