# Eq. 16: priority = |TD error|, TorchRL's proportional prioritized buffer.
kind: prioritized
