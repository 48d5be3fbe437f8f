seed_everything: 1
trainer:
  max_epochs: 20
  default_root_dir: results/synth/runs/no_text_retrieval/or100/seed1
  enable_progress_bar: false
model:
  class_path: sasi_zoo.tasks.sasi.SASITask
  init_args:
    model: sasi_ctrgcn
    model_args:
      backbone_args:
        drop_out: 0.0
        base_channels: 16
        stage_blocks:
        - 2
        - 2
        - 2
      text_encoder: sbert
      text_config: ViT-B-32
      text_pretrained: null
      text_quick_gelu: true
      freeze_text: true
      text_source: onehot
      fusion: xattn_res
      num_heads: 1
      fusion_dropout: 0.1
      semantic_dropout: 0.1
      lambda_recog: 1.0
      lambda_semantic: 1.0
    sub_action_source: segmenter
    segmenter_checkpoint: results/synth/runs/fact/or100/seed1
    segmentation_accuracy: 1.0
    error_seed: 0
    text_lr_ratio: 1.0
    optimizer: sgd
    lr: 0.1
    momentum: 0.9
    nesterov: true
    weight_decay: 0.0004
    lr_schedule: multistep
    warmup_epochs: 2
    milestones:
    - 11
    - 17
    lr_gamma: 0.1
    label_smoothing: 0.0
data:
  class_path: sasi_zoo.data.BabelDataModule
  init_args:
    root: /work/data/synthetic
    num_frames: 32
    use_timestamp: true
    batch_size: 32
    merge_threshold: 0.5
    merge_method: evidence
    train_ratio: 1.0
    test_ratios:
    - 1.0
    eval_batch_size: 64
