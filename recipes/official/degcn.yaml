# Official schedule of degcn (its own published hyperparameters), kept beside the Table I row
# recipes/degcn.yaml, which uses the paper's one shared set instead. Trained on 100% of each
# sequence, tested at OR 25/50/75/100; for an OR variant add --data.train_ratio R --data.test_ratios [R].
# DeGCN (Myung et al., IEEE TIP 2024), Table I row: trained on 100% of each sequence, tested at OR 25/50/75/100.
# Official config (WoominM/DeGCN_pytorch config/nturgbd120-cross-subject/default.yaml): two jointly trained
# streams (CE with label smoothing 0.1 on each, logits summed), SGD lr 0.1 (nesterov, momentum 0.9,
# weight decay 4e-4), batch 64, 80 epochs, 5 warm-up epochs.
# Schedule: upstream is a hybrid, a cosine lr = 0.1 * (1 + cos(pi (e - 5) / 60)) / 2 for epochs 5-52 (while it
# stays above 0.01), then the steps 0.1 * 0.1^#{35, 60, 75 <= e}: 0.01 until 59, 1e-3 until 74, 1e-4 after.
# The task's `cosine_step` schedule reproduces it exactly (cosine_epochs 60, cosine_floor 0.1).
# Upstream crops/resizes to T = 64; following the SASI paper we use T = 500 frames of BABEL with the
# timestamp channel (C = 4). The official seed is 1.
# Usage: python -m sasi_zoo fit recipes/official/degcn.yaml --data.root /path/to/babel
seed_everything: 1
trainer:
  max_epochs: 80
model:
  class_path: sasi_zoo.tasks.RecognitionTask
  init_args:
    model: degcn
    model_args: {num_streams: 2, eta: 4, drop_out: 0.0}
    optimizer: sgd
    lr: 0.1
    momentum: 0.9
    nesterov: true
    weight_decay: 0.0004
    lr_schedule: cosine_step
    cosine_epochs: 60
    cosine_floor: 0.1
    warmup_epochs: 5
    milestones: [35, 60, 75]
    lr_gamma: 0.1
    label_smoothing: 0.1
data:
  class_path: sasi_zoo.data.BabelDataModule
  init_args:
    root: data/babel
    num_frames: 500
    use_timestamp: true
    batch_size: 64
    merge_threshold: 0.5
    merge_method: evidence
    train_ratio: 1.0
    test_ratios: [0.25, 0.5, 0.75, 1.0]
