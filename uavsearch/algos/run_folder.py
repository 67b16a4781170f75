"""A run folder of ``train.py`` (or a shipped ``models/<name>``): its ``config.yml`` and its ``model.zip``, read
without training anything. Below the teams (a team may play a trained actor), evaluation and training.
"""

from __future__ import annotations

import pickle
from pathlib import Path

from uavsearch.algos import ALGOS, saved_class
from uavsearch.config import ConfigError, read_yaml


def check_model_file(path: Path) -> Path:
    """``path`` if it can be an SB3 model (a zip archive), else ConfigError naming it: a cut or foreign file is refused
    before anything is trained or written, not found by the loader half-way."""
    import zipfile

    if not zipfile.is_zipfile(path):
        raise ConfigError(f"{path}: not a model (SB3 saves a zip archive; this file is not one)")
    return Path(path)


def load_model(algo_cls, path: Path, device: str = "cpu"):
    """``algo_cls.load(path)``; a file that does not load as that algorithm's model is a ConfigError naming it."""
    import zipfile

    check_model_file(path)
    algo_cls = saved_class(algo_cls, path)  # the class of the model's own action mode (SAC -> DiscreteSAC ...)
    try:
        return algo_cls.load(path, device=device)
    except (KeyError, ValueError, OSError, EOFError, RuntimeError, zipfile.BadZipFile, pickle.UnpicklingError) as err:
        raise ConfigError(f"{path}: does not load as a {algo_cls.__name__} model ({type(err).__name__}: "
                          f"{' '.join(str(err).split())})") from None


def run_algorithm(run_dir: Path) -> tuple[str, int]:
    """(algorithm name, training seed) of a run folder, from its ``config.yml`` (the model is not loaded)."""

    cfg = run_config(run_dir)
    algo, seed = cfg.get("algo"), cfg.get("seed")
    if not isinstance(algo, str) or algo not in ALGOS:
        raise ConfigError(f"{run_dir}: unknown algorithm {algo!r} in config.yml; allowed: {', '.join(ALGOS)}")
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise ConfigError(f"{run_dir}: config.yml's seed = {seed!r}; allowed: an integer (as train.py writes it)")
    return algo, seed


def run_config(run_dir: Path) -> dict:
    """A run folder's ``config.yml`` (ConfigError naming the file when it is missing, broken or not a mapping)."""
    return read_yaml(Path(run_dir) / "config.yml", "a run's config: the mapping train.py writes")


def _run_scenario(run_dir: Path) -> dict:
    trained = run_config(run_dir).get("scenario") or {}
    if not isinstance(trained, dict):
        raise ConfigError(f"{run_dir}: config.yml's scenario = {trained!r}; allowed: a mapping of Scenario fields")
    return dict(trained)


def load_run(run_dir: Path, device: str = "cpu"):
    """(algorithm name, seed, model) of a run folder written by ``train.py``."""

    algo, seed = run_algorithm(run_dir)
    return algo, seed, load_model(ALGOS[algo], Path(run_dir) / "model.zip", device)
