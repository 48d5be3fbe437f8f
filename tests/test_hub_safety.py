"""Safe loading: a checkpoint whose pickle would run code is refused with a clear message and runs nothing,
through from_pretrained, the segmenter loader and SASI's segmenter source; no torch.load in the package
unpickles arbitrary objects."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import torch

import sasi_zoo
from sasi_zoo.hub import UnsafeCheckpointError

PACKAGE = Path(sasi_zoo.__file__).parent


class Payload:
    """Unpickling this object calls ``open(marker, "w")``: it creates a file (code ran)."""

    def __init__(self, marker: Path) -> None:
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


@pytest.fixture()
def malicious(tmp_path):
    marker = tmp_path / "pwned"
    ckpt = tmp_path / "run" / "checkpoints" / "best-epoch000.ckpt"
    ckpt.parent.mkdir(parents=True)
    hparams = {"model": "fact", "num_sub_actions": 3, "max_sub_actions": 2, "in_channels": 3}
    torch.save({"hyper_parameters": hparams, "state_dict": {}, "callbacks": Payload(marker)}, ckpt)
    return ckpt, marker


def _loaders():
    from sasi_zoo.tasks.segmentation import load_segmenter
    from sasi_zoo.tasks.subaction_sources import SegmenterSource

    return {
        "from_pretrained": sasi_zoo.from_pretrained,
        "from_pretrained(run folder)": lambda p: sasi_zoo.from_pretrained(p.parent.parent),
        "load_segmenter": load_segmenter,
        "SegmenterSource": lambda p: SegmenterSource(str(p), 3),
    }


@pytest.mark.parametrize("loader", list(_loaders()))
def test_malicious_checkpoint_is_refused_and_runs_nothing(malicious, loader):
    ckpt, marker = malicious
    with pytest.raises(UnsafeCheckpointError, match=r"refused to load.*nothing in it was run"):
        _loaders()[loader](ckpt)
    assert not marker.exists()


def test_the_payload_is_real(malicious):
    """The same file, unpickled without weights_only, does run its code: the refusal is what saved us."""
    ckpt, marker = malicious
    torch.load(ckpt, weights_only=False)
    assert marker.exists()


def test_no_unsafe_torch_load_in_the_package():
    calls = []
    for path in PACKAGE.rglob("*.py"):
        for match in re.finditer(r"torch\.load\(([^)]*)\)", path.read_text()):
            calls.append((path.relative_to(PACKAGE), match.group(1)))
    assert calls, "expected the package's torch.load calls"
    for where, args in calls:
        assert "weights_only=True" in args, f"{where}: torch.load({args}) must pass weights_only=True"


def test_not_a_checkpoint_is_a_clear_error(tmp_path):
    junk = tmp_path / "junk.ckpt"
    junk.write_bytes(b"not a checkpoint at all")
    with pytest.raises(ValueError, match="junk.ckpt"):
        sasi_zoo.from_pretrained(junk)
