"""The method: the initial lattice, tank motion, the time-step limits, the SMAC scheme."""
