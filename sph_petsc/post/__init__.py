"""After a run: the metrics of a run directory."""
