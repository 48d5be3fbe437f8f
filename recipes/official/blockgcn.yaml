# Official schedule of blockgcn (its own published hyperparameters), kept beside the Table I row
# recipes/blockgcn.yaml, which uses the paper's one shared set instead. Trained on 100% of each
# sequence, tested at OR 25/50/75/100; for an OR variant add --data.train_ratio R --data.test_ratios [R].
# BlockGCN (Zhou et al., CVPR 2024), joint stream.
# Official NTU config (ZhouYuxuanYX/BlockGCN config/nturgbd120-cross-subject/default.yaml + train.sh): SGD
# lr 0.05 (nesterov, momentum 0.9, weight decay 4e-4), 5 warm-up epochs, steps [110, 120], 140 epochs,
# batch 64 (2 GPUs), plain CE, no dropout, AMP. AMP is not set here so that the recipe also runs on CPU:
# add --trainer.precision=16-mixed on a GPU to match. The spine-shoulder-relative joint transform of the
# official feeder is done inside the model. T = 500 frames of BABEL with the timestamp channel (upstream:
# 64-frame crops).
seed_everything: 0
trainer:
  max_epochs: 140
model:
  class_path: sasi_zoo.tasks.RecognitionTask
  init_args:
    model: blockgcn
    model_args: {drop_out: 0.0}
    optimizer: sgd
    lr: 0.05
    momentum: 0.9
    nesterov: true
    weight_decay: 0.0004
    lr_schedule: multistep
    warmup_epochs: 5
    milestones: [110, 120]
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
