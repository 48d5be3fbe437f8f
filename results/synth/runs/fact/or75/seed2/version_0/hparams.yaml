_instantiator: lightning.pytorch.cli.instantiate_module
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
lr: 0.001
lr_decay_epoch: 12
max_sub_actions: 7
model: fact
model_args:
  a_dim: 64
  a_ffdim: 128
  a_layers: 2
  a_nhead: 4
  channel_mask: 0.3
  enc_hidden: 128
  f_dim: 64
  f_layers: 6
  feat_dim: 64
  hid_dim: 256
  update_f_layers: 6
num_classes: 36
num_sub_actions: 63
weight_decay: 0.0
