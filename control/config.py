"""Controller configuration: typed, frozen, validated (``control/configs/default.yaml``).

Every number the whole-body controller, the smoother, the balance feedback, the fail-safe and
the closed loop use lives here, with its unit and valid range. Load with :func:`load_config`;
any problem raises :class:`mimetic.errors.ConfigError` with file, key path and line (the
mechanism: :mod:`mimetic.config`; the same checks run on objects built in Python). Per-joint
values are :class:`RobotJointValues`, which carries the robot's joint order.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from mimetic_robot.model import JOINT_NAMES

from mimetic.config import Config, JointValues, field, load, parse

DEFAULT_CONFIG_PATH = Path(__file__).parent / "configs" / "default.yaml"


class RobotJointValues(JointValues):
    """Per-joint values in the robot's joint order (``mimetic_robot.model.JOINT_NAMES``)."""

    names = JOINT_NAMES


@dataclass(frozen=True)
class Rates(Config):
    """Loop rates."""

    physics_hz: float = field(lo=100.0, hi=10000.0, unit="Hz")
    wbc_hz: float = field(lo=10.0, hi=1000.0, unit="Hz")
    decision_period_s: float = field(lo=0.001, hi=1.0, unit="s")

    def validate(self) -> tuple[str, str] | None:
        ratio = self.physics_hz / self.wbc_hz
        if abs(ratio - round(ratio)) > 1e-9:
            return ("wbc_hz", f"physics_hz/wbc_hz must be an integer (got {ratio:.4g})")
        return None


@dataclass(frozen=True)
class WeightedTask(Config):
    """A soft task: weight (relative, dimensionless; errors are in m or rad)."""

    weight: float = field(lo=0.0, hi=1e6)


@dataclass(frozen=True)
class PostureTask(Config):
    """Joints task toward the (smoothed) reference q_ref."""

    weight: float = field(lo=0.0, hi=1e6)
    joint_weights: RobotJointValues = field(lo=0.0, hi=1e3)


@dataclass(frozen=True)
class Tasks(Config):
    """Task weights of the whole-body QP (feet in support are hard, not weighted)."""

    posture: PostureTask
    trunk: WeightedTask
    com: WeightedTask
    swing_foot: WeightedTask
    regularization: float = field(lo=0.0, hi=1.0)


@dataclass(frozen=True)
class SelfCollision(Config):
    """placo self-collision constraint over model.SELF_COLLISION_PAIRS."""

    enabled: bool
    margin_m: float = field(lo=0.0, hi=0.1, unit="m")
    trigger_m: float = field(lo=0.0, hi=0.3, unit="m")

    def validate(self) -> tuple[str, str] | None:
        if self.trigger_m <= self.margin_m:
            return ("trigger_m", f"trigger_m must exceed margin_m ({self.margin_m} m)")
        return None


@dataclass(frozen=True)
class Support(Config):
    """Support polygon and support switching."""

    com_margin_m: float = field(lo=0.0, hi=0.05, unit="m")
    shift_margin_m: float = field(lo=0.0, hi=0.05, unit="m")
    shift_timeout_s: float = field(lo=0.05, hi=5.0, unit="s")
    shift_speed_mps: float = field(lo=0.01, hi=2.0, unit="m/s")
    shift_accel_mps2: float = field(lo=0.01, hi=20.0, unit="m/s^2")
    double_lateral_limit_m: float = field(lo=0.0, hi=0.2, unit="m")
    min_single_s: float = field(lo=0.0, hi=5.0, unit="s")
    lift_delay_s: float = field(lo=0.0, hi=5.0, unit="s")
    swing_clearance_m: float = field(lo=0.0, hi=0.3, unit="m")
    land_time_s: float = field(lo=0.02, hi=3.0, unit="s")
    settle_time_s: float = field(lo=0.0, hi=3.0, unit="s")
    emergency_capture_margin_m: float = field(lo=0.0, hi=0.2, unit="m")
    emergency_land_time_s: float = field(lo=0.02, hi=3.0, unit="s")
    touchdown_force_n: float = field(lo=0.1, hi=1000.0, unit="N")
    com_height_m: float = field(lo=0.05, hi=2.0, unit="m")


@dataclass(frozen=True)
class Balance(Config):
    """Feedback from the measured state (see mimetic_control.balance)."""

    trunk_kp: float = field(lo=0.0, hi=2.0)
    com_kp: float = field(lo=0.0, hi=5.0)
    capture_kp: float = field(lo=0.0, hi=5.0)
    max_correction_m: float = field(lo=0.0, hi=0.1, unit="m")
    velocity_filter_hz: float = field(lo=0.1, hi=500.0, unit="Hz")


@dataclass(frozen=True)
class Smoothing(Config):
    """Ruckig jerk-limited smoothing of the reference (per joint)."""

    max_velocity: RobotJointValues = field(lo=1e-3, hi=100.0, unit="rad/s")
    max_acceleration: RobotJointValues = field(lo=1e-3, hi=10000.0, unit="rad/s^2")
    max_jerk: RobotJointValues = field(lo=1e-3, hi=1e6, unit="rad/s^3")


@dataclass(frozen=True)
class Limits(Config):
    """Joint and velocity limits enforced in the QP."""

    joint_limits: bool
    velocity_limits: bool
    velocity_scale: float = field(lo=0.01, hi=1.0)
    joint_margin_rad: float = field(lo=0.0, hi=0.2, unit="rad")


@dataclass(frozen=True)
class FailSafe(Config):
    """Failure handling: hold last safe command, recover, give up."""

    max_consecutive_failures: int = field(lo=1, hi=100000)
    max_command_step_rad: float = field(lo=1e-3, hi=10.0, unit="rad")


@dataclass(frozen=True)
class Fall(Config):
    """Fall detection thresholds."""

    min_trunk_height_m: float = field(lo=0.0, hi=2.0, unit="m")
    max_tilt_deg: float = field(lo=1.0, hi=90.0, unit="deg")


@dataclass(frozen=True)
class MetricsConfig(Config):
    """Metric tolerances."""

    joint_limit_tolerance_rad: float = field(lo=0.0, hi=0.5, unit="rad")
    torque_saturation_frac: float = field(lo=0.5, hi=1.0)
    self_contact_tolerance_m: float = field(lo=0.0, hi=0.02, unit="m",
                                            doc="robot geoms closer than this count as a "
                                                "self-contact (0: penetration only)")
    cop_edge_m: float = field(0.002, lo=0.0, hi=0.05, unit="m",
                              doc="the CoP nearer a sole edge than this counts as on the edge "
                                  "(cop_edge_s)")


@dataclass(frozen=True)
class SteppingConfig(Config):
    """Push recovery by stepping (:mod:`mimetic_control.stepping`): the trigger, the step
    planner's timing, reach and QP weights (:mod:`mimetic_control.step_planner`), the swing of
    a recovery step and the step back to guard."""

    enabled: bool
    trigger_margin_m: float = field(lo=-0.1, hi=0.05, unit="m", doc="step when the predicted "
                                    "capture point is less than this inside the polygon")
    predict_s: float = field(lo=0.0, hi=0.5, unit="s", doc="look-ahead of that prediction")
    trigger_rate_mps: float = field(lo=0.0, hi=10.0, unit="m/s", doc="the capture point's "
                                    "measured rate enters the prediction from this speed")
    step_time_min_s: float = field(lo=0.02, hi=2.0, unit="s")
    step_time_max_s: float = field(lo=0.02, hi=3.0, unit="s")
    step_time_nominal_s: float = field(lo=0.02, hi=3.0, unit="s")
    swing_speed_mps: float = field(gt=0.0, hi=10.0, unit="m/s", doc="T >= distance / this")
    reach_forward_m: float = field(lo=0.0, hi=0.5, unit="m")
    reach_backward_m: float = field(lo=0.0, hi=0.5, unit="m")
    reach_outward_m: float = field(lo=0.0, hi=0.5, unit="m", doc="largest lateral distance")
    reach_diagonal_m: float = field(lo=0.0, hi=1.0, unit="m", doc="|dx| + |dy - nominal|")
    min_width_m: float = field(lo=0.0, hi=0.5, unit="m", doc="no crossing: lateral distance")
    min_foot_gap_m: float = field(lo=0.0, hi=0.1, unit="m", doc="between the soles")
    nominal_width_m: float = field(lo=0.0, hi=0.5, unit="m", doc="guard stance width")
    max_steps: int = field(lo=1, hi=10, doc="recovery steps per push")
    chain_margin_m: float = field(lo=-0.1, hi=0.1, unit="m", doc="after a recovery "
                                  "step, another one unless the capture point is this far "
                                  "inside the polygon")
    recovered_margin_m: float = field(lo=-0.1, hi=0.05, unit="m", doc="after a recovery, "
                                      "the trigger margin while standing where the feet "
                                      "landed")
    cop_fraction: float = field(lo=0.0, hi=1.0, doc="stance CoP toward the capture point")
    capture_margin_m: float = field(lo=0.0, hi=0.05, unit="m")
    capture_blend: float = field(lo=0.0, hi=0.5)
    double_support_s: float = field(lo=0.0, hi=2.0, unit="s", doc="between two steps")
    weight_capture: float = field(gt=0.0, hi=1e6)
    weight_nominal: float = field(lo=0.0, hi=1e6)
    weight_time: float = field(lo=0.0, hi=1e6)
    replan_every: int = field(lo=0, hi=100, doc="re-plan the landing every n ticks (0: no)")
    stance_load_fraction: float = field(lo=0.0, hi=0.5, doc="a foot carrying less of the "
                                        "weight is not chosen to stand on")
    clearance_m: float = field(lo=0.0, hi=0.2, unit="m", doc="recovery swing-foot height")
    land_fraction: float = field(lo=0.05, hi=0.9, doc="part of the step spent descending")
    return_step: bool
    return_delay_s: float = field(lo=0.0, hi=5.0, unit="s")
    return_swing_s: float = field(lo=0.05, hi=5.0, unit="s")
    return_tolerance_m: float = field(lo=0.0, hi=0.2, unit="m")
    return_calm_mps: float = field(gt=0.0, hi=1.0, unit="m/s", doc="step back only once the "
                                   "measured CoM is slower than this")
    return_wait_s: float = field(lo=0.0, hi=10.0, unit="s", doc="never that calm within this "
                                 "after return_delay_s: stay where the feet are")

    def validate(self) -> tuple[str, str] | None:
        if self.step_time_max_s <= self.step_time_min_s:
            return ("step_time_max_s", f"must exceed step_time_min_s ({self.step_time_min_s} s)")
        if not self.step_time_min_s <= self.step_time_nominal_s <= self.step_time_max_s:
            return ("step_time_nominal_s", "must lie in [step_time_min_s, step_time_max_s]")
        if self.min_width_m > self.reach_outward_m:
            return ("min_width_m", f"must not exceed reach_outward_m ({self.reach_outward_m} m)")
        if not self.min_width_m <= self.nominal_width_m <= self.reach_outward_m:
            return ("nominal_width_m", "must lie in [min_width_m, reach_outward_m]")
        return None


@dataclass(frozen=True)
class ControllerConfig(Config):
    """The whole controller configuration (root of default.yaml)."""

    rates: Rates
    tasks: Tasks
    self_collision: SelfCollision
    support: Support
    balance: Balance
    smoothing: Smoothing
    limits: Limits
    failsafe: FailSafe
    fall: Fall
    metrics: MetricsConfig
    stepping: SteppingConfig

    @property
    def wbc_dt(self) -> float:
        """WBC period [s]."""
        return 1.0 / self.rates.wbc_hz

    @property
    def physics_dt(self) -> float:
        """Physics step [s]."""
        return 1.0 / self.rates.physics_hz

    @property
    def substeps(self) -> int:
        """Physics steps per WBC tick."""
        return int(round(self.rates.physics_hz / self.rates.wbc_hz))


def packaged_config(name: str) -> Path | None:
    """The controller YAML shipped in this package under ``name`` (``default``,
    ``stepping_off``: a file ``configs/<name>.yaml`` next to default.yaml), or None when
    ``name`` is not a bare packaged name (a path, or no such file). Installed, only these
    files are there: a scenario names them so, not by a path into the source tree."""
    if not name or name != Path(name).name or name.endswith((".yaml", ".yml")):
        return None
    p = DEFAULT_CONFIG_PATH.parent / f"{name}.yaml"
    return p if p.is_file() else None


def load_config(path: str | Path | None = None) -> ControllerConfig:
    """Load and validate a controller YAML (default: the packaged default.yaml)."""
    return load(ControllerConfig, DEFAULT_CONFIG_PATH if path is None else path)


def parse_config(text: str, *, path: str | Path | None = None) -> ControllerConfig:
    """Validate controller YAML given as text (``path`` only names it in errors)."""
    return parse(ControllerConfig, text, path=path)
