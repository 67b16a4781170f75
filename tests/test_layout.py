"""The package's layout: every import arrow (module-level or inside a function) points down a fixed order of layers,
so there is no circle (issue: evaluation -> parallel -> render -> evaluation was one)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "uavsearch"

# Low to high. The game env sits below the teams; the root's parallel_env wires greedy's advice into it, so the
# wrappers that build advised envs (vec, centralized) sit above the teams, with it.
LAYERS = [
    ["uavsearch.config"],
    ["uavsearch.scenario"],
    ["uavsearch.game"],
    ["uavsearch.algos"],
    ["uavsearch.envs.parallel", "uavsearch.envs.render", "uavsearch.envs"],
    ["uavsearch.teams"],
    ["uavsearch"],
    ["uavsearch.envs.vec", "uavsearch.envs.centralized"],
    # one run's training (hparams, experiment, checkpoints, distill) below evaluation, which rebuilds a trained
    # model as training builds it (uavsearch.training.rebuild); tuning, which evaluates its trials, above it
    ["uavsearch.training"],
    ["uavsearch.evaluation"],
    ["uavsearch.training.tune"],
    ["uavsearch.analysis", "uavsearch.experiments", "uavsearch.cli", "uavsearch.reproduce"],
]


def modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _resolve(name: str, mods: dict) -> str | None:
    while name and name not in mods:
        name = name.rpartition(".")[0]
    return name or None


def import_edges(mods: dict[str, Path]) -> dict[str, set[str]]:
    """module -> the project modules it imports anywhere in its file (lazy imports count)."""
    edges = {}
    for name, path in mods.items():
        out = set()
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                out |= {_resolve(a.name, mods) for a in node.names if a.name.split(".")[0] == "uavsearch"}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module \
                    and node.module.split(".")[0] == "uavsearch":
                for a in node.names:  # `from uavsearch.x import y` imports the module uavsearch.x.y when there is one
                    full = f"{node.module}.{a.name}"
                    out.add(full if full in mods else _resolve(node.module, mods))
        edges[name] = out - {name, None}
    return edges


def layer_of(module: str) -> int:
    best = max((p for layer in LAYERS for p in layer if module == p or module.startswith(p + ".")), key=len)
    return next(k for k, layer in enumerate(LAYERS) if best in layer)


def test_every_module_has_a_layer():
    for name in modules():
        layer_of(name)  # raises ValueError (max of nothing) for a module outside every layer


def test_every_import_points_down():
    up = [(a, b) for a, bs in import_edges(modules()).items() for b in bs if layer_of(b) > layer_of(a)]
    assert not up, f"imports that point up the layers: {sorted(up)}"


def test_no_import_circle():
    edges = import_edges(modules())
    state: dict[str, int] = {}

    def visit(m, stack):
        state[m] = 1
        for n in sorted(edges[m]):
            if state.get(n) == 1:
                pytest.fail(f"import circle: {' -> '.join(stack[stack.index(n):] + [n])}")
            if n not in state:
                visit(n, stack + [n])
        state[m] = 2

    for m in sorted(edges):
        if m not in state:
            visit(m, [m])


def test_the_old_circle_is_caught(tmp_path):
    """The checker finds a circle such as the one this layout broke (render importing evaluation)."""
    root = tmp_path / "uavsearch"
    (root / "envs").mkdir(parents=True)
    (root / "__init__.py").write_text("")
    (root / "envs" / "__init__.py").write_text("")
    (root / "envs" / "render.py").write_text("def f():\n    from uavsearch.evaluation import TrainedTeam\n")
    (root / "evaluation.py").write_text("from uavsearch.envs import render\n")
    mods = {"uavsearch": root / "__init__.py", "uavsearch.envs": root / "envs" / "__init__.py",
            "uavsearch.envs.render": root / "envs" / "render.py", "uavsearch.evaluation": root / "evaluation.py"}
    edges = import_edges(mods)
    assert "uavsearch.evaluation" in edges["uavsearch.envs.render"]
    assert "uavsearch.envs.render" in edges["uavsearch.evaluation"]
    assert layer_of("uavsearch.evaluation") > layer_of("uavsearch.envs.render")
