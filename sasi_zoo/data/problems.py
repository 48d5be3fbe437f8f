"""Bad-input bookkeeping shared by the reader, the motion loader and the preparation.

Every problem names the file and the BABEL sequence id it concerns. A :class:`ProblemLog` either raises
at the first problem (the default: nothing fails silently) or, when the user asked to skip bad
sequences (``skip_bad=True``), records it so that the caller drops the sequence and reports a counted
warning. A problem that drops a whole file (unreadable JSON) has ``whole_file=True`` and is counted
apart, so that a warning never says "1 bad sequence" for a file of thousands. Handled quirks of the real
release that are *not* errors (an ``end_t`` clipped to ``dur``, a ``"transition"`` label removed, ...) are
counted as notes so that ``data check`` can show them.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field


class BabelDataError(ValueError):
    """Bad input in a BABEL-format dataset: the message names the file, the sid and what to do."""


@dataclass(frozen=True)
class Problem:
    """One bad input: ``kind`` is a short category (``"missing_motion"``, ``"non_finite"``, ...)."""

    kind: str
    file: str
    sid: int | None
    message: str
    whole_file: bool = False

    def __str__(self) -> str:
        where = self.file if self.sid is None else f"{self.file}: sid {self.sid}"
        return f"{where}: {self.message}"


@dataclass
class ProblemLog:
    """Collects problems (``skip_bad=True``) or raises :class:`BabelDataError` at the first one."""

    skip_bad: bool = False
    problems: list[Problem] = field(default_factory=list)
    notes: Counter = field(default_factory=Counter)

    def report(self, kind: str, file: str, sid: int | None, message: str, whole_file: bool = False) -> None:
        problem = Problem(kind, str(file), sid, message, whole_file)
        if not self.skip_bad:
            raise BabelDataError(f"{problem} (pass skip_bad=True to skip such sequences with a warning)")
        self.problems.append(problem)

    def note(self, what: str, n: int = 1) -> None:
        self.notes[what] += n

    def counts(self) -> Counter:
        return Counter(p.kind for p in self.problems)

    def dropped(self) -> dict[str, int | list[str]]:
        """What the skipped problems dropped: ``{"sequences": n, "files": [file, ...]}``."""
        files = sorted({p.file for p in self.problems if p.whole_file})
        return {"sequences": sum(not p.whole_file for p in self.problems), "files": files}

    def summary(self) -> str:
        return ", ".join(f"{n} {kind}" for kind, n in sorted(self.counts().items()))


def dropped_text(dropped: dict) -> str:
    """``"2 bad sequence(s) and 1 whole file (every sequence of val.json)"`` for a warning."""
    parts = [f"{dropped.get('sequences', 0)} bad sequence(s)"]
    files = dropped.get("files") or []
    if files:
        parts.append(f"{len(files)} whole file(s) (every sequence of {', '.join(files)})")
    return " and ".join(parts)
