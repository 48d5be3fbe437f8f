"""CLIP text tower (the SASI paper's text encoder), built from open_clip's modules.

SASI (Methodology, "Sub-Action Semantics Branch") encodes label texts "following the encoder design of
CLIP": token embedding ``E``, a causal transformer and a final norm, ``T = Norm(Transformer(E(t)))``,
pooled at the end-of-text token and projected (``text_projection``) as CLIP's ``encode_text`` does
(open_clip ``model.py``; Radford et al. 2021, github.com/openai/CLIP). The modules are open_clip's own
``TextTransformer``; only the forward is written here, so that

* the context can be trimmed to the longest label of a batch (exact: the causal mask means no token
  attends to later ones, and the embedding is read at the EOT token, so padding after the EOT never
  changes it; ``tests/test_text_encoders.py`` checks the equality), and
* input embeddings can replace ``E(t)`` (``encode_embeds``, the one-hot ablation of Table V), and
* the token-level features ``Norm(Transformer(E(t)))`` projected by ``text_projection`` can be read for
  every token up to the EOT (``encode_tokens``, SASI's ``text_features="tokens"``; the EOT token's is the
  pooled embedding; tokens after the EOT are padding and masked).

Sizes: ``config="ViT-B-32"`` reads open_clip's bundled ``ViT-B-32`` text config (width 512, 12 layers,
8 heads, context 77, vocabulary 49,408, projection to 512: 63,428,096 parameters); a dict such as
``{"width": 64, "layers": 2, "heads": 4}`` builds a small tower for CPU recipes (vocabulary and context
stay CLIP's, so the same BPE tokenizer serves both).

Weights (``pretrained``): ``None`` = random initialisation; an open_clip tag of the config (``"openai"``,
``"laion2b_s34b_b79k"``, ...), taken from the Hugging Face cache or downloaded; or a local file
(``.safetensors``, ``.bin``, ``.pt`` holding a state dict of open_clip's ``CLIP``, of ``CustomTextCLIP``
(``text.*`` keys) or of the text tower alone). Offline (``HF_HUB_OFFLINE=1``) a tag that is not cached
fails at once with a message on how to supply the file. OpenAI weights need QuickGELU: set for the
``openai`` tag automatically, set ``quick_gelu=True`` when loading them from a file.
"""

from __future__ import annotations

import os
from typing import Any

import torch
from torch import Tensor, nn

from sasi_zoo.models.text.base import TextEncoder

CLIP_CONTEXT_LENGTH = 77
CLIP_VOCAB_SIZE = 49408


def _import_open_clip() -> Any:
    import open_clip

    return open_clip


def _tower_config(config: str | dict[str, Any]) -> dict[str, Any]:
    open_clip = _import_open_clip()
    if isinstance(config, str):
        full = open_clip.get_model_config(config)
        if full is None:
            raise ValueError(f"unknown open_clip model config {config!r}; try 'ViT-B-32' or a dict of sizes")
        text = dict(full["text_cfg"])
        return {
            "context_length": text.get("context_length", CLIP_CONTEXT_LENGTH),
            "vocab_size": text.get("vocab_size", CLIP_VOCAB_SIZE),
            "width": text["width"],
            "heads": text["heads"],
            "layers": text["layers"],
            "output_dim": full["embed_dim"],
        }
    cfg = {"context_length": CLIP_CONTEXT_LENGTH, "vocab_size": CLIP_VOCAB_SIZE, **config}
    cfg.setdefault("output_dim", cfg["width"])
    unknown = set(cfg) - {"context_length", "vocab_size", "width", "heads", "layers", "output_dim"}
    if unknown:
        raise ValueError(f"unknown CLIP text tower size keys {sorted(unknown)}")
    return cfg


def _offline_message(config: str, tag: str) -> str:
    return (
        f"pretrained CLIP text weights {tag!r} for {config!r} are not available here (offline or not "
        'cached). Either download them once where there is internet, e.g. `python -c "import open_clip; '
        f"open_clip.create_model('{config}', pretrained='{tag}')\"` (cached under ~/.cache/huggingface), "
        "or pass a local file as text_pretrained=/path/to/open_clip_model.safetensors (a state dict of "
        "open_clip's CLIP or of its text tower; add text_quick_gelu=true for OpenAI weights), or use "
        "text_pretrained=null for a randomly initialised tower. In a SASI recipe: "
        "--model.init_args.model_args.text_pretrained PATH_OR_null."
    )


def resolve_pretrained(config: str | dict[str, Any], pretrained: str) -> tuple[str, bool]:
    """The local weight file for ``pretrained`` (a file path or an open_clip tag) and whether the tag
    asks for QuickGELU. Never waits on the network when ``HF_HUB_OFFLINE`` is set."""
    if os.path.isfile(pretrained):
        return pretrained, False
    if os.sep in pretrained or pretrained.endswith((".pt", ".bin", ".pth", ".safetensors")):
        raise FileNotFoundError(f"CLIP text weight file {pretrained!r} does not exist")
    if not isinstance(config, str):
        raise ValueError(f"pretrained tag {pretrained!r} needs a named open_clip config, not {config}")
    open_clip = _import_open_clip()
    cfg = open_clip.pretrained.get_pretrained_cfg(config, pretrained)
    if not cfg:
        tags = open_clip.pretrained.list_pretrained_tags_by_model(config)
        raise ValueError(f"unknown pretrained tag {pretrained!r} for {config!r}; known tags: {tags}")
    quick_gelu = bool(cfg.get("quick_gelu", False))
    from huggingface_hub import constants, hf_hub_download

    repo = cfg.get("hf_hub", "").rstrip("/")
    names = ("open_clip_model.safetensors", "open_clip_pytorch_model.bin")
    if "/" in repo and not repo.endswith(names):
        for name in names:
            try:
                return hf_hub_download(repo_id=repo, filename=name, local_files_only=True), quick_gelu
            except Exception:  # noqa: BLE001 - not cached under this name; try the next one
                continue
    if constants.HF_HUB_OFFLINE:
        raise RuntimeError(_offline_message(config, pretrained))
    try:
        return open_clip.pretrained.download_pretrained(cfg), quick_gelu
    except Exception as err:
        raise RuntimeError(_offline_message(config, pretrained)) from err


def load_text_state_dict(path: str) -> dict[str, Tensor]:
    """Read a weight file and return the text-tower part of it with the tower's own key names."""
    if path.endswith(".safetensors"):
        from safetensors.torch import load_file

        state = load_file(path)
    else:
        try:
            state = torch.load(path, map_location="cpu", weights_only=True)
        except RuntimeError as err:
            raise RuntimeError(
                f"{path}: cannot read it as a state dict ({err}). OpenAI's original .pt is a TorchScript "
                "archive: convert it once to safetensors with open_clip (create_model(..., pretrained=PATH) "
                "then save_file(model.state_dict(), 'clip.safetensors'))."
            ) from err
    if isinstance(state, dict) and "state_dict" in state:
        state = state["state_dict"]
    out = {}
    for key, value in state.items():
        key = key.removeprefix("module.")
        key = key.removeprefix("text.")
        if not key.startswith(("visual.", "logit_scale", "logit_bias")):
            out[key] = value
    return out


class ClipTextEncoder(TextEncoder):
    """CLIP text tower with its BPE tokenizer; ``encode`` returns one embedding per text."""

    def __init__(
        self,
        config: str | dict[str, Any] = "ViT-B-32",
        pretrained: str | None = None,
        quick_gelu: bool = False,
        trim_context: bool = True,
    ) -> None:
        super().__init__()
        open_clip = _import_open_clip()
        from open_clip.model import QuickGELU
        from open_clip.transformer import TextTransformer

        cfg = _tower_config(config)
        path = None
        if pretrained is not None:
            path, tag_quick_gelu = resolve_pretrained(config, pretrained)
            quick_gelu = quick_gelu or tag_quick_gelu
        self.tower = TextTransformer(**cfg, act_layer=QuickGELU if quick_gelu else nn.GELU)
        if path is not None:
            state = load_text_state_dict(path)
            own = set(self.tower.state_dict())
            missing = sorted(own - set(state) - {"attn_mask"})
            if missing:
                raise KeyError(
                    f"{path}: no CLIP text tower weights for {missing[:5]} (and {len(missing)} in all)"
                )
            self.tower.load_state_dict({k: v for k, v in state.items() if k in own}, strict=False)
        self.tokenizer = open_clip.tokenizer.SimpleTokenizer(context_length=cfg["context_length"])
        self.context_length = cfg["context_length"]
        self.trim_context = trim_context
        self.output_dim = cfg["output_dim"]
        self.embed_width = cfg["width"]

    def tokenize(self, texts: list[str]) -> dict[str, Tensor]:
        """``[SOT] + BPE + [EOT]`` ids zero-padded to 77, then cut after the last EOT when trimming."""
        return self._trim(self.tokenizer(texts, context_length=self.context_length))

    def select(self, tokens: dict[str, Tensor], ids: Tensor) -> dict[str, Tensor]:
        return self._trim(tokens["tokens"][ids])

    def _trim(self, tokens: Tensor) -> dict[str, Tensor]:
        if self.trim_context:
            tokens = tokens[:, : int(tokens.argmax(dim=-1).max()) + 1]
        return {"tokens": tokens}

    def encode(self, tokens: dict[str, Tensor]) -> Tensor:
        ids = tokens["tokens"]
        return self._transform(self.tower.token_embedding(ids), ids.argmax(dim=-1))

    def encode_tokens(self, tokens: dict[str, Tensor]) -> tuple[Tensor, Tensor]:
        """Projected features of every token ``(K, S, output_dim)``, real up to and including the EOT."""
        ids = tokens["tokens"]
        x = self._hidden(self.tower.token_embedding(ids))
        real = self.num_tokens(tokens)[:, None] > torch.arange(ids.shape[1], device=ids.device)
        return x @ self.tower.text_projection, real

    def pool(self, features: Tensor, mask: Tensor) -> Tensor:
        """The EOT token's feature (the last real one)."""
        return features[torch.arange(features.shape[0], device=features.device), mask.sum(dim=1) - 1]

    def num_tokens(self, tokens: dict[str, Tensor]) -> Tensor:
        return tokens["tokens"].argmax(dim=-1) + 1  # the EOT has the largest id

    def encode_embeds(self, embeds: Tensor) -> Tensor:
        """Encode ``(K, S, width)`` input embeddings, read at the last position (the EOT's role)."""
        last = torch.full((embeds.shape[0],), embeds.shape[1] - 1, dtype=torch.long, device=embeds.device)
        return self._transform(embeds, last)

    def _hidden(self, x: Tensor) -> Tensor:
        """``Norm(Transformer(x + pos))`` of input embeddings ``(K, S, width)``, causal."""
        s = x.shape[1]
        x = x + self.tower.positional_embedding[:s]
        x = self.tower.transformer(x, attn_mask=self.tower.attn_mask[:s, :s])
        return self.tower.ln_final(x)

    def _transform(self, x: Tensor, pool_index: Tensor) -> Tensor:
        x = self._hidden(x)
        pooled = x[torch.arange(x.shape[0], device=x.device), pool_index]
        return pooled @ self.tower.text_projection
