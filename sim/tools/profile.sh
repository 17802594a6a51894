#!/usr/bin/env bash
# Where a training iteration's time goes: perf samples of
# `scoop-sim bench --train N` (PPO iterations of approach and scoop_toss at
# the training defaults, in memory), grouped by part: rapier's joint and
# contact solvers, its narrow and broad phase, the PPO update's matrix
# kernels, PPO itself, our simulator code, the runtime's observation code.
#
#   sim/tools/profile.sh [ITERATIONS]      (needs perf; default 6)
set -euo pipefail
cd "$(dirname "$0")/../.."
iters="${1:-6}"
cargo build --release -p scoop-sim >/dev/null
data="$(mktemp -d)/perf.data"
perf record -F 499 -g -o "$data" target/release/scoop-sim bench --worlds 1 --steps 10 --train "$iters"
perf report -i "$data" --no-children --sort symbol --stdio 2>/dev/null | python3 -c '
import collections, re, sys
parts = [
    ("rapier joint solver", ("joint_constraint", "JointConstraint")),
    ("rapier contact solver", ("contact_constraint",)),
    ("rapier narrow phase (parry)", ("narrow_phase", "parry3d")),
    ("rapier broad phase", ("broad_phase",)),
    ("rapier, the rest", ("rapier",)),
    ("PPO update matrix kernels (gemm)", ("gemm",)),
    ("PPO (scoop_ppo)", ("scoop_ppo",)),
    ("simulator (scoop_sim)", ("scoop_sim",)),
    ("runtime (observation, kinematics)", ("scoop_toss",)),
    ("memset / memcpy / malloc", ("memset", "memmove", "memcpy", "malloc", "free")),
    ("libm", ("atan", "sinf", "cosf", "expf", "logf")),
]
share = collections.Counter()
for line in sys.stdin:
    m = re.match(r"\s+([0-9.]+)%\s+\[\.\]\s+(.*)", line)
    if not m:
        continue
    v, sym = float(m.group(1)), m.group(2)
    share[next((name for name, keys in parts if any(k in sym for k in keys)), "other")] += v
print("| part | share of samples |")
print("|---|---:|")
for name, v in share.most_common():
    print(f"| {name} | {v:.1f}% |")
'
