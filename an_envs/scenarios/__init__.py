"""Mission scenarios as TOML files: the paper's ship as package data (``SCENARIO_NAMES``).

``load_scenario(name_or_path)`` validates a file against the schema in ``docs/scenarios.md``
and returns a :class:`Scenario` whose ``env_kwargs`` go straight to ``gymnasium.make``. An unknown
key, a wrong type or an out-of-range value raises ``ScenarioError`` naming the key and the file.
"""

from __future__ import annotations

import inspect
import math
import re
from dataclasses import dataclass, field
from dataclasses import fields as dataclass_fields
from importlib import resources
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

from ..dynamics import VehicleParams
from ..envs.tasks import TASKS
from ..fields import PAPER_FIELD_NAMES, D1Plume, Profile, SumField
from ..sensors import SensorConfig
from ..wind import WindConfig

DATA = resources.files(__package__) / "data"
SCENARIO_NAMES = tuple(sorted(p.name[:-5] for p in DATA.iterdir() if p.name.endswith(".toml")))

TOP_KEYS = {"name", "task", "description", "duration", "dt", "seed", "field", "formation",
            "start", "speeds", "mission", "wind", "noise", "vehicle", "policy",
            "paper"}  # fmt: skip
PROFILE_KEYS = {f.name for f in dataclass_fields(Profile)}
PLUME_KEYS = {"p1", "p2", "p3", "p4", "x_p", "y_p"}


class ScenarioError(ValueError):
    """A scenario file that does not fit the schema."""


@dataclass(frozen=True)
class Scenario:
    """A validated mission: what to fly and for how long."""

    name: str
    task: str
    duration: float
    dt: float
    seed: int
    env_kwargs: dict
    description: str = ""
    source: str = ""
    paper: dict = field(default_factory=dict)
    #: The scripted policy's own options (``baselines.for_env``'s ``policy_kwargs``).
    policy: dict = field(default_factory=dict)

    @property
    def env_id(self) -> str:
        """The registered Gymnasium id."""
        return f"an_envs/{self.task}-v0"

    @property
    def max_episode_steps(self) -> int:
        """Control steps in ``duration``."""
        return max(1, round(self.duration / self.dt))


def _number(value, key, src, *, positive=False, minimum=None, integer=False) -> float:
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    if integer:
        ok = isinstance(value, int) and not isinstance(value, bool)
    if not ok or not math.isfinite(value):
        kind = "an integer" if integer else "a number"
        raise ScenarioError(f"{src}: {key} must be {kind}, got {value!r}")
    if positive and value <= 0:
        raise ScenarioError(f"{src}: {key} must be positive, got {value!r}")
    if minimum is not None and value < minimum:
        raise ScenarioError(f"{src}: {key} must be >= {minimum}, got {value!r}")
    return value


def _table(value, key, src) -> dict:
    if not isinstance(value, dict):
        raise ScenarioError(f"{src}: [{key}] must be a table, got {value!r}")
    return value


def _vector(value, key, src, size=3) -> tuple:
    if not isinstance(value, list) or len(value) != size:
        raise ScenarioError(f"{src}: {key} must be a list of {size} numbers, got {value!r}")
    return tuple(float(_number(v, key, src)) for v in value)


def _unknown(table: dict, known: set, where: str, src: str) -> None:
    extra = sorted(set(table) - known)
    if extra:
        raise ScenarioError(f"{src}: unknown key(s) {extra} in {where}; known: {sorted(known)}")


def _degrees(table: dict, where: str, src: str) -> dict:
    """``*_deg`` keys converted to radians under their plain names (checked under their own)."""
    out = {}
    for k, v in table.items():
        plain = k[:-4] if k.endswith("_deg") else k
        if plain in out:
            raise ScenarioError(f"{src}: [{where}] gives {plain!r} twice (as {plain} and {k})")
        out[plain] = math.radians(_number(v, f"{where}.{k}", src)) if plain != k else v
    return out


def _profile(value, key, src) -> Profile | float:
    if isinstance(value, int | float) and not isinstance(value, bool):
        return float(_number(value, key, src))  # finite: TOML reads 1e400 as inf
    if not isinstance(value, dict):
        raise ScenarioError(f"{src}: {key} must be a number or a profile table, got {value!r}")
    table = value
    _unknown(table, PROFILE_KEYS, key, src)
    try:
        return Profile(**{k: float(_number(v, f"{key}.{k}", src)) for k, v in table.items()})
    except ValueError as exc:
        raise ScenarioError(f"{src}: {key}: {exc}") from None


def _field(value, src):
    if isinstance(value, str):
        if value not in PAPER_FIELD_NAMES:
            raise ScenarioError(f"{src}: field {value!r} is not one of {list(PAPER_FIELD_NAMES)}")
        return value
    table = _table(value, "field", src)
    _unknown(table, {"plumes"}, "[field]", src)
    plumes = table.get("plumes")
    if not isinstance(plumes, list) or not plumes:
        raise ScenarioError(f"{src}: [field] needs a non-empty list 'plumes' of D1 plume tables")
    out = []
    for i, plume in enumerate(plumes):
        where = f"field.plumes[{i}]"
        plume = _table(plume, where, src)
        _unknown(plume, PLUME_KEYS, where, src)
        kwargs = {k: _profile(v, f"{where}.{k}", src) for k, v in plume.items() if k != "p4"}
        p4 = _number(plume.get("p4", D1Plume.p4), f"{where}.p4", src, positive=True)
        out.append(D1Plume(p4=float(p4), **kwargs))
    return SumField(tuple(out))


def _config_table(value, kind, key, src) -> dict:
    table = _table(value, key, src)
    known = {f.name for f in dataclass_fields(kind)}
    _unknown(table, known, f"[{key}]", src)
    out = {}
    defaults = kind()
    for k, v in table.items():
        if isinstance(v, list):
            size = getattr(defaults, k)
            if not isinstance(size, tuple):
                raise ScenarioError(f"{src}: {key}.{k} must be a number, got {v!r}")
            out[k] = _vector(v, f"{key}.{k}", src, size=len(size))
        elif isinstance(getattr(defaults, k), tuple):
            size = len(getattr(defaults, k))
            raise ScenarioError(f"{src}: {key}.{k} must be a list of {size} numbers, got {v!r}")
        elif isinstance(v, bool):
            out[k] = v
        elif isinstance(v, str):
            out[k] = v
        else:
            out[k] = float(_number(v, f"{key}.{k}", src))
    try:
        kind(**out)
    except ValueError as exc:
        raise ScenarioError(f"{src}: [{key}]: {exc}") from None
    return out


def parse_scenario(data: dict, src: str) -> Scenario:
    """Validate a parsed TOML document (``src`` names it in errors)."""
    _unknown(data, TOP_KEYS, "the top level", src)
    for key in ("name", "task", "duration"):
        if key not in data:
            raise ScenarioError(f"{src}: missing required key {key!r}")
    name = data["name"]
    if not isinstance(name, str):
        raise ScenarioError(f"{src}: name must be a string, got {name!r}")
    task = data["task"]
    if not isinstance(task, str) or task not in TASKS:
        raise ScenarioError(f"{src}: task {task!r} is not one of {list(TASKS)}")
    duration = float(_number(data["duration"], "duration", src, positive=True))
    dt = float(_number(data.get("dt", 0.1), "dt", src, positive=True))
    if duration / dt > 2.0**53:
        raise ScenarioError(f"{src}: duration {duration!r} s is more control steps than a run "
                            f"can count (dt = {dt!r} s)")  # fmt: skip
    seed = int(_number(data.get("seed", 0), "seed", src, integer=True, minimum=0))
    kwargs: dict = {"dt": dt}
    origin: dict[str, str] = {}  # env argument -> the key it came from, where they differ
    if "field" in data:
        kwargs["field"] = _field(data["field"], src)
    defaults = inspect.signature(TASKS[task].__init__).parameters
    task_params = set(defaults) - {"self"}
    if "formation" in data:
        formation = _table(data["formation"], "formation", src)
        _unknown(formation, {"shape"}, "[formation]", src)
        shape = _degrees(_table(formation.get("shape", {}), "formation.shape", src),
                         "formation.shape", src)  # fmt: skip
        kwargs["shape"] = {k: float(_number(v, f"formation.shape.{k}", src))
                           for k, v in shape.items()}  # fmt: skip
    if "start" in data:
        start = _table(data["start"], "start", src)
        _unknown(start, {"position", "yaw_deg"}, "[start]", src)
        pos = _vector(start.get("position"), "start.position", src)
        yaw = math.radians(float(_number(start.get("yaw_deg", 0.0), "start.yaw_deg", src)))
        kwargs["start"] = (*pos, yaw)
    if "speeds" in data:
        speeds = _table(data["speeds"], "speeds", src)
        _unknown(speeds, {"speed", "rot_speed_deg"}, "[speeds]", src)
        for raw, (k, v) in zip(speeds, _degrees(speeds, "speeds", src).items()):
            kwargs[k] = float(_number(v, f"speeds.{raw}", src, positive=True))
            origin[k] = f"speeds.{raw}"
    if "mission" in data:
        mission = _table(data["mission"], "mission", src)
        allowed = task_params - {"speed", "rot_speed", "workspace"}
        for raw in mission:
            if (raw[:-4] if raw.endswith("_deg") else raw) not in allowed:
                raise ScenarioError(
                    f"{src}: unknown key {raw!r} in [mission] for task {task}; known: "
                    f"{sorted(allowed)} (angles may be given in degrees as <name>_deg)"
                )
        converted = _degrees(mission, "mission", src)
        choices = {k for k in allowed if isinstance(defaults[k].default, str)}
        for raw, (k, v) in zip(mission, converted.items()):
            kwargs[k] = (_vector(v, f"mission.{raw}", src) if isinstance(v, list)
                         else v if k in choices  # a word (progress): the task checks it
                         else float(_number(v, f"mission.{raw}", src)))  # fmt: skip
            origin[k] = f"mission.{raw}"
    if "wind" in data:
        kwargs["wind"] = _config_table(data["wind"], WindConfig, "wind", src)
    if "noise" in data:
        kwargs["noise"] = _config_table(data["noise"], SensorConfig, "noise", src)
    if "vehicle" in data:
        kwargs["vehicle"] = _config_table(data["vehicle"], VehicleParams, "vehicle", src)
    description = data.get("description", "")
    if not isinstance(description, str):
        raise ScenarioError(f"{src}: description must be a string")
    paper = _table(data.get("paper", {}), "paper", src)
    policy = _policy(data.get("policy", {}), src)
    _check_buildable(task, kwargs, origin, src, policy)
    return Scenario(name, task, duration, dt, seed, kwargs, description, src, paper, policy)


def _policy(value, src) -> dict:
    """``[policy]``: the scripted policy's options, angles in degrees as ``<name>_deg``."""
    table = _table(value, "policy", src)
    for k, v in table.items():
        if not isinstance(v, str | bool):
            _number(v, f"policy.{k}", src)
    return {k: (float(v) if isinstance(v, int | float) and not isinstance(v, bool) else v)
            for k, v in _degrees(table, "policy", src).items()}  # fmt: skip


def _check_buildable(task: str, kwargs: dict, origin: dict[str, str], src: str,
                     policy: dict) -> None:  # fmt: skip
    """Build the scenario's task engine once, so out-of-range values fail here, naming the file.

    The task's and the simulator's own checks know each value's range (a positive threshold, a
    non-zero ``s_des``, a ``dt`` the sensors can sample); the error names the env argument, and
    the scenario key it came from where the two differ (``psi_threshold`` from ``_deg``). The
    scripted policy is built on it too when ``[policy]`` sets its options.
    """
    from ..envs.engine import TaskEngine

    try:
        engine = TaskEngine(task, 1, **kwargs)
    except (ValueError, TypeError) as exc:
        message = str(exc)
        keys = [key for arg, key in origin.items()
                if re.search(rf"\b{arg}\b", message) and not key.endswith(f".{arg}")]  # fmt: skip
        where = f" (key {keys[0]})" if keys else ""
        raise ScenarioError(f"{src}: {message}{where}") from None
    if policy:
        # The baselines sit on top of the envs: imported only for a file that configures one.
        from baselines import for_env

        try:
            for_env(engine, policy_kwargs=policy)
        except (ValueError, TypeError) as exc:
            raise ScenarioError(f"{src}: [policy]: {exc}") from None


def load_scenario(spec: str | Path) -> Scenario:
    """A shipped scenario by name, or a TOML file by path."""
    if not isinstance(spec, str | Path):
        raise ScenarioError(f"a scenario is a shipped name or a TOML file's path, got {spec!r}")
    path = Path(spec)
    if not path.suffix:
        if str(spec) not in SCENARIO_NAMES:
            raise ScenarioError(f"unknown scenario {str(spec)!r}; shipped: {list(SCENARIO_NAMES)}")
        text, src = (DATA / f"{spec}.toml").read_text(), f"{spec}.toml"
    else:
        if not path.is_file():
            raise ScenarioError(f"scenario file {str(path)!r} does not exist")
        text, src = path.read_text(), str(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{src}: not valid TOML: {exc}") from None
    return parse_scenario(data, src)


def as_scenario(spec: Scenario | str | Path) -> Scenario:
    """``spec`` if it is a :class:`Scenario`, else :func:`load_scenario` of it."""
    return spec if isinstance(spec, Scenario) else load_scenario(spec)
