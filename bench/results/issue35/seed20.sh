#!/bin/bash
# the seed's case, 20 s at dt 1e-3, 2 ranks, snapshots off: 386b5dc (/work/wt_old) and HEAD (/work/main), interleaved
source /work/main/tools/ensure_env.sh >/dev/null 2>&1
for k in 0 1; do
 for tree in /work/wt_old /work/main; do
  cd $tree
  PYTHONPATH=$tree $PYTHON -c "
from sph_petsc.run.runner import run_case
s = run_case('slosh.yaml', '/work/runs/seed20_$(basename $tree)_$k', ['output.snapshots=false'], 2)
ph = s['phase_seconds']
print('$tree', $k, s['status'], s['steps'], 'wall %.1f' % s['wall_seconds'], 'its %.2f' % s['ppe_iterations_mean'], 'rebalances', s.get('rebalances'), s['version'], ' '.join('%s %.1f' % kv for kv in sorted(ph.items())))
"
 done
done
