# base: recipes/protogcn.yaml (official settings and their differences are described there)
# Table I, separately trained OR variant: trained and tested on the first 25% of each sequence.
seed_everything: 0
trainer:
  max_epochs: 150
model:
  class_path: sasi_zoo.tasks.RecognitionTask
  init_args:
    model: protogcn
    model_args: {num_prototypes: 400, csc_weight: 0.2, drop_out: 0.0}
    optimizer: sgd
    lr: 0.025
    momentum: 0.9
    nesterov: true
    weight_decay: 0.0005
    lr_schedule: cosine
    warmup_epochs: 0
    label_smoothing: 0.0
data:
  class_path: sasi_zoo.data.BabelDataModule
  init_args:
    root: data/babel
    num_frames: 500
    use_timestamp: true
    batch_size: 16
    train_ratio: 0.25
    test_ratios: [0.25]
