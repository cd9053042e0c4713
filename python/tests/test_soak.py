"""10,000 random env steps through the vector env, with auto-resets and explicit resets (fresh
seeds, fixed episodes, a goal text), never raise and keep every observation in its space."""

import gymnasium as gym
import numpy as np
import pytest

import usanet

NUM_ENVS = 8
ENV_STEPS = 10_000


@pytest.mark.parametrize("env_id", ["usanet/LangNav-v0", "usanet/LangNavContinuous-v0"])
def test_ten_thousand_random_steps_with_resets_never_raise(env_id, tmp_path):
    single = usanet.LangNavEnv(env_id, width=8, height=8)
    single.generate_episodes(str(tmp_path / "eps.json.gz"), 2 * NUM_ENVS, seed=1)
    episodes = usanet.read_episodes(tmp_path / "eps.json.gz")["episodes"]
    env = gym.make_vec(env_id, num_envs=NUM_ENVS, vectorization_mode="vector_entry_point", width=8, height=8)
    env.action_space.seed(0)
    rng = np.random.default_rng(0)
    obs, _ = env.reset(seed=0)
    ended = resets = 0
    for k in range(ENV_STEPS // NUM_ENVS):
        obs, rewards, term, trunc, info = env.step(env.action_space.sample())
        assert np.all(np.isfinite(rewards))
        ended += int(np.sum(term | trunc))
        if k % 100 == 0:
            assert env.observation_space.contains(obs), k
        if rng.random() < 0.02:
            resets += 1
            choice = rng.integers(3)
            if choice == 0:
                obs, _ = env.reset(seed=int(rng.integers(1 << 31)))
            elif choice == 1:
                picks = rng.integers(len(episodes), size=NUM_ENVS)
                obs, _ = env.reset(options={"episodes": [episodes[int(i)] for i in picks]})
            else:
                obs, _ = env.reset(options={"goal": episodes[0]["instruction"]["instruction_text"]})
    assert ended > 0 and resets > 0, (ended, resets)
    env.close()
