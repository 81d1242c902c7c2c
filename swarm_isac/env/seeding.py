"""Random streams of a batch of environments: one seed for the batch, or one per environment.

``Seeds`` is what ``IsacCore.reset`` is given: an int (one stream for the whole batch: each
draw of shape (B, ...) is a single numpy call, the fastest), a sequence of B ints (one stream
per environment: row b of every draw comes from environment b's seed alone, so environment b
plays the same episode whatever else is in the batch), or None (fresh OS entropy). Every
stream is a ``numpy.random.SeedSequence``; each episode spawns its fading, measurement and
initial-condition streams (and, for a scenario family, its geometry stream) from it, and the
next ``spawn`` (an auto-reset) gives the next episode, deterministically.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

Seeds = int | Sequence[int] | None


class BatchRng:
    """Draws (B, ...) arrays from one numpy Generator, or from one Generator per row."""

    def __init__(self, generators: Sequence[np.random.Generator], batch: int) -> None:
        if len(generators) not in (1, batch):
            raise ValueError(f"BatchRng: need 1 or {batch} generators, got {len(generators)}")
        self.generators = list(generators)
        self.batch = batch

    def _draw(self, method: str, size: tuple[int, ...]) -> np.ndarray:
        if size[0] != self.batch:
            raise ValueError(f"BatchRng: first axis must be the batch {self.batch}, got {size}")
        if len(self.generators) == 1:
            return getattr(self.generators[0], method)(size)
        out = np.empty(size)
        for b, gen in enumerate(self.generators):
            out[b] = getattr(gen, method)(size[1:])
        return out

    def standard_normal(self, size: tuple[int, ...]) -> np.ndarray:
        """N(0, 1) draws of shape ``size``; size[0] must be the batch B."""
        return self._draw("standard_normal", size)

    def random(self, size: tuple[int, ...]) -> np.ndarray:
        """U[0, 1) draws of shape ``size``; size[0] must be the batch B."""
        return self._draw("random", size)


class BatchSeeds:
    """The root SeedSequence(s) of a batch; ``spawn()`` gives the next episode's streams."""

    def __init__(self, seeds: Seeds, batch: int) -> None:
        self._one_seed = seeds is None or isinstance(seeds, int | np.integer)
        if self._one_seed:
            self.roots = [np.random.SeedSequence(seeds)]
        else:
            seeds = [int(s) for s in seeds]
            if len(seeds) != batch:
                raise ValueError(f"seed: need one per environment ({batch}), got {len(seeds)}")
            self.roots = [np.random.SeedSequence(s) for s in seeds]
        self.batch = batch

    def spawn_per_environment(self) -> BatchRng:
        """One more stream for the episode, with a generator per environment even under one
        seed for the batch: then environment b's comes from that seed and b alone, so the
        draw of environment b is the same in a batch of any size (what a scenario family's
        geometry needs: episode b of ``evaluate --seed S`` is the same for any --episodes)."""
        if self._one_seed:
            per_env = self.roots[0].spawn(1)[0].spawn(self.batch)
        else:
            per_env = [root.spawn(1)[0] for root in self.roots]
        return BatchRng([np.random.default_rng(s) for s in per_env], self.batch)

    def spawn(self, count: int) -> list[BatchRng]:
        """``count`` independent batch streams for the next episode."""
        children = [root.spawn(count) for root in self.roots]  # [env][stream]
        return [
            BatchRng([np.random.default_rng(env[k]) for env in children], self.batch)
            for k in range(count)
        ]
