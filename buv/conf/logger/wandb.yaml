# wandb, offline by default: works with no account and no network (`logger.mode=online` to sync).
backend: wandb
mode: offline
