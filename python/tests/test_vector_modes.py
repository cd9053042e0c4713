"""Every gymnasium vectorisation mode, each in a fresh interpreter with a timeout.

The parent steps a single env first, so that its native thread pool is running when the
vector env forks its workers: a pool copied into a forked child without its threads is what
made ``async`` with the default ``fork`` context hang. A hang fails the test (the child is
killed) instead of blocking the suite. All modes must give the same observations.
"""

import json
import os
import signal
import subprocess
import sys
import textwrap

import pytest

TIMEOUT_S = 240
NUM_ENVS = 2
STEPS = 40

SCRIPT = textwrap.dedent(
    """
    import hashlib, json, sys, time
    import gymnasium as gym
    import numpy as np
    import usanet

    env_id, mode, context, num_envs, steps = sys.argv[1:6]
    num_envs, steps = int(num_envs), int(steps)
    size = {"width": 32, "height": 32}

    # The parent uses the native pool before the vector env starts its workers.
    single = gym.make(env_id, **size)
    single.reset(seed=0)
    for _ in range(3):
        if any(single.step(single.action_space.sample())[2:4]):
            single.reset()

    kwargs = {"vector_kwargs": {"context": context}} if context != "none" else {}
    vec = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode=mode, **size, **kwargs)
    vec.action_space.seed(11)
    obs, _ = vec.reset(seed=3)
    digest = hashlib.sha256()
    t0 = time.perf_counter()
    for _ in range(steps):
        obs, reward, term, trunc, info = vec.step(vec.action_space.sample())
        for key in sorted(obs):
            digest.update(np.ascontiguousarray(obs[key]).tobytes())
        digest.update(np.asarray(reward, np.float64).tobytes())
    dt = time.perf_counter() - t0
    vec.close()
    print(json.dumps({"digest": digest.hexdigest(), "steps_per_s": steps * num_envs / dt,
                      "type": type(vec.unwrapped if hasattr(vec, "unwrapped") else vec).__name__}))
    """
)

MODES = [
    ("sync", "none"),
    ("async", "none"),  # gymnasium's default context: fork on Linux
    ("async", "fork"),
    ("async", "spawn"),
    ("async", "forkserver"),
    ("vector_entry_point", "none"),
]


def run_mode(env_id, mode, context, cwd):
    """The script's result for one mode, run in its own process group (a hung run is killed
    with its workers)."""
    cmd = [sys.executable, "-c", SCRIPT, env_id, mode, context, str(NUM_ENVS), str(STEPS)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=cwd,
                            start_new_session=True)
    try:
        stdout, stderr = proc.communicate(timeout=TIMEOUT_S)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        pytest.fail(f"{mode} ({context}) hung: no result within {TIMEOUT_S} s")
    assert proc.returncode == 0, f"{mode} ({context}) failed:\n{stderr[-4000:]}"
    return json.loads(stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    results = {}

    def get(env_id):
        if env_id not in results:
            results[env_id] = run_mode(env_id, "sync", "none", tmp_path_factory.mktemp("sync"))
        return results[env_id]

    return get


@pytest.mark.parametrize("mode,context", MODES, ids=[f"{m}-{c}" for m, c in MODES])
def test_vectorization_mode(mode, context, reference, tmp_path):
    env_id = "usanet/LangNav-v0"
    got = run_mode(env_id, mode, context, tmp_path)
    print(f"{mode} ({context}): {got['steps_per_s']:.0f} env steps/s ({got['type']})")
    assert got["digest"] == reference(env_id)["digest"], f"{mode} ({context}) differs from sync"
    if mode == "vector_entry_point":
        assert got["type"] == "LangNavVectorEnv"


def test_async_fork_continuous(tmp_path):
    # The continuous (normalised) action space through forked workers.
    got = run_mode("usanet/LangNavContinuous-v0", "async", "fork", tmp_path)
    ref = run_mode("usanet/LangNavContinuous-v0", "vector_entry_point", "none", tmp_path)
    assert got["digest"] == ref["digest"]
