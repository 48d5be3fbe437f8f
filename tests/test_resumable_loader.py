"""The training loader's mid-epoch position (``ResumableLoader``), without Lightning: a consumer that draws
random numbers between batches (as the model's observation cuts and dropout do) stops inside an epoch; a
new loader given the saved state and the random state of the stop yields the rest of the uninterrupted
epoch, augmentations included."""

from __future__ import annotations

import pytest
import torch
from lightning.fabric.utilities.types import _Stateful
from torch.utils.data import DataLoader, Dataset

from sasi_zoo.core.rng import collect_rng_state, restore_rng_state
from sasi_zoo.data.resumable import ResumableLoader


class NoisyItems(Dataset):
    """Item ``i`` is ``i`` plus a random draw from the global generator (an augmentation)."""

    def __len__(self) -> int:
        return 23

    def __getitem__(self, i: int) -> torch.Tensor:
        return torch.tensor([float(i), torch.rand(()).item()])


def consume(loader: DataLoader, steps: int | None = None) -> tuple[list[list[float]], dict, dict]:
    """Train-like consumption, one 'step' (a random draw) per batch, stopped after ``steps`` batches: the
    batches, the loader's state and the random state at the stop."""
    seen = []
    for batch in loader:
        torch.rand(3)  # the model's draws
        seen.append(batch.tolist())
        if len(seen) == steps:
            break
    state = loader.state_dict() if isinstance(loader, ResumableLoader) else {}
    return seen, state, collect_rng_state()


def loader(kind: type[DataLoader] = ResumableLoader) -> DataLoader:
    return kind(NoisyItems(), batch_size=4, shuffle=True)


def resumed_epoch(state: dict, rng: dict) -> list[list[float]]:
    """The rest of the epoch from a new loader in a new process, given the checkpoint's states."""
    torch.manual_seed(123)  # whatever the new process drew before
    again = loader()
    again.load_state_dict(state)
    restore_rng_state(rng)  # what ResumeState does before the loader's iterator is made
    return consume(again)[0]


def test_a_resumed_epoch_yields_the_rest_of_the_uninterrupted_one() -> None:
    torch.manual_seed(0)
    straight, _, _ = consume(loader())
    assert len(straight) == 6
    torch.manual_seed(0)
    assert consume(loader(DataLoader))[0] == straight  # the same draws as a plain DataLoader

    torch.manual_seed(0)
    first, state, rng = consume(loader(), steps=2)
    assert state["fetched"] == 2
    assert first + resumed_epoch(state, rng) == straight


def test_a_plain_dataloader_would_not_resume_exactly() -> None:
    # the failure the resumable loader removes: a new iterator after the stop shuffles anew
    torch.manual_seed(0)
    straight, _, _ = consume(loader(DataLoader))
    torch.manual_seed(0)
    first, _, rng = consume(loader(DataLoader), steps=2)
    restore_rng_state(rng)
    assert first + consume(loader(DataLoader), steps=4)[0] != straight


def test_an_epoch_end_state_starts_a_new_epoch_and_lightning_sees_a_stateful_loader() -> None:
    torch.manual_seed(0)
    full = loader()
    _, state, rng = consume(full)
    assert state["fetched"] == len(full) == 6
    assert isinstance(full, _Stateful) and not isinstance(loader(DataLoader), _Stateful)
    restore_rng_state(rng)
    next_epoch, _, _ = consume(loader())
    assert resumed_epoch(state, rng) == next_epoch  # nothing skipped


def test_a_position_past_the_loaders_end_is_refused() -> None:
    small = ResumableLoader(NoisyItems(), batch_size=8)
    with pytest.raises(ValueError, match="after batch 6 of an epoch, but this training loader has 3"):
        small.load_state_dict({"fetched": 6})
