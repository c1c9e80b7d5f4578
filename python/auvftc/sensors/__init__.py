"""Sensing: navigation sensor kits, their presets, and sensor faults.

A scenario's ``sensors`` is ``"perfect"`` (the paper's: the loop reads the true state, plus
``eta_noise_std`` on eta) or a kit: an AHRS, rate gyros, a DVL, a depth sensor, a USBL and a GNSS
receiver, each with its rate (Hz), latency (s), noise (1 sigma, SI units), biases and validity
range, fused by the core's navigation filter into the estimate every later stage reads (eta_hat,
nu_hat). Presets (``Sensors.preset("odin")``, ``"bluerov2_heavy"``, ``"rexrov"``) are TOML files
in ``auvftc/sensors/kits``; ``docs/sensors.md`` gives every number with its source.

Sensor faults (``scenario.with_sensor_fault("dvl", Dropout(onset=30, duration=60))``) act on a
named sensor from an onset: ``Dropout`` (no output; for the DVL also lost bottom lock),
``Frozen`` (the last value repeated), ``Bias`` (a step plus drift on one channel), ``Outliers``
(a burst of outliers).
"""

from __future__ import annotations

import copy
import dataclasses
import math
import numbers
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple, Union

from .. import _core, _toml
from ..faults import did_you_mean

#: The sensors of a kit, in the order of the ``sensor_health`` columns.
SENSORS = ("ahrs", "gyro", "dvl", "depth", "usbl", "gnss")
#: Output channels of each sensor (a ``Bias`` names one of them).
CHANNELS = {"ahrs": ("roll", "pitch", "heading"), "gyro": ("p", "q", "r"),
            "dvl": ("u", "v", "w"), "depth": ("z",), "usbl": ("x", "y", "z"),
            "gnss": ("x", "y")}
#: Fields of every sensor table (SI units; see the core's ``sensing::sensors``).
FIELDS = {
    "ahrs": ("rate", "latency", "roll_pitch_std", "heading_std", "roll_pitch_bias",
             "heading_bias", "bias_walk"),
    "gyro": ("rate", "latency", "std", "bias", "bias_walk"),
    "dvl": ("rate", "latency", "std_fixed", "std_proportional", "max_velocity",
            "min_altitude", "max_altitude", "dropout_probability"),
    "depth": ("rate", "latency", "std", "resolution"),
    "usbl": ("rate", "latency", "std_fixed", "std_slant", "outlier_probability",
             "outlier_std", "transceiver"),
    "gnss": ("rate", "latency", "std", "max_depth"),
}
#: The noise figures ``Sensors.scaled`` multiplies (white noise, biases, walks, outliers).
NOISE_FIELDS = {
    "ahrs": ("roll_pitch_std", "heading_std", "roll_pitch_bias", "heading_bias", "bias_walk"),
    "gyro": ("std", "bias", "bias_walk"),
    "dvl": ("std_fixed", "std_proportional"),
    "depth": ("std",),
    "usbl": ("std_fixed", "std_slant"),
    "gnss": ("std",),
}
#: The navigation filter's settings (``Sensors(navigation={...})``; docs/sensors.md).
NAVIGATION_FIELDS = ("prediction", "jerk_noise", "accel_noise", "ang_accel_noise",
                     "model_error_time", "output_smoothing",
                     "delay_horizon", "gate", "init_position_std", "init_attitude_std",
                     "init_velocity_std",
                     "cusum_drift", "cusum_threshold", "readmit_after", "silence")

KITS_DIR = Path(__file__).parent / "kits"


class SensorWarning(UserWarning):
    """A sensor setting is legal but leaves a sensor silent (a DVL that never locks)."""


def warn_sensing(scenario: Any, stacklevel: int = 3) -> None:
    """Emit the core's warnings about `scenario`'s sensors as SensorWarning."""
    import warnings

    if not scenario.sensors.is_kit:
        return
    for msg in _core.sensing_warnings(scenario.to_json()):
        warnings.warn(f"{scenario.name}: {msg}", SensorWarning, stacklevel=stacklevel)


def kit_names() -> List[str]:
    """The preset kits (``Sensors.preset(name)``)."""
    return sorted(p.stem for p in KITS_DIR.glob("*.toml"))


def _check_table(path: str, name: str, table: Any) -> Dict[str, Any]:
    if table is None:
        return {}
    if not isinstance(table, dict):
        raise _core.ParameterError(
            f"invalid parameter `{path}` = {table!r}: expected a table with some of "
            f"{list(FIELDS[name])}")
    unknown = [k for k in table if k not in FIELDS[name]]
    if unknown:
        raise _core.ScenarioError(
            f"could not read scenario: unknown field `{path}.{unknown[0]}`; expected some of "
            f"{list(FIELDS[name])}{did_you_mean(unknown[0], FIELDS[name])}")
    for k, v in table.items():
        vals = v if k == "transceiver" else [v]
        if k == "transceiver" and (not isinstance(v, (list, tuple)) or len(v) != 3):
            raise _core.ParameterError(
                f"invalid parameter `{path}.transceiver` = {v!r}: expected [x, y, z] (m, NED)")
        for x in vals:
            if isinstance(x, bool) or not isinstance(x, numbers.Real) or not math.isfinite(x):
                raise _core.ParameterError(
                    f"invalid parameter `{path}.{k}` = {x!r}: expected a finite number")
    return {k: (list(v) if k == "transceiver" else float(v)) for k, v in table.items()}


@dataclass(frozen=True, eq=True)
class Sensors:
    """How a scenario senses its vehicle: ``Sensors.perfect()`` or a kit.

    kind: "perfect" or "kit"; name, source: the kit's name and where its figures come from;
    ahrs, gyro, dvl, depth, usbl, gnss: each sensor's table (absent or ``rate = 0``: not in
    the kit; fields in ``auvftc.sensors.FIELDS``); seafloor_depth: NED depth of a flat
    seafloor (m; the DVL's altitude is seafloor_depth - z); navigation: the filter's
    settings (``auvftc.sensors.NAVIGATION_FIELDS``).
    """

    kind: str = "kit"
    name: str = ""
    source: str = ""
    ahrs: Optional[Dict[str, Any]] = None
    gyro: Optional[Dict[str, Any]] = None
    dvl: Optional[Dict[str, Any]] = None
    depth: Optional[Dict[str, Any]] = None
    usbl: Optional[Dict[str, Any]] = None
    gnss: Optional[Dict[str, Any]] = None
    seafloor_depth: float = 20.0
    navigation: Dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.kind not in ("perfect", "kit"):
            raise _core.ParameterError(
                f"invalid parameter `sensors.kind` = {self.kind!r}: expected 'perfect' or 'kit'")
        for s in SENSORS:
            t = getattr(self, s)
            if t is not None:
                object.__setattr__(self, s, _check_table(f"sensors.{s}", s, t))
        if not isinstance(self.navigation, dict):
            raise _core.ParameterError(
                f"invalid parameter `sensors.navigation` = {self.navigation!r}: expected a "
                f"table with some of {list(NAVIGATION_FIELDS)}")
        unknown = [k for k in self.navigation if k not in NAVIGATION_FIELDS]
        if unknown:
            raise _core.ScenarioError(
                f"could not read scenario: unknown field `sensors.navigation.{unknown[0]}`; "
                f"expected some of {list(NAVIGATION_FIELDS)}"
                f"{did_you_mean(unknown[0], NAVIGATION_FIELDS)}")
        sd = self.seafloor_depth
        if isinstance(sd, bool) or not isinstance(sd, numbers.Real) or not math.isfinite(sd):
            raise _core.ParameterError(
                f"invalid parameter `sensors.seafloor_depth` = {sd!r}: expected a finite NED "
                "depth (m)")

    __hash__ = None  # type: ignore[assignment]  # holds tables

    @classmethod
    def perfect(cls) -> Sensors:
        """The true state (the paper's)."""
        return cls(kind="perfect")

    @classmethod
    def preset(cls, name: str) -> Sensors:
        """A preset kit by name (``kit_names()``: odin, bluerov2_heavy, rexrov)."""
        names = kit_names()
        if name not in names:
            raise _core.ParameterError(
                f"invalid parameter `sensors` = {name!r}: expected 'perfect' or a kit in "
                f"{names}{did_you_mean(name, names)}")
        return cls.from_toml(KITS_DIR / f"{name}.toml")

    @classmethod
    def from_toml(cls, path: Union[str, Path]) -> Sensors:
        """A kit from a TOML file (the format of the presets)."""
        return cls.from_dict(_toml.loads(Path(path).read_text(encoding="utf-8")))

    @classmethod
    def from_dict(cls, d: Dict[str, Any]) -> Sensors:
        """From the dict form (``to_dict``, a TOML ``[sensors]`` table). A key ``preset``
        names a kit to start from; the other keys override it (tables are merged)."""
        if not isinstance(d, dict):
            raise _core.ScenarioError(
                f"could not read scenario: `sensors` = {d!r}: expected 'perfect', a kit name "
                "or a table")
        d = dict(d)
        base = d.pop("preset", None)
        if base is not None:
            return cls.preset(str(base)).updated(**d)
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = [k for k in d if k not in known]
        if unknown:
            raise _core.ScenarioError(
                f"could not read scenario: unknown field `sensors.{unknown[0]}`; expected "
                f"some of {sorted(known | {'preset'})}{did_you_mean(unknown[0], sorted(known))}")
        return cls(**d)

    def updated(self, **changes: Any) -> Sensors:
        """A copy with `changes`; a sensor table given as a dict is merged into the kit's
        (``kit.updated(dvl={"rate": 4.0})``), None removes the sensor."""
        known = {f.name for f in dataclasses.fields(self)}
        kw: Dict[str, Any] = {}
        for k, v in changes.items():
            if k not in known:
                raise _core.ScenarioError(
                    f"unknown field `sensors.{k}`; expected some of {sorted(known)}"
                    f"{did_you_mean(k, sorted(known))}")
            old = getattr(self, k)
            if isinstance(v, dict) and isinstance(old, dict):
                merged = copy.deepcopy(old)
                merged.update(v)
                v = merged
            kw[k] = v
        if self.kind == "perfect" and any(k in SENSORS for k in kw):
            kw.setdefault("kind", "kit")
        return dataclasses.replace(self, **kw)

    def scaled(self, noise: float) -> Sensors:
        """A copy whose every noise figure (white noise, biases, bias walks; not rates,
        latencies, ranges or outlier settings) is multiplied by `noise` (>= 0): the noise sweep
        of docs/sensors.md."""
        if isinstance(noise, bool) or not isinstance(noise, numbers.Real) or not (
                math.isfinite(noise) and noise >= 0):
            raise _core.ParameterError(
                f"invalid parameter `noise` = {noise!r}: expected a factor >= 0")
        kw = {}
        for s in SENSORS:
            t = getattr(self, s)
            if t:
                kw[s] = {k: (v * noise if k in NOISE_FIELDS[s] else v) for k, v in t.items()}
        return dataclasses.replace(self, **kw)

    @property
    def is_kit(self) -> bool:
        return self.kind == "kit"

    def to_dict(self) -> Dict[str, Any]:
        """The core's form."""
        if self.kind == "perfect":
            return {"kind": "perfect"}
        d: Dict[str, Any] = {"kind": "kit", "name": self.name, "source": self.source,
                             "seafloor_depth": float(self.seafloor_depth)}
        for s in SENSORS:
            t = getattr(self, s)
            if t:
                # a sensor table in the core has every field; absent ones are 0
                full = {k: 0.0 for k in FIELDS[s] if k != "transceiver"}
                full.update(t)
                d[s] = full
        if self.navigation:
            d["navigation"] = dict(self.navigation)
        return d

    def __repr__(self) -> str:
        if self.kind == "perfect":
            return "Sensors.perfect()"
        present = [s for s in SENSORS if getattr(self, s) and getattr(self, s).get("rate", 0) > 0]
        return f"Sensors({self.name or 'kit'!r}: {', '.join(present)})"


def as_sensors(value: Any, path: str = "sensors") -> Sensors:
    """A Sensors from a Sensors, "perfect", a kit name, or a table."""
    if isinstance(value, Sensors):
        return value
    if isinstance(value, str):
        if value == "perfect":
            return Sensors.perfect()
        return Sensors.preset(value)
    if isinstance(value, dict):
        d = dict(value)
        kind = d.pop("kind", None)
        if kind == "perfect" and not d:
            return Sensors.perfect()
        if kind not in (None, "kit", "perfect"):
            raise _core.ParameterError(
                f"invalid parameter `{path}.kind` = {kind!r}: expected 'perfect' or 'kit'")
        if "preset" not in d:
            d["kind"] = "kit"
        return Sensors.from_dict(d)
    raise _core.ParameterError(
        f"invalid parameter `{path}` = {value!r}: expected 'perfect', a kit name in "
        f"{kit_names()}, a table or an auvftc.Sensors")


# ----------------------------------------------------------------------------------------------
# Sensor faults


@dataclass(frozen=True)
class SensorFaultProfile:
    """A sensor fault: from `onset` (s) for `duration` (s; infinite: to the end)."""

    onset: float
    duration: float = math.inf
    KIND = ""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name == "channel":
                continue  # checked against the sensor's channels by sensor_fault()
            if isinstance(v, bool) or not isinstance(v, numbers.Real) or math.isnan(v):
                raise _core.ParameterError(
                    f"invalid parameter `{type(self).__name__}.{f.name}` = {v!r}: expected a "
                    "number")
        if not (math.isfinite(self.onset) and self.onset >= 0):
            raise _core.ParameterError(
                f"invalid parameter `{type(self).__name__}.onset` = {self.onset!r}: expected a "
                "time >= 0 (s)")
        if not self.duration > 0:
            raise _core.ParameterError(
                f"invalid parameter `{type(self).__name__}.duration` = {self.duration!r}: "
                "expected a duration > 0 (s)")

    def to_dict(self, sensor: str) -> Dict[str, Any]:
        d: Dict[str, Any] = {"sensor": sensor, "kind": self.KIND, "onset": float(self.onset)}
        if math.isfinite(self.duration):
            d["duration"] = float(self.duration)
        for f in dataclasses.fields(self):
            if f.name not in ("onset", "duration"):
                d[f.name] = getattr(self, f.name)
        return d

    def describe(self) -> str:
        end = "" if math.isinf(self.duration) else f" for {self.duration:g} s"
        return f"{self.KIND} from {self.onset:g} s{end}"


@dataclass(frozen=True)
class Dropout(SensorFaultProfile):
    """No output (a DVL's lost bottom lock, a dead sensor: ``duration`` infinite)."""

    KIND = "dropout"


@dataclass(frozen=True)
class Frozen(SensorFaultProfile):
    """The output stays at its last value before the onset."""

    KIND = "frozen"


@dataclass(frozen=True)
class Bias(SensorFaultProfile):
    """`value` (SI units: m, rad, m/s) added to channel `channel` (an index, or a name of
    ``auvftc.sensors.CHANNELS``), growing by `drift` per second."""

    value: float = 0.0
    channel: Union[int, str] = 0
    drift: float = 0.0
    KIND = "bias"


@dataclass(frozen=True)
class Outliers(SensorFaultProfile):
    """Each sample an outlier with `probability`, its error 1 sigma `std` per channel."""

    probability: float = 0.5
    std: float = 1.0
    KIND = "outliers"


_FAULTS = {c.KIND: c for c in (Dropout, Frozen, Bias, Outliers)}


def sensor_fault(sensor: str, profile: Any, path: str = "sensor_faults[i]") -> Dict[str, Any]:
    """The core's form of `profile` (a profile or its table) on `sensor`."""
    if sensor not in SENSORS:
        raise _core.ParameterError(
            f"invalid parameter `{path}.sensor` = {sensor!r}: expected one of {list(SENSORS)}"
            f"{did_you_mean(str(sensor), SENSORS)}")
    if isinstance(profile, dict):
        d = dict(profile)
        kind = d.pop("kind", None)
        d.pop("sensor", None)
        if kind not in _FAULTS:
            raise _core.ParameterError(
                f"invalid parameter `{path}.kind` = {kind!r}: expected one of {list(_FAULTS)}"
                f"{did_you_mean(str(kind), list(_FAULTS))}")
        cls = _FAULTS[kind]
        names = [f.name for f in dataclasses.fields(cls)]
        unknown = [k for k in d if k not in names]
        if unknown:
            raise _core.ScenarioError(
                f"could not read scenario: unknown field `{path}.{unknown[0]}` for a {kind} "
                f"fault; expected some of {names}{did_you_mean(unknown[0], names)}")
        profile = cls(**d)
    if not isinstance(profile, SensorFaultProfile):
        raise _core.ParameterError(
            f"invalid parameter `{path}` = {profile!r}: expected a sensor fault profile "
            f"({', '.join(c.__name__ for c in _FAULTS.values())}) or its table")
    if isinstance(profile, Bias):
        ch = profile.channel
        names = CHANNELS[sensor]
        if isinstance(ch, str):
            if ch not in names:
                raise _core.ParameterError(
                    f"invalid parameter `{path}.channel` = {ch!r}: expected a channel of the "
                    f"{sensor}: {list(names)}{did_you_mean(ch, names)}")
            profile = dataclasses.replace(profile, channel=names.index(ch))
        elif isinstance(ch, bool) or not isinstance(ch, numbers.Integral) \
                or not 0 <= ch < len(names):
            raise _core.ParameterError(
                f"invalid parameter `{path}.channel` = {ch!r}: expected an index in "
                f"0..{len(names) - 1} or a name in {list(names)}")
    return profile.to_dict(sensor)


def fault_profile_from(d: Dict[str, Any]) -> Tuple[str, SensorFaultProfile]:
    """(sensor, profile) of the core's form."""
    d = dict(d)
    sensor = d.pop("sensor")
    cls = _FAULTS[d.pop("kind")]
    return sensor, cls(**d)
