"""Compare ``sasi_zoo``'s ``mixformer`` with the official Skeleton-MixFormer on the same weights (CPU).

Needs a checkout of github.com/ElricXin/Skeleton-MixFormer (no licence file: it is read at run time, never
copied into this repository). Its model files are copied to a temporary folder with the two hard-coded
CUDA calls of ``model/spa_mixf.py`` made device-agnostic; the official model is built at random, its
weights are renamed onto ours (the tensors its forward never uses dropped), and both run the same input
in training mode (batch statistics: random running statistics would overflow in eval). Printed: the
largest logit difference with our graph (``graph.ntu25_mixformer_layout``) and with CTR-GCN's NTU graph,
which ``mixformer`` used before issue 9.

    python benchmarks/mixformer_official_check.py --official /path/to/Skeleton-MixFormer
"""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
from pathlib import Path

import torch

import sasi_zoo
from sasi_zoo.core.io import atomic_write_text
from sasi_zoo.models.graph import spatial_graph

FILES = ("model/__init__.py", "model/ske_mixf.py", "model/spa_mixf.py", "model/tem_mixf.py",
         "graph/ntu_rgb_d.py", "graph/tools.py")  # fmt: skip
BLOCKS = [(0, 0), (0, 1), (0, 2), (0, 3), (1, 0), (1, 1), (1, 2), (2, 0), (2, 1), (2, 2)]
RULES = [
    (r"\.spa_mixf\.A_GEME$", ".spatial.A_learn"),
    (r"\.spa_mixf\.linear\.", ".spatial.mix_linear."),
    (r"\.spa_mixf\.Spa_Att\.linear\.", ".spatial.att_linear."),
    (r"\.spa_mixf\.ChaRef_conv\.", ".spatial.reform."),
    (r"\.spa_mixf\.", ".spatial."),
    (r"\.tem_mixf\.branches\.([01])\.3\.conv\.", r".temporal.branches.\1.3."),
    (r"\.tem_mixf\.branches\.([01])\.3\.bn\.", r".temporal.branches.\1.4."),
    (r"combine_conv", "combine"),
    (r"\.tem_mixf\.", ".temporal."),
    (r"\.residual\.conv\.", ".residual.0."),
    (r"\.residual\.bn\.", ".residual.1."),
]
UNUSED = re.compile(r"alpha$|Spa_Att\.bn\.|spa_mixf\.fc\.|branches\.4\.0\.bn\.|num_batches_tracked")
TOP = {"pos_embedding": "pos_embed", "to_joint_embedding": "joint_embed", "first_tram": "retrospect.0",
       "second_tram": "retrospect.1"}  # fmt: skip


def official_model(checkout: Path, folder: Path) -> torch.nn.Module:
    for name in FILES:
        text = (checkout / name).read_text()
        if name == "model/spa_mixf.py":
            text = text.replace("self.A_SE.cuda(x0.get_device())", "self.A_SE.to(x0.device)")
            text = text.replace("device='cuda'", "device=x0.device")
        atomic_write_text(folder / name, text)
    atomic_write_text(folder / "graph/__init__.py", "from . import ntu_rgb_d\n")
    sys.path.insert(0, str(folder))
    from model.ske_mixf import Model

    return Model(num_class=60, num_point=25, num_person=1, graph="graph.ntu_rgb_d.Graph", in_channels=3)


def renamed(state: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    out = {}
    for key, value in state.items():
        if UNUSED.search(key):
            continue
        head, _, rest = key.partition(".")
        if head in TOP:
            key = TOP[head] + (f".{rest}" if rest else "")
        elif re.fullmatch(r"l\d+", head):
            stage, block = BLOCKS[int(head[1:]) - 1]
            key = f"stages.{stage}.{block}.{rest}"
            for pattern, repl in RULES:
                key = re.sub(pattern, repl, key)
        out[key] = value
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--official", type=Path, required=True, help="a Skeleton-MixFormer checkout")
    args = parser.parse_args()
    torch.manual_seed(0)
    with tempfile.TemporaryDirectory() as tmp:
        off = official_model(args.official, Path(tmp))
    with torch.no_grad():  # a learned topology, not just its initialisation
        for name, p in off.named_parameters():
            if name.endswith("A_GEME"):
                p.add_(0.05 * torch.randn_like(p))
    ours = sasi_zoo.create_model("mixformer", num_classes=60)
    state = renamed(off.state_dict())
    missing, unexpected = ours.load_state_dict(state, strict=False)
    assert not unexpected and all(k.endswith("spatial.A") for k in missing), (missing, unexpected)
    off.train()
    ours.train()
    x = torch.randn(8, 3, 64, 25, 1)
    with torch.no_grad():
        ref, new = off(x), ours(x)
        for module in ours.modules():
            if hasattr(module, "A_learn"):
                module.A.copy_(torch.from_numpy(spatial_graph("ntu25")))
        old = ours(x)
    print(f"largest |official logit|: {ref.abs().max():.3f}")
    print(f"our graph (official edges): max |ours - official| = {(new - ref).abs().max():.2e}")
    print(f"CTR-GCN's NTU graph (before): max |ours - official| = {(old - ref).abs().max():.2e}")


if __name__ == "__main__":
    main()
