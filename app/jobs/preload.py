"""What the job fork server loads once, so that every job's process starts warm.

The fork server imports this module at its start; each planning job (and each CPU-pool
worker) is forked from it and inherits what it holds. Besides the worker's imports, that
is the planner's compiled kernels, serial and parallel: `planner.load_kernels` makes
numba load them from its on-disk cache (or compile them, the very first time on a
machine), which would otherwise cost every job's process about half a second before its
first iteration.
"""

from __future__ import annotations

from app.jobs import worker  # noqa: F401  (the job body and everything it imports)
from planner import load_kernels

load_kernels()
