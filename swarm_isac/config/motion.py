"""How the target truly moves (``target_motion``) and how it is tracked (``tracker``).

``target_motion`` is one of four models, told apart by its ``model`` key; the default,
``constant_acceleration``, is the paper's (SPEC.md: the start state and
``target_acceleration_mps2``, bit for bit what it was before the others existed). The
others leave ``target_acceleration_mps2`` unused. ``swarm_isac.tracking.truth`` plays them.

``tracker`` is ``ekf`` (the paper's, the default) or ``imm`` (``swarm_isac.tracking.imm``:
constant velocity plus coordinated turn, configured by ``imm``).
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

Vec3 = tuple[float, float, float]


def _tag_required(schema: dict) -> None:
    """In the JSON schema, ``model`` is required: a motion model over the wire must name
    itself to be told apart (in Python each class fills its own tag)."""
    schema["required"] = ["model", *schema.get("required", [])]


MOTION_CONFIG = ConfigDict(extra="forbid", frozen=True, json_schema_extra=_tag_required)


class ConstantAcceleration(BaseModel):
    """The paper's truth: zeta_0 and the constant ``target_acceleration_mps2``."""

    model_config = MOTION_CONFIG
    model: Literal["constant_acceleration"] = "constant_acceleration"


class Turn(BaseModel):
    """A coordinated turn: the velocity rotates about the vertical at ``rate_dps`` (positive:
    counter-clockwise seen from above) over slots ``start_slot`` < t <= ``stop_slot``."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    start_slot: int = Field(ge=0, description="the turn starts after this slot")
    stop_slot: int = Field(ge=1, description="the last slot of the turn")
    rate_dps: float = Field(ge=-90.0, le=90.0, description="turn rate, deg/s")

    @model_validator(mode="after")
    def _check(self) -> Turn:
        if self.stop_slot <= self.start_slot:
            raise ValueError(
                f"stop_slot: must be > start_slot = {self.start_slot}, got {self.stop_slot}"
            )
        return self


class CoordinatedTurn(BaseModel):
    """Constant velocity, with horizontal coordinated turns (constant speed, constant height
    rate) in the slots the ``turns`` name; the default is the issue's 3 deg/s for 30 slots."""

    model_config = MOTION_CONFIG
    model: Literal["coordinated_turn"] = "coordinated_turn"
    turns: list[Turn] = Field(
        default_factory=lambda: [Turn(start_slot=20, stop_slot=50, rate_dps=3.0)],
        min_length=1,
        description="the turns, in slot order, not overlapping",
    )

    @model_validator(mode="after")
    def _check(self) -> CoordinatedTurn:
        for before, after in zip(self.turns, self.turns[1:], strict=False):
            if after.start_slot < before.stop_slot:
                raise ValueError(
                    f"turns: each turn must start at or after the previous one's stop_slot "
                    f"({before.stop_slot}), got start_slot {after.start_slot}"
                )
        return self


class Singer(BaseModel):
    """Singer's random acceleration: each axis's acceleration a first-order Gauss-Markov
    process, a_{t+1} = r a_t + sigma sqrt(1 - r^2) w, r = exp(-T / time_constant_s), held
    over each slot, a_0 from its stationary N(0, sigma^2). Over times well past the time
    constant the velocity random-walks with intensity 2 sigma^2 tau: the defaults' 0.1
    m^2/s^3 is the paper's process_noise_intensity."""

    model_config = MOTION_CONFIG
    model: Literal["singer"] = "singer"
    time_constant_s: float = Field(5.0, gt=0, le=1e4, description="manoeuvre time constant")
    acceleration_sigma_mps2: float = Field(
        0.1, ge=0, le=50, description="standard deviation of each axis's acceleration"
    )


class WaypointPath(BaseModel):
    """A scripted path: from its start the target flies straight at ``speed_mps`` to each
    waypoint in turn and holds at the last one."""

    model_config = MOTION_CONFIG
    model: Literal["waypoints"] = "waypoints"
    waypoints_m: list[Vec3] = Field(min_length=1, description="positions in the BS frame, m")
    speed_mps: float = Field(2.0, gt=0, le=100, description="ground speed along the path")


TargetMotion = Annotated[
    ConstantAcceleration | CoordinatedTurn | Singer | WaypointPath, Field(discriminator="model")
]


class TargetSpec(BaseModel):
    """One target of a K-target system (``targets``): where it starts and how it truly
    moves. ``acceleration_mps2`` is the constant acceleration of ``constant_acceleration``
    (unused by the other models)."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    start_position_m: Vec3 = Field(description="zeta_0's position in the BS frame, m")
    start_velocity_mps: Vec3 = Field((0.0, 0.0, 0.0), description="zeta_0's velocity, m/s")
    acceleration_mps2: Vec3 = Field(
        (0.0, 0.0, 0.0), description="constant_acceleration's acceleration, m/s^2"
    )
    motion: TargetMotion = Field(
        default_factory=ConstantAcceleration, description="the target's true motion"
    )
    appear_slot: int = Field(
        1, ge=1, description="the first slot it is in the air (1: from the start); before it "
        "it is neither detected nor scored (tracker gm-phd)"
    )  # fmt: skip
    leave_slot: int | None = Field(
        None, ge=1, description="the last slot it is in the air (null: to the end)"
    )

    @model_validator(mode="after")
    def _check_slots(self) -> TargetSpec:
        if self.leave_slot is not None and self.leave_slot < self.appear_slot:
            raise ValueError(
                f"leave_slot: needs leave_slot >= appear_slot = {self.appear_slot}, got "
                f"{self.leave_slot}"
            )
        return self

    @property
    def always_present(self) -> bool:
        """In the air every slot: what the trackers told the targets (ekf, imm) need."""
        return self.appear_slot == 1 and self.leave_slot is None


MAX_TARGETS = 8
TargetList = Annotated[list[TargetSpec], Field(min_length=1, max_length=MAX_TARGETS)]


class ImmConfig(BaseModel):
    """The IMM's two models, [constant velocity, coordinated turn], over the state
    [x, y, z, vx, vy, vz, omega]: ``transition_matrix`` p_ij = P(model j at t | model i at
    t-1) (rows sum to 1), ``initial_probabilities`` mu_0. Both models take the system's
    ``process_noise_intensity`` on position and velocity; the turn rate omega random-walks
    with intensity ``turn_rate_noise_dps`` ^2 (deg^2/s^3) in the turn model and is held in
    the constant-velocity one."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    transition_matrix: list[list[float]] = Field(
        default_factory=lambda: [[0.95, 0.05], [0.05, 0.95]],
        description="2x2 Markov matrix [CV, CT]",
    )
    initial_probabilities: list[float] = Field(
        default_factory=lambda: [0.9, 0.1], description="mu_0 of [CV, CT]"
    )
    turn_rate_noise_dps: float = Field(
        1.0, gt=0, le=100, description="turn-rate random walk, deg/s per sqrt(s)"
    )
    initial_turn_rate_sigma_dps: float = Field(
        5.0, gt=0, le=180, description="prior standard deviation of omega, deg/s"
    )

    @model_validator(mode="after")
    def _check(self) -> ImmConfig:
        rows = self.transition_matrix
        if len(rows) != 2 or any(len(r) != 2 for r in rows):
            raise ValueError("transition_matrix: needs 2x2 [[CV->CV, CV->CT], [CT->CV, CT->CT]]")
        for name, probs in [("transition_matrix row", r) for r in rows] + [
            ("initial_probabilities", self.initial_probabilities)
        ]:
            if len(probs) != 2 or min(probs) < 0 or abs(sum(probs) - 1.0) > 1e-9:
                raise ValueError(f"{name}: needs 2 probabilities in [0, 1] summing to 1")
        return self
