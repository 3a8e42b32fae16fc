#!/usr/bin/env bash
# Session 12, call D: the README table at HEAD on this card (all sizes), and the 1 M dam break.
cd "$(dirname "$0")/.."
[ -d /tmp/site/warp ] || bash /tmp/parts/install.sh >/dev/null 2>&1
nvidia-smi --query-gpu=name --format=csv,noheader | tee $OUT/device.txt
cd .gpu/t_head && export PYTHONPATH=/tmp/site:$PWD
step() { echo "== $* $(date +%T)" | tee -a $OUT/bench.txt; timeout "$1" "${@:2}" > $OUT/step.txt 2>&1; grep "^| NVIDIA\|^|  *NVIDIA\|example\|front\|wall\|simulated" $OUT/step.txt | grep -v "^Module" | tee -a $OUT/bench.txt; cat $OUT/step.txt >> $OUT/full.txt; }
step 150 python3 pipelines/bench_wcsph.py --device cuda:0 --sizes 22 46 100 216 --substeps 512 --out $OUT/a
step 90 python3 pipelines/bench_wcsph.py --device cuda:0 --sizes 127 159 --substeps 512 --out $OUT/b
step 150 python3 pipelines/bench_wcsph.py --device cuda:0 --sizes 310 --substeps 128 --out $OUT/c
step 120 python3 pipelines/bench_dam_break.py --device cuda:0 --resolution 100 --depth 50 --end-time 0.05
echo "done $(date +%T)"
