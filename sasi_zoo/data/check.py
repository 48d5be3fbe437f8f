"""Dataset validation: run the preparation in collect mode and summarise what was found.

``check_dataset`` reads every file with ``skip_bad=True``, so that all bad inputs are listed at once (each
naming file and sid) instead of stopping at the first; ``data check`` prints the summary and exits non-zero
when there is any problem. A split without a usable sample is a problem too. On the synthetic benchmark,
whose generator knows the canonical class of every label text, the summary also scores the label merging
against that truth (:mod:`sasi_zoo.data.merge_quality`).
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sasi_zoo.data.merge_quality import level_quality
from sasi_zoo.data.prepare import PrepareConfig, empty_splits, prepare


@dataclass
class CheckReport:
    root: str
    summary: dict[str, Any]
    problems: list[str]

    @property
    def ok(self) -> bool:
        return not self.problems

    def format(self, max_problems: int = 50) -> str:
        s = self.summary
        seq, smp = s.get("sequences", {}), s.get("samples", {})
        lines = [f"dataset: {self.root}"]
        if seq:
            lines += [
                f"sequences: train.json {seq.get('train', 0)}, val.json {seq.get('test', 0)} (test set), "
                f"test.json {seq.get('hidden', 0)} (labels hidden, not used)",
                f"samples: train {smp.get('train', 0)} (incl. validation hold-out), "
                f"test {smp.get('test', 0)}",
                f"frames: {s['frames_30fps']} at 30 fps ({s['seconds'] / 3600:.2f} h)",
                f"classes: {s['num_classes']} holistic actions",
                f"sub-actions: {s['num_sub_actions']} (incl. 'none'); "
                f"max per sample {s['longest_sub_actions']} (slots {s['max_sub_actions']})",
            ]
            lines += _merging_lines(s.get("label_merging"), s.get("merge_quality"))
            lines += [f"note: {n} {what}" for what, n in s.get("notes", {}).items()]
        lines.append(f"problems: {len(self.problems)}")
        lines += [f"  - {p}" for p in self.problems[:max_problems]]
        if len(self.problems) > max_problems:
            lines.append(f"  ... and {len(self.problems) - max_problems} more")
        return "\n".join(lines)


def _merging_lines(merging: dict[str, Any] | None, quality: dict[str, Any] | None) -> list[str]:
    if not merging:
        return []
    rule = "off" if merging["threshold"] is None else f"{merging['method']}, threshold {merging['threshold']}"
    lines = [f"label merging ({rule}); class sets from train.json only, val.json texts mapped onto them:"]
    for level, title in (("actions", "holistic"), ("sub_actions", "sub-actions")):
        m = merging[level]
        new = m["test_texts"] - m["test_texts_in_train"]
        lines.append(
            f"  {title}: {m['train_texts']} train texts -> {m['groups']} groups; val.json {m['test_texts']} "
            f"texts, {new} not in train.json: {m['test_texts_mapped']} mapped, {m['test_texts_unseen']} "
            f"unseen ({m['test_occurrences_unseen']} occurrences)"
        )
    if quality:
        lines.append("label merging against the generator's ground truth (train.json occurrences):")
        for level, title in (("actions", "holistic"), ("sub_actions", "sub-actions")):
            q = quality[level]
            lines.append(
                f"  {title}: purity {q['purity']:.3f}, {q['groups']} groups for {q['classes']} classes "
                f"({q['groups'] / max(q['classes'], 1):.2f}x), ARI {q['ari']:.3f}; val.json texts not in "
                f"train.json: {q['test_new_correct']} of {q['test_new_occurrences']} occurrences mapped right"
            )
    return lines


def ground_truth_classes(root: str | Path) -> dict[str, dict[str, str]] | None:
    """The canonical class of every label text when ``root`` holds the synthetic benchmark of this
    generator version (its manifest says so), else None."""
    from sasi_zoo.data.synthetic.labels import text_classes
    from sasi_zoo.data.synthetic.writer import GENERATOR_VERSION, MANIFEST

    manifest = Path(root) / MANIFEST
    try:
        meta = json.loads(manifest.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(meta, dict) or meta.get("generator") != "sasi_zoo.data.synthetic":
        return None
    return text_classes() if meta.get("version") == GENERATOR_VERSION else None


def merge_quality(summary: dict[str, Any], truth: dict[str, dict[str, str]]) -> dict[str, Any]:
    """:func:`sasi_zoo.data.merge_quality.level_quality` of both vocabularies of a preparation summary."""
    merging = summary["label_merging"]
    return {level: level_quality(merging[level]["texts"], truth[level]) for level in truth}


def check_dataset(
    root: str | Path,
    *,
    motion_root: str | None = None,
    cache_dir: str | Path | None = None,
    progress: bool | None = None,
    **config: Any,
) -> CheckReport:
    """Validate a BABEL-format folder; ``config`` are further :class:`PrepareConfig` fields."""
    cfg = PrepareConfig(root=str(root), motion_root=motion_root, skip_bad=True, **config)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            out = prepare(cfg, cache_dir, progress)
    except OSError as e:  # incl. FileNotFoundError: a missing release file or text model
        return CheckReport(str(root), {}, [str(e)])
    summary = dict(out.summary)
    truth = ground_truth_classes(root) if cfg.label_level == "proc_label" else None
    if truth is not None and "label_merging" in summary:
        summary["merge_quality"] = merge_quality(summary, truth)
    return CheckReport(str(root), summary, [*out.problems, *empty_splits(out, cfg)])
