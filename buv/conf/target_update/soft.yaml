# TorchRL's SoftUpdate every update (Table I's methods without asynchronous target updates).
kind: soft
