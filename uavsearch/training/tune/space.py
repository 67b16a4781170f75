"""Search spaces: ``hparams/search/<algo>.yml`` -> a validated :class:`SearchSpace` -> Optuna suggestions that map onto
``train.py --set`` dotted paths.

A space file is a flat mapping. Each key is a dotted hyperparameter path as ``--set`` takes it (``target_entropy``,
``policy.net_arch``, ``env_kwargs.reward.target``), each value one distribution:

- ``{low: L, high: H}``: a number in [L, H]; ``log: true`` samples it log-uniformly, ``step: S`` on a grid of S
  (an integer field gives integers);
- ``{choices: [a, b, ...]}``: one of the values (lists such as ``[64, 64]`` allowed).

A key is checked against the algorithm's config dataclass (``uavsearch.training.hparams.CONFIGS[algo]``), field by field, and
under ``env_kwargs`` against :class:`uavsearch.scenario.Scenario`: nothing here names an algorithm, so a new learner's
space needs only its YAML file. Under ``env_kwargs`` only the reward (``reward.*``) and the observation fields may be
searched: every trial is scored on its own game, and a search over the game itself (sea size, T_max, UUV ...) would
compare different games.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, Union, get_args, get_origin, get_type_hints

import yaml

from uavsearch.config import ConfigError, _check_range, read_yaml, to_dict
from uavsearch.training.hparams import CONFIGS, HPARAMS_DIR
from uavsearch.scenario import OBSERVATION_FIELDS, Scenario

SEARCH_DIR = HPARAMS_DIR / "search"
DIST_KEYS = ("low", "high", "log", "step", "choices")
ENV_KWARGS_ALLOWED = ("reward.<field>", *OBSERVATION_FIELDS)


@dataclass(frozen=True)
class Param:
    """One searched hyperparameter.

    :param path: the dotted ``--set`` path (also the Optuna parameter name)
    :param kind: ``float``, ``int`` or ``categorical``
    :param low, high: the range (numbers); None for categorical
    :param log: log-uniform sampling
    :param step: grid step, or None
    :param choices: the values of a categorical (as written in the YAML; lists allowed)
    """

    path: str
    kind: Literal["float", "int", "categorical"]
    low: float | None = None
    high: float | None = None
    log: bool = False
    step: float | None = None
    choices: tuple = ()

    def suggest(self, trial) -> Any:
        """The trial's value for this parameter (Optuna's ``suggest_*``), as the config takes it."""
        if self.kind == "float":
            return trial.suggest_float(self.path, self.low, self.high, log=self.log, step=self.step)
        if self.kind == "int":
            return trial.suggest_int(self.path, int(self.low), int(self.high), log=self.log, step=int(self.step or 1))
        # Optuna's categoricals hold scalars only: a list choice goes in as its YAML text and comes back decoded
        encoded = [encode_choice(c) for c in self.choices]
        return decode_choice(trial.suggest_categorical(self.path, encoded))

    def values(self) -> list:
        """The values a grid search runs over: the choices, or the range on its step (else an error)."""
        if self.kind == "categorical":
            return list(self.choices)
        if self.step is None:
            raise ConfigError(f"{self.path}: the grid sampler needs a finite set of values; give it 'choices' or a "
                              f"'step'")
        n = int(math.floor((self.high - self.low) / self.step + 1e-9)) + 1
        vals = [self.low + k * self.step for k in range(n)]
        return [int(round(v)) for v in vals] if self.kind == "int" else [round(v, 12) for v in vals]

    def contains(self, value: Any) -> bool:
        """Whether ``value`` (as a config holds it) is one this parameter can take: a choice, or in the range (on
        its step)."""
        if self.kind == "categorical":
            return encode_choice(to_dict(value)) in [encode_choice(c) for c in self.choices]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not self.low <= value <= self.high:
            return False
        if self.kind == "int" and value != int(value):
            return False
        return self.step is None or abs((value - self.low) / self.step - round((value - self.low) / self.step)) < 1e-9

    def optuna_value(self, value: Any) -> Any:
        """``value`` as Optuna stores this parameter (a list choice as its YAML text), for ``enqueue_trial``."""
        if self.kind == "categorical":
            return encode_choice(to_dict(value))
        return int(value) if self.kind == "int" else float(value)

    def allowed(self) -> str:
        """What this parameter can take, for a message."""
        if self.kind == "categorical":
            return "one of " + ", ".join(repr(to_dict(c)) for c in self.choices)
        grid = f" on a step of {self.step}" if self.step is not None else ""
        kind = "an integer" if self.kind == "int" else "a number"
        return f"{kind} in [{self.low}, {self.high}]{grid}"

    def endpoints(self) -> list:
        """Values that must all build a valid config: both ends of a range, every choice."""
        if self.kind == "categorical":
            return list(self.choices)
        return [int(self.low), int(self.high)] if self.kind == "int" else [self.low, self.high]


@dataclass(frozen=True)
class SearchSpace:
    """The parameters of a study, in the file's order; ``source`` is the file (or '<dict>')."""

    params: tuple[Param, ...]
    source: str = "<dict>"

    def suggest(self, trial) -> dict[str, Any]:
        """``{path: value}`` for one trial."""
        return {p.path: p.suggest(trial) for p in self.params}

    def to_dict(self) -> dict:
        """The space as its YAML mapping (for the study's user attributes)."""
        out = {}
        for p in self.params:
            if p.kind == "categorical":
                out[p.path] = {"choices": list(p.choices)}
            else:
                d = {"low": p.low, "high": p.high}
                if p.log:
                    d["log"] = True
                if p.step is not None:
                    d["step"] = p.step
                out[p.path] = d
        return out


def lookup(tree: dict, path: str) -> Any:
    """The value at a dotted ``path`` of a nested mapping; KeyError if a part is missing."""
    for part in path.split("."):
        tree = tree[part]
    return tree


def base_values(space: SearchSpace, hparams: dict, scenario: dict) -> tuple[dict[str, Any], list[str]]:
    """What the untuned recipe gives each searched parameter, as Optuna's params, and the ``path=value`` of those
    whose recipe value the space does not hold. ``hparams``: the recipe's config as a mapping (``to_dict``);
    ``scenario``: its scenario's (an ``env_kwargs.<field>`` path reads the scenario's field, which env_kwargs set
    or left at the scenario's value). For ``study.enqueue_trial``: the study's first trial is then the untuned
    recipe, the reference a tuned trial is compared with, and TPE's first good point."""
    out, outside = {}, []
    for p in space.params:
        head, _, rest = p.path.partition(".")
        try:
            value = lookup(scenario, rest) if head == "env_kwargs" else lookup(hparams, p.path)
        except (KeyError, TypeError):
            outside.append(f"{p.path} (not in the recipe)")
            continue
        if p.contains(value):
            out[p.path] = p.optuna_value(value)
        else:
            outside.append(f"{p.path}={value!r}")
    return out, outside


def encode_choice(value: Any) -> Any:
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    return yaml.safe_dump(value, default_flow_style=True).strip()


def decode_choice(value: Any) -> Any:
    """Undo :func:`encode_choice`: a list choice stored as its YAML text (``'[64, 64]'``) becomes the list again."""
    if isinstance(value, str) and value[:1] in "[{":
        return yaml.safe_load(value)
    return value


def set_items(values: dict[str, Any]) -> list[str]:
    """``{path: value}`` -> ``["path=value", ...]`` in ``--set``'s syntax (values in YAML, read back as they were)."""
    out = []
    for path, value in values.items():
        text = yaml.safe_dump(value, default_flow_style=True, width=10**6)
        text = text[: -len("...\n")] if text.endswith("...\n") else text  # a scalar ends its document with '...'
        text = text.strip()
        if yaml.safe_load(text) != value:  # e.g. a float that YAML would read as a string: never pass it on wrong
            raise ConfigError(f"{path} = {value!r} cannot be written as a --set value")
        out.append(f"{path}={text}")
    return out


def nested(values: dict[str, Any]) -> dict:
    """``{"env_kwargs.reward.target": 2.0}`` -> ``{"env_kwargs": {"reward": {"target": 2.0}}}``."""
    out: dict = {}
    for path, value in values.items():
        *head, last = path.split(".")
        node = out
        for p in head:
            node = node.setdefault(p, {})
        node[last] = value
    return out


def _fields(cls) -> tuple[dict, dict]:
    hints = get_type_hints(cls)
    return hints, {f.name: f for f in dataclasses.fields(cls) if f.init}


def _leaf(cls, path: str, where: str) -> tuple[Any, dict]:
    """The type hint and metadata of the field that ``path`` names in ``cls`` (descending into nested dataclasses,
    and from a ``dict`` field ``env_kwargs`` into Scenario); errors name the key and list the allowed ones."""
    parts = path.split(".")
    node, done = cls, []
    while True:
        name = parts[len(done)]
        hints, fields = _fields(node)
        if name not in fields:
            prefix = ".".join(done + [name])
            allowed = ", ".join(".".join(done + [f]) for f in fields)
            raise ConfigError(f"{where}: unknown key {prefix!r} (in {path!r}); allowed keys here: {allowed}")
        done.append(name)
        tp, meta = hints[name], dict(fields[name].metadata)
        rest = parts[len(done):]
        if node is Scenario and name != "reward" and name not in OBSERVATION_FIELDS:
            raise ConfigError(f"{where}: {path!r} would tune the game itself, and each trial is scored on its own "
                              f"game; allowed under env_kwargs: {', '.join(ENV_KWARGS_ALLOWED)}")
        if not rest:
            if dataclasses.is_dataclass(tp) or (tp is dict or get_origin(tp) is dict):
                raise ConfigError(f"{where}: {path!r} is a mapping; name one of its fields ({path}.<field>)")
            return tp, meta
        if tp is dict and name == "env_kwargs":  # the scenario overrides, validated by Scenario
            node = Scenario
        elif dataclasses.is_dataclass(tp):
            node = tp
        else:
            raise ConfigError(f"{where}: {'.'.join(done)!r} is a value, not a mapping: {path!r} names nothing")


def _numeric(tp) -> str | None:
    """'int' or 'float' when the field takes numbers (a union such as ``str | float`` counts as float), else None."""
    if tp is int:
        return "int"
    if tp is float:
        return "float"
    if get_origin(tp) in (Union, types.UnionType):
        kinds = {_numeric(a) for a in get_args(tp)} - {None}
        return "float" if "float" in kinds else ("int" if "int" in kinds else None)
    return None


def _number(value: Any, where: str, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"{where}.{what} must be a finite number, got {value!r}")
    return value


def parse_param(path: str, dist: Any, config_cls, where: str) -> Param:
    """One entry of a space file, checked against ``config_cls``."""
    tp, meta = _leaf(config_cls, path, where)
    at = f"{where}[{path}]"
    if not isinstance(dist, dict):
        raise ConfigError(f"{at} must be a mapping {{low, high[, log, step]}} or {{choices: [...]}}, got {dist!r}")
    unknown = [k for k in dist if k not in DIST_KEYS]
    if unknown:
        raise ConfigError(f"{at}: unknown key(s) {', '.join(map(repr, unknown))}; allowed keys: {', '.join(DIST_KEYS)}")
    if "choices" in dist:
        extra = [k for k in dist if k != "choices"]
        if extra:
            raise ConfigError(f"{at}: 'choices' goes alone, without {', '.join(extra)}")
        choices = dist["choices"]
        if not isinstance(choices, list) or not choices:
            raise ConfigError(f"{at}.choices must be a non-empty list, got {choices!r}")
        encoded = [encode_choice(c) for c in choices]
        if len(set(map(repr, encoded))) != len(encoded):
            raise ConfigError(f"{at}.choices has repeated values: {choices!r}")
        return Param(path, "categorical", choices=tuple(choices))
    if "low" not in dist or "high" not in dist:
        raise ConfigError(f"{at} needs both 'low' and 'high' (or 'choices'), got {dist!r}")
    kind = _numeric(tp)
    if kind is None:
        raise ConfigError(f"{at}: {path} is not a number ({getattr(tp, '__name__', tp)}); give it 'choices'")
    low, high = _number(dist["low"], at, "low"), _number(dist["high"], at, "high")
    log = dist.get("log", False)
    if not isinstance(log, bool):
        raise ConfigError(f"{at}.log must be true or false, got {log!r}")
    step = dist.get("step")
    if step is not None:
        step = _number(step, at, "step")
        if step <= 0:
            raise ConfigError(f"{at}.step must be > 0, got {step!r}")
        if log:
            raise ConfigError(f"{at}: 'log' and 'step' cannot go together (Optuna samples a stepped range uniformly)")
    if kind == "int":
        for what, v in (("low", low), ("high", high), ("step", step)):
            if v is not None and not float(v).is_integer():
                raise ConfigError(f"{at}.{what} must be an integer ({path} is an integer field), got {v!r}")
    if not low < high:
        raise ConfigError(f"{at}: low must be below high, got low = {low!r}, high = {high!r}")
    if log and low <= 0:
        raise ConfigError(f"{at}: a log range needs low > 0, got low = {low!r}")
    for what, v in (("low", low), ("high", high)):  # the field's own range, from its metadata
        _check_range(v, meta, f"{at}.{what}")
    if kind == "float":
        low, high = float(low), float(high)
    return Param(path, kind, low, high, log, step)


def parse_space(data: Any, algo: str, source: str = "<dict>") -> SearchSpace:
    """A space from its YAML mapping (see the module docstring) for ``algo`` (a key of ``hparams.CONFIGS``)."""
    if algo not in CONFIGS:
        raise ConfigError(f"unknown algorithm {algo!r}; allowed: {', '.join(CONFIGS)}")
    if not isinstance(data, dict) or not data:
        raise ConfigError(f"{source}: a search space maps dotted hparams paths to distributions, got {data!r}")
    params = tuple(parse_param(str(path), dist, CONFIGS[algo], source) for path, dist in data.items())
    return SearchSpace(params, source)


def space_path(algo: str) -> Path:
    return SEARCH_DIR / f"{algo}.yml"


def load_space(algo: str, path: str | Path | None = None) -> SearchSpace:
    """The search space of ``algo`` from ``path`` (default ``hparams/search/<algo>.yml``)."""
    file = Path(path) if path is not None else space_path(algo)
    if not file.exists():
        hint = "" if path is not None else "; write one or pass --search-space FILE"
        raise ConfigError(f"search space file {str(file)!r} does not exist{hint}")
    data = read_yaml(file, "a search space: dotted hparams paths mapped to {low, high[, log, step]} or {choices: [...]}")
    return parse_space(data, algo, str(file))


@dataclass(frozen=True)
class QueuedTrial:
    """A trial to queue before the sampler's draws (``train.py --optimize --enqueue FILE``).

    :param why: what it tests (kept as the trial's ``queued`` user attribute and in trials.csv)
    :param params: Optuna's values of the parameters it fixes (a searched parameter it leaves out is the sampler's)
    :param from_trial: start from that trial's parameters in the same study, ``params`` over them; None: none
    """

    why: str
    params: dict
    from_trial: int | None = None


QUEUE_WHAT = ("trials to queue: {trials: [{why: TEXT, from_trial: N (optional), params: {PATH: VALUE, ...}}, ...]} "
              "over the study's searched parameters")


def load_queue(path: str | Path, space: SearchSpace) -> tuple[QueuedTrial, ...]:
    """The trials of a queue file, each checked against ``space``: a parameter the space does not search, or a value
    it cannot take, is a ConfigError naming the entry, the parameter and what is allowed."""
    data = read_yaml(path, QUEUE_WHAT)
    if set(data) != {"trials"} or not isinstance(data["trials"], list) or not data["trials"]:
        raise ConfigError(f"{path}: keys {sorted(data)}; allowed: one key 'trials', a non-empty list ({QUEUE_WHAT})")
    by_path = {p.path: p for p in space.params}
    out = []
    for k, entry in enumerate(data["trials"]):
        where = f"{path}: trials[{k}]"
        if not isinstance(entry, dict) or not set(entry) <= {"why", "from_trial", "params"} or "why" not in entry:
            keys = sorted(entry) if isinstance(entry, dict) else type(entry).__name__
            raise ConfigError(f"{where} is {keys}; allowed: a mapping of why (required), from_trial, params")
        why, base, params = entry["why"], entry.get("from_trial"), entry.get("params") or {}
        if not isinstance(why, str) or not why.strip():
            raise ConfigError(f"{where}.why = {why!r}; allowed: a sentence saying what the trial tests")
        if base is not None and (isinstance(base, bool) or not isinstance(base, int) or base < 0):
            raise ConfigError(f"{where}.from_trial = {base!r}; allowed: a trial number of this study (0, 1, ...)")
        if not isinstance(params, dict) or (base is None and not params):
            raise ConfigError(f"{where}.params = {params!r}; allowed: a mapping of searched parameters to values "
                              f"(empty only with from_trial)")
        values = {}
        for name, value in params.items():
            if name not in by_path:
                raise ConfigError(f"{where}.params: {name!r} is not searched by {space.source}; allowed: "
                                  f"{', '.join(by_path)}")
            if not by_path[name].contains(value):
                raise ConfigError(f"{where}.params.{name} = {value!r}; allowed: {by_path[name].allowed()}")
            values[name] = by_path[name].optuna_value(value)
        out.append(QueuedTrial(why.strip(), values, base))
    return tuple(out)


def check_values(space: SearchSpace, build: typing.Callable[[dict], Any]) -> None:
    """Build the config at every range end and choice of every parameter (``build(nested_overrides)`` raises
    ConfigError for a bad value), so a bad space fails before the first trial, not in trial 17."""
    for p in space.params:
        for v in p.endpoints():
            try:
                build(nested({p.path: v}))
            except ConfigError as err:
                raise ConfigError(f"{space.source}[{p.path}] = {v!r}: {err}") from None
