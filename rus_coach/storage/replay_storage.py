"""Replay storage whose batch reads gather each stored key with one ``index_select``.

TorchRL's ``LazyTensorStorage.get`` reads a batch as ``storage[:len][index]``:
while the buffer is filling it first slices every stored key, then indexes each
slice with the sampled rows through advanced indexing. Both are TensorDict calls
per key, and at this project's batch (256 rows of 9 keys) they cost more than
the copy itself (``python benchmarks/replay_sampling.py``). ``GatherStorage``
reads the same rows with one ``index_select`` per key; the sampler, its random
draws, the stored rows and everything else of the buffer stay TorchRL's.
"""

from __future__ import annotations

import torch
from tensordict import TensorDict
from torchrl.data import LazyTensorStorage


class GatherStorage(LazyTensorStorage):
    """``LazyTensorStorage`` whose reads of a 1-D int64 index tensor within the written rows are one
    ``index_select`` per stored key: the same values, keys, dtypes and batch size as the parent's ``get``.

    Any other read (a slice, an int, a list, negative or out-of-range indices, a multi-dimensional
    storage, a storage that is not a plain ``TensorDict``) is the parent's, with its results and errors.
    """

    def get(self, index):
        if not self._gathers(index):
            return super().get(index)
        if index.numel():
            low, high = torch.aminmax(index)
            if int(low) < 0 or int(high) >= self._len_along_dim0:
                return super().get(index)  # negative rows count from the written end there; out of range raises
        return self._storage.apply(lambda stored: stored.index_select(0, index), batch_size=index.shape)

    def _gathers(self, index) -> bool:
        return (
            isinstance(index, torch.Tensor)
            and index.dim() == 1
            and index.dtype == torch.int64
            and self.initialized
            and self.ndim == 1
            and type(self._storage) is TensorDict
            and index.device == self._storage.device
        )
