# Training of the image-quality network (rus_coach.quality.train).
# Fields and their meaning: rus_coach/quality/train.py:QualityTrainConfig.
defaults:
  - quality_train_schema
  - _self_

phantom: p0          # train on P0, as the paper
n_images: 80000      # stratified: 16,000 per rating 1..5
test_phantom: p1     # report on the unseen phantom
epochs: 16
batch_size: 128
lr: 0.003
seed: 0
out_dir: .           # Hydra's run directory

hydra:
  run:
    dir: runs/quality/${now:%Y-%m-%d_%H-%M-%S}
