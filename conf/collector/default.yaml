# torchrl.collectors.Collector
frames_per_batch: 16      # two steps of the 8 cells (one per cell crashes torchrl 0.15)
init_random_frames: 2000  # random warm-up
