# Official schedule of protogcn (its own published hyperparameters), kept beside the Table I row
# recipes/protogcn.yaml, which uses the paper's one shared set instead. Trained on 100% of each
# sequence, tested at OR 25/50/75/100; for an OR variant add --data.train_ratio R --data.test_ratios [R].
# ProtoGCN (Liu et al., CVPR 2025), Table I row: trained on 100% of each sequence, tested at OR 25/50/75/100.
# Official joint-stream (j) config (firework8/ProtoGCN configs/ntu120_xsub/j.py): SGD lr 0.025 at batch 16
# (nesterov, momentum 0.9, weight decay 5e-4), cosine annealing to 0 with no warm-up, 150 epochs, no label
# smoothing, 400 prototypes, CE + 0.2 * class-specific contrastive loss.
# Differences from upstream: the cosine is stepped per epoch (upstream per iteration); T = 500 frames of
# BABEL with the timestamp channel (upstream 100-frame clips, 10-clip testing); the DataModule's own
# augmentation (upstream: rotation 0.2 rad + spatial flip).
# Usage: python -m sasi_zoo fit recipes/official/protogcn.yaml --data.root /path/to/babel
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
    merge_threshold: 0.5
    merge_method: evidence
    train_ratio: 1.0
    test_ratios: [0.25, 0.5, 0.75, 1.0]
