# Official schedule of gap_ctrgcn (its own published hyperparameters), kept beside the Table I row
# recipes/gap_ctrgcn.yaml, which uses the paper's one shared set instead. Trained on 100% of each
# sequence, tested at OR 25/50/75/100; for an OR variant add --data.train_ratio R --data.test_ratios [R].
# Table I row ("Skeleton + text"): GAP + CTR-GCN (Xiang et al., ICCV 2023), trained on 100% of each sequence,
# tested at OR 25/50/75/100. Method, texts and deviations: docs/gap.md.
# Official NTU config (MartinXM/GAP config/nturgbd120-cross-subject/lst_joint.yaml, model Model_lst_4part,
# main_multipart_ntu.py): SGD lr 0.1 (nesterov, momentum 0.9, weight decay 5e-4 on every parameter, the CLIP
# text tower included), 5 warm-up epochs, steps [90, 100] x0.1, 110 epochs, loss CE + 0.8 * multi-part
# contrastive loss, AMP, batch 200 of 64-frame crops. Here T = 500 frames of BABEL with the timestamp channel
# (C = 4), as every Table I row, and batch 64 as recipes/ctrgcn.yaml (GAP's backbone): batch 200 at T = 500
# does not fit one GPU. The contrastive targets depend on which classes share a batch, so the batch size is
# part of the recipe. AMP is not set so that the recipe also runs on CPU: add --trainer.precision=16-mixed.
# Inference costs exactly CTR-GCN (1,446,522 parameters at 60 classes, 3 channels); the training-only heads
# add 657,925 and the text tower 63,428,096 (ViT-B-32 size).
# Text tower: the CLIP ViT-B-32 text tower with OpenAI's pretrained weights (text_pretrained: openai,
# QuickGELU), as GAP defines it, trained jointly; offline the run stops at once and says how to pass a
# local file instead.
# Run: python -m sasi_zoo fit recipes/official/gap_ctrgcn.yaml --data.root /path/to/babel
seed_everything: 1
trainer:
  max_epochs: 110
model:
  class_path: sasi_zoo.tasks.gap.GAPTask
  init_args:
    model: gap_ctrgcn
    model_args:
      drop_out: 0.0
      text_encoder: clip
      text_config: ViT-B-32
      text_pretrained: openai
      text_quick_gelu: true
      freeze_text: false
      alpha: 0.8
    text_lr_ratio: 1.0
    optimizer: sgd
    lr: 0.1
    momentum: 0.9
    nesterov: true
    weight_decay: 0.0005
    lr_schedule: multistep
    warmup_epochs: 5
    milestones: [90, 100]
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
