# Official schedule of agcn2s (its own published hyperparameters), kept beside the Table I row
# recipes/agcn2s.yaml, which uses the paper's one shared set instead. Trained on 100% of each
# sequence, tested at OR 25/50/75/100; for an OR variant add --data.train_ratio R --data.test_ratios [R].
# 2s-AGCN (Shi et al., CVPR 2019), joint stream (the bone stream is the same recipe on bone vectors).
# Official config (lshiwjx/2s-AGCN config/nturgbd-cross-subject/train_joint.yaml): SGD lr 0.1 (nesterov,
# momentum 0.9, weight decay 1e-4), steps [30, 40], 50 epochs, batch 64, plain CE, no warm-up.
# T = 500 frames of BABEL with the timestamp channel (upstream: 300 loop-padded, pre-normalised frames).
seed_everything: 0
trainer:
  max_epochs: 50
model:
  class_path: sasi_zoo.tasks.RecognitionTask
  init_args:
    model: agcn2s
    model_args: {drop_out: 0.0}
    optimizer: sgd
    lr: 0.1
    momentum: 0.9
    nesterov: true
    weight_decay: 0.0001
    lr_schedule: multistep
    warmup_epochs: 0
    milestones: [30, 40]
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
