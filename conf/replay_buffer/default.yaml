# TensorDictReplayBuffer + LazyTensorStorage
size: 200000
batch_size: 256
