"""Configuration of the host planner: shipped TOML defaults, user overrides, validation.

What this module is for: reading ``defaults.toml`` (package data), merging a user's TOML file
and ``section.key=value`` overrides on top, checking every value, and building the library
objects from it.  A bad value raises :class:`ConfigError` naming the key and the value; nothing
from inside the library ever surfaces as a raw traceback for a configuration mistake.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path as FsPath
from typing import Any

from .distribution import MODES, RECENTRE_STRATEGIES, DistributionSettings, HomeSearch
from .kinematics import BasePose, MobileBase, StepperDrive, TaskRobot
from .manipulability import CN_MEASURES
from .motion import ARM_TARGETS, ControllerSettings
from .trajectory import MotionLimits, Path, polyline_path

#: Largest number of grid cells the home search may use (memory guard).
MAX_HOME_SEARCH_CELLS = 4_000_000

#: Largest number of path points (run-time guard).
MAX_PATH_POINTS = 100_000


class ConfigError(ValueError):
    """A configuration value is wrong; ``key`` is its dotted name, ``value`` what was given."""

    def __init__(self, key: str, value: Any, problem: str):
        self.key, self.value, self.problem = key, value, problem
        super().__init__(f"config key '{key}' = {value!r}: {problem}")


# -- value checkers: each returns the normalised value or raises ValueError(problem) ----------


def _number(v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ValueError("must be a number")
    if not math.isfinite(v):
        raise ValueError("must be finite")
    return float(v)


def real(gt: float | None = None, ge: float | None = None, le: float | None = None,
         lt: float | None = None) -> Callable[[Any], float]:
    def check(v):
        x = _number(v)
        if gt is not None and not x > gt:
            raise ValueError(f"must be > {gt}")
        if ge is not None and not x >= ge:
            raise ValueError(f"must be >= {ge}")
        if le is not None and not x <= le:
            raise ValueError(f"must be <= {le}")
        if lt is not None and not x < lt:
            raise ValueError(f"must be < {lt}")
        return x
    return check


def bounded_int(lo: int, hi: int):
    def check(v):
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
            raise ValueError(f"must be an integer in {lo} .. {hi}")
        return v
    return check


def positive_int(v) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v <= 0:
        raise ValueError("must be a positive integer")
    return int(v)


def vector(n: int | None, item: Callable[[Any], Any], min_len: int = 1):
    def check(v):
        if not isinstance(v, list):
            raise ValueError("must be a list" + (f" of {n} values" if n else ""))
        if n is not None and len(v) != n:
            raise ValueError(f"must have {n} values, has {len(v)}")
        if len(v) < min_len:
            raise ValueError(f"must have at least {min_len} values")
        out = []
        for i, x in enumerate(v):
            try:
                out.append(item(x))
            except ValueError as e:
                raise ValueError(f"item {i}: {e}") from None
        return tuple(out)
    return check


def interval(v):
    lo, hi = vector(2, real())(v)
    if not lo < hi:
        raise ValueError("must be [low, high] with low < high")
    return (lo, hi)


def choice(options):
    def check(v):
        if v not in options:
            raise ValueError(f"must be one of {', '.join(map(repr, options))}")
        return v
    return check


def string(v):
    if not isinstance(v, str) or not v:
        raise ValueError("must be a non-empty string")
    return v


def boolean(v):
    if not isinstance(v, bool):
        raise ValueError("must be true or false")
    return v


def one_of_ints(*options):
    def check(v):
        if isinstance(v, bool) or not isinstance(v, int) or v not in options:
            raise ValueError(f"must be one of {', '.join(map(str, options))}")
        return v
    return check


def auto_or_point(v):
    if v == "auto":
        return None
    return vector(3, real())(v)


SCHEMA: dict[str, dict[str, Callable[[Any], Any]]] = {
    "task_robot": {
        "shoulder_height_m": real(ge=0.0),
        "upper_arm_m": real(gt=0.0),
        "forearm_m": real(gt=0.0),
        "pen_m": real(ge=0.0),
        "joint_limits_deg": vector(5, interval),
    },
    "stepper": {
        "steps_per_rev": vector(5, positive_int),
        "gear_ratio": vector(5, real(gt=0.0)),
    },
    "mobile_base": {
        "wheel_radius_m": real(gt=0.0),
        "half_track_m": real(gt=0.0),
        "wheel_gear_ratio": real(gt=0.0),
        "wheel_encoder_counts_per_motor_rev": positive_int,
        "screw_lead_m": real(gt=0.0),
        "screw_gear_ratio": real(gt=0.0),
        "screw_encoder_counts_per_motor_rev": positive_int,
        "screw_travel_m": interval,
    },
    "task": {
        "waypoints_m": vector(None, vector(3, real()), min_len=2),
        "spacing_m": real(gt=0.0),
        "pen_pitch_deg": real(gt=-90.0, lt=90.0),
        "start_x_m": real(),
        "start_y_m": real(),
        "start_heading_deg": real(),
        "start_z_m": real(),
        "plate_height_m": real(),
    },
    "distribution": {
        "cn_star": real(ge=1.0),
        "cn_measure": choice(tuple(CN_MEASURES)),
        "mode": choice(MODES),
        "recentre": choice(RECENTRE_STRATEGIES),
        "home_m": auto_or_point,
        "home_search_x_m": interval,
        "home_search_y_m": interval,
        "home_search_z_m": interval,
        "home_search_step_m": real(gt=0.0),
        "joint_limit_margin_deg": real(ge=0.0),
        "continuous_gain": real(gt=0.0, le=1.0),
        "compensation_step_m": real(ge=1e-4),
        "compensation_step_deg": real(ge=0.01),
    },
    "limits": {
        "base_speed_m_s": real(gt=0.0),
        "base_accel_m_s2": real(gt=0.0),
        "base_turn_rate_deg_s": real(gt=0.0),
        "base_turn_accel_deg_s2": real(gt=0.0),
        "screw_speed_m_s": real(gt=0.0),
        "screw_accel_m_s2": real(gt=0.0),
        "joint_speed_deg_s": vector(5, real(gt=0.0)),
        "joint_accel_deg_s2": vector(5, real(gt=0.0)),
        "pen_speed_m_s": real(gt=0.0),
        "pen_accel_m_s2": real(gt=0.0),
    },
    "controller": {
        "period_s": real(ge=0.001, le=0.1),
        "command_delay_periods": one_of_ints(0, 1, 2, 3),
        "feedforward": boolean,
        "gain_along_per_s": real(ge=0.0, le=50.0),
        "gain_lateral_per_m2": real(ge=0.0, le=10000.0),
        "gain_heading_per_s": real(ge=0.0, le=50.0),
        "gain_z_per_s": real(ge=0.0, le=50.0),
        "max_wheel_velocity_counts_s": bounded_int(1, 2**31 - 1),
        "max_screw_velocity_counts_s": bounded_int(1, 2**31 - 1),
        "correction": boolean,
        "arm_target": choice(ARM_TARGETS),
        "arm_lead_periods": real(ge=0.0, le=4.0),
        "encoder_bits": one_of_ints(16, 32),
    },
    "main_loop": {
        "sdo_timeout_s": real(gt=0.0, le=10.0),
        "sdo_retries": bounded_int(0, 10),
        "boot_timeout_s": real(gt=0.0, le=60.0),
        "heartbeat_timeout_s": real(gt=0.0, le=60.0),
        "command_timeout_ms": bounded_int(0, 65535),
        "tpdo_timeout_periods": real(gt=0.0, lt=1.0),
        "wheel_gains": vector(3, bounded_int(0, 32767)),
        "screw_gains": vector(3, bounded_int(0, 32767)),
        "arm_accel_steps_s2": bounded_int(100, 10_000_000),
        "arm_max_velocity_steps_s": bounded_int(1, 100_000),
        "arm_coordinated_velocity": boolean,
        "arm_velocity_tolerance": real(ge=0.0, lt=1.0),
        "arm_home_timeout_s": real(gt=0.0, le=3600.0),
        "settle_s": real(ge=0.0, le=60.0),
        "stop_periods": bounded_int(1, 100),
        "idle_poll": boolean,
    },
    "output": {
        "directory": string,
    },
}


def _read_toml_text(text: str, source: str) -> dict:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(source, "<file>", f"not valid TOML: {e}") from None


def default_toml_text() -> str:
    return resources.files("hostpc").joinpath("defaults.toml").read_text(encoding="utf-8")


def _merge(base: dict, layer: Mapping, source: str) -> None:
    for section, table in layer.items():
        if section not in SCHEMA:
            raise ConfigError(section, table, f"unknown section in {source} "
                              f"(known: {', '.join(SCHEMA)})")
        if not isinstance(table, Mapping):
            raise ConfigError(section, table, f"must be a table in {source}")
        for key, value in table.items():
            if key not in SCHEMA[section]:
                raise ConfigError(f"{section}.{key}", value,
                                  f"unknown key in {source} (known in [{section}]: "
                                  f"{', '.join(SCHEMA[section])})")
            base.setdefault(section, {})[key] = value


def parse_override(text: str) -> tuple[str, Any]:
    """``section.key=value`` with a TOML value (bare words are taken as strings)."""
    if "=" not in text:
        raise ConfigError(text, text, "an override must look like section.key=value")
    key, raw = (s.strip() for s in text.split("=", 1))
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key, value


def _section(name: str):
    """Turn a ValueError from a library constructor into a ConfigError naming the section."""
    def wrap(method):
        def built(self):
            try:
                return method(self)
            except ValueError as e:
                raise ConfigError(f"[{name}]", dict(self.values[name]), str(e)) from None
        built.__name__, built.__doc__ = method.__name__, method.__doc__
        return built
    return wrap


@dataclass(frozen=True)
class Config:
    """Validated configuration: ``values[section][key]`` in the units named by the key."""

    values: Mapping[str, Mapping[str, Any]]

    def __getitem__(self, dotted: str) -> Any:
        section, key = dotted.split(".", 1)
        return self.values[section][key]

    # -- builders ---------------------------------------------------------------------------

    @_section("task_robot")
    def robot(self) -> TaskRobot:
        t = self.values["task_robot"]
        limits = tuple((math.radians(lo), math.radians(hi)) for lo, hi in t["joint_limits_deg"])
        return TaskRobot(t["shoulder_height_m"], t["upper_arm_m"], t["forearm_m"], t["pen_m"],
                         limits)

    @_section("stepper")
    def stepper(self) -> StepperDrive:
        s = self.values["stepper"]
        return StepperDrive(s["steps_per_rev"], s["gear_ratio"])

    @_section("mobile_base")
    def base(self) -> MobileBase:
        return MobileBase(**self.values["mobile_base"])

    @_section("task")
    def path(self) -> Path:
        t = self.values["task"]
        return polyline_path(t["waypoints_m"], t["spacing_m"])

    @_section("task")
    def start_pose(self) -> BasePose:
        t = self.values["task"]
        return BasePose(t["start_x_m"], t["start_y_m"], math.radians(t["start_heading_deg"]),
                        t["start_z_m"])

    @_section("distribution")
    def distribution(self) -> DistributionSettings:
        d = self.values["distribution"]
        return DistributionSettings(
            cn_star=d["cn_star"],
            cn_measure=d["cn_measure"],
            mode=d["mode"],
            recentre=d["recentre"],
            home_m=d["home_m"],
            home_search=HomeSearch(d["home_search_x_m"], d["home_search_y_m"],
                                   d["home_search_z_m"], d["home_search_step_m"]),
            pitch_rad=math.radians(self.values["task"]["pen_pitch_deg"]),
            joint_limit_margin_rad=math.radians(d["joint_limit_margin_deg"]),
            continuous_gain=d["continuous_gain"],
            compensation_step_m=d["compensation_step_m"],
            compensation_step_rad=math.radians(d["compensation_step_deg"]),
        )

    @_section("limits")
    def limits(self) -> MotionLimits:
        m = self.values["limits"]
        return MotionLimits(
            base_speed_m_s=m["base_speed_m_s"],
            base_accel_m_s2=m["base_accel_m_s2"],
            base_turn_rate_rad_s=math.radians(m["base_turn_rate_deg_s"]),
            base_turn_accel_rad_s2=math.radians(m["base_turn_accel_deg_s2"]),
            screw_speed_m_s=m["screw_speed_m_s"],
            screw_accel_m_s2=m["screw_accel_m_s2"],
            joint_speed_rad_s=tuple(math.radians(v) for v in m["joint_speed_deg_s"]),
            joint_accel_rad_s2=tuple(math.radians(v) for v in m["joint_accel_deg_s2"]),
            pen_speed_m_s=m["pen_speed_m_s"],
            pen_accel_m_s2=m["pen_accel_m_s2"],
        )


    @_section("controller")
    def controller(self) -> ControllerSettings:
        return ControllerSettings(**self.values["controller"])

    @_section("main_loop")
    def main_loop(self):
        """The bus side of the main controller (:class:`hostpc.controller.LoopSettings`)."""
        from .controller import LoopSettings

        return LoopSettings(**self.values["main_loop"])


def _cross_checks(values: dict) -> None:
    """Checks that involve several keys; each names the key to change."""
    d, t = values["distribution"], values["task_robot"]
    margin = d["joint_limit_margin_deg"]
    for lo, hi in t["joint_limits_deg"]:
        if 2 * margin >= hi - lo:
            raise ConfigError("distribution.joint_limit_margin_deg", margin,
                              f"leaves no range of the joint limited to [{lo}, {hi}] deg")
    step = d["home_search_step_m"]
    cells = 1
    for k in ("home_search_x_m", "home_search_y_m", "home_search_z_m"):
        lo, hi = d[k]
        cells *= int((hi - lo) / step) + 1
    if cells > MAX_HOME_SEARCH_CELLS:
        raise ConfigError("distribution.home_search_step_m", step,
                          f"gives {cells} grid cells (at most {MAX_HOME_SEARCH_CELLS})")
    wp = values["task"]["waypoints_m"]
    if all(a == b for a, b in zip(wp[:-1], wp[1:], strict=True)):
        raise ConfigError("task.waypoints_m", [list(p) for p in wp], "the path has no length")
    spacing = values["task"]["spacing_m"]
    n_points = 1 + sum(math.ceil(math.dist(a, b) / spacing - 1e-9)
                       for a, b in zip(wp[:-1], wp[1:], strict=True))
    if n_points > MAX_PATH_POINTS:
        raise ConfigError("task.spacing_m", spacing,
                          f"gives {n_points} path points (at most {MAX_PATH_POINTS})")


def load_config(path: str | FsPath | None = None,
                overrides: Mapping[str, Any] | None = None) -> Config:
    """Defaults, then the TOML file at ``path``, then ``{"section.key": value}`` overrides."""
    raw: dict = {}
    _merge(raw, _read_toml_text(default_toml_text(), "defaults.toml"), "defaults.toml")
    if path is not None:
        try:
            text = FsPath(path).read_text(encoding="utf-8")
        except OSError as e:
            raise ConfigError("<config file>", str(path),
                              f"cannot be read ({e.strerror})") from None
        _merge(raw, _read_toml_text(text, str(path)), str(path))
    for dotted, value in (overrides or {}).items():
        if "." not in dotted:
            raise ConfigError(dotted, value, "an override key must be section.key")
        section, key = dotted.split(".", 1)
        _merge(raw, {section: {key: value}}, "overrides")
    values: dict[str, dict[str, Any]] = {}
    for section, keys in SCHEMA.items():
        values[section] = {}
        for key, check in keys.items():
            if key not in raw.get(section, {}):
                raise ConfigError(f"{section}.{key}", None, "missing (and no default)")
            value = raw[section][key]
            try:
                values[section][key] = check(value)
            except ValueError as e:
                raise ConfigError(f"{section}.{key}", value, str(e)) from None
    _cross_checks(values)
    return Config(values)
