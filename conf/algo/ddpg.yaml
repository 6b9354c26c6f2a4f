# The paper's algorithm (Algorithm 1). Hyper-parameters: buv.algorithms.AlgoConfig.
name: ddpg
