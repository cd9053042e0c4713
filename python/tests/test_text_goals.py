"""Text goals through the API users call: ``env.reset(options={"goal": ...})`` resolves a text
by meaning (MiniLM + the lexicon, the same Rust resolver as ``usanet eval``), every shipped
held-out paraphrase reaches its objects, a goal matching nothing is a GoalError naming the
nearest labels, and ``phrasings=`` draws sampled goals from a shipped set."""

import json
import os
from pathlib import Path

import gymnasium as gym
import pytest

import usanet

ROOT = Path(__file__).resolve().parents[2]
HELDOUT = ROOT / "assets" / "queries" / "paraphrases-heldout.jsonl"
MODEL = Path(os.environ.get("USANET_MODEL_DIR") or Path.home() / ".cache/usanet/models/all-MiniLM-L6-v2")
SIZE = {"width": 32, "height": 32}


def _need_model():
    if not (MODEL / "model.safetensors").exists():
        if os.environ.get("USANET_REQUIRE_MODEL"):
            pytest.fail(f"USANET_REQUIRE_MODEL is set but the MiniLM model is missing from {MODEL}")
        pytest.skip("SKIPPED: MiniLM model files absent (run `usanet models fetch`)")


def _queries(path):
    out = []
    for line in path.read_text().splitlines():
        line = line.strip()
        if line.startswith("{"):
            out.append(json.loads(line))
    return out


@pytest.fixture(scope="module")
def env():
    _need_model()
    e = gym.make("usanet/LangNav-v0", **SIZE)
    yield e
    e.close()


@pytest.mark.parametrize(
    "text,label",
    [
        ("go to the fridge", "refrigerator"),
        ("the couch", "sofa"),
        ("go to the tv", "television"),
        ("a place to take a nap", "bed"),
        ("I want to sleep", "bed"),
        ("the bedside table", "nightstand"),
    ],
)
def test_everyday_words_resolve_to_the_scene_labels(env, text, label):
    _, info = env.reset(seed=0, options={"goal": text})
    assert info["goal_text"] == text
    assert info["goal_label"] == label


def test_every_shipped_heldout_paraphrase_resolves_to_its_objects(env):
    queries = _queries(HELDOUT)
    present = {l for q in queries for l in q["labels"] if _has_label(env, l)}
    assert {"refrigerator", "bed", "sofa", "toilet"} <= present, present
    wrong, checked = [], 0
    for q in queries:
        if not present & set(q["labels"]):
            continue  # the apartment has none of its objects
        checked += 1
        try:
            _, info = env.reset(seed=0, options={"goal": q["text"]})
        except usanet.GoalError as e:
            wrong.append(f"{q['text']!r}: {e}")
            continue
        got = info["goal_label"].split("|")
        if not all(g in q["labels"] for g in got):
            wrong.append(f"{q['text']!r} -> {info['goal_label']} (expected {q['labels']})")
    assert checked >= 60, checked
    assert not wrong, "\n".join(wrong)


def _has_label(env, label):
    """Whether the scene has a goal object labelled ``label`` (its own name resolves to it)."""
    try:
        _, info = env.reset(seed=0, options={"goal": f"go to the {label}"})
    except usanet.GoalError:
        return False
    return info["goal_label"] == label


def test_a_goal_matching_nothing_names_the_nearest_candidates(env):
    with pytest.raises(usanet.GoalError, match="nearest candidates") as e:
        env.reset(seed=0, options={"goal": "recite the periodic table of elements"})
    assert "needs" in str(e.value)
    _, info = env.reset(seed=1, options={"goal": "the sofa"})
    assert info["goal_label"] == "sofa"


def test_sampled_goals_come_from_the_chosen_phrasing_set():
    heldout = {q["text"]: q["labels"] for q in _queries(HELDOUT)}
    with pytest.warns(usanet.EncoderFallbackWarning):
        env = usanet.LangNavEnv("LangNav-v0", encoder="hashed", phrasings="heldout", **SIZE)
    drawn = 0
    for seed in range(20):
        _, info = env.reset(seed=seed)
        if info["goal_text"] in heldout:
            assert info["goal_label"] in heldout[info["goal_text"]]
            drawn += 1
    assert drawn >= 15, drawn
    with pytest.raises(usanet.SpecError, match="phrasings"):
        usanet.LangNavEnv("LangNav-v0", encoder="hashed", phrasings="nonsense", **SIZE)
