"""Callbacks that make a run resumable and its checkpoints self-describing (used by ``SasiCLI``).

* :class:`LatestCheckpoint`: Lightning's ``ModelCheckpoint`` writes ``last.ckpt`` only when a top-k
  checkpoint was written at the same step (Lightning 2.6), so with ``monitor`` set ``last.ckpt`` froze at the
  best epoch; this subclass also writes it at every other epoch end, so it always holds the latest state.
* :class:`ResumeState`: stores the random-number state (python, numpy, torch, CUDA) in every checkpoint and
  restores it on resume, so that the resumed run draws the same data order (the sampler's seed comes from
  torch's global generator), augmentations and observation cuts as the uninterrupted one. SIGINT is turned
  into Lightning's graceful SIGTERM stop; on either, the current state is saved to ``last.ckpt`` and
  ``interrupted`` describes the stop (:class:`Interrupted`, raised by the CLI, which exits non-zero with the
  resume command).
* :class:`DataSettings`: stores ``datamodule.preprocessing`` as ``checkpoint["preprocessing"]`` and refuses
  to load a checkpoint (test, validate, resume) whose data settings differ from the current DataModule's.

Under DDP only rank 0's random state is stored (the ranks' data order comes from the distributed sampler's
seed and epoch, which Lightning restores itself). Resuming inside an epoch (after a signal, or from an
``every_n_train_steps`` checkpoint) is exact too: the training loader checkpoints its place in the epoch
(:class:`sasi_zoo.data.resumable.ResumableLoader`), and this callback's state is the random state it returns
to after replaying the epoch's start.
"""

from __future__ import annotations

import os
import signal
from pathlib import Path
from types import FrameType
from typing import Any

import lightning.pytorch as pl
import torch
from lightning.pytorch.callbacks import Callback, ModelCheckpoint
from lightning.pytorch.trainer.states import TrainerFn
from lightning.pytorch.utilities.exceptions import SIGTERMException

from sasi_zoo.core.rng import collect_rng_state, restore_rng_state

PREPROCESSING_KEY = "preprocessing"


class Interrupted(Exception):
    """A fit stopped by a signal after saving its state to ``checkpoint``."""

    def __init__(self, signal_name: str, checkpoint: str, epoch: int, step: int) -> None:
        super().__init__(f"{signal_name} at epoch {epoch}, step {step}; state saved to {checkpoint}")
        self.signal_name, self.checkpoint, self.epoch, self.step = signal_name, checkpoint, epoch, step


class DataSettingsMismatch(Exception):
    """A checkpoint's stored data settings differ from those of the DataModule it is used with."""


class LatestCheckpoint(ModelCheckpoint):
    """``ModelCheckpoint`` whose ``last.ckpt`` is rewritten at every epoch end, not only with a new best."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._last_step_written = -1

    def _save_last_checkpoint(self, trainer: pl.Trainer, monitor_candidates: dict[str, torch.Tensor]) -> None:
        super()._save_last_checkpoint(trainer, monitor_candidates)
        if self.save_last:
            self._last_step_written = trainer.global_step

    def _write_latest(self, trainer: pl.Trainer) -> None:
        fitting = trainer.state.fn == TrainerFn.FITTING and not trainer.sanity_checking
        if self.save_last and fitting and not trainer.fast_dev_run:
            if self._last_step_written != trainer.global_step and trainer.global_step > 0:
                self._save_last_checkpoint(trainer, self._monitor_candidates(trainer))

    def on_train_epoch_end(self, trainer: pl.Trainer, pl_module: pl.LightningModule) -> None:
        super().on_train_epoch_end(trainer, pl_module)
        if self._should_save_on_train_epoch_end(trainer):
            self._write_latest(trainer)

    def on_validation_end(self, trainer: pl.Trainer, pl_module: pl.LightningModule) -> None:
        super().on_validation_end(trainer, pl_module)
        if not self._should_save_on_train_epoch_end(trainer):
            self._write_latest(trainer)


class ResumeState(Callback):
    """Random-number state in every checkpoint; a graceful, resumable stop on SIGTERM and SIGINT."""

    def __init__(self) -> None:
        self._signal_name = "SIGTERM"
        self._previous_sigint: Any = None
        self.interrupted: Interrupted | None = None

    def state_dict(self) -> dict[str, Any]:
        return {"rng": collect_rng_state()}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        # called while the checkpoint is restored, before the training loader's iterator (and its sampler
        # seed) is created; the sanity check in between runs under Lightning's isolate_rng
        restore_rng_state(state_dict["rng"])

    def _on_sigint(self, signum: int, frame: FrameType | None) -> None:
        self._signal_name = "SIGINT"
        signal.signal(signal.SIGINT, self._previous_sigint)  # a second Ctrl+C interrupts at once
        os.kill(os.getpid(), signal.SIGTERM)  # Lightning's graceful stop at the next batch or epoch end

    def on_fit_start(self, trainer: pl.Trainer, pl_module: pl.LightningModule) -> None:
        self._signal_name = "SIGTERM"
        self._previous_sigint = signal.getsignal(signal.SIGINT)
        signal.signal(signal.SIGINT, self._on_sigint)

    def teardown(self, trainer: pl.Trainer, pl_module: pl.LightningModule, stage: str) -> None:
        if stage == "fit" and self._previous_sigint is not None:
            signal.signal(signal.SIGINT, self._previous_sigint)
            self._previous_sigint = None

    def on_exception(
        self, trainer: pl.Trainer, pl_module: pl.LightningModule, exception: BaseException
    ) -> None:
        if not isinstance(exception, SIGTERMException) or trainer.state.fn != TrainerFn.FITTING:
            return
        callback = trainer.checkpoint_callback
        folder = callback.dirpath if callback is not None and callback.dirpath else trainer.log_dir or "."
        path = Path(folder) / f"{ModelCheckpoint.CHECKPOINT_NAME_LAST}{ModelCheckpoint.FILE_EXTENSION}"
        if callback is not None:
            callback.last_model_path = str(path)
        trainer.save_checkpoint(path, weights_only=False)  # the whole training state
        self.interrupted = Interrupted(
            self._signal_name, str(path), trainer.current_epoch, trainer.global_step
        )


def settings_difference(stored: Any, current: Any, prefix: str = "") -> list[str]:
    """Dotted keys whose values differ between two (nested) data-settings dicts."""
    if isinstance(stored, dict) and isinstance(current, dict):
        keys = sorted(set(stored) | set(current))
        return [d for k in keys for d in settings_difference(stored.get(k), current.get(k), f"{prefix}{k}.")]
    return [] if stored == current else [f"{prefix[:-1]} (checkpoint {stored!r}, recipe {current!r})"]


class DataSettings(Callback):
    """``checkpoint["preprocessing"]`` = the DataModule's ``preprocessing``; a checkpoint trained on other
    data settings is refused (:class:`DataSettingsMismatch`) when it is loaded for testing or resuming."""

    @staticmethod
    def _current(trainer: pl.Trainer) -> dict[str, Any] | None:
        return getattr(trainer.datamodule, PREPROCESSING_KEY, None)

    def on_save_checkpoint(
        self, trainer: pl.Trainer, pl_module: pl.LightningModule, checkpoint: dict[str, Any]
    ) -> None:
        current = self._current(trainer)
        if current is not None:
            checkpoint[PREPROCESSING_KEY] = current

    def on_load_checkpoint(
        self, trainer: pl.Trainer, pl_module: pl.LightningModule, checkpoint: dict[str, Any]
    ) -> None:
        stored, current = checkpoint.get(PREPROCESSING_KEY), self._current(trainer)
        if stored is None or current is None:
            return
        differences = settings_difference(stored, current)
        if differences:
            raise DataSettingsMismatch(
                "the checkpoint was trained with other data settings than this recipe's: "
                f"{'; '.join(differences)} -- use the data settings stored in its 'preprocessing' entry"
            )
