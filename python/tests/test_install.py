"""The wheel on its own: installed into a fresh venv and run where the checkout is not visible.

Needs the wheel's path in ``$USANET_WHEEL`` (``.ci/run`` sets it); skipped otherwise. The
wheel is copied away from the checkout, installed with its dependencies into a new venv, and
every registered id is made, reset and stepped from a scratch directory with an isolated
interpreter (``-I``: no ``PYTHONPATH``, no user site, no current directory on the path) and no
``$USANET_ENVS_DIR``. Where unprivileged user namespaces are allowed, the checkout is also
hidden under an empty tmpfs while it runs.
"""

import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

WHEEL = os.environ.get("USANET_WHEEL")
ROOT = Path(__file__).resolve().parents[2]

CHECK = textwrap.dedent(
    """
    import json, sys, warnings
    from pathlib import Path
    import gymnasium as gym
    import usanet

    pkg = Path(usanet.__file__).resolve().parent
    checkout = Path(sys.argv[1])
    assert Path(sys.prefix).resolve() in pkg.parents, (pkg, sys.prefix)
    assert not any(p.is_symlink() for p in pkg.rglob("*")), "symlinks in the installed package"
    for f in usanet.shipped_envs_dir().glob("*.toml"):
        assert str(checkout) not in f.read_text(), f
    made = {}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for env_id in sorted(usanet.ENV_IDS):
            env = gym.make(env_id, width=32, height=32)
            obs, info = env.reset(seed=0)
            obs, reward, term, trunc, info = env.step(env.action_space.sample())
            assert env.observation_space.contains(obs)
            made[env_id] = info["goal_text"]
            env.close()
    print(json.dumps({"package": str(pkg), "made": made,
                      "checkout_visible": (checkout / "envs").exists()}))
    """
)


def _hidden(cmd, checkout):
    """``cmd`` run with an empty tmpfs over ``checkout`` when user namespaces allow it."""
    unshare = shutil.which("unshare")
    if unshare is None:
        return cmd
    probe = subprocess.run([unshare, "--user", "--map-root-user", "--mount", "true"], capture_output=True)
    if probe.returncode != 0:
        return cmd
    script = 'mount -t tmpfs none "$0" && exec "$@"'
    return [unshare, "--user", "--map-root-user", "--mount", "sh", "-c", script, str(checkout), *cmd]


@pytest.mark.skipif(not WHEEL, reason="SKIPPED: set USANET_WHEEL to a built usanet-*.whl (.ci/run does)")
def test_fresh_venv_from_the_wheel_makes_every_id(tmp_path):
    wheel = tmp_path / Path(WHEEL).name
    shutil.copy(WHEEL, wheel)
    size_mb = wheel.stat().st_size / 1e6
    assert size_mb < 30, f"wheel is {size_mb:.1f} MB"
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    py = venv / "bin" / "python"
    subprocess.run([str(py), "-m", "pip", "install", "--quiet", "--disable-pip-version-check", str(wheel)],
                   check=True, timeout=600)
    scratch = tmp_path / "scratch"
    scratch.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("USANET_ENVS_DIR", "PYTHONPATH", "VIRTUAL_ENV")}
    cmd = _hidden([str(py), "-I", "-c", CHECK, str(ROOT)], ROOT)
    out = subprocess.run(cmd, capture_output=True, text=True, cwd=scratch, env=env, timeout=600)
    assert out.returncode == 0, out.stderr[-4000:]
    got = json.loads(out.stdout.strip().splitlines()[-1])
    print(f"wheel {size_mb:.2f} MB; checkout visible: {got['checkout_visible']}; made {sorted(got['made'])}")
    assert set(got["made"]) >= {"usanet/LangNav-v0", "usanet/LangNavContinuous-v0",
                                "usanet/LangNavCustom-v0", "usanet/LangNavWaypoint-v0"}
