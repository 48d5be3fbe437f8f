# SASI + ProtoGCN (Table I, "Skeleton + text"): trained on 100% of each sequence, tested at OR 25/50/75/100.
# Method and every open choice: docs/sasi.md.
# Table I protocol. The paper: "All trainings are conducted using the same set of hyperparameters." Every
# Table I row (recipes/<model>.yaml) and its OR variants (recipes/or/) use ONE set, CTR-GCN's official NTU
# schedule (the backbone SASI and GAP are defined on): SGD lr 0.1, Nesterov momentum 0.9, weight decay 4e-4,
# 5 linear warm-up epochs, steps at 35 and 55 (x0.1), 65 epochs, batch 64, plain CE (no label smoothing), no
# gradient clipping, seed 1; data: T = 500 frames of BABEL with the timestamp channel, labels merged at
# cosine 0.5 by the evidence method (merge_threshold, merge_method). Only architecture and loss settings
# of the model itself differ. tests/test_cli.py checks that every row agrees.
# SASI has no schedule of its own: the paper states this one.
# Text branch: the CLIP ViT-B-32 text tower (63,428,096 parameters) with OpenAI's pretrained weights
# (text_pretrained: openai, QuickGELU), fine-tuned with the rest. The weights download once into the Hugging
# Face cache; offline the run stops at once and says how to pass a local file instead
# (--model.init_args.model_args.text_pretrained /path/open_clip_model.safetensors; null = random tower).
# The sub-actions come from the frozen FACT segmenter: train it first
# with `python -m sasi_zoo fit recipes/segmenter/fact.yaml` (it writes runs/segmenter/fact, read here), or
# pass --model.init_args.segmenter_checkpoint PATH (a .ckpt or a run folder).
# Run: python -m sasi_zoo fit recipes/sasi_protogcn.yaml --data.root /path/to/babel
seed_everything: 1
trainer:
  max_epochs: 65
model:
  class_path: sasi_zoo.tasks.sasi.SASITask
  init_args:
    model: sasi_protogcn
    model_args:
      backbone_args: {drop_out: 0.0}
      text_encoder: clip
      text_config: ViT-B-32
      text_pretrained: openai
      text_quick_gelu: true
      freeze_text: false
      text_source: text
      fusion: xattn_res
      num_heads: 1
      fusion_dropout: 0.1
      semantic_dropout: 0.1
      lambda_recog: 1.0
      lambda_semantic: 1.0
    sub_action_source: segmenter
    segmenter_checkpoint: runs/segmenter/fact
    segmentation_accuracy: 1.0
    error_seed: 0
    text_lr_ratio: 1.0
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
