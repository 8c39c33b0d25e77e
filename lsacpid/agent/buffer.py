"""Preallocated replay buffer D: a ring of transitions (s, k, r, s', terminated) in one tensor.

Each transition is one row of a single float32 tensor ``[s | k | r | s' | done]``, allocated
once at full capacity (``torch.empty`` only touches memory as rows are written). Sampling a
minibatch is one ``randint`` and one ``index_select`` into a preallocated batch tensor; the
returned fields are views of that tensor, valid until the next ``sample`` call. ``done`` is 1.0
only for a true termination (success or failure); a time-limit truncation is stored as 0.0 so
the critic bootstraps through it.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch

from lsacpid.errors import CheckpointError


class Batch(NamedTuple):
    """A minibatch as views of one tensor; ``obs_act`` is [s | k], the critics' input."""

    obs_act: torch.Tensor
    obs: torch.Tensor
    act: torch.Tensor
    rew: torch.Tensor
    next_obs: torch.Tensor
    done: torch.Tensor


class ReplayBuffer:
    """Fixed-capacity FIFO of transitions with uniform sampling."""

    def __init__(self, obs_dim: int, act_dim: int, capacity: int, batch_size: int, device: torch.device):
        self.obs_dim, self.act_dim, self.capacity = obs_dim, act_dim, capacity
        self.width = 2 * obs_dim + act_dim + 2
        self.data = torch.empty(capacity, self.width, dtype=torch.float32, device=device)
        self.ptr = 0  # next row to write
        self.size = 0  # rows filled
        self._idx = torch.empty(batch_size, dtype=torch.int64, device=device)
        self._batch = torch.empty(batch_size, self.width, dtype=torch.float32, device=device)
        o, a = obs_dim, act_dim
        self._splits = (o, a, 1, o, 1)
        self._batch_views = self.as_batch(self._batch)  # made once: views cost a few us each
        # ``add``: the fields' column slices, and where a row is written
        ends = np.cumsum(self._splits).tolist()
        self._fields = tuple(slice(e - n, e) for e, n in zip(ends, self._splits))
        self._sizes = (obs_dim, act_dim, obs_dim)
        self._ring_np = self.data.numpy() if self.data.device.type == "cpu" else None
        self._row = np.empty(self.width, np.float32)
        self._row_tensor = torch.from_numpy(self._row)

    def __len__(self) -> int:
        return self.size

    def add(self, obs, action, reward: float, next_obs, terminated: bool) -> None:
        """Store one transition (1-D sequences), overwriting the oldest when full. On the CPU the
        row is written in place through a numpy view of the ring (no allocation, no tensor call);
        on another device it is assembled in a preallocated row and copied in one call."""
        if (len(obs), len(action), len(next_obs)) != self._sizes:
            raise ValueError(f"transition has {len(obs) + len(action) + len(next_obs) + 2} values, "
                             f"expected {self.width}")
        row = self._row if self._ring_np is None else self._ring_np[self.ptr]
        o, a, r, o2, d = self._fields
        row[o], row[a], row[r], row[o2], row[d] = obs, action, reward, next_obs, float(terminated)
        if self._ring_np is None:
            self.data[self.ptr].copy_(self._row_tensor)
        self.ptr = (self.ptr + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, generator: torch.Generator) -> Batch:
        """A uniform minibatch (with replacement) of views, shapes (B, obs_dim + act_dim),
        (B, obs_dim), (B, act_dim), (B, 1), (B, obs_dim), (B, 1); valid until the next call."""
        torch.randint(0, self.size, self._idx.shape, generator=generator, out=self._idx)
        torch.index_select(self.data, 0, self._idx, out=self._batch)
        return self._batch_views

    def as_batch(self, rows: torch.Tensor) -> Batch:
        """Field views of transition rows (B, width)."""
        obs, act, rew, next_obs, done = rows.split(self._splits, dim=1)
        return Batch(rows[:, : self.obs_dim + self.act_dim], obs, act, rew, next_obs, done)

    def state_dict(self) -> dict:
        """The filled rows (a copy, so a save does not write the whole preallocated storage)."""
        return {"data": self.data[: self.size].clone().cpu(), "ptr": self.ptr, "size": self.size,
                "capacity": self.capacity}

    def load_state_dict(self, sd: dict) -> None:
        """Restore rows in their original ring positions, so sampling continues identically."""
        data, size, ptr, cap = sd["data"], int(sd["size"]), int(sd["ptr"]), int(sd["capacity"])
        if data.shape != (size, self.width):
            raise CheckpointError(f"replay buffer rows have shape {tuple(data.shape)}, expected ({size}, {self.width})")
        full = size == cap
        if size > self.capacity or (full and cap != self.capacity):
            raise CheckpointError(f"replay buffer of the checkpoint ({size} of {cap} rows) does not fit "
                                  f"buffer_size={self.capacity}")
        self.data[:size].copy_(data)
        self.size = size
        self.ptr = ptr if full else size % self.capacity
