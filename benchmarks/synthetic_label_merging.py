"""Label merging against the synthetic benchmark's ground truth, per method and threshold.

Reads ``train.json`` and ``val.json`` of a synthetic benchmark folder exactly as the DataModule does
(:func:`sasi_zoo.data.prepare.sequence_texts`, no motion is loaded), builds the holistic and sub-action
class sets with :func:`sasi_zoo.data.label_sets.class_maps` and scores them with
:func:`sasi_zoo.data.merge_quality.level_quality` against the canonical class of every text
(:func:`sasi_zoo.data.synthetic.labels.text_classes`), over the training occurrences: purity, groups
against true classes, adjusted Rand index. The ``founding`` row is the founding code's rule for
comparison: embeddings only at 0.8, holistic and sub-action texts of train.json **and** val.json clustered
together, and the sequence label used as the sub-action of a sequence without ``frame_ann``.

    python benchmarks/synthetic_label_merging.py --root data/synthetic [--thresholds 0.4 0.5 0.6 0.7 0.8]
"""

from __future__ import annotations

import argparse
import os
from collections import Counter
from pathlib import Path

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("TRANSFORMERS_OFFLINE", "1")

from sasi_zoo.data.babel import read_babel  # noqa: E402
from sasi_zoo.data.cache import cache_key  # noqa: E402
from sasi_zoo.data.label_merging import TextEvidence, group_texts  # noqa: E402
from sasi_zoo.data.label_sets import LEVELS, SequenceTexts, class_maps, split_evidence  # noqa: E402
from sasi_zoo.data.labels import DEFAULT_TEXT_MODEL, cached_embeddings, label_text  # noqa: E402
from sasi_zoo.data.merge_quality import level_quality  # noqa: E402
from sasi_zoo.data.prepare import RELEASE_DIR, SPLIT_FILES, default_cache_dir, sequence_texts  # noqa: E402
from sasi_zoo.data.problems import ProblemLog  # noqa: E402
from sasi_zoo.data.synthetic.labels import text_classes  # noqa: E402


def read_texts(root: Path) -> tuple[dict[str, list[SequenceTexts]], dict[str, list[SequenceTexts]]]:
    """Per split: the DataModule's texts, and the founding code's (sequence label as sub-action)."""
    log = ProblemLog(skip_bad=True)
    ours, founding = {}, {}
    for split, name in SPLIT_FILES.items():
        seqs = read_babel(root / RELEASE_DIR / name, log=log)
        ours[split] = [sequence_texts(s, "proc_label", log) for s in seqs]
        founding[split] = [
            SequenceTexts(t.holistic, [(label_text(lab, "proc_label"), lab) for lab in s.frame_labels])
            if t.holistic and not s.has_frame_ann
            else t
            for s, t in zip(seqs, ours[split])
        ]
    return ours, founding


def founding_maps(texts: dict[str, list[SequenceTexts]], cache_dir: Path) -> dict[str, dict[str, str]]:
    """The founding rule: one embedding-only clustering (0.8) of every train and val text together."""
    pooled = TextEvidence()
    for split in texts.values():
        for level in split_evidence(split).values():
            pooled.counts.update(level.counts)
    train = split_evidence(texts["train"])
    counts = train["actions"].counts + train["sub_actions"].counts
    pooled.counts = Counter({t: counts.get(t, 0) for t in pooled.counts})
    distinct = sorted(pooled.counts)
    emb_file = cache_dir / "embeddings" / f"{cache_key({'text_model': DEFAULT_TEXT_MODEL})}.npz"
    emb = cached_embeddings(distinct, DEFAULT_TEXT_MODEL, emb_file)
    groups = group_texts(distinct, emb, pooled, 0.8, "embedding")
    return {level: groups for level in LEVELS}


def scores(texts: dict[str, list[SequenceTexts]], maps: dict[str, dict], truth: dict) -> dict:
    ev = {split: split_evidence(seqs) for split, seqs in texts.items()}
    out = {}
    for level in LEVELS:
        tr, te = ev["train"][level].counts, ev["test"][level].counts
        table = {t: [tr.get(t, 0), te.get(t, 0), maps[level].get(t)] for t in set(tr) | set(te)}
        out[level] = level_quality(table, truth[level])
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--root", default="data/synthetic")
    ap.add_argument("--cache-dir", default=None, help="embedding cache (default <root>/.sasi_cache)")
    ap.add_argument("--methods", nargs="+", default=["evidence", "embedding"])
    ap.add_argument("--thresholds", type=float, nargs="+", default=[0.4, 0.5, 0.6, 0.7, 0.8])
    args = ap.parse_args()
    root = Path(args.root)
    cache_dir = Path(args.cache_dir) if args.cache_dir else default_cache_dir(root)
    truth = text_classes()
    ours, founding = read_texts(root)
    rows = [("founding", 0.8, scores(founding, founding_maps(founding, cache_dir), truth))]
    for method in args.methods:
        for thr in args.thresholds:
            maps, _ = class_maps(ours["train"], ours["test"], thr, method, DEFAULT_TEXT_MODEL, cache_dir)
            rows.append((method, thr, scores(ours, maps, truth)))
    head = "purity | groups / classes | ARI"
    print(f"| method | threshold | holistic {head} | sub-action {head} |")
    print("|---|---|---|---|---|---|---|---|")
    for method, thr, s in rows:
        cells = [
            f"{q['purity']:.3f} | {q['groups']} / {q['classes']} ({q['groups'] / q['classes']:.2f}x) | "
            f"{q['ari']:.3f}"
            for q in (s["actions"], s["sub_actions"])
        ]
        print(f"| {method} | {thr} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
