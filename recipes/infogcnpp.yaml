# Table I row: trained on 100% of each sequence, tested at OR 25/50/75/100.
# InfoGCN++ (Chi et al., TPAMI 2024), the released SODE model (causal encoder + latent ODE); its loss:
# per-frame CE + 0.1 reconstruction + 0.1 feature prediction (model arguments). Inputs are resampled
# inside the model to the official 64-frame window; early recognition reads the last observed frame.
# Table I protocol. The paper: "All trainings are conducted using the same set of hyperparameters." Every
# Table I row (recipes/<model>.yaml) and its OR variants (recipes/or/) use ONE set, CTR-GCN's official NTU
# schedule (the backbone SASI and GAP are defined on): SGD lr 0.1, Nesterov momentum 0.9, weight decay 4e-4,
# 5 linear warm-up epochs, steps at 35 and 55 (x0.1), 65 epochs, batch 64, plain CE (no label smoothing), no
# gradient clipping, seed 1; data: T = 500 frames of BABEL with the timestamp channel, labels merged at
# cosine 0.5 by the evidence method (merge_threshold, merge_method). Only architecture and loss settings
# of the model itself differ. tests/test_cli.py checks that every row agrees.
# This model's own official schedule: recipes/official/infogcnpp.yaml.
# Usage: python -m sasi_zoo fit recipes/infogcnpp.yaml --data.root /path/to/babel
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
    train_ratio: 1.0
    test_ratios: [0.25, 0.5, 0.75, 1.0]
