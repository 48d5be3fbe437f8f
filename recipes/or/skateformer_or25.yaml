# base: recipes/skateformer.yaml (official settings and their differences are described there)
# Table I, separately trained OR variant: trained and tested on the first 25% of each sequence.
seed_everything: 0
trainer:
  max_epochs: 500
  gradient_clip_val: 1.0
  gradient_clip_algorithm: norm
model:
  class_path: sasi_zoo.tasks.RecognitionTask
  init_args:
    model: skateformer
    model_args: {attn_drop: 0.5, drop_path: 0.2, drop_out: 0.0}
    optimizer: adamw
    lr: 0.001
    weight_decay: 0.1
    lr_schedule: cosine
    warmup_epochs: 25
    label_smoothing: 0.1
data:
  class_path: sasi_zoo.data.BabelDataModule
  init_args:
    root: data/babel
    num_frames: 500
    use_timestamp: true
    batch_size: 128
    train_ratio: 0.25
    test_ratios: [0.25]
