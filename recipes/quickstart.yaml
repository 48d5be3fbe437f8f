# Quickstart, the embedded default: `python -m sasi_zoo fit recipes/quickstart.yaml`.
# Writes the synthetic BABEL-format benchmark into data/synthetic if it is absent (docs/data.md), trains a
# CPU-sized CTR-GCN on sequences cut at random observation ratios in [0.2, 1] and, when training ends, tests
# the best checkpoint (selected on the seeded validation hold-out) at observation ratios 25/50/75/100%, printing top-1 at each ratio and
# writing runs/quickstart/version_<n>/test_results.json. The full-size paper recipe is recipes/ctrgcn.yaml.
seed_everything: 0
trainer:
  max_epochs: 10
  log_every_n_steps: 10
model:
  class_path: sasi_zoo.tasks.RecognitionTask
  init_args:
    model: ctrgcn
    model_args: {base_channels: 16, stage_blocks: [2, 2, 2]}
    optimizer: sgd
    lr: 0.1
    momentum: 0.9
    nesterov: true
    weight_decay: 0.0004
    lr_schedule: cosine
    warmup_epochs: 1
    label_smoothing: 0.0
    train_min_ratio: 0.2  # observation-ratio augmentation (not in the paper's recipes)
data:
  class_path: sasi_zoo.data.BabelDataModule
  init_args:
    root: data/synthetic
    synthesize_if_missing: true
    num_frames: 32
    use_timestamp: true
    batch_size: 32
    eval_batch_size: 64
    merge_threshold: 0.5
    merge_method: evidence
    train_ratio: 1.0
    test_ratios: [0.25, 0.5, 0.75, 1.0]
