"""Shared test setup.

One intra-op thread: on a 2-core machine MKL's vectorised sin/cos/exp with 2 threads slow down by
~1000x under any CPU contention, and the batched simulator's tensors are too small to gain from
threads anyway.
"""

import torch

torch.set_num_threads(1)
