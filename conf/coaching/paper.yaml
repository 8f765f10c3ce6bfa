# The method as this project ships it (the default recipe): Algorithm 1 read literally.
# After each collection, coaching.update.steps SAC gradient steps on R^c batches, with the KL of eq. 7
# (lambda = coaching.update.kl_coef) on their rows; eq. 6 with w_u = 1 and small learnt w_c, w_Pi.
# The values are the schema's defaults (rus_coach/coaching/config.py documents every field), so they are
# written there only. How often coaching happens: +schedule=every_10k (conf/schedule/).
# Source: Raina, Balakuntala et al., "Coaching a Robotic Sonographer" (../shared/paper), Algorithm 1, eqs. 4-7.
