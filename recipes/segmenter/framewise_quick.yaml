# The per-frame classifier baseline of fact_quick.yaml: the same skeleton encoder and frame branch
# (64 x 6 dilated layers), no action tokens; frame CE + smoothing, channel/temporal masking; identical data,
# epochs, batches and optimiser.
seed_everything: 0
trainer:
  max_epochs: 80
  limit_train_batches: 25
  limit_val_batches: 6
  limit_test_batches: 13
  gradient_clip_val: 10.0
  default_root_dir: runs/segmenter/framewise_quick
checkpoint:
  monitor: val/f1_50
  mode: max
model:
  class_path: sasi_zoo.tasks.segmentation.SegmentationTask
  init_args:
    model: framewise
    model_args: {feat_dim: 64, enc_hidden: 128, f_dim: 64, f_layers: 6, channel_mask: 0.3}
    lr: 0.001
    weight_decay: 0.0
data:
  class_path: sasi_zoo.data.BabelDataModule
  init_args:
    root: data/synthetic
    synthesize_if_missing: true
    num_frames: 64
    batch_size: 8
    eval_batch_size: 16
    train_ratio: 1.0
    test_ratios: [0.25, 0.5, 0.75, 1.0]
