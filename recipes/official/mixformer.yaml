# Official schedule of mixformer (its own published hyperparameters), kept beside the Table I row
# recipes/mixformer.yaml, which uses the paper's one shared set instead. Trained on 100% of each
# sequence, tested at OR 25/50/75/100; for an OR variant add --data.train_ratio R --data.test_ratios [R].
# Skeleton-MixFormer (Xin et al., ACM MM 2023), joint stream.
# Official NTU config (ElricXin/Skeleton-MixFormer config/nturgbd120-cross-subject/default.yaml): SGD lr 0.1
# (nesterov, momentum 0.9, weight decay 5e-4), 5 warm-up epochs, steps [35, 55, 75], 100 epochs, batch 128
# (2 GPUs), plain CE, no dropout.
# The network fixes its input at 64 frames (Linear(Frames, Frames)): it resamples the DataModule's T = 500
# frames (BABEL, with the timestamp channel) to 64 inside the model, as the official feeder resizes crops.
seed_everything: 0
trainer:
  max_epochs: 100
model:
  class_path: sasi_zoo.tasks.RecognitionTask
  init_args:
    model: mixformer
    model_args: {drop_out: 0.0}
    optimizer: sgd
    lr: 0.1
    momentum: 0.9
    nesterov: true
    weight_decay: 0.0005
    lr_schedule: multistep
    warmup_epochs: 5
    milestones: [35, 55, 75]
    lr_gamma: 0.1
    label_smoothing: 0.0
data:
  class_path: sasi_zoo.data.BabelDataModule
  init_args:
    root: data/babel
    num_frames: 500
    use_timestamp: true
    batch_size: 128
    merge_threshold: 0.5
    merge_method: evidence
    train_ratio: 1.0
    test_ratios: [0.25, 0.5, 0.75, 1.0]
