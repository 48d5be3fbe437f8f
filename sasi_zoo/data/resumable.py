"""A training ``DataLoader`` whose place inside an epoch is checkpointed, for an exact mid-epoch resume.

A run resumed from a checkpoint written inside an epoch (a SIGTERM stop, ``ModelCheckpoint(
every_n_train_steps=...)``) should train on the batches the uninterrupted run trained on, in its order and
with its random augmentations. Lightning stores the ``state_dict`` of a training loader that has one (its
``_Stateful`` protocol) in every checkpoint and hands it back before the resumed epoch's iterator is made;
a plain ``DataLoader`` has none, so Lightning starts the epoch with a new shuffle and warns that the resumed
run is not exact.

The state of :class:`ResumableLoader` says where the epoch stands: the random state its iterator was made
with (the sampler's shuffle comes from it) and how many batches were fetched. Lightning fetches a batch of a
loader with a length only when it trains on it (``_PrefetchDataFetcher`` fetches ahead only without one),
so at a checkpoint every fetched batch was trained on. The resumed iterator replays the epoch's shuffle,
skips those batches, and puts back the random state it found (the checkpoint's, restored by
:class:`sasi_zoo.tasks.callbacks.ResumeState`), from which the uninterrupted run fetched the next batch.

Exact with ``num_workers=0``, every recipe's default, where augmentations draw from the process's generators.
With worker processes the resumed epoch has the same batches in the same order, but the augmentations of
persistent workers come from generators no checkpoint holds.
"""

from __future__ import annotations

from typing import Any

from torch.utils.data import DataLoader

from sasi_zoo.core.rng import collect_rng_state, restore_rng_state


class ResumableLoader(DataLoader):
    """``DataLoader`` with ``state_dict`` / ``load_state_dict``: the current epoch's position (see module)."""

    _position: dict[str, Any] | None = None  # of the newest iterator
    _resume_from: dict[str, Any] | None = None  # loaded, applied by the next iterator

    def state_dict(self) -> dict[str, Any]:
        return dict(self._position or {})

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        fetched = state_dict.get("fetched", 0)
        if fetched > len(self):
            raise ValueError(
                f"the checkpoint was written after batch {fetched} of an epoch, but this training loader has "
                f"{len(self)} batches: resume with the data settings of the checkpoint"
            )
        self._resume_from = dict(state_dict) if 0 < fetched < len(self) else None  # else: at an epoch end

    def __iter__(self) -> EpochIterator:
        resume, self._resume_from = self._resume_from, None
        given = collect_rng_state()  # on resume: the checkpoint's, restored by ResumeState
        if resume:
            restore_rng_state(resume["epoch_rng"])
        self._position = {"epoch_rng": resume["epoch_rng"] if resume else given, "fetched": 0}
        batches = EpochIterator(super().__iter__(), self._position)
        if resume:
            for _ in range(resume["fetched"]):  # trained on before the checkpoint
                next(batches)
            restore_rng_state(given)
        return batches


class EpochIterator:
    """One epoch's batches, counting in ``position["fetched"]`` how many were fetched."""

    def __init__(self, inner: Any, position: dict[str, Any]) -> None:
        self.inner, self.position = inner, position

    def __iter__(self) -> EpochIterator:
        return self

    def __len__(self) -> int:
        return len(self.inner)

    def __next__(self) -> Any:
        batch = next(self.inner)
        self.position["fetched"] += 1
        return batch
