# Quick CPU comparison baseline for SASI (benchmarks/sasi_vs_ctrgcn.sh): recipes/quickstart.yaml's CPU-sized
# CTR-GCN and data (T = 48, base 16 channels, 2+2+2 blocks, SGD with a cosine schedule, batch 32) on a smaller
# budget: 6 epochs of 25 batches (150 steps; quickstart: 12 full epochs), exactly the budget of
# recipes/quick/sasi_ctrgcn*.yaml, which add the text branch to this backbone. Trained on 100% of each
# sequence, tested at OR 25/50/75/100.
seed_everything: 0
trainer:
  max_epochs: 6
  limit_train_batches: 25
  log_every_n_steps: 10
  default_root_dir: runs/quick/ctrgcn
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
data:
  class_path: sasi_zoo.data.BabelDataModule
  init_args:
    root: data/synthetic
    synthesize_if_missing: true
    num_frames: 48
    use_timestamp: true
    batch_size: 32
    eval_batch_size: 64
    merge_threshold: 0.5
    merge_method: evidence
    train_ratio: 1.0
    test_ratios: [0.25, 0.5, 0.75, 1.0]
