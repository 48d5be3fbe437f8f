"""Shared test set-up: offline Hub, quiet jsonargparse, few torch threads, a tiny BABEL-format dataset."""

from __future__ import annotations

import os

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("TRANSFORMERS_OFFLINE", "1")
os.environ.setdefault("JSONARGPARSE_DEPRECATION_WARNINGS", "off")

from pathlib import Path  # noqa: E402

import pytest  # noqa: E402
import torch  # noqa: E402

torch.set_num_threads(1)  # tiny tensors: a second thread only adds spin-waiting on a shared CPU


@pytest.fixture(scope="session")
def tiny_babel_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A tiny BABEL-format dataset (3 holistic actions, a dozen sequences), written once per session."""
    from data_fixtures import write_tiny_dataset

    root = tmp_path_factory.mktemp("tiny_babel")
    write_tiny_dataset(root)
    return root
