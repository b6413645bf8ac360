"""Subcommands of `gesticulate-train`, one module each (see `gesticulate_trainer.cli`)."""
