#!/bin/bash
# A/B: row terms inlined in Numba IR (A = /work/main) vs left to LLVM (B = /tmp/fresh), interleaved
unset NUMBA_CACHE_DIR SPH_PETSC_NUMBA_CACHE_DIR
for k in 0 1 2; do
 for wt in /work/main /tmp/fresh; do
  for case in slosh.yaml dam_break_3d.yaml; do
   cd $wt
   tag=$(basename $wt)
   [ $case = slosh.yaml ] && sets="'time.t_end=2', 'output.snapshots=false'" || sets="'time.t_end=0.3', 'output.snapshots=false'"
   /work/main/.venv/bin/python -c "
from sph_petsc.run.runner import run_case
s = run_case('$case', '/work/runs/inl/$tag-$case-$k', [$sets], 1)
ph = s['phase_seconds']
print('$tag', '$case', $k, s['status'], s['steps'], 'ms/step %.3f' % (1e3 * s['wall_seconds'] / s['steps']), ' '.join('%s %.3f' % (p, 1e3 * v / s['steps']) for p, v in sorted(ph.items())))
"
  done
 done
done
