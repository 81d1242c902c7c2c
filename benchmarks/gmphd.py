"""The GM-PHD update's cost: wall time of one ``phd_update`` and of one ``reduce_mixture``
per number of predicted components J and measurements Z (one environment).

    python benchmarks/gmphd.py                              # J in 10, 30, 100; Z in 5, 20, 50
    python benchmarks/gmphd.py --components 50 --measurements 10 --repeats 50

The median over ``--repeats`` calls (after one warm-up) on random components about 300-800 m
from the BS and random measurements; the update makes J (Z + 1) components. Numbers depend
on the machine and on what else runs on it.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from swarm_isac.tracking.gmphd import phd_update
from swarm_isac.tracking.measurement import measure
from swarm_isac.tracking.mixture import (
    GaussianMixture,
    LabelSource,
    MixtureReduction,
    reduce_mixture,
)

BS = np.array([0.0, 0.0, 10.0])
PSI = np.diag([4.0, 1e-4, 1e-4, 0.25])


def problem(j: int, z: int, rng: np.random.Generator) -> tuple[GaussianMixture, np.ndarray]:
    """J components and Z measurements, a third of them near a component."""
    radius = rng.uniform(300.0, 800.0, j)
    bearing = rng.uniform(0.0, 2.0 * np.pi, j)
    means = np.column_stack(
        [
            radius * np.cos(bearing),
            radius * np.sin(bearing),
            rng.uniform(50.0, 200.0, j),
            rng.normal(0.0, 5.0, (j, 3)),
        ]
    )
    covs = np.broadcast_to(np.diag([25.0] * 3 + [4.0] * 3), (j, 6, 6)).copy()
    mixture = GaussianMixture(rng.uniform(0.01, 1.0, j), means, covs, np.arange(j))
    near = measure(means[rng.integers(0, j, z // 3)], BS)
    lo, hi = np.array([100.0, 0.3, -np.pi, -20.0]), np.array([1000.0, 1.5, np.pi, 20.0])
    return mixture, np.concatenate([near, lo + (hi - lo) * rng.random((z - z // 3, 4))])


def median_ms(fn, repeats: int) -> float:
    fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return 1e3 * float(np.median(times))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--components", type=int, nargs="+", default=[10, 30, 100])
    parser.add_argument("--measurements", type=int, nargs="+", default=[5, 20, 50])
    parser.add_argument("--repeats", type=int, default=20)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    reduction = MixtureReduction()
    rows = []
    for j in args.components:
        for z in args.measurements:
            mixture, meas = problem(j, z, rng)
            psi = np.broadcast_to(PSI, (z, 4, 4))
            updated, _ = phd_update(mixture, meas, psi, BS, 0.9, 1e-6)
            rows.append(
                {
                    "components": j,
                    "measurements": z,
                    "updated_components": len(updated),
                    "update_ms": median_ms(
                        lambda m=mixture, y=meas, p=psi: phd_update(m, y, p, BS, 0.9, 1e-6),
                        args.repeats,
                    ),
                    "reduce_ms": median_ms(
                        lambda u=updated: reduce_mixture(u, reduction, LabelSource()), args.repeats
                    ),
                    "reduced_components": len(reduce_mixture(updated, reduction, LabelSource())),
                }
            )
            print(json.dumps(rows[-1]))


if __name__ == "__main__":
    main()
