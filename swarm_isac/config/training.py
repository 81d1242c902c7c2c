"""Training configuration: the paper's Table CHAPPOParameters and the method presets."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from swarm_isac.config.system import ConfigError, format_validation_error, parse_override

# --- training: the paper's Table CHAPPOParameters and the method presets ---
#
# From the table: 5 parallel environments, mini-batch 5 (read as B of eq. CriticUpdate: one
# update uses the 5 episodes x T slots just played), 2 hidden layers of 512, learning rate
# 1e-4, gamma 0.99, lambda_s = 1 and lambda_c = 5 (system config), R_min = -800, L = 2, the
# reduced grading set R_1 and Kronecker rank r = 2.
#
# Not given by the paper, chosen here (override with ``--hp key=value``): GAE lambda 0.95;
# 10 PPO epochs over that batch, each split into 4 SGD mini-batches, an agent's epochs stopped
# early once its approx-KL passes 0.03 (without it the product of ratios that weights the
# later agents explodes within a few dozen episodes); clip 0.2; entropy
# coefficient 0; gradient-norm clip 0.5; Huber value loss with delta 10; value normalisation
# and per-batch advantage normalisation on; initial log-std -1.6 (std 0.2: with std 1 the
# 192 beam factors are pure noise and nothing is learnt in 240 episodes); tanh activations;
# Adam (eps 1e-5); one torch thread (deterministic, and fastest at this size).

#
# Beyond the paper: ``res-happo`` learns corrections to a model-based reference policy
# (``reference``, approach-zf by default): per-beam pointing offsets and a power split on the
# reference's beams, waypoint offsets on its trajectory (``env.decoders.ResidualDecoder``),
# observing the array geometry as well (``observation``: geometry). No curriculum: its zero
# action already meets gamma_min. Its ablations are ``--hp`` overrides: observation=paper,
# reference=hover-zf, reference=mpc-zf (the receding-horizon planner: slower per step);
# reference=search-zf (or mpc-search-zf) corrects the raster search of targets a GM-PHD
# must find; observation=search also shows it the filter's tentative targets.

Method = Literal["c-happo", "happo", "ncl", "nkr", "nqr", "res-happo"]
ObservationKind = Literal["paper", "geometry", "search"]  # env.features builds each


@dataclass(frozen=True)
class MethodFlags:
    """The three C-HAPPO mechanisms: curriculum learning, Kronecker factors, QR; and, beyond
    the paper, actions as residuals on a model-based reference."""

    curriculum: bool
    kronecker: bool
    qr: bool
    residual: bool = False


METHODS: dict[str, MethodFlags] = {
    "c-happo": MethodFlags(curriculum=True, kronecker=True, qr=True),
    "happo": MethodFlags(curriculum=False, kronecker=False, qr=False),
    "ncl": MethodFlags(curriculum=False, kronecker=True, qr=True),
    "nkr": MethodFlags(curriculum=True, kronecker=False, qr=True),
    "nqr": MethodFlags(curriculum=True, kronecker=True, qr=False),
    "res-happo": MethodFlags(curriculum=False, kronecker=False, qr=False, residual=True),
}


class TrainingConfig(BaseModel):
    """Hyper-parameters of HAPPO / C-HAPPO (defaults: Table CHAPPOParameters + module doc)."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True)

    method: Method = "c-happo"
    n_envs: int = Field(5, ge=1, le=4096, description="parallel environments per episode")
    hidden_sizes: list[Annotated[int, Field(ge=1, le=65536)]] = Field(
        [512, 512], min_length=1, description="MLP hidden widths"
    )
    lr: float = Field(1e-4, gt=0, le=1.0, description="Adam learning rate, actors and critic")
    gamma: float = Field(0.99, ge=0, le=1, description="reward discount factor")
    gae_lambda: float = Field(0.95, ge=0, le=1, description="GAE lambda")
    ppo_epochs: int = Field(10, ge=1, le=100, description="passes over each episode's batch")
    num_minibatches: int = Field(4, ge=1, le=1024, description="SGD mini-batches per pass")
    clip_eps: float = Field(0.2, gt=0, lt=1, description="PPO clip epsilon")
    target_kl: float | None = Field(
        0.03, gt=0, description="stop an agent's epochs once its approx-KL exceeds this"
    )
    entropy_coef: float = Field(0.0, ge=0, description="entropy bonus weight")
    max_grad_norm: float = Field(0.5, gt=0, description="gradient-norm clip")
    huber_delta: float = Field(10.0, gt=0, description="Huber value-loss delta")
    value_norm: bool = Field(True, description="normalise value targets (running mean/std)")
    adv_norm: bool = Field(True, description="normalise advantages per batch")
    log_std_init: float = Field(-1.6, ge=-10, le=2, description="initial Gaussian log-std")
    kronecker_rank: int = Field(2, ge=1, le=16, description="Kronecker rank r")
    curriculum_levels: int = Field(2, ge=1, le=100, description="curriculum L")
    curriculum_r_min: float = Field(-800.0, description="advance when episode return > R_min")
    reduced_gamma_min_db: float = Field(1.0, description="R_1: gamma_min in dB")
    reduced_kappa_d: float = Field(0.2, gt=0, description="R_1: kappa_d")
    reduced_kappa_angle_v: float = Field(
        2e-7, gt=0, description="R_1: kappa_theta = kappa_varphi = kappa_v"
    )
    observation: ObservationKind | None = Field(
        None,
        description="actor/critic inputs: paper (eq. Observation), geometry (plus direction "
        "cosines and UAV-target offsets) or search (geometry plus which target slots hold a "
        "track and the GM-PHD's heaviest unconfirmed components); null = geometry for "
        "res-happo, paper otherwise",
    )
    reference: Literal["approach-zf", "hover-zf", "mpc-zf", "search-zf", "mpc-search-zf"] = Field(
        "approach-zf", description="res-happo: the model-based policy the actions correct"
    )
    beam_offset_scale: float = Field(
        0.02, gt=0, le=1, description="res-happo: beam pointing offset per unit action (dir. cos.)"
    )
    log_power_scale: float = Field(
        1.0, gt=0, le=10, description="res-happo: log power weight per unit action"
    )
    sinr_shield_db: float | None = Field(
        None,
        ge=0,
        le=30,
        description="res-happo: keep the corrected beams only where every UAV's modelled "
        "line-of-sight SINR stays >= gamma_min + this many dB, else fly the reference's beams; "
        "null = no shield",
    )
    anneal_lr: bool = Field(False, description="lr linearly to 0 over the run's episodes")
    eval_every: int = Field(
        0, ge=0, description="episodes between validation runs kept as best.pt; 0 = none"
    )
    eval_episodes: int = Field(8, ge=1, le=1024, description="validation episodes (seeds)")
    eval_select: Literal["pcrb", "return"] = Field(
        "pcrb",
        description="best.pt: lowest validation trace(PCRB) at <= 1 % violations, or the "
        "highest validation return",
    )
    checkpoint_every: int = Field(10, ge=1, description="episodes between checkpoints")
    torch_threads: int = Field(1, ge=1, le=256, description="torch intra-op threads")

    @property
    def flags(self) -> MethodFlags:
        return METHODS[self.method]

    @property
    def observation_kind(self) -> ObservationKind:
        """The observation actually used (``observation`` or the method's default)."""
        if self.observation is not None:
            return self.observation
        return "geometry" if self.flags.residual else "paper"

    def reduced_grading(self) -> dict[str, float]:
        """The reduced grading set R_1 (eq. GradingParameters) as system-config keys."""
        return {
            "gamma_min_db": self.reduced_gamma_min_db,
            "kappa_d": self.reduced_kappa_d,
            "kappa_theta": self.reduced_kappa_angle_v,
            "kappa_varphi": self.reduced_kappa_angle_v,
            "kappa_v": self.reduced_kappa_angle_v,
        }


def build_training_config(method: str, sets: list[str] | None = None) -> TrainingConfig:
    """Method preset plus ``key=value`` overrides -> TrainingConfig, or raise ConfigError."""
    if method not in METHODS:
        raise ConfigError(f"method: unknown {method!r}; allowed: {', '.join(METHODS)}")
    data: dict[str, Any] = dict(parse_override(s) for s in sets or [])
    if "method" in data:
        raise ConfigError("method: set it with --method, not --hp")
    data["method"] = method
    try:
        return TrainingConfig.model_validate(data)
    except ValidationError as err:
        raise ConfigError(format_validation_error(err)) from None
