"""Curriculum learning of C-HAPPO (Section IV-C-1): grade the task by {gamma_min, kappas}.

Levels l = 0, 1, .., L of eq. GradingParametersUpate, R_l = l (R_L - R_1) / L + R_1: level
0 is the reduced set R_1 (the algorithm's initial R_0), level L the system's own values.
The level advances by one after an episode whose return (mean over the parallel
environments) exceeds R_min; the networks keep their weights. gamma_min is interpolated in dB.
"""

from __future__ import annotations

from dataclasses import dataclass

from swarm_isac.config import SystemConfig, build_config

GRADING_KEYS = ("gamma_min_db", "kappa_d", "kappa_theta", "kappa_varphi", "kappa_v")


def grading_parameters(
    level: int, n_levels: int, reduced: dict[str, float], final: dict[str, float]
) -> dict[str, float]:
    """Eq. GradingParametersUpate: R_l = l (R_L - R_1) / L + R_1 for each grading key."""
    return {k: level * (final[k] - reduced[k]) / n_levels + reduced[k] for k in GRADING_KEYS}


@dataclass
class Curriculum:
    """The grading schedule of one run; ``level`` runs from 0 (R_1) to ``n_levels`` (R_L)."""

    final: SystemConfig
    reduced: dict[str, float]
    n_levels: int
    r_min: float
    level: int = 0

    def config(self) -> SystemConfig:
        """The system configuration of the current level."""
        final = {k: getattr(self.final, k) for k in GRADING_KEYS}
        graded = grading_parameters(self.level, self.n_levels, self.reduced, final)
        return build_config(self.final.model_dump(), graded)

    def observe(self, episode_return: float) -> bool:
        """Advance one level if ``episode_return`` > R_min and not at the last; True if so."""
        if episode_return > self.r_min and self.level < self.n_levels:
            self.level += 1
            return True
        return False
