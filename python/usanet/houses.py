"""Generated houses: the splits of an env file with ``[scene.houses]``
(``usanet/LangNavHouses-v0``) and the generator itself (:func:`usanet.generate_scene`)."""

from __future__ import annotations

from typing import Optional

from usanet import _native
from usanet.specs import spec_path


def split_houses(split: str, env_id: str = "LangNavHouses-v0", count: Optional[int] = None) -> list[str]:
    """The house names of ``split`` of ``env_id``'s ``[scene.houses]`` (``"val"`` / ``"test"``:
    every house, in index order; ``"train"``, open-ended: the first ``count``, 100 unless
    given). Each name (``"apartment-test-3"``) is a scene for ``reset(options={"scene": ...})``
    and the ``scene_id`` of its episodes. A bad split raises :class:`usanet.SpecError`."""
    return _native.split_houses(str(spec_path(env_id)), split, count)


__all__ = ["split_houses"]
