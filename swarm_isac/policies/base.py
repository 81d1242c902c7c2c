"""The one interface of everything that acts: observation in, action out."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from swarm_isac.env.core import Action, Observation


@runtime_checkable
class Policy(Protocol):
    """Maps a batched observation to a batched action (waypoints and beams).

    ``reset(seed)`` is called at the start of each episode batch; a deterministic policy may
    ignore the seed.
    """

    name: str

    def reset(self, seed: int | None = None) -> None: ...

    def act(self, obs: Observation) -> Action: ...
