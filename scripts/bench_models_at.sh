#!/bin/sh
# CPU time of the Python side of a co-simulation (psdrx.bench.models, `make bench-models`)
# with the models of another commit: today's benchmark code run against that tree's
# psdrx.scenario and psdrx.demo.modelchain, in a temporary git worktree.
# usage: scripts/bench_models_at.sh REV OUT.json     (from the repository root, after make setup)
set -eu
rev=${1:?usage: scripts/bench_models_at.sh REV OUT.json}
out=${2:?usage: scripts/bench_models_at.sh REV OUT.json}
top=$(pwd)
wt=$(mktemp -d /tmp/psdrx-bench-XXXXXX)
trap 'git -C "$top" worktree remove --force "$wt" >/dev/null 2>&1 || rm -rf "$wt"' EXIT
git -C "$top" worktree add -q --detach "$wt" "$rev"
mkdir -p "$wt/sim/psdrx/bench"
[ -f "$wt/sim/psdrx/bench/__init__.py" ] || : > "$wt/sim/psdrx/bench/__init__.py"
cp "$top/sim/psdrx/bench/models.py" "$wt/sim/psdrx/bench/models_today.py"
# trees before the co-simulation harness was named rtlchain call it cosim
if [ ! -f "$wt/sim/psdrx/demo/rtlchain.py" ]; then
    sed -i 's/^from \.\.demo import modelchain, rtlchain, scenarios$/from ..demo import modelchain, scenarios\nfrom ..demo import cosim as rtlchain/' \
        "$wt/sim/psdrx/bench/models_today.py"
fi
case $out in /*) ;; *) out="$top/$out" ;; esac
cd "$wt"
PYTHONPATH="$wt/sim" "$top/.venv/bin/python" -m psdrx.bench.models_today --out "$out"
