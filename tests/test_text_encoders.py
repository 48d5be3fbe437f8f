"""Text branch: CLIP tower (sizes, tokenizer, exact context trimming, weights, offline failure), the
Sentence-BERT encoder, the label cache (distinct-label encoding, cached table), and the recipes' choice of
encoder (pretrained CLIP in the paper recipes, the offline Sentence-BERT in every recipe that runs here)."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
import yaml
from safetensors.torch import save_file

from sasi_zoo.models.text.cache import LabelEmbedder, text_encoder_from_args
from sasi_zoo.models.text.clip_text import ClipTextEncoder, resolve_pretrained

RECIPES = Path(__file__).resolve().parents[1] / "recipes"
TEXT_MODELS = ("sasi_ctrgcn", "sasi_blockgcn", "sasi_protogcn", "gap_ctrgcn")
OPENAI_CLIP = {
    "text_encoder": "clip",
    "text_config": "ViT-B-32",
    "text_pretrained": "openai",
    "text_quick_gelu": True,
}

TINY = {"width": 16, "layers": 2, "heads": 2}
TEXTS = ["none", "walk", "sit down on a chair very slowly", "raise the right arm", "walk"]


def tiny_clip(**kw) -> ClipTextEncoder:
    torch.manual_seed(0)
    return ClipTextEncoder(config=TINY, **kw)


def test_vit_b32_text_tower_has_the_open_clip_parameter_count():
    enc = ClipTextEncoder("ViT-B-32")
    # token 49408*512 + positional 77*512 + 12 blocks * 3,152,384 + ln_final 1024 + projection 512*512
    expected = 49408 * 512 + 77 * 512 + 12 * 3_152_384 + 1024 + 512 * 512
    assert expected == 63_428_096
    assert sum(p.numel() for p in enc.parameters()) == expected
    assert enc.output_dim == 512


def test_tokenizer_is_clip_bpe_and_trims_after_the_longest_eot():
    enc = tiny_clip()
    ids = enc.tokenize(["walk", "none"])["tokens"]
    assert ids.shape == (2, 3)  # [SOT] word [EOT]: both labels are one BPE token
    assert ids[:, 0].tolist() == [49406, 49406] and ids[:, 2].tolist() == [49407, 49407]
    enc.trim_context = False
    assert enc.tokenize(["walk"])["tokens"].shape == (1, 77)


def test_trimmed_context_gives_the_same_embeddings_as_the_full_77():
    enc = tiny_clip().eval()
    trimmed = enc.encode(enc.tokenize(TEXTS))
    enc.trim_context = False
    full = enc.encode(enc.tokenize(TEXTS))
    assert enc.tokenize(TEXTS)["tokens"].shape[1] == 77
    torch.testing.assert_close(trimmed, full, atol=1e-5, rtol=1e-5)
    alone = torch.cat([enc.encode(enc.tokenize([t])) for t in TEXTS])
    torch.testing.assert_close(trimmed, alone, atol=1e-5, rtol=1e-5)
    assert not torch.allclose(trimmed[1], trimmed[2])


def test_local_weight_file_loads_with_clip_key_names(tmp_path):
    src = tiny_clip().eval()
    state = {f"text.{k}": v.contiguous() for k, v in src.tower.state_dict().items() if k != "attn_mask"}
    state["visual.conv1.weight"] = torch.zeros(2)  # a full CLIP file also holds the image tower
    path = tmp_path / "clip.safetensors"
    save_file(state, str(path))
    torch.manual_seed(123)
    loaded = ClipTextEncoder(config=TINY, pretrained=str(path)).eval()
    torch.testing.assert_close(loaded(TEXTS), src(TEXTS))
    with pytest.raises(FileNotFoundError, match="does not exist"):
        ClipTextEncoder(config=TINY, pretrained=str(tmp_path / "missing.safetensors"))


def test_pretrained_tag_offline_fails_with_instructions(monkeypatch, tmp_path):
    from huggingface_hub import constants

    monkeypatch.setattr(constants, "HF_HUB_OFFLINE", True)
    monkeypatch.setattr(constants, "HF_HUB_CACHE", str(tmp_path))  # nothing cached
    with pytest.raises(RuntimeError, match="text_pretrained=/path/to"):
        resolve_pretrained("ViT-B-32", "openai")
    with pytest.raises(ValueError, match="unknown pretrained tag"):
        resolve_pretrained("ViT-B-32", "no-such-tag")


def _text_recipes(*patterns: str) -> dict[str, dict]:
    """The model_args of every recipe under ``patterns`` whose model has a text branch."""
    found = {}
    for pattern in patterns:
        for path in sorted(RECIPES.glob(pattern)):
            init = yaml.safe_load(path.read_text())["model"]["init_args"]
            if init["model"] in TEXT_MODELS:
                found[path.relative_to(RECIPES).as_posix()] = init.get("model_args") or {}
    return found


def test_paper_recipes_start_from_openai_clip_and_fail_offline_before_building(monkeypatch, tmp_path):
    from huggingface_hub import constants
    from open_clip import transformer

    paper = _text_recipes("*.yaml", "or/*.yaml", "ablations/*.yaml", "official/*.yaml")
    # Table I rows, their OR variants, Tables III-V (+ Table IV's token-level variant), official GAP
    assert len(paper) == 4 + 4 * 3 + 14 + 1
    monkeypatch.setattr(constants, "HF_HUB_OFFLINE", True)
    monkeypatch.setattr(constants, "HF_HUB_CACHE", str(tmp_path))  # nothing cached

    def no_tower(*args, **kwargs):
        raise AssertionError("the 63 M-parameter tower was built before the missing weights were noticed")

    monkeypatch.setattr(transformer.TextTransformer, "__init__", no_tower)
    for recipe, args in paper.items():
        text = {k: args.get(k) for k in ("text_encoder", "text_config", "text_pretrained", "text_quick_gelu")}
        assert text == OPENAI_CLIP, recipe
        with pytest.raises(RuntimeError, match="text_pretrained=/path/to"):
            text_encoder_from_args("clip", "ViT-B-32", "openai", True, bool(args.get("freeze_text")))


def test_recipes_that_run_here_use_the_offline_sentence_bert():
    runnable = _text_recipes("quick/*.yaml", "quickstart.yaml")
    assert sorted(runnable) == [
        "quick/gap_ctrgcn.yaml",
        "quick/sasi_ctrgcn.yaml",
        "quick/sasi_ctrgcn_gt.yaml",
    ]
    for recipe, args in runnable.items():
        assert args["text_encoder"] == "sbert" and args["freeze_text"] is True, recipe
        assert "text_pretrained" not in args and "text_config" not in args, f"{recipe}: CLIP-only settings"


def test_sbert_encoder_matches_the_measured_minilm_similarities():
    from sasi_zoo.models.text.sbert_text import SbertTextEncoder

    enc = SbertTextEncoder().eval()
    with torch.no_grad():
        e = enc(["walk", "walking forward", "throw"])
    assert e.shape == (3, 384)
    torch.testing.assert_close(e.norm(dim=1), torch.ones(3))
    # environment notes: cosine "walk"/"walking forward" 0.725, "walk"/"throw" 0.309
    assert float(e[0] @ e[1]) == pytest.approx(0.725, abs=0.01)
    assert float(e[0] @ e[2]) == pytest.approx(0.309, abs=0.01)
    tokens = enc.tokenize(TEXTS)
    with torch.no_grad():
        subset = enc.encode(enc.select(tokens, torch.tensor([1, 3])))
        torch.testing.assert_close(subset, enc(["walk", "raise the right arm"]), atol=1e-5, rtol=1e-5)


def test_label_embedder_encodes_distinct_labels_once_and_matches_per_slot_encoding():
    enc = tiny_clip()
    bank = LabelEmbedder(enc, TEXTS).train()
    calls = []
    original = enc.encode
    enc.encode = lambda tokens: calls.append(tokens["tokens"].shape[0]) or original(tokens)
    labels = torch.tensor([[1, 1, 0, 0], [3, 1, 0, 0]])
    out = bank(labels)
    assert calls == [3]  # distinct labels {0, 1, 3}
    per_slot = torch.stack(
        [torch.stack([original(enc.tokenize([TEXTS[i]])).squeeze(0) for i in row]) for row in labels.tolist()]
    )
    torch.testing.assert_close(out, per_slot, atol=1e-5, rtol=1e-5)
    out.sum().backward()
    assert enc.tower.token_embedding.weight.grad is not None


def test_label_embedder_table_in_eval_and_when_frozen():
    enc = tiny_clip()
    bank = LabelEmbedder(enc, TEXTS)
    labels = torch.tensor([2, 4, 0])
    train_out = bank.train()(labels).detach()
    eval_out = bank.eval()(labels)
    assert not eval_out.requires_grad
    torch.testing.assert_close(eval_out, train_out)
    bank.train()(labels)  # a training step, then its weight update: the table must be rebuilt
    with torch.no_grad():
        enc.tower.text_projection.mul_(2)
    torch.testing.assert_close(bank.eval()(labels), 2 * train_out)
    enc.requires_grad_(False)
    assert bank.frozen and not bank.train()(labels).requires_grad
    with pytest.raises(IndexError, match="out of range"):
        bank(torch.tensor([len(TEXTS)]))


def test_table_is_refreshed_when_modes_are_set_without_train():
    """Lightning restores module modes by assigning ``.training``; the table must still not go stale."""
    enc = tiny_clip()
    bank = LabelEmbedder(enc, TEXTS)
    labels = torch.tensor([1, 2])
    before = bank.eval()(labels)
    for m in bank.modules():
        m.training = True
    bank(labels).sum().backward()  # a training step ...
    with torch.no_grad():
        enc.tower.text_projection.mul_(3)  # ... that changes the weights
    for m in bank.modules():
        m.training = False
    torch.testing.assert_close(bank(labels), 3 * before)


def test_onehot_source_skips_the_tokenizer():
    enc = tiny_clip()
    bank = LabelEmbedder(enc, TEXTS, source="onehot")
    assert not hasattr(bank, "tokens_tokens")
    out = bank(torch.tensor([[1, 2], [0, 1]]))
    assert out.shape == (2, 2, enc.output_dim)
    torch.testing.assert_close(out[0, 0], out[1, 1])
    out.sum().backward()
    assert bank.onehot.weight.grad is not None and enc.tower.token_embedding.weight.grad is None
