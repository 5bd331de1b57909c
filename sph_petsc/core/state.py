"""The state interface of a run's components.

A component that carries state from step to step (the slab decomposition, the guards, the
phase timers, the PPE solver, the time stepper, each monitor) has three methods:

* ``state()``: its part of a checkpoint's ``state`` (a dict of JSON values, under keys no
  other component uses); collective when it gathers per-rank values;
* ``restore(state, same_ranks)``: continue from a checkpoint's whole ``state`` (it reads
  its own keys); ``same_ranks`` says whether the run that wrote it had this rank count, so
  that per-rank values can be taken back as they were (bit for bit) or merged;
* ``summary()``: its keys of ``summary.json``; collective when it reduces over the ranks.

:class:`sph_petsc.run.simulation.Simulation` loops over its components for the checkpoint,
the resume and the summary, so a new counter is one line in its own class.  The time
loop's own counters are :class:`sph_petsc.core.runstate.RunState`'s fields.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable


@runtime_checkable
class Stateful(Protocol):
    def state(self) -> dict: ...

    def restore(self, state: dict, same_ranks: bool) -> None: ...

    def summary(self) -> dict: ...


def per_rank(values, rank, same_ranks, merge=sum):
    """This rank's entry of a per-rank list of counter dicts gathered at a checkpoint: its
    own on the same rank count; on another, ``merge`` of each key over the writer's ranks
    on rank 0 and zero elsewhere (``merge=max``: the largest on every rank)."""
    if same_ranks:
        return dict(values[rank])
    if merge is max:
        return {k: max(v[k] for v in values) for k in values[0]}
    return {k: merge(v[k] for v in values) if rank == 0 else 0 for k in values[0]}
