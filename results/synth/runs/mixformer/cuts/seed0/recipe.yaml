seed_everything: 0
trainer:
  max_epochs: 20
  default_root_dir: results/synth/runs/mixformer/cuts/seed0
  enable_progress_bar: false
model:
  class_path: sasi_zoo.tasks.RecognitionTask
  init_args:
    model: mixformer
    model_args:
      drop_out: 0.0
      base_channels: 40
      stage_blocks:
      - 2
      - 2
      - 2
    optimizer: sgd
    lr: 0.1
    momentum: 0.9
    nesterov: true
    weight_decay: 0.0004
    lr_schedule: multistep
    warmup_epochs: 2
    milestones:
    - 11
    - 17
    lr_gamma: 0.1
    label_smoothing: 0.0
    train_min_ratio: 0.2
data:
  class_path: sasi_zoo.data.BabelDataModule
  init_args:
    root: /work/data/synthetic
    num_frames: 32
    use_timestamp: true
    batch_size: 32
    merge_threshold: 0.5
    merge_method: evidence
    train_ratio: 1.0
    test_ratios:
    - 0.25
    - 0.5
    - 0.75
    - 1.0
    eval_batch_size: 64
