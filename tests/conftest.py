"""Test-session set-up shared by every test module."""

import torch

# torch 2.13.0 (CPU build) on the development machine: in about 1 process in 10 the first
# torch.exp call of the process returns float32 values off by up to 1.5e-4 relative (half the
# elements of a 3000-element tensor), and every later call is exact (checked against float64,
# 2026-12-15). The log-probability test compares with 1e-4 tolerance and met that first call;
# one warm-up call here keeps the torch quirk out of the comparisons of our own formulas.
torch.exp(torch.zeros(64))
