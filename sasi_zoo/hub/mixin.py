"""``ZooArtifact``: huggingface_hub's ``ModelHubMixin`` over the zoo's folder format.

The mixin gives ``save_pretrained``, ``push_to_hub`` (``create_repo`` + one ``upload_folder`` commit) and
``from_pretrained`` (a local folder, or a Hub download); this class supplies the format (``artifact``), the
card (``cards``) and strict loading. The networks themselves stay plain ``nn.Module`` s (the mixin's
config capture would drop the non-JSON arguments of the Lightning-built modules); ``save_pretrained`` /
``push_to_hub`` below wrap any zoo module, and ``attach_hub_methods`` gives loaded modules
``model.save_pretrained(folder)`` and ``model.push_to_hub(repo_id)``.
"""

from __future__ import annotations

import json
import types
from pathlib import Path
from typing import Any

from huggingface_hub import ModelCard, ModelHubMixin, snapshot_download
from torch import nn

from sasi_zoo.core.io import atomic_write_bytes, atomic_write_text
from sasi_zoo.hub.artifact import (
    CARD_NAME,
    CONFIG_NAME,
    artifact_config,
    read_artifact,
    read_config,
    write_artifact,
)
from sasi_zoo.hub.cards import DEFAULT_LICENSE, build_card
from sasi_zoo.hub.errors import ArtifactError, reason


class ZooArtifact(
    ModelHubMixin,
    library_name="sasi_zoo",
    license=DEFAULT_LICENSE,
    tags=["skeleton-based-action-recognition", "early-action-recognition"],
):
    """A zoo module with its ``config.json`` and any extra files (a run's ``config.yaml``, results).

    Args:
        module: a network made by ``create_model``, a loaded model, or a ``SASIPipeline``.
        metadata: ``artifact_config`` keyword arguments (``label_maps``, ``preprocessing``, ``results``,
            ``recipe``, ``sub_action_source``, ``license``).
        extra_files: ``{name: bytes}`` written next to the weights.
        recipe_text: the run's resolved configuration, quoted in the card.
        inference: an inference-only folder: the text table instead of the text tower (``artifact``).
        dtype: storage precision of weights and tables, ``"float32"`` or ``"float16"``.
    """

    def __init__(
        self,
        module: nn.Module,
        metadata: dict[str, Any] | None = None,
        extra_files: dict[str, bytes] | None = None,
        recipe_text: str | None = None,
        inference: bool = False,
        dtype: str = "float32",
    ) -> None:
        self.module = module
        self.config = artifact_config(module, inference, dtype, **(metadata or {}))
        self.extra_files = dict(extra_files or {})
        self.recipe_text = recipe_text
        self.repo_id: str | None = None  # names the card once pushed

    def _save_pretrained(self, save_directory: Path) -> None:
        write_artifact(self.module, save_directory, self.config)
        for name, data in self.extra_files.items():
            atomic_write_bytes(save_directory / name, data)
        atomic_write_text(save_directory / CARD_NAME, str(self.generate_model_card()))

    def generate_model_card(self, *args: Any, **kwargs: Any) -> ModelCard:
        return build_card(self.config, repo_id=self.repo_id, recipe_text=self.recipe_text)

    def push_to_hub(self, repo_id: str, **kwargs: Any) -> str:  # type: ignore[override]
        """The mixin's upload (create_repo, then one upload_folder commit), the card named ``repo_id``."""
        self.repo_id = repo_id
        return super().push_to_hub(repo_id, **kwargs)

    @classmethod
    def from_pretrained(cls, pretrained_model_name_or_path: str | Path, **kwargs: Any) -> nn.Module:  # type: ignore[override]
        """The mixin's loading, its ``config.json`` checked first: a damaged one is an ``ArtifactError``
        naming the file (the mixin itself would raise a bare ``JSONDecodeError``)."""
        if Path(pretrained_model_name_or_path).is_dir():
            read_config(pretrained_model_name_or_path)
        try:
            return super().from_pretrained(pretrained_model_name_or_path, **kwargs)
        except (json.JSONDecodeError, UnicodeDecodeError) as err:  # a Hub snapshot's config.json
            raise ArtifactError(
                f"{pretrained_model_name_or_path}: {CONFIG_NAME} is not valid JSON ({reason(err)}); the "
                "download is damaged: download it again with force_download=True"
            ) from err

    @classmethod
    def _from_pretrained(
        cls,
        *,
        model_id: str,
        revision: str | None,
        cache_dir: str | Path | None,
        force_download: bool,
        local_files_only: bool,
        token: str | bool | None,
        map_location: str = "cpu",
        **overrides: Any,
    ) -> nn.Module:
        folder = Path(model_id)
        if not folder.is_dir():
            folder = Path(
                snapshot_download(
                    model_id,
                    revision=revision,
                    cache_dir=cache_dir,
                    force_download=force_download,
                    local_files_only=local_files_only,
                    token=token,
                )
            )
        return attach_hub_methods(read_artifact(folder, map_location, **overrides))


def save_pretrained(
    module: nn.Module, folder: str | Path, inference: bool = False, dtype: str = "float32", **metadata: Any
) -> Path:
    """Write ``module`` as a model folder (config.json, model.safetensors, README.md card; SASI: its
    segmenter and text table). ``inference=True`` stores the text table instead of the text tower,
    ``dtype="float16"`` halves the weights. ``metadata``: ``label_maps``, ``preprocessing``, ``results``,
    ``recipe``; what is not given comes from the module's own attributes (a loaded model keeps its
    metadata)."""
    ZooArtifact(module, metadata, inference=inference, dtype=dtype).save_pretrained(folder)
    return Path(folder)


def push_to_hub(
    module: nn.Module,
    repo_id: str,
    private: bool | None = None,
    inference: bool = False,
    dtype: str = "float32",
    **metadata: Any,
) -> str:
    """Upload ``module`` as a model folder to the Hub repository ``repo_id`` (created if missing)."""
    artifact = ZooArtifact(module, metadata, inference=inference, dtype=dtype)
    return artifact.push_to_hub(repo_id, private=private)


def attach_hub_methods(module: nn.Module) -> nn.Module:
    """Give a loaded module ``save_pretrained(folder)`` and ``push_to_hub(repo_id)`` methods."""
    module.save_pretrained = types.MethodType(save_pretrained, module)
    module.push_to_hub = types.MethodType(push_to_hub, module)
    return module
