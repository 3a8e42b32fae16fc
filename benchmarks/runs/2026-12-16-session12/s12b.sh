#!/usr/bin/env bash
# Session 12, call B: 1e7 base/head, then HEAD's GPU-only tests (lanes, lists against brute force).
cd "$(dirname "$0")/.."
[ -d /tmp/site/warp ] || bash /tmp/parts/install.sh >/dev/null 2>&1
nvidia-smi --query-gpu=name --format=csv,noheader | tee $OUT/device.txt
(cd .gpu/t_head && PYTHONPATH=/tmp/site:$PWD timeout 150 python3 run_lanes_test.py 2>&1 | grep -v "^Module\|^Warp\|^   " | tail -20 | tee $OUT/lanes.txt)
(cd .gpu/t_head && PYTHONPATH=/tmp/site:$PWD timeout 100 python3 gpu_lists.py cuda:0 2>&1 | grep -v "^Module\|^Warp\|^   " | tail -10 | tee $OUT/lists.txt)
for t in t_base t_head; do
  echo "== $t $(date +%T)" | tee -a $OUT/bench.txt
  (cd .gpu/$t && PYTHONPATH=/tmp/site:$PWD timeout 100 python3 pipelines/bench_wcsph.py --device cuda:0 --sizes 216 --substeps 128 --out $OUT/w7_$t > $OUT/full7_$t.txt 2>&1; grep "^| NVIDIA" $OUT/full7_$t.txt | tail -3 | tee -a $OUT/bench.txt)
done
echo "done $(date +%T)"
