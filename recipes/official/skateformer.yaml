# Official schedule of skateformer (its own published hyperparameters), kept beside the Table I row
# recipes/skateformer.yaml, which uses the paper's one shared set instead. Trained on 100% of each
# sequence, tested at OR 25/50/75/100; for an OR variant add --data.train_ratio R --data.test_ratios [R].
# SkateFormer (Do & Kim, ECCV 2024), joint stream.
# Official NTU config (KAIST-VICLab/SkateFormer config/train/ntu120_csub/SkateFormer_j.yaml): AdamW lr 1e-3,
# weight decay 0.1 on every parameter, 500 epochs, batch 128, 25 warm-up epochs, cosine schedule, gradient
# clipping at global norm 1.0, label-smoothing CE 0.1, attention dropout 0.5, drop path 0.2.
# Differences from upstream: the schedule is stepped per epoch, warm-up lr * (e + 1) / 25 then a half-cosine
# to 0 (upstream: per-iteration timm cosine from 1e-7 to a 1e-5 floor, over the whole run); the official
# feeder's augmentations (Skeleton-AdaIN, flips, joint drops) are not used, the DataModule rotates instead.
# The network drops joint 21, reorders the parts and resamples the T = 500 BABEL frames (with the timestamp
# channel) to 512, the next multiple of its 64-frame partition constraint (upstream samples 64 frames).
seed_everything: 0
trainer:
  max_epochs: 500
  gradient_clip_val: 1.0
  gradient_clip_algorithm: norm
model:
  class_path: sasi_zoo.tasks.RecognitionTask
  init_args:
    model: skateformer
    model_args: {attn_drop: 0.5, drop_path: 0.2, drop_out: 0.0}
    optimizer: adamw
    lr: 0.001
    weight_decay: 0.1
    lr_schedule: cosine
    warmup_epochs: 25
    label_smoothing: 0.1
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
