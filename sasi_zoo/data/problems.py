"""Bad-input bookkeeping shared by the reader, the motion loader and the preparation.

Every problem names the file and the BABEL sequence id it concerns. A :class:`ProblemLog` either raises
at the first problem (the default: nothing fails silently) or, when the user asked to skip bad
sequences (``skip_bad=True``), records it so that the caller drops the sequence and reports a counted
warning. Handled quirks of the real release that are *not* errors (an ``end_t`` clipped to ``dur``, a
``"transition"`` label removed, ...) are counted as notes so that ``data check`` can show them.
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

    def __str__(self) -> str:
        where = self.file if self.sid is None else f"{self.file}: sid {self.sid}"
        return f"{where}: {self.message}"


@dataclass
class ProblemLog:
    """Collects problems (``skip_bad=True``) or raises :class:`BabelDataError` at the first one."""

    skip_bad: bool = False
    problems: list[Problem] = field(default_factory=list)
    notes: Counter = field(default_factory=Counter)

    def report(self, kind: str, file: str, sid: int | None, message: str) -> None:
        problem = Problem(kind, str(file), sid, message)
        if not self.skip_bad:
            raise BabelDataError(f"{problem} (pass skip_bad=True to skip such sequences with a warning)")
        self.problems.append(problem)

    def note(self, what: str, n: int = 1) -> None:
        self.notes[what] += n

    def counts(self) -> Counter:
        return Counter(p.kind for p in self.problems)

    def summary(self) -> str:
        return ", ".join(f"{n} {kind}" for kind, n in sorted(self.counts().items()))
