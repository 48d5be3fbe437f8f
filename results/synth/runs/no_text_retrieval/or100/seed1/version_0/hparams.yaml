_instantiator: lightning.pytorch.cli.instantiate_module
cosine_epochs: null
cosine_floor: 0.1
error_seed: 0
in_channels: 4
label_maps:
  actions:
  - fetch an object
  - sit on a chair
  - walk
  - put an object away
  - greet a friend
  - tidy up
  - open a door
  - stand
  - drink water
  - make a phone call
  - search for something
  - carry a box
  - eat a meal
  - wave
  - work at a desk
  - throw a ball
  - wait for a bus
  - run
  - go jog
  - clean a table
  - hail a taxi
  - give directions
  - relax on a sofa
  - kick a ball
  - ask a question
  - warm up
  - push a cart
  - take a nap
  - do squat
  - call for help
  - do jump jacks
  - hide
  - salute the flag
  - shadow boxing
  - do sit ups
  - play hopscotch
  sub_actions:
  - none
  - walk
  - pick up
  - stand
  - turn right
  - turn left
  - sit down
  - put down
  - look around
  - stay seated
  - wave
  - drink
  - stand up from the chair
  - crouch down
  - straighten up
  - type
  - point
  - squat
  - pull
  - side step left
  - stretch
  - eat
  - punch
  - check watch
  - side step right
  - wipe
  - bend over
  - raise right arm
  - talk on the phone
  - nod
  - lie down
  - push
  - run
  - get up
  - jump jacks
  - do sit-ups
  - throw
  - kick
  - cross arms
  - hop on one foot
  - leap forward
  - lie still
  - arm circle
  - twist torso
  - salute
  - raise both arms
  - scratch head
  - reach forward
  - shake head
  - duck down
  - bow
  - jump
  - lean to the side
  - knee bend
  - march in place
  - rest on the back
  - walk backwards
  - raise left arm
  - place hands on hips
  - clap
  - sprint
  - bound forward
  - applaud
label_smoothing: 0.0
lr: 0.1
lr_gamma: 0.1
lr_schedule: multistep
max_sub_actions: 7
milestones:
- 11
- 17
model: sasi_ctrgcn
model_args:
  backbone_args:
    base_channels: 16
    drop_out: 0.0
    stage_blocks:
    - 2
    - 2
    - 2
  freeze_text: true
  fusion: xattn_res
  fusion_dropout: 0.1
  lambda_recog: 1.0
  lambda_semantic: 1.0
  num_heads: 1
  semantic_dropout: 0.1
  text_config: ViT-B-32
  text_encoder: sbert
  text_pretrained: null
  text_quick_gelu: true
  text_source: onehot
momentum: 0.9
nesterov: true
num_classes: 36
num_sub_actions: 63
optimizer: sgd
segmentation_accuracy: 1.0
segmenter_checkpoint: results/synth/runs/fact/or100/seed1
segmenter_num_frames: null
sub_action_source: segmenter
text_lr_ratio: 1.0
train_min_ratio: 1.0
warmup_epochs: 2
weight_decay: 0.0004
