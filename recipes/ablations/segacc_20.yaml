# Table III row "20%": ground-truth sub-actions with action-level errors for a simulated
# segmentation accuracy of 20% (sasi_zoo/tasks/subaction_sources.py: each sub-action wrong with
# probability 0.8, then substituted, deleted or split in two). The paper reports the mean and SD
# over three seeds: run with --model.init_args.error_seed S --seed_everything S for S in 0 1 2.
# All ablations: SASI + CTR-GCN, trained and tested on 100% of each sequence (the paper compares them
# with the 100% column of Table I), hyperparameters of recipes/sasi_ctrgcn.yaml.
seed_everything: 0
trainer:
  max_epochs: 65
  default_root_dir: runs/ablations/segacc_20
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
    sub_action_source: ground_truth
    segmenter_checkpoint: runs/segmenter/fact
    segmentation_accuracy: 0.2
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
    test_ratios: [1.0]
