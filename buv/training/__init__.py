"""The training loop's parts: collection, logging, checkpoints, evaluation, and the loop that wires
them into Algorithm 1 (``loop``; ``buv.train`` runs it)."""
