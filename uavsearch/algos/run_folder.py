"""A run folder of ``train.py`` (or a shipped ``models/<name>``): its ``config.yml`` and its ``model.zip``, read
without training anything. Below the teams (a team may play a trained actor), evaluation and training.
"""

from __future__ import annotations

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


POLICY_FILE = "policy.pth"  # in SB3's model.zip: the policy's state dict, tensors only (torch.save)


def read_policy_state(path: Path, device: str = "cpu") -> dict:
    """The policy's weights in an SB3 ``model.zip`` (its ``policy.pth``), read as tensors only: ``torch.load``'s
    ``weights_only`` unpickler builds tensors and plain containers and refuses any other object, so a model from
    elsewhere runs no code here. The zip's ``data`` entry, whose pickled parts SB3's ``load`` would run, is never
    read. ConfigError naming the file when it has no such entry or the entry holds anything but tensors."""
    import io
    import zipfile

    import torch

    check_model_file(path)
    try:
        with zipfile.ZipFile(path) as archive:
            raw = archive.read(POLICY_FILE)
        state = torch.load(io.BytesIO(raw), map_location=device, weights_only=True)
    except KeyError:
        raise ConfigError(f"{path}: no {POLICY_FILE} in it (SB3 saves the policy's weights there)") from None
    except Exception as err:  # noqa: BLE001 (a cut or changed file: RuntimeError, IndexError, UnpicklingError ...)
        raise ConfigError(f"{path}: its {POLICY_FILE} does not load as tensors alone ({type(err).__name__}: "
                          f"{' '.join(str(err).split())[:300]})") from None
    if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise ConfigError(f"{path}: its {POLICY_FILE} is not a state dict (names -> tensors)")
    return state


def load_model(algo_cls, path: Path, device: str = "cpu"):
    """``algo_cls.load(path)``; a file that does not load as that algorithm's model is a ConfigError naming it.

    Unsafe on a file from elsewhere: SB3's load unpickles the zip's ``data`` (and so runs any code put there). For
    one's own runs only (``train.py --resume``, ``evaluate.py --trust-model``); :func:`read_policy_state` reads the
    weights alone."""
    check_model_file(path)
    algo_cls = saved_class(algo_cls, path)  # the class of the model's own action mode (SAC -> DiscreteSAC ...)
    try:
        return algo_cls.load(path, device=device)
    except Exception as err:  # noqa: BLE001 (a cut or changed file: any error of the unpickling is the file's)
        raise ConfigError(f"{path}: does not load as a {algo_cls.__name__} model ({type(err).__name__}: "
                          f"{' '.join(str(err).split())[:300]})") from None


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
    return read_run_config(Path(run_dir) / "config.yml")


LAST_KEY = "device"  # the key train.py writes last into a run's config.yml (uavsearch.training.experiment)


def read_run_config(path: Path) -> dict:
    """The mapping in the run config ``path``; ConfigError naming it when it is missing, broken or not a mapping, or
    cut short: one that train.py wrote (it has a ``command``) ends in a newline after its last key, ``device``. A file
    cut at a line's end is valid YAML, and its missing fields would silently take their defaults."""
    data = read_yaml(path, "a run's config: the mapping train.py writes")
    if "command" in data:
        raw = Path(path).read_bytes()
        if not raw.endswith(b"\n") or LAST_KEY not in data:
            lines = raw.count(b"\n") + (not raw.endswith(b"\n"))
            raise ConfigError(f"{path}: cut short: it ends at line {lines} without {LAST_KEY!r}, the key train.py "
                              "writes last; allowed: a run's config.yml whole, as train.py writes it")
    return data


def _run_scenario(run_dir: Path) -> dict:
    trained = run_config(run_dir).get("scenario") or {}
    if not isinstance(trained, dict):
        raise ConfigError(f"{run_dir}: config.yml's scenario = {trained!r}; allowed: a mapping of Scenario fields")
    return dict(trained)


def load_run(run_dir: Path, device: str = "cpu", model: str = "model.zip"):
    """(algorithm name, seed, model) of a run folder written by ``train.py``, by SB3's full load: unsafe on a folder
    from elsewhere (:func:`load_model`). ``uavsearch.evaluation.load_run`` rebuilds the model from ``config.yml``
    and reads its weights alone. ``model``: the model's file in the run folder (the final one by default)."""

    algo, seed = run_algorithm(run_dir)
    return algo, seed, load_model(ALGOS[algo], Path(run_dir) / model, device)
