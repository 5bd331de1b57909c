"""Running a case: the time loop, its monitors, preflight checks, the runner."""
