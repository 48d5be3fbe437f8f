"""Safe loading: a checkpoint whose pickle would run code is refused with a clear message and runs nothing,
through from_pretrained, the segmenter loader and SASI's segmenter source; no torch.load in the package
unpickles arbitrary objects."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
import torch

import sasi_zoo
from sasi_zoo.hub import ArtifactError, UnsafeCheckpointError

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


# -- damaged artifacts (issue 13): the project's own one-line error naming the file, cause chained ----------


@pytest.fixture(scope="module")
def saved_folder(tmp_path_factory) -> Path:
    from sasi_zoo.models import tiny_config

    net = sasi_zoo.create_model("ctrgcn", num_classes=3, in_channels=3, **tiny_config("ctrgcn"))
    return sasi_zoo.save_pretrained(net, tmp_path_factory.mktemp("damage") / "m")


@pytest.fixture()
def folder(saved_folder, tmp_path) -> Path:
    import shutil

    return Path(shutil.copytree(saved_folder, tmp_path / "m"))


def _load_error(source: Path, match: str, culprit: Path | None = None) -> ArtifactError:
    with pytest.raises(ArtifactError, match=match) as info:
        sasi_zoo.from_pretrained(str(source))
    message = str(info.value)
    assert str(culprit or source) in message and "\n" not in message, message
    return info.value


def test_cut_config_json_names_the_file(folder):
    raw = (folder / "config.json").read_bytes()
    (folder / "config.json").write_bytes(raw[: len(raw) // 2])
    err = _load_error(folder, r"config\.json: config\.json is not valid JSON")
    assert isinstance(err.__cause__, json.JSONDecodeError)


def test_non_utf8_config_json_names_the_file(folder):
    (folder / "config.json").write_bytes(b'{"architecture": "\xff\xfe"}')
    err = _load_error(folder, r"config\.json is not valid JSON \(UnicodeDecodeError")
    assert isinstance(err.__cause__, UnicodeDecodeError)


def test_config_json_that_is_not_an_object(folder):
    (folder / "config.json").write_text("[1, 2]")
    _load_error(folder, r"not a sasi_zoo config")


@pytest.mark.parametrize(
    ("field", "value", "cause"),
    [("stage_blocks", 7, TypeError), ("no_such_argument", 1, TypeError), ("base_channels", 2**70, None)],
)
def test_model_args_that_do_not_build(folder, field, value, cause):
    config = json.loads((folder / "config.json").read_text())
    config["model_args"][field] = value
    (folder / "config.json").write_text(json.dumps(config))
    err = _load_error(folder, r"config\.json: model_args do not build 'ctrgcn': ")
    assert err.__cause__ is not None and (cause is None or isinstance(err.__cause__, cause))


def test_unknown_architecture(folder):
    config = json.loads((folder / "config.json").read_text())
    config["architecture"] = "no_such_net"
    (folder / "config.json").write_text(json.dumps(config))
    err = _load_error(folder, r"model_args do not build 'no_such_net': KeyError")
    assert isinstance(err.__cause__, KeyError)


@pytest.mark.parametrize("cut", [4, 0.5])
def test_cut_safetensors_names_the_file(folder, cut):
    from safetensors import SafetensorError

    weights = folder / "model.safetensors"
    raw = weights.read_bytes()
    weights.write_bytes(raw[: cut if isinstance(cut, int) else int(len(raw) * cut)])
    err = _load_error(folder, r"model\.safetensors is damaged or truncated \(SafetensorError", weights)
    assert isinstance(err.__cause__, SafetensorError) and str(weights) in str(err)


def test_a_file_that_is_not_a_checkpoint_names_it(folder):
    weights = folder / "model.safetensors"
    err = _load_error(weights, r"model\.safetensors: not a (PyTorch|sasi_zoo training) checkpoint")
    assert "\n" not in str(err)


def test_checkpoint_with_model_args_that_do_not_build(tmp_path):
    ckpt = tmp_path / "bad.ckpt"
    hparams = {"model": "fact", "num_sub_actions": 3, "max_sub_actions": 2, "in_channels": 3}
    torch.save(
        {"hyper_parameters": {**hparams, "model_args": {"no_such_argument": 1}}, "state_dict": {}}, ckpt
    )
    err = _load_error(ckpt, r"bad\.ckpt: model_args do not build 'fact': TypeError")
    assert isinstance(err.__cause__, TypeError)


@pytest.mark.parametrize(
    ("damaged", "match"), [("config.json", "not valid JSON"), ("model.safetensors", "damaged")]
)
def test_damaged_hub_snapshot_names_the_file(saved_folder, tmp_path, damaged, match):
    """A cached Hub download (offline: huggingface_hub reads the local cache) damaged after the download."""
    import shutil

    from sasi_zoo.hub import ZooArtifact

    repo = tmp_path / "models--org--tiny"
    snapshot = Path(shutil.copytree(saved_folder, repo / "snapshots" / ("a" * 40)))
    (repo / "refs").mkdir()
    (repo / "refs" / "main").write_text("a" * 40)
    assert ZooArtifact.from_pretrained("org/tiny", cache_dir=tmp_path).pretrained_config
    raw = (snapshot / damaged).read_bytes()
    (snapshot / damaged).write_bytes(raw[:50])
    with pytest.raises(ArtifactError, match=f"{damaged}.*{match}") as info:
        ZooArtifact.from_pretrained("org/tiny", cache_dir=tmp_path)
    assert damaged in str(info.value) and ("org/tiny" in str(info.value) or str(snapshot) in str(info.value))
    assert info.value.__cause__ is not None
