"""Dataset validation: run the preparation in collect mode and summarise what was found.

``check_dataset`` reads every file with ``skip_bad=True``, so that all bad inputs are listed at once (each
naming file and sid) instead of stopping at the first; ``data check`` prints the summary and exits non-zero
when there is any problem.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sasi_zoo.data.prepare import PrepareConfig, prepare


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
                f"classes: {s['num_classes']} holistic actions; {s['distinct_texts']} distinct label texts "
                f"merged into {s['merged_groups']} groups",
                f"sub-actions: {s['num_sub_actions']} (incl. 'none'); "
                f"max per sample {s['longest_sub_actions']} (slots {s['max_sub_actions']})",
            ]
            lines += [f"note: {n} {what}" for what, n in s.get("notes", {}).items()]
        lines.append(f"problems: {len(self.problems)}")
        lines += [f"  - {p}" for p in self.problems[:max_problems]]
        if len(self.problems) > max_problems:
            lines.append(f"  ... and {len(self.problems) - max_problems} more")
        return "\n".join(lines)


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
    return CheckReport(str(root), out.summary, list(out.problems))
