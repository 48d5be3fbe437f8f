"""Synthetic BABEL-format benchmark: procedural NTU-25 motion composed from sub-action grammars.

``write_synthetic_babel(out_dir, num_sequences=None, seed=0)`` writes ``babel_v1.0_release/*.json`` and
``motion/<feat_p>.npz`` that :func:`sasi_zoo.data.read_babel` loads unchanged. See
``docs/synthetic_benchmark.md`` for the grammar, the statistics and trivial-baseline scores.
"""

from sasi_zoo.data.synthetic.compose import FPS_CHOICES
from sasi_zoo.data.synthetic.grammar import ACTIONS, CLASS_WEIGHTS
from sasi_zoo.data.synthetic.primitives import PRIMITIVES
from sasi_zoo.data.synthetic.writer import DEFAULT_NUM_SEQUENCES, RELEASE_DIR, write_synthetic_babel

NUM_PRIMITIVES = len(PRIMITIVES)
NUM_ACTIONS = len(ACTIONS)

__all__ = [
    "ACTIONS",
    "CLASS_WEIGHTS",
    "DEFAULT_NUM_SEQUENCES",
    "FPS_CHOICES",
    "NUM_ACTIONS",
    "NUM_PRIMITIVES",
    "PRIMITIVES",
    "RELEASE_DIR",
    "write_synthetic_babel",
]
