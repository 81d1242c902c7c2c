"""The GM-PHD tracker's parameters (``tracker: gm-phd``, key ``gmphd``) and the GOSPA metric's.

The filter is ``swarm_isac.tracking.gmphd_tracker`` (Vo & Ma 2006, Stone Soup's
decomposition); the environment core runs it through ``swarm_isac.env.rfs``. The defaults
are the filter's own (``GmPhdConfig``, ``MixtureReduction``, ``ExtractionRules``), checked
against Stone Soup there. GOSPA (``tracking.metrics.gospa``, alpha = 2) is computed for every
tracker, with the cut-off and exponent here.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, model_validator


class GmPhdParams(BaseModel):
    """Survival, measurement-driven birth, mixture reduction, track confirmation and deletion
    (``tracking.extract``), and GOSPA's cut-off c (m) and exponent p."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    survival_probability: float = Field(0.99, gt=0, le=1, description="p_S per slot, (0, 1]")
    birth_weight: float = Field(
        0.05, gt=0, le=1, description="a measurement-driven birth's weight (times the share "
        "of its measurement no track explains), (0, 1]"
    )  # fmt: skip
    birth_transverse_velocity_sigma_mps: float = Field(
        10.0, gt=0, le=100, description="a birth's prior sigma of the two velocity components "
        "the radial velocity does not measure, m/s, (0, 100]"
    )  # fmt: skip
    prune_threshold: float = Field(
        1e-5, gt=0, lt=1, description="components lighter than this are dropped, (0, 1)"
    )
    merge_threshold: float = Field(
        4.0, gt=0, le=1000, description="squared Mahalanobis distance under which components "
        "merge, (0, 1000]"
    )  # fmt: skip
    max_components: int = Field(100, ge=1, le=10000, description="J_max per environment")
    confirm_threshold: float = Field(
        0.5, gt=0, le=1, description="a label's weight that counts towards confirmation, (0, 1]"
    )
    confirm_m: int = Field(2, ge=1, le=100, description="confirmed: M of the last N slots")
    confirm_n: int = Field(3, ge=1, le=100, description="... of the last N slots")
    delete_threshold: float = Field(
        0.05, ge=0, lt=1, description="a confirmed label weighing less is low, [0, 1)"
    )
    delete_slots: int = Field(
        2, ge=1, le=100, description="deleted after this many low slots in a row"
    )
    gospa_cutoff_m: float = Field(
        20.0, gt=0, le=10000, description="GOSPA's cut-off c, m (alpha = 2), (0, 10000]"
    )
    gospa_p: float = Field(2.0, ge=1, le=10, description="GOSPA's exponent p, [1, 10]")

    @model_validator(mode="after")
    def _check(self) -> GmPhdParams:
        if self.confirm_m > self.confirm_n:
            raise ValueError(
                f"confirm_m: needs confirm_m <= confirm_n = {self.confirm_n}, got {self.confirm_m}"
            )
        if self.delete_threshold >= self.confirm_threshold:
            raise ValueError(
                f"delete_threshold: needs < confirm_threshold = {self.confirm_threshold}, "
                f"got {self.delete_threshold}"
            )
        return self
