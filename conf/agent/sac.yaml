# Soft Actor-Critic, standard values (Haarnoja et al. 2018).
hidden_sizes: [256, 256]
gamma: 0.99
alpha_init: 1.0
target_entropy: null   # -action_dim
num_qvalue_nets: 2
critic_layer_norm: true   # LayerNorm after each hidden critic layer (RLPD); benchmarks/results/informative_state
fused_loss: true       # FusedSACLoss: batched critics, same values as TorchRL's SACLoss
native_loss: true      # with fused_loss: the terms and their backward as one C++ call (rus_coach/losses/native_sac.cpp)
