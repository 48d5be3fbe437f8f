# Official schedule of shiftgcn (its own published hyperparameters), kept beside the Table I row
# recipes/shiftgcn.yaml, which uses the paper's one shared set instead. Trained on 100% of each
# sequence, tested at OR 25/50/75/100; for an OR variant add --data.train_ratio R --data.test_ratios [R].
# Shift-GCN (Cheng et al., CVPR 2020), joint stream, pure-PyTorch temporal shift.
# Official config (kchengiva/Shift-GCN config/nturgbd-cross-subject/train_joint.yaml + main.py): SGD lr 0.1
# (nesterov, momentum 0.9), steps [60, 80, 100], 140 epochs, batch 64, plain CE, no warm-up. Upstream hard-codes
# weight decay per parameter: 1e-4 by default, 1e-3 on Linear_weight, 0 on Feature_Mask; the network's
# weight_decay_groups() gives these groups, used when the task asks the network for its groups (else 1e-4 on
# every parameter). T = 500 frames of BABEL with the timestamp channel (upstream: 300 loop-padded frames).
seed_everything: 0
trainer:
  max_epochs: 140
model:
  class_path: sasi_zoo.tasks.RecognitionTask
  init_args:
    model: shiftgcn
    model_args: {drop_out: 0.0}
    optimizer: sgd
    lr: 0.1
    momentum: 0.9
    nesterov: true
    weight_decay: 0.0001
    lr_schedule: multistep
    warmup_epochs: 0
    milestones: [60, 80, 100]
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
