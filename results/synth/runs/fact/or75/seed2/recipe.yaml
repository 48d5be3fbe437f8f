seed_everything: 2
trainer:
  max_epochs: 20
  gradient_clip_val: 10.0
  default_root_dir: results/synth/runs/fact/or75/seed2
  enable_progress_bar: false
checkpoint:
  monitor: val/f1_50
  mode: max
model:
  class_path: sasi_zoo.tasks.segmentation.SegmentationTask
  init_args:
    model: fact
    model_args:
      feat_dim: 64
      enc_hidden: 128
      hid_dim: 256
      f_dim: 64
      f_layers: 6
      a_dim: 64
      a_ffdim: 128
      a_layers: 2
      a_nhead: 4
      update_f_layers: 6
      channel_mask: 0.3
    lr: 0.001
    weight_decay: 0.0
    lr_decay_epoch: 12
data:
  class_path: sasi_zoo.data.BabelDataModule
  init_args:
    root: /work/data/synthetic
    num_frames: 32
    use_timestamp: true
    batch_size: 8
    train_ratio: 0.75
    test_ratios:
    - 0.75
    eval_batch_size: 64
