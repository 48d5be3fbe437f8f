# FACT (Lu & Elhamifar, CVPR 2024) on BABEL skeletons: the sub-action segmenter that SASI loads and freezes.
# Trained on 100% of each sequence, tested at OR 25/50/75/100 (Table II, "Model Trained on 100% OR").
# Network: FACT's released GTEA configuration (blocks iuU, hid 512, MS-TCN frame branch 128 x 10 layers,
# token decoder 128-d, 6 layers, 8 heads; update blocks 1 token layer + 10 frame layers; dropout 0.2; channel
# masking 0.5; temporal masking t=60 p=0.1 m=5; o2o matching pc=0.2 a2fc=1.0; auto null weight; smoothing 5;
# inference 0.9 action / 0.1 frame), action tokens = the padded sub-action length (data.max_sub_actions), as
# SASI does. Skeleton front end: a per-frame MLP over the 25 joints (x, y, z, t), see docs/segmenter.md.
# Optimiser: FACT's Adam lr 1e-4, no weight decay, gradient clip 10, one LR step x0.1. Choices for BABEL (not
# in FACT or SASI): batch of 4 sequences (Breakfast's), 100 epochs with the step at 60 (GTEA: batch 1, 400
# epochs, step at 250, on 28 videos), best checkpoint by val/f1_50 on the hold-out (FACT: on the test set).
# Width: hid_dim 512 grows to C + 1 + 128 (rounded up to even) when the sub-action vocabulary C needs it
# (FACT keeps the class logits in the last C channels; BABEL has hundreds of sub-actions), docs/segmenter.md.
seed_everything: 0
trainer:
  max_epochs: 100
  gradient_clip_val: 10.0
  default_root_dir: runs/segmenter/fact
checkpoint:
  monitor: val/f1_50
  mode: max
model:
  class_path: sasi_zoo.tasks.segmentation.SegmentationTask
  init_args:
    model: fact
    model_args: {hid_dim: 512, min_free_channels: 128}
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
    train_ratio: 1.0
    test_ratios: [0.25, 0.5, 0.75, 1.0]
