# FACT, CPU-sized, on the synthetic BABEL-format benchmark (written into data/synthetic on first use):
# trains in minutes on 2 CPU cores. Same blocks (iuU), losses, matching, masking and inference as
# recipes/segmenter/fact.yaml, with smaller widths (hid 256: 113 sub-action logits + 143 feature channels,
# frame branch 64 x 6 layers,
# token decoder 64-d / 2 layers / 4 heads), T = 64 frames, lr 1e-3 (FACT: 1e-4, too slow for a minute-scale
# budget), channel masking 0.3 (Breakfast's; GTEA 0.5), 80 epochs of 25 random training batches of 8;
# validation on 96 and test on 208 sequences per ratio (limit_*_batches; drop them for the full splits).
# Baseline with the identical budget: recipes/segmenter/framewise_quick.yaml.
seed_everything: 0
trainer:
  max_epochs: 80
  limit_train_batches: 25
  limit_val_batches: 6
  limit_test_batches: 13
  gradient_clip_val: 10.0
  default_root_dir: runs/segmenter/fact_quick
checkpoint:
  monitor: val/f1_50
  mode: max
model:
  class_path: sasi_zoo.tasks.segmentation.SegmentationTask
  init_args:
    model: fact
    model_args: {feat_dim: 64, enc_hidden: 128, hid_dim: 256, f_dim: 64, f_layers: 6, a_dim: 64, a_ffdim: 128,
                 a_layers: 2, a_nhead: 4, update_f_layers: 6,
                 channel_mask: 0.3}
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
