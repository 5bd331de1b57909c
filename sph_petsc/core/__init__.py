"""Bottom layer: particle arrays, thread chunks, phase timers, stop signals, the run's counters, CSR helpers."""
