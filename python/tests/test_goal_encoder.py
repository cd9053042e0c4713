"""The goal encoder of the shipped ids: MiniLM by default (fetched on first use), the hashed
n-gram encoder only when named, with a warning; and per-env episodes in the vector env."""

import os
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import usanet

HERE_SIZE = {"width": 32, "height": 32}
MODEL = Path(os.environ.get("USANET_MODEL_DIR") or Path.home() / ".cache/usanet/models/all-MiniLM-L6-v2")

# Measured: MiniLM 0.67 (paraphrase) vs 0.36 (unrelated); hashed 0.39 vs 0.76.
ANCHOR = "navigate to the sofa"
PARAPHRASE = "I want to sit on the sofa and relax"
UNRELATED = "navigate to the stove"


def _need_model():
    if not (MODEL / "model.safetensors").exists():
        if os.environ.get("USANET_REQUIRE_MODEL"):
            pytest.fail(f"USANET_REQUIRE_MODEL is set but the MiniLM model is missing from {MODEL}")
        pytest.skip("SKIPPED: MiniLM model files absent (run `usanet models fetch`)")


def _goal(env, text):
    obs, info = env.reset(seed=0, options={"goal": text})
    assert info["goal_text"] == text
    g = obs["goal"].astype(np.float64)
    return g / np.linalg.norm(g)


@pytest.mark.parametrize("env_id", sorted(usanet.ENV_IDS))
def test_every_shipped_spec_selects_minilm_without_a_warning(env_id):
    text = (usanet.shipped_envs_dir() / f"{env_id.split('/')[1]}.toml").read_text()
    assert '[encoder]\ntype = "minilm"' in text
    _need_model()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make(env_id, **HERE_SIZE)
    assert env.unwrapped._cfg["encoder"] == "minilm"
    assert env.unwrapped._cfg["encoder_warning"] is None


def test_paraphrases_embed_closer_than_unrelated_goals_with_minilm():
    _need_model()
    env = usanet.LangNavEnv("LangNav-v0", **HERE_SIZE)
    a, p, u = (_goal(env, t) for t in (ANCHOR, PARAPHRASE, UNRELATED))
    assert a @ p > a @ u + 0.2, (a @ p, a @ u)
    # The hashed fallback follows spelling: the unrelated goal with the same words around it
    # is the nearer one there (which is why it is only a named fallback).
    with pytest.warns(usanet.EncoderFallbackWarning):
        hashed = usanet.LangNavEnv("LangNav-v0", encoder="hashed", **HERE_SIZE)
    a, p, u = (_goal(hashed, t) for t in (ANCHOR, PARAPHRASE, UNRELATED))
    assert a @ u > a @ p + 0.2, (a @ p, a @ u)


def test_hashed_encoder_is_a_named_fallback_that_warns():
    with pytest.warns(usanet.EncoderFallbackWarning, match="spelling, not meaning"):
        env = gym.make("usanet/LangNav-v0", encoder="hashed", **HERE_SIZE)
    obs, _ = env.reset(seed=0)
    assert obs["goal"].shape == (384,) and env.observation_space.contains(obs)
    with pytest.warns(usanet.EncoderFallbackWarning):
        vec = gym.make_vec("usanet/LangNav-v0", num_envs=2, vectorization_mode="vector_entry_point",
                           encoder="hashed", **HERE_SIZE)
    vec.reset(seed=0)
    with pytest.raises(usanet.SpecError, match="encoder"):
        usanet.LangNavEnv("LangNav-v0", encoder="clip", **HERE_SIZE)


def test_minilm_with_fetching_off_and_no_files_names_the_fetch_command(tmp_path, monkeypatch):
    text = (usanet.shipped_envs_dir() / "LangNav-v0.toml").read_text()
    text = text.replace('path = "../assets/', f'path = "{usanet.shipped_assets_dir()}/')
    text = text.replace('id = "LangNav-v0"', 'id = "NoModel-v0"')
    text = text.replace('type = "minilm"', f'type = "minilm"\nmodel_dir = "{tmp_path / "none"}"\nfetch_if_missing = false')
    (tmp_path / "NoModel-v0.toml").write_text(text)
    with pytest.raises(usanet.SpecError, match="usanet models fetch"):
        usanet.LangNavEnv(str(tmp_path / "NoModel-v0.toml"), **HERE_SIZE)


def test_vector_env_replays_one_episode_per_env(tmp_path):
    single = usanet.LangNavEnv("LangNav-v0", **HERE_SIZE)
    path = tmp_path / "eps.json.gz"
    single.generate_episodes(str(path), 5, seed=40)
    eps = usanet.read_episodes(path)["episodes"]
    vec = gym.make_vec("usanet/LangNav-v0", num_envs=3, vectorization_mode="vector_entry_point", **HERE_SIZE)
    chosen = [eps[4], eps[1], None]
    obs, info = vec.reset(seed=7, options={"episodes": chosen})
    for i, ep in enumerate(chosen):
        seed = 40 + (4 if i == 0 else 1) if ep is not None else 7 + i
        ref_obs, ref_info = single.reset(seed=seed)
        assert info["goal_text"][i] == ref_info["goal_text"], i
        np.testing.assert_array_equal(info["true_pose"][i], ref_info["true_pose"])
        for k in ref_obs:
            np.testing.assert_array_equal(obs[k][i], ref_obs[k], err_msg=f"env {i} {k}")
        if ep is not None:
            assert info["goal_label"][i] == ep["object_category"]
    # One `episode` goes to every env, as gymnasium's SyncVectorEnv passes options on.
    _, info = vec.reset(options={"episode": eps[2]})
    assert list(info["goal_text"]) == [eps[2]["instruction"]["instruction_text"]] * 3
    # The wrapped gymnasium vector env gets the same options through.
    wrapped = gym.wrappers.vector.RecordEpisodeStatistics(vec)
    _, info = wrapped.reset(options={"episodes": [eps[0], eps[1], eps[2]]})
    assert [str(t) for t in info["goal_text"]] == [e["instruction"]["instruction_text"] for e in eps[:3]]
    for bad, match in (
        ({"episodes": eps[:2]}, "one per env"),
        ({"episodes": eps[0]}, "list of 3"),
        ({"episodes": [eps[0], "x", None]}, r"episodes\[1\]"),
        ({"episodes": eps[:3], "episode": eps[0]}, "exclude"),
        ({"episodes": [eps[0], -1, None]}, ">= 0"),
    ):
        with pytest.raises(usanet.SpecError, match=match):
            vec.reset(options=bad)
    # Still usable after the rejected resets.
    vec.reset(seed=0)
    vec.step(vec.action_space.sample())
