"""Where env specs come from: the package's own data, user folders and spec files.

The shipped specs (``envs/*.toml`` of the repository) and the scenes they use are package
data of the installed ``usanet`` (``usanet/data/envs`` and ``usanet/data/assets``), found with
:mod:`importlib.resources`; nothing points back to the checkout the wheel was built from.
User specs load from a file path (``gym.make("usanet/LangNav-v0")`` or
``LangNavEnv("path/to/My-v0.toml")``), from the folders in ``$USANET_ENVS_DIR``
(``os.pathsep``-separated, searched before the shipped folder) or from a folder given to
:func:`usanet.register_envs`.
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path
from typing import Optional, Union

from usanet import _native
from usanet.errors import SpecError

#: Environment variable naming extra spec folders (``os.pathsep``-separated).
ENVS_DIR_VAR = "USANET_ENVS_DIR"


def _package_dir(*parts: str) -> Path:
    root = resources.files("usanet")
    if not isinstance(root, Path):
        raise SpecError(
            f"usanet is installed as {root!r}, not as a folder: its env specs and scenes need "
            "a regular (unzipped) install, e.g. `pip install usanet-*.whl`"
        )
    path = root.joinpath(*parts)
    if not path.is_dir():
        raise SpecError(
            f"the usanet package has no `{'/'.join(parts)}` folder ({path}): the install is "
            "incomplete; reinstall the wheel (`pip install --force-reinstall usanet-*.whl`)"
        )
    return path


def shipped_envs_dir() -> Path:
    """The folder of the env specs shipped in the package (``usanet/data/envs``)."""
    return _package_dir("data", "envs")


def shipped_assets_dir() -> Path:
    """The folder of the scenes shipped in the package (``usanet/data/assets``)."""
    return _package_dir("data", "assets")


def envs_dirs() -> list[Path]:
    """Every folder searched for a spec id: ``$USANET_ENVS_DIR``'s, then the shipped one (the
    Rust rule ``EnvSpec::search_dirs``, which the ``usanet`` command line follows too)."""
    return [Path(p) for p in _native.spec_search_dirs(str(shipped_envs_dir()))]


def user_envs_dirs() -> list[Path]:
    """The spec folders named by ``$USANET_ENVS_DIR``, in order (empty when unset)."""
    return envs_dirs()[:-1]


def envs_dir() -> Path:
    """The first spec folder searched: ``$USANET_ENVS_DIR``'s first, else the shipped one."""
    return envs_dirs()[0]


def read_header(path: Union[str, os.PathLike]) -> tuple[str, int]:
    """``(id, max_episode_steps)`` of a spec file, read and checked in full by the Rust loader
    (``_native.read_spec_header``; ``max_episode_steps`` is 500 when the file leaves it out);
    raises :class:`usanet.SpecError` naming the file and field of a missing or malformed
    spec."""
    return _native.read_spec_header(str(path))


def spec_files(folder: Path) -> list[tuple[Path, str, int]]:
    """``(path, id, max_episode_steps)`` of every ``*.toml`` spec in ``folder``, by file name."""
    if not folder.is_dir():
        raise SpecError(f"env spec folder {folder} does not exist (check ${ENVS_DIR_VAR})")
    return [(p, *read_header(p)) for p in sorted(folder.glob("*.toml"))]


def spec_path(env_id: Union[str, os.PathLike]) -> Path:
    """The spec file of ``env_id``: a path to a ``.toml`` file, or an id (with or without the
    ``usanet/`` prefix) looked up in :func:`envs_dirs` (``EnvSpec::locate`` in Rust, the
    command line's rule); raises :class:`usanet.SpecError` naming the folders and the known
    ids."""
    return Path(_native.locate_spec(os.fspath(env_id), str(shipped_envs_dir()))).resolve()


def shipped_scene(name: str) -> tuple[Path, Optional[str]]:
    """``(path, scene_name)`` of a shipped scene dataset by folder name (``apartment``,
    ``kitchen``), for ``scene=``/``options={"scene": ...}``."""
    folder = shipped_assets_dir() / name
    configs = sorted(folder.glob("*.scene_dataset_config.json"))
    if not configs:
        known = sorted(p.name for p in shipped_assets_dir().iterdir() if p.is_dir())
        raise SpecError(f"no shipped scene `{name}`; shipped: {', '.join(known)}")
    config = configs[0]
    return config, config.name[: -len(".scene_dataset_config.json")]
