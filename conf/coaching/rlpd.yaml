# @package _global_
# Symmetric sampling: once R^c holds data, half of every SAC batch comes from R^c and half from R, the batch
# keeping replay_buffer.batch_size rows (R^c's rows replace as many of R's); no separate coaching steps and no
# KL (RLPD and HIL-SERL learn from the prior data by off-policy RL alone, on eq. 6's reward here).
# Why: R^c is small (tens of rows per session), so in the paper's recipe each update sees ~6 % coach rows;
# here every update sees as many coach transitions as online ones.
# Source: Ball et al., "Efficient Online RL with Offline Data" (RLPD, ICML 2023), symmetric sampling;
# Luo et al., "HIL-SERL" (2024), which samples intervention and online buffers half and half.
#   python -m rus_coach.train coaching=rlpd +schedule=every_1250 total_steps=30000
coaching:
  update:
    mode: mixed
    rows: 128
    replace_rows: true
    kl_coef: 0.0
