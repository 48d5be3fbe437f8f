# base: recipes/sasi_ctrgcn.yaml (settings and choices are described there)
# Table I, separately trained OR variant: SASI + CTR-GCN trained and tested on the first 75% of
# each sequence, with the FACT segmenter trained on the same OR (recipes/segmenter/fact_or75.yaml,
# which writes runs/segmenter/fact_or75).
seed_everything: 1
trainer:
  max_epochs: 65
model:
  class_path: sasi_zoo.tasks.sasi.SASITask
  init_args:
    model: sasi_ctrgcn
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
    segmenter_checkpoint: runs/segmenter/fact_or75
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
    train_ratio: 0.75
    test_ratios: [0.75]
