"""Files: output writers and readers, checkpoints."""
