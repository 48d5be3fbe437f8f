"""Model folders, model cards, the Hugging Face Hub, pretrained tags and safe checkpoint loading.

* ``artifact``: the folder format (config.json + model.safetensors; SASI: segmenter/ and the text table).
* ``mixin``: ``ZooArtifact`` (huggingface_hub's ``ModelHubMixin``): ``save_pretrained``, ``push_to_hub``.
* ``sources``: ``from_pretrained(folder | .ckpt | run folder | name.tag | ORG/NAME[@REV])``.
* ``checkpoint``, ``safe_load``: training checkpoints, read with ``weights_only=True`` only.
* ``cards``: model cards; ``pretrained_cfgs``: ``name.tag`` configs; ``export``: a folder from a run;
  ``checkpoints_doc``: the generated ``checkpoints.md``.
* ``errors``: ``ArtifactError``, every load failure of a damaged folder, snapshot or checkpoint.
"""

from sasi_zoo.hub.errors import ArtifactError
from sasi_zoo.hub.mixin import ZooArtifact, push_to_hub, save_pretrained
from sasi_zoo.hub.pretrained_cfgs import PretrainedCfg, register_pretrained, unregister_pretrained
from sasi_zoo.hub.safe_load import UnsafeCheckpointError, load_checkpoint
from sasi_zoo.hub.sources import from_pretrained

__all__ = [
    "ArtifactError",
    "PretrainedCfg",
    "UnsafeCheckpointError",
    "ZooArtifact",
    "from_pretrained",
    "load_checkpoint",
    "push_to_hub",
    "register_pretrained",
    "save_pretrained",
    "unregister_pretrained",
]
