"""``SasiCLI``: the LightningCLI behind ``python -m sasi_zoo fit|validate|test|predict RECIPE.yaml``.

On top of LightningCLI (subclass mode for both the task and the DataModule):

* the DataModule's ``num_classes, in_channels, num_sub_actions, max_sub_actions, label_maps`` are linked
  into ``model.init_args`` when the classes are instantiated (a task without such a parameter is skipped);
* a ``ModelCheckpoint`` configurable as ``checkpoint.*`` (default: best ``val/top1``, plus ``last.ckpt``);
* a rich progress bar, a ``CSVLogger`` (and a ``TensorBoardLogger`` when ``tensorboard`` is installed) unless
  the recipe sets ``trainer.logger``; ``trainer.default_root_dir`` defaults to ``runs/<recipe name>``;
* the config is saved in every run's log folder;
* ``fit`` ends by testing the best checkpoint at every observation ratio (``--test_after_fit false`` to skip).
"""

from __future__ import annotations

import importlib.util
from pathlib import Path
from typing import Any

from lightning.pytorch import LightningDataModule, LightningModule, Trainer
from lightning.pytorch.callbacks import ModelCheckpoint, ProgressBar, RichProgressBar
from lightning.pytorch.cli import LightningArgumentParser, LightningCLI
from lightning.pytorch.loggers import CSVLogger, Logger

LINKED_FROM_DATA = ("num_classes", "in_channels", "num_sub_actions", "max_sub_actions", "label_maps")
CHECKPOINT_DEFAULTS = {
    "checkpoint.monitor": "val/top1",
    "checkpoint.mode": "max",
    "checkpoint.save_last": True,
    "checkpoint.filename": "best-epoch{epoch:03d}",
    "checkpoint.auto_insert_metric_name": False,
}


def default_loggers(root: str | Path) -> list[Logger]:
    """A CSV logger in ``<root>/version_<n>``, and TensorBoard in the same folder when it is installed."""
    csv = CSVLogger(save_dir=str(root), name="")
    loggers: list[Logger] = [csv]
    if importlib.util.find_spec("tensorboard") is not None:
        from lightning.pytorch.loggers import TensorBoardLogger

        loggers.append(TensorBoardLogger(save_dir=str(root), name="", version=csv.version))
    return loggers


class SasiCLI(LightningCLI):
    def __init__(self, args: list[str] | None = None, run: bool = True, **kwargs: Any) -> None:
        kwargs.setdefault("save_config_kwargs", {"overwrite": True})
        super().__init__(
            LightningModule,
            LightningDataModule,
            subclass_mode_model=True,
            subclass_mode_data=True,
            auto_configure_optimizers=False,
            args=args,
            run=run,
            **kwargs,
        )

    def add_arguments_to_parser(self, parser: LightningArgumentParser) -> None:
        for key in LINKED_FROM_DATA:
            parser.link_arguments(f"data.{key}", f"model.init_args.{key}", apply_on="instantiate")
        parser.add_lightning_class_args(ModelCheckpoint, "checkpoint")
        parser.set_defaults(CHECKPOINT_DEFAULTS)
        parser.add_argument(
            "--test_after_fit",
            type=bool,
            default=True,
            help="fit only: test the best checkpoint at every observation ratio once training ends",
        )

    def _recipe_name(self) -> str | None:
        configs = self._get(self.config, "config") or []
        paths = [str(c) for c in configs if c is not None]
        return Path(paths[0]).stem if paths else None

    def instantiate_trainer(self, **kwargs: Any) -> Trainer:
        trainer_cfg = self._get(self.config_init, "trainer", default={})
        root = trainer_cfg.get("default_root_dir")
        if root is None:
            name = self._recipe_name()
            root = str(Path("runs") / name) if name else "."
            kwargs["default_root_dir"] = root
        if trainer_cfg.get("logger") in (None, True):
            kwargs["logger"] = default_loggers(root)
        configured = trainer_cfg.get("callbacks") or []
        configured = configured if isinstance(configured, list) else [configured]
        wants_bar = trainer_cfg.get("enable_progress_bar") is not False
        if wants_bar and not any(isinstance(c, ProgressBar) for c in configured):
            self.trainer_defaults = {**self.trainer_defaults, "callbacks": [RichProgressBar()]}
        return super().instantiate_trainer(**kwargs)

    def after_fit(self) -> None:
        if not self._get(self.config, "test_after_fit", True) or self.trainer.interrupted:
            return
        best = self.trainer.checkpoint_callback.best_model_path if self.trainer.checkpoint_callback else ""
        self.trainer.test(self.model, datamodule=self.datamodule, ckpt_path=best or None, verbose=False)
