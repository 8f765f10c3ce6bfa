"""``GatherStorage``: the batches of TorchRL's ``LazyTensorStorage``, gathered with one ``index_select`` per key."""

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from rus_coach.storage.checkpoint import buffer_contents, restore_buffer
from rus_coach.storage.replay_storage import GatherStorage


def _rows(n: int, start: int = 0) -> TensorDict:
    """Rows shaped as the replay stores them: float, int and bool keys, some under ``next``."""
    values = torch.arange(start, start + n)
    return TensorDict(
        {
            "observation": values[:, None] + torch.rand(n, 4),
            "action": torch.rand(n, 2),
            "is_coach": values[:, None] % 3 == 0,
            "next": {
                "observation": torch.rand(n, 4),
                "reward": torch.rand(n, 1),
                "quality_gt": values[:, None] % 6,
                "done": values[:, None] % 5 == 0,
            },
        },
        [n],
    )


def _same(a: TensorDict, b: TensorDict) -> None:
    assert a.batch_size == b.batch_size
    assert set(a.keys(True, True)) == set(b.keys(True, True))
    for key in a.keys(True, True):
        assert a[key].dtype == b[key].dtype and torch.equal(a[key], b[key]), key


@pytest.mark.parametrize("capacity", [1000, 150], ids=["filling", "full_and_wrapped"])
def test_gathered_batches_are_torchrl_storages_batches(capacity):
    """The same seeded draws give the same rows, keys and dtypes, while the buffer fills and once it wraps."""
    buffers = {}
    for storage in (LazyTensorStorage, GatherStorage):
        torch.manual_seed(0)
        buffer = TensorDictReplayBuffer(storage=storage(capacity), batch_size=32)
        buffer.extend(_rows(100))
        buffer.extend(_rows(100, start=100))
        buffers[storage] = [buffer.sample() for _ in range(5)]
    for ours, theirs in zip(buffers[GatherStorage], buffers[LazyTensorStorage], strict=True):
        _same(ours, theirs)


def test_reads_it_does_not_gather_are_torchrls():
    """Negative rows count from the written end, slices and lists read as before, unwritten rows raise."""
    theirs, ours, rows = LazyTensorStorage(1000), GatherStorage(1000), _rows(100)
    for storage in (theirs, ours):
        storage.set(torch.arange(100), rows)
    for index in (torch.tensor([-1, 0, 5]), slice(2, 9), [3, 4], torch.tensor([], dtype=torch.int64)):
        _same(ours.get(index), theirs.get(index))
    _same(ours.get(7).unsqueeze(0), theirs.get(7).unsqueeze(0))
    for storage in (theirs, ours):
        with pytest.raises(IndexError):
            storage.get(torch.tensor([3, 100]))


def test_a_checkpointed_buffer_restores_into_a_gather_storage():
    buffer = TensorDictReplayBuffer(storage=GatherStorage(500), batch_size=16)
    buffer.extend(_rows(120))
    restored = TensorDictReplayBuffer(storage=GatherStorage(500), batch_size=16)
    restore_buffer(restored, buffer_contents(buffer))
    torch.manual_seed(3)
    first = buffer.sample()
    torch.manual_seed(3)
    _same(restored.sample(), first)
