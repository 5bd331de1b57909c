#!/bin/bash
# before (/work/wt35 at 4f58627: tolerance 10 %) and after (/work/main: 3 %, a split that cannot help not redone), interleaved
source /work/main/tools/ensure_env.sh >/dev/null 2>&1
for k in 0 1; do
  cd /work/wt35; PYTHONPATH=/work/wt35 $PYTHON /work/main/bench/results/issue35/rank_balance.py /work/runs/balF_before_$k
  cd /work/main; PYTHONPATH=/work/main $PYTHON /work/main/bench/results/issue35/rank_balance.py /work/runs/balF_after_$k
done
