"""Property-based fuzzing of every entry point and YAML loader (issue 11): bad input is one line on stderr and exit
status 2, never a traceback, and nothing is written before the input is known to be good.

Command lines are drawn from each parser's own actions (``parser._actions``): for an option, values of the kind its
``type`` or ``choices`` refuse (negative, zero, huge, NaN, inf, words where numbers go, unknown names, missing and
unreadable files) and of the kind they accept. The entry points are called in-process through their check stage
(``cli.prepare_train``, ``cli.prepare_evaluate``, ``critic_probe.prepare``: the very code ``main`` runs before any
work), which returns the exit status or the job it would run: a valid call is never trained or evaluated. Around
every example the sandbox (its inputs, a run folder to resume, the output folder and the working directory) is
compared file by file: no example may write or touch anything there.

Examples are bounded (``max_examples``) and derandomized, so CI sees the same examples on every run; set
``UAVSEARCH_FUZZ=explore`` for fresh random ones, ten times as many. ``UAVSEARCH_FUZZ_COUNTS=FILE`` writes the
number of examples each test ran to FILE (JSON).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import subprocess
import sys
import zipfile
from collections import Counter
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from uavsearch import cli
from uavsearch.analysis import critic_probe, search_bound
from uavsearch.experiments import reproduce
from uavsearch.config import ConfigError, to_dict
from uavsearch.training.hparams import CONFIGS, load_hparams
from uavsearch.scenario import Scenario, available_scenarios, load_scenario
from uavsearch.teams import TEAMS
from uavsearch.training.tune.space import load_space

EXPLORE = os.environ.get("UAVSEARCH_FUZZ") == "explore"
settings.register_profile("fuzz", deadline=None, database=None, derandomize=not EXPLORE,
                          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow,
                                                 HealthCheck.filter_too_much])
SCALE = 10 if EXPLORE else 1
COUNTS: Counter = Counter()  # examples per test, for the closing note
VALID: Counter = Counter()  # of which the command line was valid (the job returned, not run)


def fuzz(n: int):
    return settings(settings.get_profile("fuzz"), max_examples=n * SCALE)


@pytest.fixture(scope="module", autouse=True)
def report_counts():
    yield
    total = sum(COUNTS.values())
    print(f"\nfuzz examples: {total} ({', '.join(f'{k} {v}' for k, v in sorted(COUNTS.items()))}); valid command "
          f"lines among them: {dict(VALID)}")
    if path := os.environ.get("UAVSEARCH_FUZZ_COUNTS"):
        Path(path).write_text(json.dumps({"total": total, "examples": COUNTS, "valid": VALID}, indent=1) + "\n")


# ------------------------------------------------------------------------------------------------------ the sandbox

TINY = {"width_km": 20.0, "height_km": 10.0, "datum_km": [10.0, 5.0], "red_start_km": [5.0, 5.0], "t_max_min": 5.0}


class Sandbox:
    """Inputs of every kind (good, broken, binary, not a mapping, a folder, a missing file), run folders, and the
    output folder and working directory that must stay empty."""

    def __init__(self, root: Path):
        self.root = root
        self.inputs = root / "inputs"
        self.out = root / "out"
        self.cwd = root / "cwd"
        self.gen = root.parent / f"{root.name}-generated"  # files written per example (outside the snapshot)
        for d in (self.inputs, self.out, self.cwd, self.gen):
            d.mkdir(parents=True)
        i = self.inputs
        (i / "good.yml").write_text(yaml.safe_dump(TINY))
        (i / "broken.yml").write_text(": : :\n")
        (i / "tab.yml").write_text("width_km:\t- [\n")
        (i / "binary.yml").write_bytes(b"\xff\xfe\x00\x01width_km: 1\n")
        (i / "list.yml").write_text("- 1\n- 2\n")
        (i / "scalar.yml").write_text("42\n")
        (i / "empty.yml").write_text("")
        (i / "intkeys.yml").write_text("1: 2\n")
        (i / "levels.yml").write_text(yaml.safe_dump({**TINY, "levels": {"x": 1, 2: [1]}}))
        (i / "hparams.yml").write_text(yaml.safe_dump({"default": {"batch_size": 16, "n_envs": 1}}))
        (i / "hparams_bad.yml").write_text(yaml.safe_dump({"default": {"batch_size": "many", "policy": 3}}))
        (i / "space.yml").write_text(yaml.safe_dump({"batch_size": {"low": 16, "high": 64}}))
        (i / "space_bad.yml").write_text(yaml.safe_dump({"batch_size": {"low": 64, "high": 16, "log": "yes"}}))
        (i / "folder.yml").mkdir()
        self.files = sorted(str(p) for p in i.iterdir()) + [str(i / "missing.yml"), str(i / "broken.yml" / "x.yml"),
                                                            "/dev/zero", "/dev/null"]  # endless, and empty, not files
        self.run = self._run("run", algo="madsac")
        self.edited_run = self._run("edited", algo="madsac", args={"n_envs": 0, "seed": -4, "device": "tpu"})
        self.ppo_run = self._run("ppo", algo="ippo")
        self.cut_run = self._run("cut", algo="sac")
        (self.cut_run / "model.zip").write_bytes(b"PK\x03\x04 cut short")
        self.broken_run = root / "runs" / "broken"
        self.broken_run.mkdir(parents=True)
        (self.broken_run / "config.yml").write_text("algo: [madsac\n")
        (self.broken_run / "model.zip").write_bytes(b"PK not a zip")
        self.runs = [str(self.run), str(self.edited_run), str(self.ppo_run), str(self.cut_run), str(self.broken_run),
                     str(self.run / "model.zip"), str(root / "runs"), str(self.inputs), str(root / "no-run")]
        self.outputs = [str(self.out / "sub"), str(self.out), str(i / "good.yml"), str(i / "good.yml" / "sub"), ""]

    def _run(self, name: str, algo: str, args: dict | None = None) -> Path:
        """A run folder as train.py writes it (config.yml), its model.zip an archive that is no model: the check
        stages (all that runs here) must not load it, but critic_probe's does and must refuse it in one line."""
        run = self.root / "runs" / name
        run.mkdir(parents=True)
        sc = load_scenario("surveillance", 1, **TINY)
        saved = {"algo": algo, "scenario": "surveillance", "level": 1, "timesteps": 10, "episodes": None, "seed": 0,
                 "hparams": None, "set": [f"env_kwargs.{k}={v}" for k, v in TINY.items()], "n_envs": 1,
                 "save_freq": 0, "eval_freq": 0, "eval_episodes": 20, "device": "cpu", **(args or {})}
        config = {"command": "python train.py", "args": saved, "algo": algo, "level": 1, "seed": 0, "n_agents": 3,
                  "hparams": {}, "scenario": to_dict(sc), "device": "cpu"}  # device: train.py's last key
        (run / "config.yml").write_text(yaml.safe_dump(config, sort_keys=False))
        with zipfile.ZipFile(run / "model.zip", "w") as archive:  # a zip, as SB3 saves: prepare reads no further
            archive.writestr("data", json.dumps({"num_timesteps": 5}))
        (run / "monitor.csv").write_text('#{"t_start": 0}\nr,l,t\n1.0,10,0.1\n')
        return run

    def snapshot(self) -> dict[str, tuple]:
        """Every file and folder under the sandbox with its size and modification time."""
        out = {}
        for dirpath, dirnames, filenames in os.walk(self.root):
            for name in dirnames + filenames:
                p = Path(dirpath) / name
                st_ = p.stat()
                out[str(p.relative_to(self.root))] = (st_.st_size, st_.st_mtime_ns)
        return out


@pytest.fixture(scope="module")
def box(tmp_path_factory):
    root = tmp_path_factory.mktemp("fuzz")
    sandbox = Sandbox(root / "box")
    old = os.getcwd()
    os.chdir(sandbox.cwd)  # default output folders (runs/, out/eval/) would land here
    yield sandbox
    os.chdir(old)


# ------------------------------------------------------------------------------------------------------ strategies

LONG = ["a" * 300, "a/" * 3000 + "x", "x" * 300 + ".yml"]  # names the system refuses (too long)
TEXT = st.text(alphabet=st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"), max_size=12) | \
    st.sampled_from(LONG)
BAD_NUMBERS = ["-1", "0", "-3", "1", "2", str(2**32), str(2**64), str(10**30), "9" * 5000, "1.5", "1e3", "-0", "nan",
               "NaN", "inf", "-inf", "abc", "", " ", "0x10", "1_000", "\u0663", "+5", "1e-320", "1e308"]
NUMBERS = st.one_of(st.sampled_from(BAD_NUMBERS), st.integers(-2**70, 2**70).map(str),
                    st.floats(allow_nan=True, allow_infinity=True).map(repr), TEXT)
YAML_VALUES = ["0", "-1", "1", "64", "nan", ".nan", ".inf", "-.inf", "1e999", "[", "]", "{", "{a: 1}", "[64, 64]",
               "[]", "auto", "auto_x", "auto_0.1", "auto_-1", "true", "null", "~", "'x'", "relu", "swish", "state",
               "rollout", "greedy", "{horizon: .inf}", "{horizon: 2}",
               "2001-01-01", "!!python/object:os.system x", "*a", "&a 1", "- 1", "a: b: c", "\t", ""]
TRAIN_KEYS = sorted({f.name for cls in CONFIGS.values() for f in cls.__dataclass_fields__.values()}
                    | {"policy.net_arch", "policy.activation", "policy.advice_gain", "distill.teacher", "bogus",
                       "distill.teacher_kwargs", "distill.teacher_kwargs.horizon", "distill.teacher_kwargs.depth",
                       "policy", "policy.bogus", "", ".", "a..b", "env_kwargs"}
                    | {f"env_kwargs.{k}" for k in ("width_km", "n_uavs", "obs_advice", "uav.speed_kmh", "reward",
                                                  "reward.target", "levels", "level", "datum_km", "warp")})


def set_items() -> st.SearchStrategy[str]:
    assignment = st.builds(lambda k, v: f"{k}={v}", st.sampled_from(TRAIN_KEYS), st.one_of(st.sampled_from(YAML_VALUES),
                                                                                          TEXT))
    return st.one_of(assignment, TEXT)


def csv_of(names: list[str]) -> st.SearchStrategy[str]:
    return st.lists(st.one_of(st.sampled_from(names), TEXT), max_size=3).map(",".join)


def values_for(action: argparse.Action, box: Sandbox) -> st.SearchStrategy:
    """Values for one option: by its type (the shared validators), its choices, or what its dest names."""
    words = {"scenario": available_scenarios() + ["harbour", ""] + box.files,
             "algo": list(CONFIGS) + ["ppo", "MADSAC", ""],
             "baselines": None, "runs": None, "run": list(TEAMS) + ["grendel"] + box.runs,
             "reference": list(TEAMS) + ["madsac", "ippo", "run", "x"],
             "resume": box.runs + box.files,
             "objectives": ["success", "completion", "success,completion", "completion,success", "success,success",
                            "speed", ",", ""],
             "study_name": ["s", "", ".", "..", "a/b", "-x"],
             "storage": [str(box.out / "j.log"), str(box.out), "sqlite:///" + str(box.out / "s.db"), "x://y",
                         "postgresql+psycopg2://nobody@nohost/db", str(box.inputs / "good.yml" / "j.log"), ""],
             "device": ["cpu", "cuda", "cuda:0", "cuda:x", "cuda:", "auto", "tpu", ""]}
    t, dest = action.type, action.dest
    if dest == "set":
        return set_items()
    if dest == "baselines":
        return csv_of(list(TEAMS))
    if dest == "team_set":  # TEAM.PARAM=VALUE: every team's own parameters, and names that are none
        from uavsearch.teams import team_parameters

        keys = [f"{t}.{k}" for t in TEAMS for k in [*team_parameters(t), "depth"]] + ["rollout", "x.y", ".", "a..b"]
        item = st.builds(lambda k, v: f"{k}={v}", st.sampled_from(keys), st.sampled_from(YAML_VALUES) | TEXT)
        return st.lists(item | TEXT, min_size=1, max_size=2)
    if dest == "runs":
        return st.lists(st.one_of(st.sampled_from(box.runs), st.sampled_from(box.runs).map(lambda r: f"lab={r}"),
                                  TEXT), min_size=1, max_size=2)
    if t in (cli.yaml_file,):
        return st.one_of(st.sampled_from(box.files), TEXT)
    if t in (cli.output_dir, cli.storage_url) and dest not in words:
        return st.one_of(st.sampled_from(box.outputs), TEXT)
    if action.choices is not None:
        return st.one_of(st.sampled_from(list(action.choices)), TEXT)
    if dest in words:
        return st.one_of(st.sampled_from(words[dest]), TEXT)
    if t is not None:  # the numeric types (bounded_int, bounded_float) and any new one
        return NUMBERS
    return TEXT


@st.composite
def command_lines(draw, parser: argparse.ArgumentParser, box: Sandbox, base: list[str]) -> list[str]:
    """``base`` then a few of the parser's options (later ones win), each with a drawn value; positionals first."""
    actions = parser._actions  # --help included: argparse formats every help text then (a stray '%' would fail)
    argv = []
    for a in (a for a in actions if not a.option_strings):
        argv.append(draw(values_for(a, box)))
    argv += base
    for a in draw(st.lists(st.sampled_from([a for a in actions if a.option_strings]), max_size=4)):
        opt = draw(st.sampled_from(a.option_strings))
        if a.nargs == 0:
            argv.append(opt)
            continue
        value = draw(values_for(a, box))
        values = value if isinstance(value, list) else [value]
        if len(values) == 1 and draw(st.booleans()):
            argv.append(f"{opt}={values[0]}")  # the '=' form: a value that starts with '-' reaches the type
        else:
            argv += [opt, *values]
    return argv


# ----------------------------------------------------------------------------------------------- the entry points

def outcome(check, argv: list[str]) -> tuple[int, str]:
    """(exit status, stdout + stderr) of an entry point's check stage; a returned job means a valid call (0)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            result = check(argv)
        except SystemExit as stop:  # argparse: a bad flag, or --help
            result = stop.code
    return (0 if callable(result) else result), out.getvalue() + err.getvalue()


def check_example(box: Sandbox, check, prog: str, argv: list[str], name: str) -> int:
    COUNTS[name] += 1
    before = box.snapshot()
    rc, text = outcome(check, argv)
    assert rc in (0, 2), (argv, rc, text)
    assert "Traceback" not in text, (argv, text)
    if rc == 2:
        lines = text.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"{prog}: error: "), (argv, text)
    assert box.snapshot() == before, f"{argv} wrote or touched files"
    return rc


ENTRIES = {  # name: (check stage, parser, prog, base arguments)
    "train": (cli.prepare_train, cli.train_parser, "train.py", ["--timesteps", "10", "--no-progress"]),
    "train_optimize": (cli.prepare_train, cli.train_parser, "train.py",
                       ["--optimize", "--n-trials", "1", "--timesteps", "10", "--no-progress"]),
    "train_resume": (cli.prepare_train, cli.train_parser, "train.py", ["--resume", "RUN", "--no-progress"]),
    "evaluate": (cli.prepare_evaluate, cli.evaluate_parser, "evaluate.py", ["--episodes", "1", "--no-progress"]),
    "evaluate_team_set": (cli.prepare_evaluate, cli.evaluate_parser, "evaluate.py",
                          ["--episodes", "1", "--no-progress", "--baselines", "greedy,rollout", "--team-set",
                           "rollout.horizon=2"]),
    "critic_probe": (critic_probe.prepare, critic_probe.parser, "python -m uavsearch.analysis.critic_probe",
                     ["--no-progress"]),
    "search_bound": (search_bound.main, search_bound.parser, "python -m uavsearch.analysis.search_bound", []),
    # --dry-run first: a drawn command line prints the plan at most, it never trains
    "reproduce": (reproduce.main, reproduce.parser, "python -m uavsearch.reproduce", ["table8", "--dry-run",
                                                                                      "--no-progress"]),
}
EXAMPLES = {"train": 120, "train_optimize": 50, "train_resume": 60, "evaluate": 100, "evaluate_team_set": 60,
            "critic_probe": 40,
            "search_bound": 25, "reproduce": 40}


@pytest.mark.parametrize("name", list(ENTRIES))
def test_command_lines(box, name):
    """Drawn command lines: exit status 0 or 2, a one-line error naming the program, no traceback, nothing written.
    The output folder defaults to the sandbox's (where nothing may appear); a drawn one may be anything."""
    check, parser, prog, base = ENTRIES[name]
    base = [str(box.run) if v == "RUN" else v for v in base]
    if name.startswith("train"):
        base = [*base, "--log-dir", str(box.out)]
    elif name.startswith("evaluate") or name in ("critic_probe", "reproduce"):
        base = [*base, "--out", str(box.out / "result")]
    statuses = Counter()

    @fuzz(EXAMPLES[name])
    @given(command_lines(parser(), box, base))
    def run(argv):
        if name == "search_bound" and "--all" in argv:  # nine scenarios' bounds: slow, and --all ignores the rest
            argv = [a for a in argv if a != "--all"]
        statuses[check_example(box, check, prog, argv, name)] += 1

    run()
    VALID[name] += statuses[0]
    assert statuses[2] > 0  # the strategies do reach the errors
    assert name == "train_resume" or statuses[0] > 0 or EXAMPLES[name] * SCALE < 20


# --------------------------------------------------------------------------------------------------- YAML documents

LEAVES = st.one_of(st.none(), st.booleans(), st.integers(-2**70, 2**70), st.floats(), TEXT)
DOCS = st.deferred(lambda: LEAVES | st.lists(DOCS, max_size=3) | st.dictionaries(TEXT, DOCS, max_size=3))
LOADERS = {
    "scenario": lambda path: load_scenario(str(path)),
    "hparams": lambda path: load_hparams("madsac", "surveillance", path),
    "search_space": lambda path: load_space("madsac", path),
}


def load_or_named_error(box: Sandbox, kind: str, content: bytes | str, name: str) -> None:
    """Load ``content`` as a ``kind`` file: it loads, or it is a ConfigError that names the file."""
    COUNTS[name] += 1
    path = box.gen / f"{kind}.yml"
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8")
    try:
        LOADERS[kind](path)
    except ConfigError as err:
        assert str(path) in str(err), err


@pytest.mark.parametrize("kind", list(LOADERS))
def test_yaml_bytes_and_texts(box, kind):
    """Random bytes, random text, and YAML-looking fragments: loaded, or a ConfigError naming the file."""
    fragments = st.lists(st.sampled_from(["a:", " b", "- ", "[", "]", "{", "}", ":", "\t", "\n", "'", '"', "&x", "*x",
                                          "!!", "%YAML 1.1", "---", "...", "#", "?", "|", ">", "\x07", "\ufeff",
                                          "width_km", "default", "batch_size", "levels", "low", "1"]),
                         max_size=12).map("".join)

    @fuzz(60)
    @given(st.one_of(st.binary(max_size=64), TEXT, fragments))
    def run(content):
        load_or_named_error(box, kind, content, f"yaml_bytes_{kind}")

    run()


@pytest.mark.parametrize("kind", list(LOADERS))
def test_yaml_random_nesting(box, kind):
    """Random documents (nested lists and mappings of any scalars), top level or under the file's own keys."""
    top = {"scenario": ["width_km", "uav", "levels", "routes"], "hparams": ["default", "surveillance"],
           "search_space": ["batch_size", "policy.net_arch", "env_kwargs.reward.target"]}[kind]
    docs = st.one_of(DOCS, st.dictionaries(st.sampled_from(top), DOCS, max_size=3))

    @fuzz(60)
    @given(docs)
    def run(doc):
        load_or_named_error(box, kind, yaml.safe_dump(doc), f"yaml_nesting_{kind}")

    run()


def _leaf_paths(cls, prefix: str = "") -> list[str]:
    """Every field of a config dataclass, nested ones as dotted paths (``uav.camera.pd``)."""
    out = []
    for name, f in cls.__dataclass_fields__.items():
        tp = type(f.default) if hasattr(f.default, "__dataclass_fields__") else None
        out += [prefix + name] + (_leaf_paths(tp, f"{prefix}{name}.") if tp is not None else [])
    return out


def _nested(path: str, value) -> dict:
    *head, last = path.split(".")
    doc = {last: value}
    for key in reversed(head):
        doc = {key: doc}
    return doc


WRONG = ["x", "../x", [1, "a"], {"a": 1}, None, True, float("nan"), -1, 10**30, [[1.0, 2.0]]]
FIELDS = {"scenario": _leaf_paths(Scenario),
          **{f"hparams_{algo}": _leaf_paths(cls) for algo, cls in CONFIGS.items()}}


def _load_field_doc(box: Sandbox, kind: str, path: str, value) -> None:
    COUNTS[f"fields_{kind}"] += 1
    file = box.gen / f"fields-{kind}.yml"
    if kind == "scenario":
        file.write_text(yaml.safe_dump({**TINY, **_nested(path, value)}))
        loader = lambda: load_scenario(str(file))
    else:
        algo = kind.removeprefix("hparams_")
        file.write_text(yaml.safe_dump({"default": _nested(path, value)}))
        loader = lambda: load_hparams(algo, "surveillance", file)
    try:
        loader()
    except ConfigError as err:
        assert str(file) in str(err), err
        # the field itself, or (a check across fields, e.g. the datum inside a smaller sea area) another one
        assert any(leaf.split(".")[-1] in str(err) for leaf in FIELDS[kind]), (path, value, err)


@pytest.mark.parametrize("kind", list(FIELDS))
def test_a_wrong_type_in_every_field(box, kind):
    """Every field of a scenario and of each algorithm's hparams, set to each of ten wrong values: the file
    loads (a value the field takes) or the error names the file and the field."""
    for path in FIELDS[kind]:
        for value in WRONG:
            _load_field_doc(box, kind, path, value)


@fuzz(80)
@given(st.sampled_from([p for k in ("hparams_madsac", "hparams_ippo") for p in FIELDS[k]]
                       + ["env_kwargs.reward.target", "env_kwargs.width_km", "env_kwargs.obs_patch_cells", "bogus"]),
       st.dictionaries(st.sampled_from(["low", "high", "log", "step", "choices", "bogus"]),
                       st.one_of(LEAVES, st.lists(LEAVES, max_size=3)), max_size=4))
def test_search_space_entries(box, path, dist):
    """A search-space entry for any field with any distribution keys and values: loads or names the file."""
    COUNTS["search_space_entries"] += 1
    file = box.gen / "space-entry.yml"
    file.write_text(yaml.safe_dump({path: dist}))
    for algo in ("madsac", "ippo"):
        try:
            load_space(algo, file)
        except ConfigError as err:
            assert str(file) in str(err), err


# ------------------------------------------------------------------------------------- the issue's table, for real

ROOT = Path(__file__).resolve().parents[1]


ISSUE_TABLE = [  # issue 11's table: each was a traceback, or a run folder with an untrained model
    ("evaluate.py", ["--scenario", "BROKEN"], "BROKEN:1:1: not valid YAML (expected <block end>, but found ':')"),
    ("train.py", ["--hparams", "BROKEN"], "BROKEN:1:1: not valid YAML (expected <block end>, but found ':')"),
    ("evaluate.py", ["--seed", "-1"], "argument --seed: -1 is out of range; allowed: an integer in [0, "),
    ("train.py", ["--n-envs", "0"], "argument --n-envs: 0 is out of range; allowed: an integer >= 1"),
    ("train.py", ["--timesteps", "-3"], "argument --timesteps: -3 is out of range; allowed: an integer >= 1"),
    ("train.py", ["--episodes", "-1"], "argument --episodes: -1 is out of range; allowed: an integer >= 1"),
]
ISSUE_30 = [  # issue 30, items 6 and 7: each was a traceback from inside torch, numpy or SB3, or (net_arch=[0]) trained
    ("train.py", ["--set", "policy.net_arch=[-1]"], "policy.net_arch[0] = -1 is out of range; allowed: [1, 65536]"),
    ("train.py", ["--set", "policy.net_arch=[0]"], "policy.net_arch[0] = 0 is out of range; allowed: [1, 65536]"),
    ("train.py", ["--set", "buffer_size=1000000000000"],
     "buffer_size = 1,000,000,000,000: the replay buffer of 1,000,000,000,000 transitions would take ~"),
    ("train.py", ["--algo", "ippo", "--set", "batch_size=1"], "batch_size = 1 is out of range; allowed: [2, inf]"),
    ("train.py", ["--set", "env_kwargs.uuv.speed_kmh=1.0e+200"],
     "Scenario.uuv.speed_kmh = 1e+200 is out of range; allowed: (0.0, 10000.0]"),
    ("train.py", ["--set", "policy.net_arch=" + "[" * 5000 + "]" * 5000], "the value nests too deeply to read"),
    ("train.py", ["--set", "env_kwargs.width_km=100000.0", "--set", "env_kwargs.height_km=100000.0"],
     "Scenario.cell_km = 1 makes 10,000,000,000 cells of the 100000 x 100000 km sea"),
]
MAINS = {"train.py": cli.train_main, "evaluate.py": cli.evaluate_main,
         "-m uavsearch.analysis.search_bound": search_bound.main, "-m uavsearch.analysis.critic_probe": critic_probe.main}


def _table_call(tmp_path: Path, script: str, argv: list[str], message: str):
    broken = tmp_path / "broken.yml"
    broken.write_text(": : :\n")
    where = {"train.py": ["--log-dir", "out", "--no-progress"], "evaluate.py": ["--out", "out", "--no-progress"],
             "-m uavsearch.analysis.critic_probe": ["--out", "out", "--no-progress"]}.get(script, [])
    argv = [str(broken) if a == "BROKEN" else a for a in argv] + where
    prog = f"python {script}" if script.startswith("-m") else script
    return argv, message.replace("BROKEN", str(broken)), prog


def _check_table_result(tmp_path: Path, rc: int, stderr: str, message: str, prog: str) -> None:
    assert rc == 2, stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{prog}: error: ") and message in lines[0], stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["broken.yml"]  # no out/, no runs/


@pytest.mark.parametrize("script, argv, message", ISSUE_TABLE)
def test_the_issues_table(tmp_path, monkeypatch, script, argv, message):
    """The table through the real main functions: one line on stderr, exit status 2, no run or output folder."""
    monkeypatch.chdir(tmp_path)
    argv, message, prog = _table_call(tmp_path, script, argv, message)
    rc, text = outcome(MAINS[script], argv)
    _check_table_result(tmp_path, rc, text, message, prog)


@pytest.mark.parametrize("script, argv, message", ISSUE_30)
def test_issue_30s_tracebacks_are_one_line(tmp_path, monkeypatch, script, argv, message):
    """The values that reached torch, numpy or SB3 (a negative layer, a petabyte buffer, a batch of one, a speed
    whose square overflows, a value nested 5000 deep) through train.py's real main: one line, exit status 2, and no
    run folder (a budget, in case one trained)."""
    monkeypatch.chdir(tmp_path)
    argv, message, prog = _table_call(tmp_path, script, [*argv, "--timesteps", "60"], message)
    rc, text = outcome(MAINS[script], argv)
    _check_table_result(tmp_path, rc, text, message, prog)


@pytest.mark.slow
@pytest.mark.parametrize("script, argv, message", [
    ISSUE_TABLE[1], ISSUE_TABLE[2], ISSUE_TABLE[4],
    ("-m uavsearch.analysis.search_bound", ["--level", "0"], "argument --level: 0 is out of range"),
])
def test_the_issues_table_as_a_user_runs_it(tmp_path, script, argv, message):
    """The scripts themselves in a fresh interpreter (a few rows: each start costs seconds)."""
    argv, message, prog = _table_call(tmp_path, script, argv, message)
    command = script.split() if script.startswith("-m") else [str(ROOT / script)]
    res = subprocess.run([sys.executable, *command, *argv], cwd=tmp_path, env={**os.environ, "PYTHONPATH": str(ROOT)},
                         capture_output=True, text=True, timeout=600, check=False)
    _check_table_result(tmp_path, res.returncode, res.stderr, message, prog)


@pytest.mark.parametrize("override", [["--set", "batch_size=0"], ["--set", "policy.net_arch=["], ["--n-envs", "0"],
                                      ["--timesteps", "-3"], ["--hparams", "BROKEN"], ["--scenario", "BROKEN"],
                                      ["--device", "tpu"], ["--set", "env_kwargs.width_km=-1"]])
def test_a_bad_resume_leaves_the_run_as_it_was(box, override):
    """train.py's real main (not only its check stage) on --resume RUN with a bad override: exit status 2, every
    file of the run folder (config.yml, model.zip, monitor.csv) byte for byte and time for time as it was."""
    argv = [str(box.inputs / "broken.yml") if a == "BROKEN" else a for a in override]
    before = box.snapshot()
    rc, text = outcome(cli.train_main, ["--resume", str(box.run), "--no-progress", *argv])
    assert rc == 2 and text.startswith("train.py: error: ") and len(text.strip().splitlines()) == 1, text
    assert box.snapshot() == before


@pytest.mark.parametrize("item", ["rollout.horizon=.inf", "rollout.samples=.nan", "rollout.mad_mass=[1]",
                                  "rollout.discount=x", "rollout.claim_radius_km=.inf"])
def test_team_parameters_are_typed(box, item):
    """What the fuzz found in --team-set (a team's constructor took int(inf) or kept a NaN for later): each value is
    checked against the constructor's annotation, one line naming the team and its parameter."""
    rc, text = outcome(cli.prepare_evaluate, ["--baselines", "rollout", "--team-set", item, "--episodes", "1"])
    assert rc == 2 and text.startswith(f"evaluate.py: error: --team-set rollout: {item.split('=')[0]} must be "), text


def test_a_resumed_runs_edited_arguments_are_checked_like_flags(box):
    """--resume takes the run's arguments from its config.yml: a value there that the flag would refuse (here
    n_envs: 0, seed: -4, device: tpu, edited by hand) is the same one-line error, naming the file and the key."""
    rc, text = outcome(cli.prepare_train, ["--resume", str(box.edited_run)])
    assert rc == 2 and text.startswith(f"train.py: error: --resume {str(box.edited_run)!r}: config.yml: args."), text
    assert "out of range" in text or "is not allowed" in text, text
