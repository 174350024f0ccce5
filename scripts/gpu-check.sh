#!/usr/bin/env bash
# The GPU check: builds mtlrp with wgpu and, on whatever Vulkan device the machine has (a GPU,
# or lavapipe on the CPU), runs the backend-agreement tests, `bench train` on wgpu for one
# encoder and for a population of 32 beside ndarray in the same run, and `reproduce --quick`
# on wgpu; writes a JSON summary.
#
#   bash scripts/gpu-check.sh [OUT]        (default OUT: artifacts/gpu-check)
#
# Environment: EPOCHS (bench epochs, default 6: the first is a warm-up that includes the
# kernels' compilation), POPULATION (default 32; on lavapipe 4 is enough to see it work),
# EPISODES (synthetic episodes of 100 steps per member of the population bench, default 80),
# STEP_TIMEOUT (seconds a step may take before it is stopped and recorded as status 124,
# default 3600), FEATURES (default flex,wgpu: the feature set CI builds, so that the build
# is shared; CARGO_TARGET_DIR is honoured). Needs a
# Vulkan driver: on Debian, `apt-get install mesa-vulkan-drivers` gives lavapipe; a GPU machine
# needs its vendor's.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-artifacts/gpu-check}
EPOCHS=${EPOCHS:-6}
POPULATION=${POPULATION:-32}
EPISODES=${EPISODES:-80}
STEP_TIMEOUT=${STEP_TIMEOUT:-3600}
FEATURES=${FEATURES:-flex,wgpu}
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-$(mktemp -d)}
started=$SECONDS

device=$(vulkaninfo --summary 2>/dev/null | sed -n 's/^[[:space:]]*deviceName[[:space:]]*= //p' | head -n 1)
echo "Vulkan device: ${device:-none found}"

# What CI builds (the binary and every test binary, features unified across the workspace),
# so that one build serves CI, this script and its test steps.
cargo test --release --workspace --features "$FEATURES" --no-run 2>&1 | tail -n 1
BIN=${CARGO_TARGET_DIR:-$PWD/target}/release/mtlrp

step() { # NAME COMMAND...: runs it, logs to OUT/NAME.log, records its status and seconds
    local name=$1 t0=$SECONDS status=0
    shift
    echo "== $name"
    timeout "$STEP_TIMEOUT" "$@" >"$OUT/$name.log" 2>&1 || status=$?
    echo "{\"status\": $status, \"seconds\": $((SECONDS - t0))}" >"$OUT/$name.status.json"
    tail -n 3 "$OUT/$name.log"
    return 0
}

step agreement-model cargo test --release --workspace --features "$FEATURES" --test it -- backends:: --nocapture
step agreement-checkpoint cargo test --release --workspace --features "$FEATURES" --test it -- encoder::a_checkpoint_trained_on_another_backend --nocapture
step bench-single "$BIN" bench train --backend all --epochs "$EPOCHS"
step bench-population-ndarray "$BIN" bench train --backend ndarray --population "$POPULATION" --epochs "$EPOCHS" --episodes "$EPISODES"
step bench-population-wgpu "$BIN" bench train --backend wgpu --population "$POPULATION" --epochs "$EPOCHS" --episodes "$EPISODES"
step reproduce-quick "$BIN" reproduce --quick --backend wgpu --out "$OUT/reproduce-quick-wgpu"

python3 - "$OUT" "$device" "$((SECONDS - started))" <<'PY'
import json, pathlib, re, sys
out, device, seconds = pathlib.Path(sys.argv[1]), sys.argv[2], int(sys.argv[3])
summary = {"vulkan_device": device or None, "seconds": seconds, "steps": {}}
for status in sorted(out.glob("*.status.json")):
    name = status.name[: -len(".status.json")]
    step = json.loads(status.read_text())
    log = (out / f"{name}.log").read_text(errors="replace")
    if name.startswith("bench"):
        start = log.find("{")
        try:
            step["result"] = json.loads(log[start:]) if start >= 0 else None
        except json.JSONDecodeError:
            step["result"] = None
    if name.startswith("agreement"):
        step["tests"] = re.findall(r"test result: .*", log)
        step["largest_differences"] = sorted(set(re.findall(r"wgpu: [^\n]*", log)))[-12:]
    summary["steps"][name] = step
failed = [n for n, s in summary["steps"].items() if s["status"] != 0]
summary["passed"] = not failed
(out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
print(json.dumps({"passed": summary["passed"], "failed": failed, "seconds": seconds}))
sys.exit(1 if failed else 0)
PY
