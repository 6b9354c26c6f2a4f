"""The training loop's parts: collection, logging, checkpoints, evaluation (``buv.train`` wires
them into Algorithm 1)."""
