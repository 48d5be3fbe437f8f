# base: recipes/infogcnpp.yaml (the shared Table I hyperparameters and the model's settings
# are described there)
# Table I, separately trained OR variant: trained and tested on the first 50% of each sequence.
seed_everything: 1
trainer:
  max_epochs: 65
model:
  class_path: sasi_zoo.tasks.RecognitionTask
  init_args:
    model: infogcnpp
    model_args: {num_frames: 64, n_step: 3, lambda_cls: 1.0, lambda_recon: 0.1, lambda_feat: 0.1, drop_out: 0.0}
    optimizer: sgd
    lr: 0.1
    momentum: 0.9
    nesterov: true
    weight_decay: 0.0004
    lr_schedule: multistep
    warmup_epochs: 5
    milestones: [35, 55]
    lr_gamma: 0.1
    label_smoothing: 0.0
data:
  class_path: sasi_zoo.data.BabelDataModule
  init_args:
    root: data/babel
    num_frames: 500
    use_timestamp: true
    batch_size: 64
    merge_threshold: 0.5
    merge_method: evidence
    train_ratio: 0.5
    test_ratios: [0.5]
