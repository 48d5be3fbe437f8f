"""How Sentence-BERT label merging treats the synthetic benchmark's paraphrases, per threshold.

Uses the DataModule's own grouping (:func:`sasi_zoo.data.labels.group_labels`: average linkage on cosine
distance, holistic and sub-action texts merged together) on every ``proc_label`` the generator can emit,
weighted by how often it is emitted (paraphrase ``k`` of a primitive with weight ``1 / (k + 1)``).

Reported per threshold (occurrence-weighted over sub-action labels):

* ``complete``: share of sub-action label occurrences that land in the group of their primitive's
  canonical label (paraphrases merged);
* ``pure``: share that land in a group whose occurrences mostly belong to their own primitive; ``pure*``
  counts mirror-image pairs (left/right variants) as one primitive;
* ``sub groups``: groups holding sub-action texts (57 primitives; 52 without the mirror distinction);
* ``holistic``: number of holistic groups (one per class when nothing splits) and classes merged with another.

    python benchmarks/synthetic_label_merging.py [--thresholds 0.7 0.75 0.8 0.85 0.9]
"""

from __future__ import annotations

import argparse
import os
from collections import Counter, defaultdict

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("TRANSFORMERS_OFFLINE", "1")

from sasi_zoo.data.labels import encode_texts, group_labels  # noqa: E402
from sasi_zoo.data.synthetic.labels import SEQ_LABELS, SUB_LABELS, process_label  # noqa: E402

MIRROR = {"turn_right": "turn_left", "side_step_right": "side_step_left", "raise_right_arm": "raise_left_arm"}


def emitted(table: dict) -> dict[str, Counter]:
    """owner -> Counter of proc_label -> emission probability."""
    out: dict[str, Counter] = {}
    for owner, (_, paras) in table.items():
        w = [1.0 / (k + 1) for k in range(len(paras))]
        c: Counter = Counter()
        for p, wk in zip(paras, w):
            c[process_label(p)] += wk / sum(w)
        out[owner] = c
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--thresholds", type=float, nargs="+", default=[0.7, 0.75, 0.8, 0.85, 0.9])
    args = ap.parse_args()
    sub = emitted(SUB_LABELS)
    seq = {k: v for k, v in emitted(SEQ_LABELS).items() if k not in SUB_LABELS}
    seq_singles = {k: v for k, v in emitted(SEQ_LABELS).items() if k in SUB_LABELS}
    counts: Counter = Counter()
    for c in list(sub.values()) + list(seq.values()) + list(seq_singles.values()):
        counts.update({t: round(1000 * p) for t, p in c.items()})
    texts = sorted(counts)
    emb = encode_texts(texts)
    print(f"{len(texts)} distinct proc_label texts ({sum(len(c) for c in sub.values())} sub-action)")
    print("threshold  complete  pure   pure*  sub_groups  holistic_groups  holistic_merged")
    for thr in args.thresholds:
        name = group_labels(texts, emb, thr, counts)
        group_owner: dict[str, Counter] = defaultdict(Counter)
        group_owner_m: dict[str, Counter] = defaultdict(Counter)
        for owner, c in sub.items():
            for t, p in c.items():
                group_owner[name[t]][owner] += p
                group_owner_m[name[t]][MIRROR.get(owner, owner)] += p
        total = complete = pure = pure_m = 0.0
        for owner, c in sub.items():
            canon = name[process_label(SUB_LABELS[owner][1][0])]
            for t, p in c.items():
                total += p
                complete += p * (name[t] == canon)
                pure += p * (group_owner[name[t]].most_common(1)[0][0] == owner)
                pure_m += p * (group_owner_m[name[t]].most_common(1)[0][0] == MIRROR.get(owner, owner))
        hol_groups: dict[str, set] = defaultdict(set)
        for owner, c in {**seq, **seq_singles}.items():
            for t in c:
                hol_groups[name[t]].add(owner)
        merged = sorted({o for g in hol_groups.values() if len(g) > 1 for o in g})
        print(
            f"{thr:9.2f}  {complete / total:8.3f}  {pure / total:.3f}  {pure_m / total:.3f}  "
            f"{len(group_owner):10d}  {len(hol_groups):15d}  {len(merged)} {merged if merged else ''}"
        )


if __name__ == "__main__":
    main()
