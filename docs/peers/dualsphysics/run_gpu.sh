#!/bin/bash
# DualSPHysics v5.4 (HEAD ef3721a, built from source for sm_90) dam-break benchmark.
# Usage on the GPU machine:
#   cp -r <this bin dir> /tmp/dsph && bash /tmp/dsph/run_gpu.sh
# Env knobs:
#   DSPH_BIN   (default: /tmp/dsph)        dir with DualSPHysics5.4_linux64, GenCase_linux64, DamBench_Def.xml
#   OUT        (default: /tmp/dsph_out)    results (logs + summary.txt)
#   WORK       (default: /tmp/dsph_work)   scratch (case bi4 at 1e7 is ~470 MB)
#   SIZES      (default: "1e5:0.0093:2000 1e6:0.00432:1000 1e7:0.002:500")  label:dp:nsteps
#   DSPH_MODE  (default: gpu; "cpu" = dry run on CPU)
#   EXTRA      extra DualSPHysics options (e.g. "-svtimers:1")
set -u
BIN=${DSPH_BIN:-/tmp/dsph}
OUT=${OUT:-/tmp/dsph_out}
WORK=${WORK:-/tmp/dsph_work}
SIZES=${SIZES:-"1e5:0.0093:2000 1e6:0.00432:1000 1e7:0.002:500"}
MODE=${DSPH_MODE:-gpu}
EXTRA=${EXTRA:-}
mkdir -p "$OUT" "$WORK"
SUM="$OUT/summary.txt"
# Reassemble the solver if it was split (DualSPHysics5.4_linux64.part_*)
if [ ! -x "$BIN/DualSPHysics5.4_linux64" ] && ls "$BIN"/DualSPHysics5.4_linux64.part_* >/dev/null 2>&1; then
  cat "$BIN"/DualSPHysics5.4_linux64.part_* > "$WORK/DualSPHysics5.4_linux64"; chmod +x "$WORK/DualSPHysics5.4_linux64"
  DSPH="$WORK/DualSPHysics5.4_linux64"
else
  DSPH="$BIN/DualSPHysics5.4_linux64"
fi
GENCASE="$BIN/GenCase_linux64"
chmod +x "$DSPH" "$GENCASE" 2>/dev/null
# Fallback libgomp (Debian 12 copy) only if the system has none
if ldd "$DSPH" | grep -q 'not found'; then export LD_LIBRARY_PATH="$BIN/libfallback:${LD_LIBRARY_PATH:-}"; fi
{
  echo "=== host"; date; uname -a; nproc
  nvidia-smi --query-gpu=name,driver_version,memory.total,clocks.max.sm --format=csv 2>&1
  echo "=== ldd solver"; ldd "$DSPH"; echo "=== ldd GenCase"; ldd "$GENCASE"
  sha256sum "$DSPH" "$GENCASE"
} > "$OUT/host.txt" 2>&1
cat "$OUT/host.txt"
echo "label fluid total steps tsim_s steps_per_s Mpart_steps_per_s(total) ns_per_part_step(total) ns_per_fluid_step gpu_mem_B B_per_part(total) B_per_fluid smi_peak_MiB steady_ns_per_part_step" > "$SUM"
for spec in $SIZES; do
  IFS=: read -r label dp nsteps <<< "$spec"
  d="$WORK/$label"; rm -rf "$d"; mkdir -p "$d"
  echo "=== $label dp=$dp nsteps=$nsteps"
  t0=$(date +%s.%N)
  "$GENCASE" "$BIN/DamBench_Def" "$d/DamBench" -dp:$dp > "$OUT/gencase_$label.log" 2>&1 || { echo "GenCase failed"; tail -20 "$OUT/gencase_$label.log"; continue; }
  t1=$(date +%s.%N); echo "GenCase $(echo "$t1 - $t0" | bc 2>/dev/null || python3 -c "print($t1-$t0)") s"
  grep -E 'Fluid\.\.\.\.|Total particles' "$OUT/gencase_$label.log"
  # tout: ~5 PART lines over the run (dt ~= 0.0101*dp for this case) -> steady-state rate from parts 2..end
  tout=$(python3 -c "print(f'{$nsteps*0.0101*$dp/5:.6g}')")
  # poll GPU memory used (MiB) while the solver runs
  smilog="$OUT/smi_$label.csv"; : > "$smilog"
  if [ "$MODE" = gpu ]; then
    ( while true; do nvidia-smi --query-gpu=memory.used --format=csv,noheader,nounits >> "$smilog" 2>/dev/null; sleep 0.2; done ) &
    smipid=$!
  fi
  t2=$(date +%s.%N)
  "$DSPH" -$MODE "$d/DamBench" "$d/out" -sv:none -svres:1 -svtimers:0 -nsteps:$nsteps -tout:$tout $EXTRA > "$OUT/dsph_$label.log" 2>&1
  rc=$?
  t3=$(date +%s.%N)
  [ "$MODE" = gpu ] && kill $smipid 2>/dev/null
  cp "$d/out/Run.out" "$OUT/Run_$label.out" 2>/dev/null; cp "$d/out/Run.csv" "$OUT/Run_$label.csv" 2>/dev/null
  echo "solver rc=$rc wall(process)=$(python3 -c "print(round($t3-$t2,3))") s"
  grep -E 'Device default|CUDA Driver Version|Compute capability|GPU Memory|allocated memory in GPU|allocated memory in CPU|Requesting|Requested gpu|Requested GPU|Simulation Runtime|Total Runtime|Steps of simulation|Steps per second|Particles of simulation|CPU Memory|Maximum number' "$OUT/dsph_$label.log"
  python3 - "$OUT/dsph_$label.log" "$OUT/gencase_$label.log" "$smilog" "$label" >> "$SUM" <<'EOF'
import re,sys
log=open(sys.argv[1]).read(); gc=open(sys.argv[2]).read(); smi=sys.argv[3]; label=sys.argv[4]
def g(p,s=log,f=float,d=float('nan')):
    m=re.search(p,s); return f(m.group(1).replace(',','')) if m else d
fluid=g(r'Fluid\.+: (\d+)',gc,int,0); total=g(r'Total particles: (\d+)',gc,int,0)
steps=g(r'Steps of simulation\.+: ([\d,]+)',log,int,0); tsim=g(r'Simulation Runtime\.+: ([\d.]+)')
mem=g(r'GPU Memory\.+: ([\d,]+)',log,int,0) or g(r'CPU Memory\.+: ([\d,]+)',log,int,0)
try: peak=max(int(x) for x in open(smi).read().split() if x.strip().isdigit())
except ValueError: peak=0
# steady state from PART lines: PART PartTime TotalSteps Steps Particles Cells Time/Sec
rows=[l.split() for l in log.splitlines() if re.match(r'^\d{5}\s+[\d.]+\s+\d+',l)]
steady=float('nan')
if len(rows)>=3:
    wall=0.0; st=0; prev=float(rows[0][1])
    for r in rows[1:]:
        pt=float(r[1]); wall+=float(r[6])*(pt-prev); st+=int(r[3]); prev=pt
    if st: steady=wall/st/total*1e9
sps=steps/tsim if tsim else float('nan')
print(label,fluid,total,steps,f'{tsim:.3f}',f'{sps:.2f}',f'{sps*total/1e6:.2f}',f'{1e9/(sps*total):.3f}',f'{1e9/(sps*fluid):.3f}',
      mem,f'{mem/total:.1f}',f'{mem/fluid:.1f}',peak,f'{steady:.3f}')
EOF
  tail -1 "$SUM"
  rm -rf "$d"
done
echo "=== summary"; column -t "$SUM" 2>/dev/null || cat "$SUM"
