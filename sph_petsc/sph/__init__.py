"""SPH sums: kernels, neighbour search, row codes, reference operators, the fused passes, sensors' interpolations."""
