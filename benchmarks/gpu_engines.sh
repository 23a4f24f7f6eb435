#!/usr/bin/env bash
# Four engines side by side on one GPU (issue 36), in device calls prepared by benchmarks/gpu_carry.sh
# (.wA/ and .wB/ carried; see its header).  Results to $OUT, one JSON/log per measurement.
#   bash benchmarks/gpu_engines.sh speed    the roofline benchmark (env-steps/s, compile, XLA's flops and
#                                           bytes per env-step, peak memory, top kernels) of exact, warp and
#                                           mjx-soft; raw MJWarp physics (testspeed, no water); the water
#                                           wrench alone (XLA against the Pallas kernel: benchmarks.water_kernel)
#   bash benchmarks/gpu_engines.sh exact    the default engine's roofline and MJWarp's own loop only (issue 46)
#   bash benchmarks/gpu_engines.sh exact-jax  the default engine's roofline alone, in ONE call: carry [".wC"] (the
#                                           wheels without warp-lang, by `bash benchmarks/gpu_carry.sh jax`), for a
#                                           device that is taken back between the two calls of the warp carry
# (The device returns at most 8 files a call: logs go to stdout, the JSON to $OUT.)
#   bash benchmarks/gpu_engines.sh maps     configs/lift.yaml with each engine (results.nc back, to compare
#                                           with this CPU's: python -m benchmarks.maps --file ...), and the default
#                                           engine at sim.unroll 2, 4 and with sim.water_kernel pallas
# BATCHES="..." picks the batches (default 16384 65536 131072).
set -uo pipefail
part=${1:-speed}
BATCHES=${BATCHES:-16384 65536 131072}
OUT=${OUT:-/tmp/out}; mkdir -p "$OUT"
if [ "$part" = exact-jax ]; then
  [ -d /tmp/site/mujoco ] || python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade \
    --target /tmp/site .wC/*.whl || { echo "carry .wC (bash benchmarks/gpu_carry.sh jax)"; exit 3; }
elif [ ! -d /tmp/site/warp ] && { [ ! -f .wA/warp.partaa ] || ! ls .wB/warp.part* >/dev/null 2>&1; }; then
  echo "warp-lang's pieces are not all here (.wA: $(ls .wA 2>/dev/null | wc -l), .wB: $(ls .wB 2>/dev/null | wc -l)):"\
       "carry them again (benchmarks/gpu_carry.sh)"; exit 3
fi
if [ "$part" != exact-jax ] && [ ! -d /tmp/site/warp ]; then
  mkdir -p /tmp/site && cat .wA/warp.part* .wB/warp.part* | xz -d | tar -x -C /tmp/site || exit 1
  python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade --target /tmp/site \
    .wA/*.whl .wB/*.whl || exit 1
fi
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$OUT/gpu.txt"
if [ "$part" = exact-jax ]; then
  python3 -c "import jax, mujoco; print('jax', jax.__version__, jax.devices(), 'mujoco', mujoco.__version__)" 2>&1 | tee -a "$OUT/gpu.txt"
else
  python3 -c "import jax, mujoco, warp; warp.init(); print('jax', jax.__version__, jax.devices(), 'mujoco', mujoco.__version__,
  'warp', warp.__version__, warp.get_cuda_devices())" 2>&1 | tail -2 | tee -a "$OUT/gpu.txt"
fi

roofline() {  # backend, extra --set ...
  local b=$1; shift
  python3 -m benchmarks.roofline --batch $BATCHES --profile --set backend=$b "$@" --out "$OUT/roofline-$b$TAG.json" 2>&1 \
    | grep -v -i "^warp\|^   \|module "
}

testspeed() {  # physics only: MJWarp's own loop of CUDA graphs (and through JAX's FFI), no water
  python3 -c "from wr_jax import config; from wr_jax.physics.model import build_mjcf
open('/tmp/fixed.xml', 'w').write(build_mjcf(config.with_overrides(config.load('configs/lift.yaml'), {}, keep_sweep=False)))"
  for n in $BATCHES; do
    for bench in "$@"; do
      echo "== testspeed $bench nenv $n"
      python3 -m mujoco.mjx.warp.testspeed --modelfile /tmp/fixed.xml --function step --benchmark $bench --nenv $n \
        --nstep 200 --njmax 12 --naconmax 0 2>&1 | grep -i "jit time\|steps per second\|error" | tail -3
    done
  done 2>&1 | tee "$OUT/testspeed.log"
}

if [ "$part" = exact-jax ]; then
  TAG= roofline exact
elif [ "$part" = exact ]; then  # issue 46's goal 2 alone: the default engine against MJWarp's own loop, one call
  TAG= roofline exact
  testspeed warp
elif [ "$part" = speed ]; then  # the most wanted first: a call stopped at its limit keeps what it wrote
  TAG= roofline exact
  TAG= roofline warp
  TAG= roofline mjx-soft
  testspeed warp jax_warp
  python3 -m benchmarks.water_kernel --pads 65536 262144 524288 --out "$OUT/water_kernel.json" 2>&1
elif [ "$part" = maps ]; then
  for b in exact mjx-soft warp; do
    python3 -m wr_jax.sweep configs/lift.yaml --set backend=$b --out /tmp/lift_$b --no-explorer 2>&1 | tail -3
    cp /tmp/lift_$b/results.nc "$OUT/lift_$b.nc"
  done 2>&1 | tee "$OUT/maps.log"
  BATCHES=${BATCHES_UNROLL:-65536}
  for u in 2 4; do TAG=-unroll$u roofline exact --set sim.unroll=$u; done
  TAG=-pallas roofline exact --set sim.water_kernel=pallas
else
  echo "usage: bash benchmarks/gpu_engines.sh exact|exact-jax|speed|maps"; exit 2
fi
