"""``from_pretrained(source)``: one entry point for every place a zoo model can come from.

In this order: an existing local path (a model folder, a training checkpoint ``.ckpt``, or a run folder:
its best checkpoint); a registered pretrained id ``name.tag``; something that looks like a local path
(a file suffix, ``/``, ``./``, ``~``, several ``/``) is "file not found"; else a Hub repository id
``ORG/NAME[@REVISION]``, downloaded with ``snapshot_download``.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import torch
from torch import nn

from sasi_zoo.hub.artifact import CONFIG_NAME
from sasi_zoo.hub.errors import ArtifactError

HUB_ID = re.compile(r"^[A-Za-z0-9][\w.-]*/[\w.-]+(@[\w./-]+)?$")
PATH_SUFFIXES = (".ckpt", ".pt", ".pth", ".safetensors", ".json", ".bin")


def from_pretrained(
    source: str | Path, map_location: str | torch.device = "cpu", **overrides: Any
) -> nn.Module:
    """The eval-mode module of ``source``, with ``label_maps``, ``preprocessing`` and ``pretrained_config``.

    ``overrides`` replace constructor arguments (``num_classes=K`` re-initialises the classifier only).
    A SASI model comes back as ``SASIPipeline`` (``model(x, valid_len) -> logits``).
    """
    from sasi_zoo.hub.mixin import ZooArtifact, attach_hub_methods

    path = Path(source).expanduser()
    if path.exists():
        if path.is_dir() and (path / CONFIG_NAME).is_file():
            return ZooArtifact.from_pretrained(str(path), map_location=map_location, **overrides)
        from sasi_zoo.hub.checkpoint import module_from_checkpoint
        from sasi_zoo.hub.export import run_checkpoint

        return attach_hub_methods(module_from_checkpoint(run_checkpoint(path), map_location, **overrides))
    text = str(source)
    from sasi_zoo.hub.pretrained_cfgs import list_pretrained, load_pretrained

    if text in list_pretrained():
        model, _, tag = text.partition(".")
        return load_pretrained(model, tag, map_location=map_location, **overrides)
    if "/" not in text:
        available = ", ".join(list_pretrained()) or "none yet"
        raise FileNotFoundError(
            f"{text}: file not found, and not a registered pretrained id (available: {available})"
        )
    if _looks_like_path(text):
        raise FileNotFoundError(f"{text}: file not found (no such file or folder)")
    if not HUB_ID.match(text):
        raise ArtifactError(
            f"{text!r} is not a model folder, a .ckpt file, a pretrained id (sasi_zoo.list_models(pretrained="
            "True)) or a Hub repository id ORG/NAME[@REVISION]"
        )
    return _from_hub(text, map_location, overrides)


def _looks_like_path(text: str) -> bool:
    return (
        text.endswith(PATH_SUFFIXES)
        or text.startswith(("/", ".", "~"))
        or "\\" in text
        or text.count("/") > 1
    )


def _from_hub(repo: str, map_location: str | torch.device, overrides: dict[str, Any]) -> nn.Module:
    from huggingface_hub.errors import LocalEntryNotFoundError, RepositoryNotFoundError, RevisionNotFoundError

    from sasi_zoo.hub.mixin import ZooArtifact

    repo_id, _, revision = repo.partition("@")
    try:
        return ZooArtifact.from_pretrained(
            repo_id, revision=revision or None, map_location=map_location, **overrides
        )
    except LocalEntryNotFoundError as err:
        raise FileNotFoundError(
            f"{repo!r} is neither a local folder nor a cached Hub repository, and the Hub cannot be reached "
            "(HF_HUB_OFFLINE is set or there is no network). Download the folder elsewhere and pass its path."
        ) from err
    except RevisionNotFoundError as err:
        raise FileNotFoundError(f"Hub repository {repo_id!r} has no revision {revision!r}") from err
    except RepositoryNotFoundError as err:
        raise FileNotFoundError(
            f"{repo!r}: no local file or folder of that name, and no such Hub repository (or it is private: "
            "log in with `hf auth login`)"
        ) from err
