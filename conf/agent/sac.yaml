# Soft Actor-Critic, standard values (Haarnoja et al. 2018; TorchRL's sota-implementations/sac).
# The networks are Hydra targets (rus_coach/networks.py): swap one with agent.critic._target_=pkg.MyCritic
# (drop the keys yours does not take with ~agent.critic.layer_norm, add your own with +agent.critic.width=64).
actor:
  _target_: rus_coach.networks.tanh_normal_actor
  hidden_sizes: [256, 256]
critic:
  _target_: rus_coach.networks.mlp_critic
  hidden_sizes: [256, 256]
  layer_norm: true   # LayerNorm after each hidden layer (RLPD); benchmarks/results/informative_state
gamma: 0.99
alpha_init: 1.0
target_entropy: null   # -action_dim
num_qvalue_nets: 2
