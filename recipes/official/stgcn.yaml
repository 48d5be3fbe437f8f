# Official schedule of stgcn (its own published hyperparameters), kept beside the Table I row
# recipes/stgcn.yaml, which uses the paper's one shared set instead. Trained on 100% of each
# sequence, tested at OR 25/50/75/100; for an OR variant add --data.train_ratio R --data.test_ratios [R].
# ST-GCN (Yan et al., AAAI 2018), joint stream.
# Official NTU config (yysijie/st-gcn config/st_gcn/ntu-xsub/train.yaml + processor/recognition.py): SGD lr 0.1
# (nesterov, momentum 0.9, weight decay 1e-4), steps [10, 50], 80 epochs, batch 64, plain CE, no warm-up,
# in-block dropout 0.5. T = 500 frames of BABEL with the timestamp channel (upstream: 300 zero-padded frames).
seed_everything: 0
trainer:
  max_epochs: 80
model:
  class_path: sasi_zoo.tasks.RecognitionTask
  init_args:
    model: stgcn
    model_args: {dropout: 0.5, drop_out: 0.0}
    optimizer: sgd
    lr: 0.1
    momentum: 0.9
    nesterov: true
    weight_decay: 0.0001
    lr_schedule: multistep
    warmup_epochs: 0
    milestones: [10, 50]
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
