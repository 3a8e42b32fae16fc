#!/usr/bin/env bash
# Session 12, call A: 3fe6e63 (base) against HEAD (branchless pair terms, CPU fill) on a GPU, alternated.
cd "$(dirname "$0")/.."
[ -d /tmp/site/warp ] || bash /tmp/parts/install.sh >/dev/null 2>&1
nvidia-smi --query-gpu=name --format=csv,noheader | tee $OUT/device.txt
for t in t_base t_head t_base t_head; do
  echo "== $t $(date +%T)" | tee -a $OUT/bench.txt
  (cd .gpu/$t && PYTHONPATH=/tmp/site:$PWD timeout 120 python3 pipelines/bench_wcsph.py --device cuda:0 --sizes 22 46 100 --substeps 512 --out $OUT/w_$t > $OUT/full_$t.txt 2>&1; grep "^| NVIDIA" $OUT/full_$t.txt | tail -9 | tee -a $OUT/bench.txt)
done
echo "done $(date +%T)"
