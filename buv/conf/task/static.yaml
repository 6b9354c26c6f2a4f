# @package env.task
# Section VII-A: the target stays at the world origin.
target:
  kind: static
