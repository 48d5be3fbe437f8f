# base: recipes/segmenter/fact.yaml
# FACT trained and tested on the first 75% of each sequence (Table II, "Model Separately Trained on each OR").
seed_everything: 0
trainer:
  max_epochs: 100
  gradient_clip_val: 10.0
  default_root_dir: runs/segmenter/fact_or75
checkpoint:
  monitor: val/f1_50
  mode: max
model:
  class_path: sasi_zoo.tasks.segmentation.SegmentationTask
  init_args:
    model: fact
    model_args: {}
    lr: 0.0001
    weight_decay: 0.0
    lr_decay_epoch: 60
data:
  class_path: sasi_zoo.data.BabelDataModule
  init_args:
    root: data/babel
    num_frames: 500
    use_timestamp: true
    batch_size: 4
    train_ratio: 0.75
    test_ratios: [0.75]
