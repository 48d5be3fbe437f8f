"""``ArtifactError``: a model folder, Hub snapshot or checkpoint that cannot be loaded as it is (issue 13)."""

from __future__ import annotations


class ArtifactError(ValueError):
    """A damaged or inconsistent artifact; the one-line message names the file and what to do, the original
    exception is chained (``__cause__``)."""


def reason(err: BaseException) -> str:
    """The first line of ``err``'s message, or its type when it has none."""
    text = str(err).strip()
    return f"{type(err).__name__}: {text.splitlines()[0][:300]}" if text else type(err).__name__
