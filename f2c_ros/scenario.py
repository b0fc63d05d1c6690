"""The ROS scenario contract (``config/bipedal_ros.yaml``, ``config/sumo_ros.yaml``, ``config/metaworld_ros.yaml``)
as typed, validated dataclasses.

:func:`load_scenario` reads the YAML once; every node takes its block (``sim``, ``belief``, one entry of
``sensors``) and the shared ones (``views``, ``tick_hz``, ``action``, ``topics``) from the returned
:class:`Scenario`. The action (:class:`ActionSpec`) joins the ``action:`` block (the joint names of the action
message) with the views YAML's action (``action_dim``, ``action_nvec``: continuous or multi-discrete).
Paths (``views``, ``model``, ``policy``) are resolved relative to the YAML file. Unknown fields, views
without a sensor entry (or sensors without a view), unsupported message types and malformed values fail
with a :class:`ScenarioError` that names the file and the field.

Per-sensor defaults (the YAML's comment): ``rate_hz`` = ``tick_hz``, ``noise_std`` 0, ``dropout`` 0,
``latency_s`` 0, ``qos`` ``sensor_data``.

QoS names (:data:`QOS_NAMES`, validated here): ``sensor_data`` (best effort, keep last 5) and ``reliable``
(reliable, volatile, keep last 100). The contract's non-sensor topics (observation, the image views' ground-truth
frames ``topics.camera/<view>``, action, reward, episode, belief, skipped) use ``reliable``; the episode topic is
additionally transient-local so a late-joining node learns the current episode. The rclpy profiles of these
names are :mod:`f2c_ros.wire.qos`'s (this module is plain data: no rclpy object is made here).

Node helpers: :func:`declare` declares a ROS parameter whose default comes from the scenario (so any field
can be overridden with ``--ros-args -p name:=value``). Signal handling and the executor are the node runtime's
(:mod:`f2c_ros.runtime`).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import yaml

from f2c_core.actions import ActionEncoding
from f2c_core.config_files import config_path
from f2c_core.errors import UserError
from f2c_core.views import ViewSpec, ViewSpecError, load_views_file
from f2c_ros.wire.codecs import check_spec, default_field
from f2c_ros.wire.message_types import (
    ACTION_NAMES,  # the names when the scenario has no ``action:`` block
    AdapterError,
)

__all__ = [
    "ACTION_NAMES",
    "DEFAULT_SCENARIO",
    "DEFAULT_SIM_MODULE",
    "QOS_NAMES",
    "SCENARIO_DOC",
    "ActionSpec",
    "BeliefSpec",
    "Scenario",
    "ScenarioError",
    "SensorSpec",
    "SimSpec",
    "Topics",
    "declare",
    "declare_scenario_parameters",
    "load_scenario",
    "parameter_help",
    "stamp_ns_of_tick",
]

DEFAULT_SCENARIO = config_path("bipedal_ros.yaml")
"""The repository's BipedalWalker ROS scenario."""

QOS_NAMES = ("sensor_data", "reliable")
SIM_MODES = ("lockstep", "free")
DEFAULT_SIM_MODULE = "sim_bridges.sim_node"
"""The simulator node ``f2c launch`` starts when ``sim.module`` is not set: any gymnasium id of the views YAML."""
_MODULE_NAME = re.compile(r"[A-Za-z_]\w*(\.[A-Za-z_]\w*)*\Z")


class ScenarioError(UserError, ValueError):
    """The scenario YAML is malformed (the message names the file and the field)."""


# ---------------------------------------------------------------------------------------------- blocks
@dataclass(frozen=True)
class SimSpec:
    """The ``sim:`` block: how the simulator node runs (see the YAML for the meaning of each field)."""

    mode: str = "lockstep"
    real_time_factor: float = 1.0
    action_timeout_s: float = 0.5
    seed: int = 0
    episodes: int = 0
    max_episode_steps: int = 1600
    module: str = DEFAULT_SIM_MODULE
    """The simulator node's Python module (``python -m MODULE``), which ``f2c launch`` starts."""
    env_id: str = "BipedalWalker-v3"  # from the views YAML's ``env`` (not a field of the ``sim:`` block)
    action_dim: int = 4  # from the views YAML's ``action_dim``

    def check(self, where: str) -> None:
        """Raise :class:`ScenarioError` for out-of-range values."""
        if self.mode not in SIM_MODES:
            raise ScenarioError(f"{where}: sim.mode must be one of {SIM_MODES}, got {self.mode!r}")
        _positive(where, "sim.real_time_factor", self.real_time_factor)
        _positive(where, "sim.action_timeout_s", self.action_timeout_s)
        if self.episodes < 0:
            raise ScenarioError(f"{where}: sim.episodes must be >= 0 (0 = forever), got {self.episodes}")
        if self.max_episode_steps <= 0:
            raise ScenarioError(f"{where}: sim.max_episode_steps must be > 0, got {self.max_episode_steps}")
        if not _MODULE_NAME.match(self.module):
            raise ScenarioError(f"{where}: sim.module must be a Python module name (e.g. {DEFAULT_SIM_MODULE}), "
                                f"got {self.module!r}")


@dataclass(frozen=True)
class ActionSpec:
    """The action on the wire (``sensor_msgs/JointState`` on the action topic, stamped with the tick it answers):
    ``name`` = :attr:`names`, ``effort`` = one float per name. A continuous action's floats are the commands; a
    multi-discrete action's are the category indices (0, 1, ... as floats: exact), which the simulator and the
    belief node check (:meth:`f2c_core.actions.ActionEncoding.check`: integers in ``[0, nvec)``) and the belief
    node feeds the model as one-hots.

    Attributes:
        names: The ``action.names`` of the scenario YAML (default :data:`ACTION_NAMES`).
        nvec: Categories per component (the views YAML's ``action_nvec``); None = a continuous action.
        dim: The model's a_{t-1} size (the views YAML's ``action_dim``: ``sum(nvec)`` one-hots, or the floats).
    """

    names: tuple[str, ...] = ACTION_NAMES
    nvec: tuple[int, ...] | None = None
    dim: int = len(ACTION_NAMES)

    @property
    def size(self) -> int:
        """Number of values of the action message."""
        return len(self.names)

    @property
    def discrete(self) -> bool:
        """A multi-discrete action."""
        return self.nvec is not None

    def encoding(self, clip: float | None = None) -> ActionEncoding:
        """The :class:`~f2c_core.actions.ActionEncoding` of a_{t-1}: one-hots of a multi-discrete action, or the
        floats of a continuous one, clipped to ``[-clip, clip]`` when ``clip`` is given (the simulator's box)."""
        if self.nvec is not None:
            return ActionEncoding(nvec=self.nvec)
        if clip is None:
            return ActionEncoding(self.dim)
        return ActionEncoding(self.dim, -float(clip), float(clip))

    def check(self, where: str) -> None:
        """Raise :class:`ScenarioError` unless there is one distinct, non-empty name per action component."""
        n = len(self.nvec) if self.nvec is not None else self.dim
        if len(self.names) != n:
            what = f"action_nvec {list(self.nvec)}" if self.nvec is not None else f"action_dim {self.dim}"
            raise ScenarioError(f"{where}: action.names has {len(self.names)} names {list(self.names)}, but the "
                                f"views YAML's {what} needs {n}")
        if not all(self.names) or len(set(self.names)) != len(self.names):
            raise ScenarioError(f"{where}: action.names must be distinct non-empty strings, got {list(self.names)}")


@dataclass(frozen=True)
class BeliefSpec:
    """The ``belief:`` block (read by the belief node)."""

    window_s: float = 0.03
    wait_s: float = 0.05
    max_future_s: float = 0.005
    diagnostics_hz: float = 1.0
    history_s: float = 0.0
    """Re-filtering: a message that arrives after its tick was fused, stamped at most this long before the last
    tick's window, is fused into its tick and the ticks since are filtered again (0 = rejected as late)."""
    gate_thresholds: Mapping[str, float] = field(default_factory=dict)
    """Consistency gating: view -> threshold on the statistic c_v of its posterior against the tick's prior
    (f2c_core/view_information.py); a present view above it is masked for that tick. Unlisted views: not gated."""
    gate_space: str = "observation"
    """What gating compares: ``latent`` (the view's posterior against the prior) or ``observation`` (the reading
    against its decoding from the prior mean, as a Kalman filter's innovation)."""
    fault_after_s: float = 1.0
    """A gated view inconsistent for this long (sim seconds) is reported faulty (diagnostics ERROR)."""
    frozen_after_s: Mapping[str, float] = field(default_factory=dict)
    """View -> seconds: a reading bit-identical for this long (sim time) is masked as inconsistent (a frozen
    driver); only for views whose real readings never repeat exactly."""
    view_information: bool = False
    """Publish each view's information (KL from the belief to the belief fused without it) every tick."""
    virtual_views: tuple[str, ...] = ()
    """Views whose decoded reconstruction is published on ``topics.virtual/<view>`` at ticks they are not fused."""


@dataclass(frozen=True)
class Topics:
    """The ``topics:`` block: the contract's shared topic names."""

    clock: str = "/clock"
    observation: str = "/f2c/sim/observation"
    episode: str = "/f2c/sim/episode"
    reward: str = "/f2c/sim/reward"
    belief: str = "/f2c/belief"
    action: str = "/f2c/action"
    diagnostics: str = "/diagnostics"
    skipped: str = "/f2c/sensors/skipped"
    virtual: str = "/f2c/virtual"
    """Prefix of the virtual sensors' topics (``belief.virtual_views``): view ``V``'s reconstruction on
    ``<virtual>/V``, in the type of V's sensor."""
    information: str = "/f2c/belief/information"
    """Per-view information of each tick (``belief.view_information``): f2c_msgs/ViewState, names = the views,
    data = nats each fused view added to the belief (0 for a view not fused)."""
    camera: str = "/f2c/sim/camera"
    """Prefix of the simulator's ground-truth image topics: image view ``V``'s frames (``sensor_msgs/Image``) are on
    :meth:`camera_topic` ``(V)`` = ``<camera>/V``, which that view's camera sensor reads (an image cannot travel in
    the flat observation)."""

    def virtual_topic(self, view: str) -> str:
        """The virtual sensor topic of view ``view``: ``<virtual>/<view>``."""
        return f"{self.virtual.rstrip('/')}/{view}"

    def camera_topic(self, view: str) -> str:
        """The simulator's ground-truth topic of image view ``view``: ``<camera>/<view>``."""
        return f"{self.camera.rstrip('/')}/{view}"


@dataclass(frozen=True)
class SensorSpec:
    """One entry of ``sensors:``: which topic and message type carry a view, and the sensor's imperfections.

    Attributes:
        view: The view this sensor publishes (name, kind, size/shape, indices into the observation).
        topic: Topic name.
        type: Message type, ``pkg/msg/Name`` (see :data:`f2c_ros.wire.codecs.SUPPORTED_TYPES`).
        field: Where the view's values live in the message (``position``, ``linear.xy``, ``data``, ...).
        names: JointState joint names, ViewState value names, or Float32MultiArray element labels
            (informational there).
        rate_hz: Publication rate in sim time (``tick_hz`` = every tick).
        noise_std: Standard deviation of additive Gaussian noise, raw units.
        dropout: Probability that a tick's message is not sent.
        latency_s: Sim-time delay before a message is sent (it keeps its original stamp).
        qos: ``sensor_data`` or ``reliable``.
    """

    view: ViewSpec
    topic: str
    type: str
    field: str = ""
    names: tuple[str, ...] = ()
    rate_hz: float = 50.0
    noise_std: float = 0.0
    dropout: float = 0.0
    latency_s: float = 0.0
    qos: str = "sensor_data"

    @property
    def name(self) -> str:
        """The view name."""
        return self.view.name

    def check(self, where: str) -> None:
        """Raise :class:`ScenarioError` for out-of-range values or a type/field the adapters cannot handle."""

        w = f"{where}: sensors.{self.name}"
        if not self.topic:
            raise ScenarioError(f"{w}: `topic` is required")
        _positive(w, "rate_hz", self.rate_hz)
        if not (self.noise_std >= 0 and math.isfinite(self.noise_std)):
            raise ScenarioError(f"{w}: noise_std must be >= 0, got {self.noise_std}")
        if not 0.0 <= self.dropout <= 1.0:
            raise ScenarioError(f"{w}: dropout must lie in [0, 1], got {self.dropout}")
        if not (self.latency_s >= 0 and math.isfinite(self.latency_s)):
            raise ScenarioError(f"{w}: latency_s must be >= 0, got {self.latency_s}")
        if self.qos not in QOS_NAMES:
            raise ScenarioError(f"{w}: qos must be one of {QOS_NAMES}, got {self.qos!r}")
        try:
            check_spec(self)
        except AdapterError as err:
            raise ScenarioError(f"{w}: {err}") from None


_SENSOR_FIELDS = ("topic", "type", "field", "names", "rate_hz", "noise_std", "dropout", "latency_s", "qos")
_TOP_FIELDS = ("scenario", "views", "model", "policy", "tick_hz", "action", "sim", "belief", "topics", "sensors")


@dataclass(frozen=True)
class Scenario:
    """A loaded ROS scenario (``config/bipedal_ros.yaml``).

    Attributes:
        name: The ``scenario:`` name.
        path: The YAML file (absolute).
        views_path: The views YAML (absolute).
        views: The view specs, in the model's order.
        model: MV-SSM checkpoint for the belief node (absolute; may not exist yet).
        policy: Latent policy for the policy node (absolute; may not exist yet).
        tick_hz: Simulator steps per second of sim time.
        sim, belief, topics: The blocks of the same names.
        sensors: View name -> :class:`SensorSpec`, in view order.
        action: The action message and the model's encoding of it (:class:`ActionSpec`).
    """

    name: str
    path: Path
    views_path: Path
    views: list[ViewSpec]
    model: Path | None
    policy: Path | None
    tick_hz: float
    sim: SimSpec
    belief: BeliefSpec
    topics: Topics
    sensors: dict[str, SensorSpec] = field(default_factory=dict)
    action: ActionSpec = field(default_factory=ActionSpec)

    @property
    def view_names(self) -> list[str]:
        """View names in order."""
        return [v.name for v in self.views]

    def view_index(self, name: str) -> int:
        """Position of view ``name`` (raises :class:`ScenarioError` listing the views if unknown)."""
        try:
            return self.view_names.index(name)
        except ValueError:
            raise ScenarioError(f"{self.path}: unknown view {name!r}; views: {self.view_names}") from None

    def sensor(self, name: str) -> SensorSpec:
        """The sensor spec of view ``name``."""
        self.view_index(name)
        return self.sensors[name]

    def stamp_ns(self, tick: int) -> int:
        """Sim time of ``tick`` in nanoseconds (``tick / tick_hz`` seconds, rounded to 1 ns)."""
        return stamp_ns_of_tick(tick, self.tick_hz)


def stamp_ns_of_tick(tick: int, tick_hz: float) -> int:
    """Sim time of ``tick`` at ``tick_hz``, in integer nanoseconds (exact for 50 Hz)."""
    return int(round(int(tick) * 1e9 / float(tick_hz)))


# ---------------------------------------------------------------------------------------------- loading
def _positive(where: str, name: str, value: float) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise ScenarioError(f"{where}: {name} must be a positive number, got {value!r}")


def _block(doc: Mapping[str, Any], key: str, cls: type, where: str) -> Any:
    raw = doc.get(key) or {}
    if not isinstance(raw, Mapping):
        raise ScenarioError(f"{where}: `{key}` must be a mapping, got {type(raw).__name__}")
    allowed = {f.name: f for f in fields(cls) if f.name not in ("env_id", "action_dim")}
    unknown = set(raw) - set(allowed)
    if unknown:
        raise ScenarioError(f"{where}: unknown field(s) in `{key}`: {sorted(unknown)}; known: {sorted(allowed)}")
    values: dict[str, Any] = {}
    for name, value in raw.items():
        default = allowed[name].default
        try:
            values[name] = _coerce(value, default)
        except (TypeError, ValueError):
            raise ScenarioError(f"{where}: {key}.{name} must be a {type(default).__name__}, got {value!r}") from None
    return cls(**values)


def _belief_views(belief: BeliefSpec, names: list[str], where: str) -> BeliefSpec:
    """Check the belief block's per-view settings against the views; thresholds as floats, views as a tuple."""
    thr = belief.gate_thresholds
    if not isinstance(thr, Mapping):
        raise ScenarioError(f"{where}: belief.gate_thresholds must be a mapping view -> threshold, got {thr!r}")
    out = {}
    for view, value in thr.items():
        if view not in names:
            raise ScenarioError(f"{where}: belief.gate_thresholds names an unknown view {view!r}; views: {names}")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
            raise ScenarioError(f"{where}: belief.gate_thresholds.{view} must be a number > 0, got {value!r}")
        out[view] = float(value)
    frozen = belief.frozen_after_s
    if not isinstance(frozen, Mapping):
        raise ScenarioError(f"{where}: belief.frozen_after_s must be a mapping view -> seconds, got {frozen!r}")
    for view, value in frozen.items():
        if view not in names:
            raise ScenarioError(f"{where}: belief.frozen_after_s names an unknown view {view!r}; views: {names}")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
            raise ScenarioError(f"{where}: belief.frozen_after_s.{view} must be a number > 0, got {value!r}")
    if belief.gate_space not in ("latent", "observation"):
        raise ScenarioError(f"{where}: belief.gate_space must be 'latent' or 'observation', got {belief.gate_space!r}")
    virtual = belief.virtual_views
    if isinstance(virtual, str) or not isinstance(virtual, (list, tuple)):
        raise ScenarioError(f"{where}: belief.virtual_views must be a list of view names, got {virtual!r}")
    unknown = [v for v in virtual if v not in names]
    if unknown:
        raise ScenarioError(f"{where}: belief.virtual_views names unknown view(s) {unknown}; views: {names}")
    return replace(belief, gate_thresholds=out, virtual_views=tuple(virtual),
                   frozen_after_s={k: float(v) for k, v in frozen.items()})


def _coerce(value: Any, default: Any) -> Any:
    """Convert a YAML value to the type of ``default`` (int <-> float where lossless, str as is)."""
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise TypeError(value)
        return value
    if isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or int(value) != value:
            raise TypeError(value)
        return int(value)
    if isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise TypeError(value)
        return float(value)
    if isinstance(default, str):
        if not isinstance(value, str):
            raise TypeError(value)
        return value
    return value


def _resolve(base: Path, value: Any, where: str, key: str) -> Path | None:
    if value is None:
        return None
    if not isinstance(value, str) or not value:
        raise ScenarioError(f"{where}: `{key}` must be a path string, got {value!r}")
    p = Path(value).expanduser()
    return (p if p.is_absolute() else base / p).resolve()


def _sensor(name: str, raw: Any, view: ViewSpec, tick_hz: float, where: str) -> SensorSpec:
    if not isinstance(raw, Mapping):
        raise ScenarioError(f"{where}: sensors.{name} must be a mapping, got {raw!r}")
    unknown = set(raw) - set(_SENSOR_FIELDS)
    if unknown:
        raise ScenarioError(f"{where}: unknown field(s) in sensors.{name}: {sorted(unknown)}; "
                            f"known: {list(_SENSOR_FIELDS)}")
    for key in ("topic", "type"):
        if not isinstance(raw.get(key), str) or not raw.get(key):
            raise ScenarioError(f"{where}: sensors.{name}.{key} is required (a string)")
    names = raw.get("names") or ()
    if isinstance(names, str) or not all(isinstance(n, str) for n in names):
        raise ScenarioError(f"{where}: sensors.{name}.names must be a list of strings, got {names!r}")
    kw: dict[str, Any] = {"rate_hz": tick_hz}
    defaults = {"rate_hz": 0.0, "noise_std": 0.0, "dropout": 0.0, "latency_s": 0.0, "qos": "", "field": ""}
    for key, default in defaults.items():
        if key in raw and raw[key] is not None:
            try:
                kw[key] = _coerce(raw[key], default)
            except (TypeError, ValueError):
                raise ScenarioError(f"{where}: sensors.{name}.{key} must be a {type(default).__name__}, "
                                    f"got {raw[key]!r}") from None
    if not kw.get("field"):

        kw["field"] = default_field(raw["type"], view)
    spec = SensorSpec(view=view, topic=raw["topic"], type=raw["type"], names=tuple(names), **kw)
    spec.check(where)
    return spec


def _action(doc: Mapping[str, Any], nvec: tuple[int, ...] | None, dim: int, where: str) -> ActionSpec:
    """The ``action:`` block (``names``) joined with the views YAML's action."""
    raw = doc.get("action") or {}
    if not isinstance(raw, Mapping):
        raise ScenarioError(f"{where}: `action` must be a mapping (names: [...]), got {type(raw).__name__}")
    unknown = set(raw) - {"names"}
    if unknown:
        raise ScenarioError(f"{where}: unknown field(s) in `action`: {sorted(unknown)}; known: ['names']")
    names = raw.get("names", ACTION_NAMES)
    if isinstance(names, str) or not isinstance(names, Sequence) or not all(isinstance(n, str) for n in names):
        raise ScenarioError(f"{where}: action.names must be a list of strings (quote numbers: \"1\"), got {names!r}")
    spec = ActionSpec(tuple(names), nvec, int(dim))
    spec.check(where)
    return spec


def load_scenario(path: str | Path = DEFAULT_SCENARIO) -> Scenario:
    """Read and validate a ROS scenario YAML (see the module docstring).

    Raises:
        ScenarioError: Anything malformed, naming the file and the field.
        FileNotFoundError: The YAML or its views YAML does not exist.
    """
    path = Path(path).expanduser().resolve()
    where = str(path)
    with open(path) as f:
        doc = yaml.safe_load(f)
    if not isinstance(doc, Mapping):
        raise ScenarioError(f"{where}: expected a mapping at the top level")
    unknown = set(doc) - set(_TOP_FIELDS)
    if unknown:
        raise ScenarioError(f"{where}: unknown top-level field(s) {sorted(unknown)}; known: {list(_TOP_FIELDS)}")
    base = path.parent
    if "views" not in doc:
        raise ScenarioError(f"{where}: `views` (the view spec YAML) is required")
    views_path = _resolve(base, doc["views"], where, "views")
    assert views_path is not None
    try:
        views_file = load_views_file(views_path)
    except ViewSpecError as err:
        raise ScenarioError(f"{where}: views {views_path}: {err}") from None
    views = views_file.views
    tick_hz = doc.get("tick_hz", 50.0)
    _positive(where, "tick_hz", tick_hz)
    tick_hz = float(tick_hz)

    sim = _block(doc, "sim", SimSpec, where)
    sim = SimSpec(**{**sim.__dict__, "env_id": views_file.env_id, "action_dim": views_file.action_dim})
    sim.check(where)
    action = _action(doc, views_file.action_nvec, views_file.action_dim, where)
    belief = _block(doc, "belief", BeliefSpec, where)
    _positive(where, "belief.window_s", belief.window_s)
    _positive(where, "belief.diagnostics_hz", belief.diagnostics_hz)
    for name in ("wait_s", "max_future_s", "fault_after_s", "history_s"):
        if not (math.isfinite(getattr(belief, name)) and getattr(belief, name) >= 0):
            raise ScenarioError(f"{where}: belief.{name} must be >= 0, got {getattr(belief, name)}")
    belief = _belief_views(belief, [v.name for v in views], where)
    topics = _block(doc, "topics", Topics, where)
    for f_ in fields(Topics):
        if not getattr(topics, f_.name):
            raise ScenarioError(f"{where}: topics.{f_.name} must be a non-empty topic name")

    raw_sensors = doc.get("sensors") or {}
    if not isinstance(raw_sensors, Mapping):
        raise ScenarioError(f"{where}: `sensors` must be a mapping view name -> sensor entry")
    names = [v.name for v in views]
    missing = [n for n in names if n not in raw_sensors]
    if missing:
        raise ScenarioError(f"{where}: view(s) {missing} have no entry in `sensors` (every view needs a sensor)")
    extra = [n for n in raw_sensors if n not in names]
    if extra:
        raise ScenarioError(f"{where}: sensors {extra} name no view of {views_path.name} (views: {names})")
    sensors = {v.name: _sensor(v.name, raw_sensors[v.name], v, tick_hz, where) for v in views}
    topic_names = [s.topic for s in sensors.values()]
    dup = sorted({t for t in topic_names if topic_names.count(t) > 1})
    if dup:
        raise ScenarioError(f"{where}: several sensors publish on {dup}")
    return Scenario(
        name=str(doc.get("scenario", path.stem)), path=path, views_path=views_path, views=views,
        model=_resolve(base, doc.get("model"), where, "model"),
        policy=_resolve(base, doc.get("policy"), where, "policy"),
        tick_hz=tick_hz, sim=sim, belief=belief, topics=topics, sensors=sensors, action=action,
    )


# ---------------------------------------------------------------------------------------------- node helpers
SCENARIO_DOC = ("scenario YAML (config/bipedal_ros.yaml, config/sumo_ros.yaml, config/metaworld_ros.yaml); the other "
                "parameters default to its values")
"""Description of every node's ``scenario`` parameter."""


def declare(node: Any, name: str, default: Any, description: str) -> Any:
    """Declare ROS parameter ``name`` with ``default`` and ``description``; return its value converted to
    the default's type (``-p rate_hz:=25`` gives 25.0 for a float parameter, not a type error).

    Raises:
        ScenarioError: The value given cannot be converted (names the parameter).
    """
    from rcl_interfaces.msg import ParameterDescriptor

    descriptor = ParameterDescriptor(description=description, dynamic_typing=True)
    value = node.declare_parameter(name, default, descriptor).value
    if value is None:
        return default
    try:
        if isinstance(default, bool):
            if isinstance(value, str):
                if value.lower() not in ("true", "false", "1", "0"):
                    raise ValueError(value)
                return value.lower() in ("true", "1")
            return bool(value)
        if isinstance(default, int):
            if isinstance(value, float) and int(value) != value:
                raise ValueError(value)
            return int(value)
        if isinstance(default, float):
            return float(value)
        if isinstance(default, str):
            return str(value)
    except (TypeError, ValueError):
        raise ScenarioError(f"parameter {name!r}: cannot use {value!r} as a {type(default).__name__}") from None
    return value



def declare_scenario_parameters(node: Any, parameter_table: Callable[[Scenario], list[tuple[str, Any, str]]],
                                default: str | Path = DEFAULT_SCENARIO) -> tuple[Scenario, dict[str, Any]]:
    """Declare the ``scenario`` parameter (``default`` when not given), load that scenario, then declare every
    other parameter of ``parameter_table(scenario)`` (defaults from the scenario); returns (scenario, {name: value})."""
    scen = load_scenario(declare(node, "scenario", str(default), SCENARIO_DOC))
    return scen, {name: declare(node, name, default, doc) for name, default, doc in parameter_table(scen)
                  if name != "scenario"}

def parameter_help(table: Iterable[tuple[str, Any, str]]) -> str:
    """Format ``(name, default, description)`` rows for ``--help``."""
    rows = list(table)
    width = max((len(n) for n, _, _ in rows), default=0)
    return "\n".join(f"  {n:<{width}}  {d}  (default: {v!r})" for n, v, d in rows)


