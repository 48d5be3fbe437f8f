"""GAP + CTR-GCN: parameter counts against the official model, the text branch kept out of inference, the
multi-part contrastive loss against a hand computation, gradients, prompts, descriptions and the task."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import pytest
import torch

import sasi_zoo.models.gap_descriptions as gd
from sasi_zoo.data.synthetic.grammar import ACTIONS
from sasi_zoo.data.synthetic.labels import LEMMAS, SEQ_LABELS, process_label
from sasi_zoo.models import create_model, tiny_config
from sasi_zoo.models.backbones.base import count_parameters
from sasi_zoo.models.gap import GAPCTRGCN, PromptVocabulary, multipart_kl_loss
from sasi_zoo.models.gap_descriptions import (
    SYNTHETIC,
    class_descriptions,
    coverage,
    describe,
    global_prompts,
    lookup,
    part_prompts,
)
from sasi_zoo.tasks.gap import GAPTask

# A one-layer text tower with CLIP ViT-B-32's output width (512): the heads then have the official sizes.
TEXT_512 = {"width": 16, "layers": 1, "heads": 2, "output_dim": 512}
LABELS = ["walk", "sit on a chair", "wave", "juggle flaming torches"]


def tiny(**kw) -> GAPCTRGCN:
    torch.manual_seed(0)
    return create_model("gap_ctrgcn", **{**tiny_config("gap_ctrgcn"), **kw})


@pytest.mark.parametrize(("num_classes", "expected"), [(60, 2_104_447), (120, 2_119_867)])
def test_skeleton_and_heads_match_the_official_count(num_classes, expected):
    # counted as: every parameter of the network except those of the text encoder (``model.text``)
    model = create_model("gap_ctrgcn", num_classes=num_classes, text_config=TEXT_512)
    assert count_parameters(model) - count_parameters(model.text) == expected


def test_inference_path_is_exactly_ctrgcn():
    model = create_model("gap_ctrgcn", num_classes=60, text_config=TEXT_512)
    (x,) = model.example_inputs(batch_size=2, num_frames=8)
    model(x).sum().backward()
    used = sum(p.numel() for p in model.parameters() if p.grad is not None)
    assert used == 1_446_522 == count_parameters(create_model("ctrgcn", num_classes=60))
    assert all(p.grad is None for p in model.text.parameters())
    assert model.heads.logit_scale.grad is None and model.heads.global_head.weight.grad is None


def test_forward_never_calls_the_text_encoder(monkeypatch):
    model = tiny()
    (x,) = model.example_inputs(batch_size=2, num_frames=16)

    def refuse(*args, **kwargs):
        raise AssertionError("the text encoder was called")

    monkeypatch.setattr(model.text.encoder, "encode", refuse)
    for training in (True, False):
        model.train(training)
        assert model(x).shape == (2, model.num_classes)
    model.train()
    with pytest.raises(AssertionError, match="text encoder was called"):
        model.forward_train(x, torch.tensor([0, 1]))  # the patch is effective: training does encode


def _hand_kl_loss(f, t, y, s):
    """Independent: cosines, softmax(10 G) targets and both KL directions written out with ``math``."""
    unit = [[v / math.sqrt(sum(u * u for u in row)) for v in row] for row in f]
    tunit = [[v / math.sqrt(sum(u * u for u in row)) for v in row] for row in t]
    b = len(y)
    logits = [[s * sum(a * c for a, c in zip(unit[i], tunit[k])) for k in range(b)] for i in range(b)]

    def softmax(row):
        e = [math.exp(v) for v in row]
        return [v / sum(e) for v in e]

    def kl(rows):
        total = 0.0
        for i in range(b):
            p = softmax([10.0 * (y[i] == y[k]) for k in range(b)])
            q = softmax(rows[i])
            total += sum(p[k] * (math.log(p[k]) - math.log(q[k])) for k in range(b))
        return total / b

    transposed = [[logits[k][i] for k in range(b)] for i in range(b)]
    return (kl(logits) + kl(transposed)) / 2


def test_contrastive_loss_matches_a_hand_computation():
    f = [[1.0, 0.0], [0.0, 2.0], [1.0, 1.0]]
    t = [[3.0, 0.0], [1.0, 0.0], [0.0, 1.0]]
    y = [0, 0, 1]  # two samples of class 0
    got = multipart_kl_loss(torch.tensor(f), torch.tensor(t), torch.tensor(y), torch.tensor(2.0))
    assert got.item() == pytest.approx(_hand_kl_loss(f, t, y, 2.0), rel=1e-5)


def test_total_loss_weights_and_gradients():
    model = tiny(alpha=0.8)
    (x,) = model.example_inputs(batch_size=4, num_frames=16)
    y = torch.tensor([0, 2, 0, 1])
    torch.manual_seed(1)
    logits, losses = model.forward_train(x, y)
    assert set(losses) == {"ce", "gap_contrastive"} and torch.isfinite(sum(losses.values()))

    # recompute alpha * (1/5) sum_j L_j from the same sampled prompts (same seed -> same synonyms)
    with torch.no_grad():
        torch.manual_seed(1)
        features = model.forward_features(x)
        ids = model.prompts.sample(y)
        emb, texts = model.heads(features), model.text(ids)
        per_type = [
            multipart_kl_loss(emb[:, j], texts[:, j], y, model.heads.logit_scale[0, j]) for j in range(5)
        ]
    assert losses["gap_contrastive"].item() == pytest.approx(0.8 * sum(per_type).item() / 5, rel=1e-5)

    sum(losses.values()).backward()
    assert (model.heads.logit_scale.grad.abs() > 0).all()  # every one of the five scales is trained
    for head in [model.heads.global_head, *model.heads.parts]:
        assert head.weight.grad.abs().sum() > 0
    assert model.text.encoder.tower.token_embedding.weight.grad.abs().sum() > 0
    assert model.fc.weight.grad.abs().sum() > 0


def test_logit_scale_is_linear_and_initialised_like_gap():
    model = tiny()
    assert model.heads.logit_scale.shape == (1, 5)
    assert torch.allclose(model.heads.logit_scale, torch.full((1, 5), math.log(1 / 0.07)))
    f, t, y = torch.randn(3, 8), torch.randn(3, 8), torch.tensor([0, 1, 1])
    # linear use: scaling s by 2 equals doubling the cosine logits, not exp(2 s)
    ref = _hand_kl_loss(f.tolist(), t.tolist(), y.tolist(), 2 * 2.659)
    assert multipart_kl_loss(f, t, y, 2 * 2.659).item() == pytest.approx(ref, rel=1e-5)


def test_part_and_global_prompts():
    walk = describe("walk")
    assert part_prompts(walk) == [
        "walk,head looks forward",
        "walk arms swing at the sides",
        "walk,hip sways with each step",
        "walk,legs step forward in turn, feet push off the ground",
    ]
    assert global_prompts(walk)[0] == "walk" and "stroll" in global_prompts(walk)

    vocab = PromptVocabulary([walk, describe("wave")])
    y = torch.zeros(300, dtype=torch.long)
    ids = vocab.sample(y)
    drawn = {vocab.texts[i] for i in ids[:, 0].tolist()}
    assert drawn == set(global_prompts(walk))  # a random synonym per sample, every candidate reachable
    assert [vocab.texts[i] for i in ids[0, 1:].tolist()] == part_prompts(walk)
    wave_ids = vocab.sample(torch.ones(50, dtype=torch.long))
    assert {vocab.texts[i] for i in wave_ids[:, 0].tolist()} <= set(global_prompts(describe("wave")))


def test_every_synthetic_action_has_a_hand_written_description():
    assert set(SYNTHETIC) == {a.name for a in ACTIONS}
    for action in ACTIONS:
        for paraphrase in SEQ_LABELS[action.name][1]:
            assert lookup(paraphrase) is SYNTHETIC[action.name], paraphrase
    desc = describe("go jog")  # the lemmatised group name of the generated data
    assert desc.name == "go jog" and desc.head == SYNTHETIC["go_jogging"].head


def test_template_fallback_for_unknown_classes():
    assert coverage(LABELS) == ["juggle flaming torches"]
    desc = describe("juggle flaming torches")
    assert desc.head == "the head moves as a person does juggle flaming torches"
    assert global_prompts(desc) == ["juggle flaming torches"]
    with pytest.raises(KeyError, match="juggle flaming torches"):
        describe("juggle flaming torches", fallback=False)


def test_task_trains_with_text_and_evaluates_without():
    torch.manual_seed(0)
    model_args = {k: v for k, v in tiny_config("gap_ctrgcn").items()}
    task = GAPTask(
        model_args=model_args, num_classes=4, in_channels=3, label_maps={"actions": LABELS}, text_lr_ratio=0.5
    )
    assert task.net.prompts.texts[0] == "walk" and "walk,head looks forward" in task.net.prompts.texts
    assert class_descriptions(LABELS)[3][1].startswith("the head moves")
    (x,) = task.net.example_inputs(batch_size=3, num_frames=16)
    batch = {"x": x, "y": torch.tensor([0, 3, 0])}
    task.train()
    _, losses = task.shared_step(batch)
    assert set(losses) == {"ce", "gap_contrastive"}
    task.eval()
    task.net.text.encoder.encode = None  # would fail if called
    _, losses = task.shared_step(batch)
    assert set(losses) == {"ce"}
    groups = task.param_groups()
    text = {id(p) for p in task.net.text.parameters()}
    assert {id(p) for p in groups[1]["params"]} == text and groups[1]["lr"] == pytest.approx(0.05)


def test_descriptions_are_package_data_read_without_the_data_layer():
    source = Path(gd.__file__)
    imports = [
        n for n in ast.walk(ast.parse(source.read_text())) if isinstance(n, (ast.Import, ast.ImportFrom))
    ]
    names = [a.name for n in imports for a in n.names] + [
        n.module or "" for n in imports if isinstance(n, ast.ImportFrom)
    ]
    assert not [m for m in names if m.startswith("sasi_zoo.data")]
    assert len(source.read_text().splitlines()) < 200  # the ~470 lines of texts live in the JSON file
    pyproject = (source.parents[2] / "pyproject.toml").read_text()
    assert '[tool.setuptools.package-data]\n"sasi_zoo.models" = ["gap_descriptions.json"]' in pyproject
    assert source.with_name(gd.DATA_FILE).is_file()
    # the JSON's lemma table is the data layer's, so matching normalises exactly like proc_label
    assert gd.load_descriptions()["lemmas"] == LEMMAS
    for text in ["Walking-Around!", "the man runs / jogs", "sits down on a chair", "Tidies up, quickly"]:
        words = process_label(text.replace("-", " ").replace("/", " ")).split()
        assert gd.match_key(text) == " ".join(w for w in words if w not in ("a", "an", "the"))


def test_descriptions_give_the_same_outputs_as_the_former_code():
    """Expected values copied from the Python tables that the JSON file replaced (commit d0a9262)."""
    assert len(SYNTHETIC) == 36
    fetch, walking, juggle = class_descriptions(["fetch an object", "walking", "juggle flaming torches"])
    assert fetch == [
        "fetch an object", "head looks down at the object, then ahead",
        "hand reaches down and grasps the object, arm lifts it to the chest", "hip bends forward, then turns",
        "legs walk to the object, knees bend, then walk back", "fetch", "fetching an object",
        "fetches an object", "get an object", "go and get something", "retrieve an item",
    ]  # fmt: skip
    assert walking == [
        "walking", "head looks forward", "arms swing at the sides", "hip sways with each step",
        "legs step forward in turn, feet push off the ground", "walk", "walks", "walk straight",
        "walking along", "walk along", "walk on", "walk forward", "stroll",
    ]  # fmt: skip
    assert juggle[1] == "the head moves as a person does juggle flaming torches"
    assert lookup("Fetches an object") is SYNTHETIC["fetch_object"]
    assert describe("martial art").hands == "fists and open hands strike and block"
