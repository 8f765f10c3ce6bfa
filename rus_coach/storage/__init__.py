"""What a run keeps on disk and in memory: checkpoints (loaded without running code) and the replay storage."""
