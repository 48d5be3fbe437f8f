"""A model folder from a training run: its checkpoint, ``config.yaml`` and ``test_results.json``.

``run_checkpoint`` finds the checkpoint of a run (a ``.ckpt`` given as is; in a run folder the newest
``best-*.ckpt``, else ``last.ckpt``). ``artifact_from_run`` loads it safely (``checkpoint``), attaches the
data settings stored with it (else those of ``test_results.json``), the test results of that very
checkpoint (a ``test_results.json`` written for another checkpoint, or for an untrained model, is not
used) and the run's resolved configuration, which travels as ``config.yaml`` and is quoted in the card.
``export_run`` writes the folder; ``python -m sasi_zoo push`` uploads it.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from sasi_zoo.hub.checkpoint import module_from_checkpoint
from sasi_zoo.hub.mixin import ZooArtifact

RUN_FILES = ("config.yaml", "test_results.json")


def run_checkpoint(source: str | Path) -> Path:
    """The checkpoint file of ``source`` (a ``.ckpt`` file or a run folder)."""
    path = Path(source)
    if path.is_file():
        return path
    if path.is_dir():
        for pattern in ("**/best*.ckpt", "**/last.ckpt"):
            found = sorted(path.glob(pattern), key=lambda f: f.stat().st_mtime)
            if found:
                return found[-1]
        raise FileNotFoundError(
            f"{path}: no config.json (not a model folder) and no .ckpt under it (not a run)"
        )
    raise FileNotFoundError(f"{path}: file not found")


def run_folder(checkpoint: Path) -> Path:
    """``runs/<recipe>/version_<n>`` of ``.../version_<n>/checkpoints/x.ckpt`` (else the file's folder)."""
    return checkpoint.parent.parent if checkpoint.parent.name == "checkpoints" else checkpoint.parent


def artifact_from_run(
    source: str | Path, recipe: str | None = None, inference: bool = False, dtype: str = "float32"
) -> ZooArtifact:
    """The artifact of a run; ``inference``/``dtype`` as ``ZooArtifact``'s (text table only, float16)."""
    ckpt = run_checkpoint(source)
    run = run_folder(ckpt)
    module = module_from_checkpoint(ckpt)
    extra = {name: (run / name).read_bytes() for name in RUN_FILES if (run / name).is_file()}
    results = _results_of(ckpt, run)
    if results is None:
        extra.pop("test_results.json", None)
    preprocessing = module.preprocessing or (results or {}).get("data")  # test_results.json's data settings
    config_yaml = extra.get("config.yaml")
    metadata: dict[str, Any] = {
        "preprocessing": preprocessing,
        "results": _public_results(results),
        "recipe": recipe or (results or {}).get("recipe") or _recipe_of(run),
    }
    recipe_text = config_yaml.decode() if config_yaml else None
    return ZooArtifact(module, metadata, extra, recipe_text, inference=inference, dtype=dtype)


def export_run(
    source: str | Path,
    folder: str | Path,
    recipe: str | None = None,
    inference: bool = False,
    dtype: str = "float32",
) -> Path:
    """Write the model folder of a run (or checkpoint) ``source`` into ``folder``."""
    artifact_from_run(source, recipe, inference, dtype).save_pretrained(folder)
    return Path(folder)


def _results_of(ckpt: Path, run: Path) -> dict[str, Any] | None:
    """The run's ``test_results.json`` when it was written for ``ckpt`` (compared by file name: runs move)."""
    path = run / "test_results.json"
    if not path.is_file():
        return None
    results = json.loads(path.read_text())
    tested = results.get("checkpoint")
    if results.get("trained") is False or not tested or Path(tested).name != ckpt.name:
        return None
    return results


def _public_results(results: dict[str, Any] | None) -> dict[str, Any] | None:
    if not results:
        return None
    return {"metrics": results.get("metrics"), "test_ratios": results.get("test_ratios"), "split": "test"}


def _recipe_of(run: Path) -> str | None:
    """The recipe a run folder was trained from: ``recipes/<name>.yaml`` for the default layout
    ``runs/<name>/version_<n>``, the leaderboard's ``recipe.yaml`` beside ``version_<n>``, else None."""
    if not run.name.startswith("version_"):
        return None
    if (run.parent / "recipe.yaml").is_file():  # a leaderboard run: runs/<row>/<ratio>/seed<k>/recipe.yaml
        return str(run.parent / "recipe.yaml")
    if run.parent.parent.name == "runs":
        return f"recipes/{run.parent.name}.yaml"
    return None
