# Official schedule of infogcnpp (its own published hyperparameters), kept beside the Table I row
# recipes/infogcnpp.yaml, which uses the paper's one shared set instead. Trained on 100% of each
# sequence, tested at OR 25/50/75/100; for an OR variant add --data.train_ratio R --data.test_ratios [R].
# InfoGCN++ (Chi et al., TPAMI 2024), the released SODE model (causal encoder + latent ODE).
# Official defaults (stnoah1/infogcn2 args.py / main.py; no NTU recipe is published): SGD lr 0.1 (nesterov,
# momentum 0.9, weight decay 3e-4), steps [50, 60], 110 epochs, batch 64, no warm-up; loss = per-frame CE
# with label smoothing 0.1 + 0.1 reconstruction + 0.1 feature prediction; gradients clipped to norm 1.0.
# Inputs (T = 500 frames of BABEL with the timestamp channel) are resampled inside the model to the official
# 64-frame window (num_frames); early recognition reads the logit at the last observed frame.
seed_everything: 0
trainer:
  max_epochs: 110
  gradient_clip_val: 1.0
model:
  class_path: sasi_zoo.tasks.RecognitionTask
  init_args:
    model: infogcnpp
    model_args: {num_frames: 64, n_step: 3, lambda_cls: 1.0, lambda_recon: 0.1, lambda_feat: 0.1, drop_out: 0.0}
    optimizer: sgd
    lr: 0.1
    momentum: 0.9
    nesterov: true
    weight_decay: 0.0003
    lr_schedule: multistep
    warmup_epochs: 0
    milestones: [50, 60]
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
