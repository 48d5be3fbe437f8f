"""Model cards (``README.md`` of a model folder), built with huggingface_hub's ``ModelCard``.

The YAML front matter (``ModelCardData``) has ``library_name: sasi_zoo``, the licence, tags, the dataset,
the metric and a ``model-index`` with one ``EvalResult`` per observation ratio (top-1 on the test split;
``metric_config`` is the ratio tag, ``metric_args`` holds the ratio and the recipe). The text gives the
recipe, the parameter count, the protocol, the deviations from the paper (the ``Deviations`` paragraph
of the model's own docstring), how to load the model, and the citation.
"""

from __future__ import annotations

import sys
from typing import Any

from huggingface_hub import EvalResult, ModelCard, ModelCardData

from sasi_zoo.models.registry import model_module

DEFAULT_LICENSE = "cc-by-nc-4.0"  # BABEL/AMASS and several official backbones are non-commercial
TASK = "skeleton-based-early-action-recognition"
SASI_BIBTEX = """@misc{cao2025sasi,
  title  = {SASI: Leveraging Sub-Action Semantics for Robust Early Action Recognition in Human-Robot
            Interaction},
  author = {Cao, Yongpeng and Hirano, Masahiro and Kim, Hyuno and Yamakawa, Yuji},
}"""


def model_index(config: dict[str, Any], name: str) -> list[EvalResult]:
    """One ``EvalResult`` (top-1, in %) per observation ratio of ``config["results"]``."""
    results = config.get("results") or {}
    metrics = results.get("metrics") or {}
    dataset = _dataset(config)
    ratios = results.get("test_ratios") or {}
    recipe = config.get("recipe") or "unknown"
    out = []
    for tag, values in metrics.items():
        if "top1" not in values:
            continue
        out.append(
            EvalResult(
                task_type=TASK,
                task_name="early action recognition",
                dataset_type=dataset,
                dataset_name=dataset,
                dataset_split=results.get("split", "test"),
                metric_type="accuracy",
                metric_name=f"top-1 @ OR {tag[2:]}%",
                metric_config=tag,
                metric_value=round(100 * float(values["top1"]), 2),
                metric_args={"observation_ratio": ratios.get(tag, int(tag[2:]) / 100), "recipe": recipe},
            )
        )
    return out


def build_card(
    config: dict[str, Any], repo_id: str | None = None, recipe_text: str | None = None
) -> ModelCard:
    """The model card of a model folder's ``config``."""
    name = repo_id or config["architecture"]
    evals = model_index(config, name)
    data = ModelCardData(
        library_name="sasi_zoo",
        license=config.get("license") or DEFAULT_LICENSE,
        tags=[
            "skeleton-based-action-recognition",
            "early-action-recognition",
            "sasi_zoo",
            config["architecture"],
        ],
        datasets=[_dataset(config)],
        metrics=["accuracy"],
        model_name=name,
        eval_results=evals or None,
    )
    body = _body(config, name, recipe_text)  # a template variable: braces in it are never Jinja syntax
    return ModelCard.from_template(data, template_str="---\n{{ card_data }}\n---\n\n{{ body }}\n", body=body)


def _dataset(config: dict[str, Any]) -> str:
    dataset = (config.get("preprocessing") or {}).get("dataset") or {}
    return str(dataset.get("name") or "unknown")


def _body(config: dict[str, Any], name: str, recipe_text: str | None) -> str:
    arch = config["architecture"]
    pre = config.get("preprocessing") or {}
    lines = [
        f"# {name}",
        "",
        f"`{arch}` of sasi_zoo, the model zoo for skeleton-based early action recognition.",
    ]
    lines += ["", "## Results", "", _results_table(config), "", "## Recipe", ""]
    recipe = config.get("recipe")
    lines.append(f"Trained with `python -m sasi_zoo fit {recipe}`." if recipe else "Recipe unknown.")
    if recipe_text:
        lines += ["", "```yaml", recipe_text.rstrip(), "```"]
    lines += [
        "",
        "## Model",
        "",
        f"* parameters: {config.get('num_parameters', 0):,} (segmenter and text tower included)",
        f"* constructor arguments: `{_short(config.get('model_args'))}`",
    ]
    if config.get("inference_only"):
        lines[-2] = f"* parameters: {config.get('num_parameters', 0):,} (segmenter included, no text tower)"
        lines.append(
            "* **inference only**: the text tower is not stored (label embeddings in "
            "`text_table.safetensors`); it loads without the text encoder's weights but cannot be fine-tuned"
        )
    if config.get("storage_dtype", "float32") != "float32":
        lines.append(f"* weights stored in {config['storage_dtype']}, loaded as float32")
    if config.get("segmenter"):
        lines.append(
            "* frozen sub-action segmenter in `segmenter/`, label embeddings in `text_table.safetensors`"
        )
    source = config.get("sub_action_source") or {}
    if source.get("kind") == "ground_truth":
        lines.append(
            "* **oracle model**: trained and tested on ground-truth sub-actions (simulated segmentation "
            f"accuracy {source.get('segmentation_accuracy')}); it needs sub-action inputs, and its numbers "
            "are not those of a real pipeline"
        )
    elif source:
        lines.append(f"* sub-action source in training: `{source}`")
    lines += ["", "## Protocol", "", _protocol(pre, config), "", "## Deviations from the paper", ""]
    lines += [deviations(arch, config.get("model_args") or {}), "", "## How to load", "", "```python"]
    where = name if "/" in name else "path/to/this/folder"
    lines += [
        "import sasi_zoo",
        "",
        f'model = sasi_zoo.from_pretrained("{where}")  # a Hub id or a local folder',
    ]
    call = "model(x, valid_len)" if config.get("segmenter") else "model(x)"
    lines += [f"logits = {call}  # x: (N, C, T, V=25, M=1)", "```", "", "## Citation", "", "```bibtex"]
    lines += [SASI_BIBTEX, "```", "", _paper(arch, config.get("model_args") or {}), ""]
    return "\n".join(lines)


def _results_table(config: dict[str, Any]) -> str:
    metrics = (config.get("results") or {}).get("metrics") or {}
    if not metrics:
        return "No test results recorded with this model."
    rows = [
        "| observation ratio | top-1 (%) | top-5 (%) | class-balanced top-1 (%) | samples |",
        "|---|---|---|---|---|",
    ]
    for tag, v in metrics.items():
        cells = [f"{100 * v[k]:.1f}" if k in v else "-" for k in ("top1", "top5", "top1_macro")]
        rows.append(f"| {tag[2:]} % | " + " | ".join(cells) + f" | {v.get('num_samples', '-')} |")
    return "\n".join(rows)


def _protocol(pre: dict[str, Any], config: dict[str, Any]) -> str:
    if not pre:
        return "Preprocessing unknown (the model was saved without its data settings)."
    cleansing = pre.get("label_cleansing") or {}
    dataset = pre.get("dataset") or {}
    return (
        f"{pre.get('layout')} joints at {pre.get('fps')} fps, centred on joint {pre.get('centering')}, "
        f"{pre.get('num_frames')} frames (observation-ratio policy `{pre.get('or_policy')}`, timestamp "
        f"channel {pre.get('use_timestamp')}); labels: {_short(cleansing)}. Data: {dataset.get('name')} "
        f"({dataset.get('num_sequences')} sequences, fingerprint `{dataset.get('fingerprint')}`). Tested on "
        "the reported test split at every observation ratio (the first OR % of each sequence); the "
        "checkpoint was selected on a hold-out of the training split."
    )


def _docstring(arch: str) -> str:
    try:
        module = sys.modules.get(model_module(arch))
    except KeyError:
        return ""
    return (module.__doc__ or "") if module else ""


def _paragraph(doc: str, starts: tuple[str, ...]) -> str:
    """The paragraph of ``doc`` whose first line starts with one of ``starts`` (with its bullet list)."""
    blocks = doc.split("\n\n")
    for i, block in enumerate(blocks):
        if block.strip().startswith(starts):
            out = [block.strip()]
            for nxt in blocks[i + 1 :]:
                if not nxt.strip().startswith(("*", "-")):
                    break
                out.append(nxt.strip())
            return "\n\n".join(out)
    return ""


def deviations(arch: str, model_args: dict[str, Any]) -> str:
    """The ``Deviations`` paragraph of the model's docstring (SASI: of its backbone too)."""
    own = _paragraph(_docstring(arch), ("Deviations", "Deliberate deviations"))
    where = f"`{arch}`: every open choice of the paper and its default is listed in `{model_module(arch)}`."
    parts = [own or where]
    backbone = _backbone(arch, model_args)
    if backbone:
        parts.append(f"Backbone `{backbone}`: " + _paragraph(_docstring(backbone), ("Deviations",)))
    return "\n\n".join(p for p in parts if p.strip())


def _paper(arch: str, model_args: dict[str, Any]) -> str:
    backbone = _backbone(arch, model_args)
    names = [arch] + ([backbone] if backbone else [])
    papers = [_paragraph(_docstring(n), ("Paper:",)) for n in names]
    return "\n\n".join(p for p in papers if p)


def _backbone(arch: str, model_args: dict[str, Any]) -> str | None:
    """The backbone of SASI and GAP (``sasi_ctrgcn`` -> ``ctrgcn``), None for the others."""
    if model_args.get("backbone"):
        return str(model_args["backbone"])
    for prefix in ("sasi_", "gap_"):
        if arch.startswith(prefix):
            return arch[len(prefix) :]
    return None


def _short(value: Any, limit: int = 300) -> str:
    text = str(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."
