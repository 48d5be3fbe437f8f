"""The ground floor: what data, models, metrics and tasks all share, importing nothing of theirs.

* :mod:`sasi_zoo.core.batch`: the batch contract (keys, ``IGNORE_INDEX``, ``NONE_INDEX``);
* :mod:`sasi_zoo.core.skeleton`: skeleton layouts (joint names, bones, centre joint);
* :mod:`sasi_zoo.core.io`: atomic file writes with normal permissions;
* :mod:`sasi_zoo.core.provenance`: the git commit a result was produced with;
* :mod:`sasi_zoo.core.rng`: the random-number state as checkpointable values.
"""
