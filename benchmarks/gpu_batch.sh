#!/usr/bin/env bash
# One GPU session's batch: CUDA smoke validations and the benchmark sweeps, results under $OUT.
# Usage (device tool): source .gpu/setup.sh && bash benchmarks/gpu_batch.sh [t15|t15ibm|momentum|fluid|minimal|single|rest|lean|dem|ibm|profile|perf|layouts|final|registers|wake80|steady|kernels ...]
# $OUT gets at most 8 files: log.txt plus the markdown/json tables.
set -u
export PYTHONUNBUFFERED=1
L=$OUT/log.txt
parts=${*:-fluid dem}
{ nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv
  python3 -c "import warp as wp; wp.init(); print('warp', wp.__version__, 'conditional graphs', wp.is_conditional_graph_supported())"
} >> "$L" 2>&1
run() {  # name timeout command...
  local name=$1 t=$2; shift 2
  local t0=$(date +%s)
  timeout "$t" "$@" >> "$L" 2>&1
  echo "== $name rc=$? ($(( $(date +%s) - t0 )) s)" >> "$L"
}
for part in $parts; do
  case $part in
    momentum)  # issue 15: the Crank-Nicolson momentum solve, Jacobi-PCG against the face-grid multigrid
      run "bench_momentum" 240 python3 benchmarks/bench_fluid.py --device cuda --sizes 128 512 1024 2048 4096 \
          --solvers mgpcg --momentum jacobi multigrid --warmup 5 --markdown "$OUT/momentum_cuda.md" ;;
    fluid)
      run "validate" 150 python3 benchmarks/gpu_validate.py --device cuda graph-capture taylor-green cavity poiseuille
      run "bench_fluid" 200 python3 benchmarks/bench_fluid.py --device cuda --sizes 128 256 512 1024 2048 4096 \
          --solvers mgpcg cg jacobi --max-cells-cg 1048576 --markdown "$OUT/fluid_cuda.md" --json "$OUT/fluid_cuda.json" ;;
    minimal)  # a couple of minutes: CUDA correctness, the 2048^2 MGPCG step, 1e5 disks
      run "validate" 70 python3 benchmarks/gpu_validate.py --device cuda graph-capture cavity
      run "bench_fluid" 60 python3 benchmarks/bench_fluid.py --device cuda --sizes 128 2048 --solvers mgpcg \
          --warmup 5 --markdown "$OUT/fluid_cuda.md" --json "$OUT/fluid_cuda.json"
      run "bench_dem" 50 python3 benchmarks/bench_dem.py --device cuda --disks 100000 --squares 10000 \
          --markdown "$OUT/dem_cuda.md" ;;
    single)  # one short call, most valuable first: step table + BW target, DEM target, CUDA correctness, IBM
      run "bench_fluid" 75 python3 benchmarks/bench_fluid.py --device cuda --sizes 128 512 2048 4096 --solvers mgpcg \
          --warmup 5 --markdown "$OUT/fluid_cuda.md"
      run "bench_dem" 55 python3 benchmarks/bench_dem.py --device cuda --disks 1000,100000,1000000 --squares 10000 \
          --markdown "$OUT/dem_cuda.md"
      run "validate" 50 python3 benchmarks/gpu_validate.py --device cuda graph-capture cavity
      run "bench_ibm" ${IBM_BUDGET:-120} python3 benchmarks/bench_ibm.py --device cuda --out "$OUT" \
          --resolutions 20 40 80 --variants-at 0 --budget $(( ${IBM_BUDGET:-120} - 10 )) ;;
    rest)  # after a 'single' run that got only the DEM table: the rest of it, plus the remaining DEM sizes
      run "bench_fluid" 70 python3 benchmarks/bench_fluid.py --device cuda --sizes 128 512 2048 4096 --solvers mgpcg \
          --warmup 5 --markdown "$OUT/fluid_cuda.md"
      run "validate" 45 python3 benchmarks/gpu_validate.py --device cuda graph-capture cavity
      run "bench_dem" 40 python3 benchmarks/bench_dem.py --device cuda --disks 10000 --squares 1000,100000 \
          --markdown "$OUT/dem_cuda_more.md"
      run "bench_ibm" ${IBM_BUDGET:-300} python3 benchmarks/bench_ibm.py --device cuda --out "$OUT" \
          --resolutions 20 40 80 --variants-at 0 --budget $(( ${IBM_BUDGET:-300} - 10 )) ;;
    profile)  # where the GPU step time goes (start of the GPU performance work, docs/notes/next-session.md)
      run "profile" 150 python3 benchmarks/profile_step.py --device cuda cavity:128 cavity:2048 \
          cylinder:20 cylinder:20:thomas cylinder:20:point cylinder:40 ;;  # tables in log.txt
    perf)  # the GPU performance work of session 4: profile old vs new solver defaults, step table, IBM sweep
      run "profile" 170 python3 benchmarks/profile_step.py --device cuda cavity:128 cavity:128:deep cavity:2048 \
          cavity:2048:deep cavity:2048:chunk4 cylinder:20 cylinder:20:pcr+deep cylinder:40 cylinder:80
      run "bench_fluid" 80 python3 benchmarks/bench_fluid.py --device cuda --sizes 128 512 2048 4096 --solvers mgpcg \
          --warmup 5 --markdown "$OUT/fluid_cuda.md" --json "$OUT/fluid_cuda.json"
      run "validate" 60 python3 benchmarks/gpu_validate.py --device cuda graph-capture cavity
      run "bench_ibm" ${IBM_BUDGET:-220} python3 benchmarks/bench_ibm.py --device cuda --out "$OUT" \
          --resolutions 20 40 80 --variants-at 0 --budget $(( ${IBM_BUDGET:-220} - 20 )) ;;
    layouts)  # the row-kernel layout sweep (columns per thread x threads per block), then the IBM profile
      run "bench_fluid" 150 python3 benchmarks/bench_fluid.py --device cuda --sizes 128 512 2048 4096 --solvers mgpcg \
          --warmup 5 --layouts 1x256 4x256 8x256 16x256 4x512 8x512 16x512 32x512 \
          --markdown "$OUT/fluid_layouts_cuda.md" --json "$OUT/fluid_layouts_cuda.json"
      run "profile" 120 python3 benchmarks/profile_step.py --device cuda cavity:128 cavity:2048:chunk8+block512 \
          cylinder:20 cylinder:40 cylinder:80
      run "bench_ibm" ${IBM_BUDGET:-260} python3 benchmarks/bench_ibm.py --device cuda --out "$OUT" \
          --resolutions 20 40 --variants-at 0 --budget $(( ${IBM_BUDGET:-260} - 20 )) ;;
    final)  # the step table with the auto layout, the reduction diagnostic, then IBM D/80 (~6 min)
      run "bench_fluid" 60 python3 benchmarks/bench_fluid.py --device cuda --sizes 128 512 2048 4096 --solvers mgpcg \
          --warmup 5 --markdown "$OUT/fluid_cuda.md" --json "$OUT/fluid_cuda.json"
      run "bench_reduction" 40 python3 benchmarks/bench_reduction.py --device cuda --n 2048
      run "bench_ibm" ${IBM_BUDGET:-440} python3 benchmarks/bench_ibm.py --device cuda --out "$OUT" \
          --resolutions 80 --variants-at 0 --budget 60 ;;
    registers)  # register caps of the solver kernels (occupancy) on the step table
      run "bench_fluid" 240 python3 benchmarks/bench_fluid.py --device cuda --sizes 128 512 2048 4096 --solvers mgpcg \
          --warmup 5 --max-registers 0 64 48 40 32 --markdown "$OUT/fluid_registers_cuda.md" \
          --json "$OUT/fluid_registers_cuda.json" ;;
    wake80)  # the Re 150 and 200 wakes at D/80 (Re 100 D/80 is bench_ibm's), ~3.5 min each on an H100
      for re in 150 200; do
        run "cylinder re $re D/80" 270 python3 -m rcfdem_warp.cli validate cylinder --re $re --device cuda \
            -p resolutions=80 -p progress=log --out /tmp/cyl$re
        cp /tmp/cyl$re/report.md "$OUT/cylinder_re${re}_d80_cuda.md" 2>/dev/null
        cp /tmp/cyl$re/report.json "$OUT/cylinder_re${re}_d80_cuda.json" 2>/dev/null
      done ;;
    steady)  # the steady cylinder wakes at D/40 on CUDA (a second call on the warm machine)
      for re in 40 20; do
        run "cylinder re $re" 120 python3 -m rcfdem_warp.cli validate cylinder --re $re --device cuda -p resolutions=40 --out /tmp/cyl$re
        cp /tmp/cyl$re/report.md "$OUT/cylinder_re${re}_cuda.md" 2>/dev/null
      done ;;
    kernels)  # session 5: the step table (float32 arithmetic on float32 data, two columns per loop step), the
      # refactor checks (graph capture, cavity, IBM D/20), the kernels against their session-4 forms, the profile
      # register caps: the two-column kernels want 72-96 registers uncapped (docs/notes/next-session.md)
      run "bench_fluid" 150 python3 benchmarks/bench_fluid.py --device cuda --sizes 128 512 2048 4096 --solvers mgpcg \
          --warmup 5 --max-registers 64 96 0 --markdown "$OUT/fluid_cuda.md" --json "$OUT/fluid_cuda.json"
      run "validate" 70 python3 benchmarks/gpu_validate.py --device cuda graph-capture cavity
      run "bench_cg_kernels" 60 python3 benchmarks/bench_cg_kernels.py --device cuda --n 2048
      run "bench_ibm" 60 python3 benchmarks/bench_ibm.py --device cuda --out "$OUT" \
          --resolutions 20 --variants-at 0 --budget 50
      run "profile" 60 python3 benchmarks/profile_step.py --device cuda cavity:2048 ;;
    t15)  # issue 15's step targets, this tree against the tree in old_tree/ in the same call; each timing
          # runs twice (the first run after a compile is slow on the lent machine). old_tree/ (ignored,
          # carried: [".gpu", "old_tree"]): git archive d9ae6e9 rcfdem_warp kernels benchmarks pyproject.toml,
          # with "rcfdem_warp.unresolved" added to its pyproject package list (missing there)
      python3 -m pip install -q --no-deps --no-index --no-build-isolation --target /tmp/gpu-old ./old_tree \
          >> "$L" 2>&1 || echo "== old tree: install failed" >> "$L"
      for tree in new old new old; do
        pp=$PYTHONPATH; [ $tree = old ] && pp=/tmp/gpu-old:$PYTHONPATH
        echo "== tree $tree" >> "$L"
        PYTHONPATH=$pp run "profile $tree" 120 python3 benchmarks/profile_step.py --device cuda --steps 50 \
            cavity:128 cavity:2048 cylinder:20
      done
      run "fused vs unfused at 2048" 80 python3 benchmarks/profile_step.py --device cuda --steps 30 \
          cavity:2048:fused cavity:2048:unfused cavity:512:fused cavity:512:unfused ;;
    t15ibm)  # the cylinder to t = 110 at D/40 and D/80 (targets 15 s and 50 s on an H100)
      run "bench_ibm" 420 python3 benchmarks/bench_ibm.py --device cuda --out "$OUT" --resolutions 40 80 \
          --variants-at 0 --budget 400 ;;
    lean)  # the minimum when device time is short: CUDA correctness, the step table, the DEM target
      run "validate" 100 python3 benchmarks/gpu_validate.py --device cuda graph-capture taylor-green cavity
      run "bench_fluid" 110 python3 benchmarks/bench_fluid.py --device cuda --sizes 128 512 2048 4096 \
          --solvers mgpcg cg --max-cells-cg 262144 --markdown "$OUT/fluid_cuda.md" --json "$OUT/fluid_cuda.json"
      run "bench_dem" 70 python3 benchmarks/bench_dem.py --device cuda --disks 1000,100000,1000000 \
          --squares 10000 --markdown "$OUT/dem_cuda.md" ;;
    dem)
      run "bench_dem" 120 python3 benchmarks/bench_dem.py --device cuda --disks 1000,10000,100000,1000000 \
          --squares 1000,10000,100000 --markdown "$OUT/dem_cuda.md" ;;
    ibm)
      if [ -f benchmarks/bench_ibm.py ]; then
        run "bench_ibm" ${IBM_BUDGET:-240} python3 benchmarks/bench_ibm.py --device cuda --out "$OUT" \
            --budget $(( ${IBM_BUDGET:-240} - 20 ))
      fi ;;
  esac
done
grep -E "^==|PASS|FAIL|conditional|ms/step|Traceback|Error" "$L" | head -80
