#!/usr/bin/env bash
# Trains the three shipped models, choosing each one's PCA variance and L2 penalty by
# episodes on the TRAINING objects (train_square_prism, train_bowl; seed 7, which is
# neither a data-generation seed nor the test seed 0). The test objects are never
# used. Cross-validated label accuracy is printed too, but it is a poor guide here:
# many directions tie, so it says little about the steps an episode takes.
#
# Usage: bash policies/select.sh      (~7 minutes on 2 cores; writes policies/*.json
#        and policies/SELECTION.md)
# Env:   SELECT_WORK (scratch, default target/select), SELECT_POSES (default 150)
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
WORK="${SELECT_WORK:-$ROOT/target/select}"
POSES="${SELECT_POSES:-150}"
BIN="$ROOT/target/release/vantage"
cargo build --release -q -p vantage-cli
mkdir -p "$WORK"

OUT="policies/SELECTION.md"
{
    echo "# Model selection ($(date -u +%F))"
    echo
    echo "\`bash policies/select.sh\`: every (PCA variance, L2) of the grid trained, then"
    echo "evaluated by the paper's protocol on the training objects (train_square_prism,"
    echo "train_bowl), $POSES poses each, seed 7. The best success rate after 2 steps wins"
    echo "(ties: after 5 steps, then the earlier grid entry). The test objects are not used."
    echo
} >"$OUT"

# select NAME STATE DATA...
select_model() {
    local name=$1 state=$2
    shift 2
    local best="" best_key="-1 -1"
    {
        echo "## $name (state $state, data $*)"
        echo
        echo "| PCA variance | L2 | CV accuracy | validation starts | after 2 steps | after 5 steps |"
        echo "|---|---|---|---|---|---|"
    } >>"$OUT"
    for v in 0.5 0.7 0.8 0.9 0.99; do
        for l in 0.001 0.1 1; do
            local model="$WORK/$name-$v-$l.json" eval_dir="$WORK/eval-$name-$v-$l"
            local cv
            cv=$("$BIN" train --data "$@" --state "$state" --pca-variance "$v" --l2 "$l" \
                --out "$model" | sed -n 's/.*cross-validated accuracy \([0-9.]*%\).*/\1/p')
            "$BIN" evaluate --objects train_square_prism,train_bowl --poses "$POSES" --seed 7 \
                --methods m --model "m=$model" --out "$eval_dir" >/dev/null
            # The `all` row of results.csv: episodes, success_1 .. success_5.
            local row n s2 s5
            row=$(grep '^all,m,' "$eval_dir/results.csv")
            n=$(cut -d, -f3 <<<"$row")
            s2=$(cut -d, -f5 <<<"$row")
            s5=$(cut -d, -f8 <<<"$row")
            echo "| $v | $l | $cv | $n | $s2 | $s5 |" >>"$OUT"
            echo "$name: pca $v l2 $l: cv $cv, validation after 2 steps $s2, after 5 $s5"
            if awk -v a="$s2 $s5" -v b="$best_key" \
                'BEGIN { split(a, x); split(b, y); exit !(x[1] > y[1] || (x[1] == y[1] && x[2] > y[2])) }'; then
                best="$v $l"
                best_key="$s2 $s5"
            fi
        done
    done
    read -r v l <<<"$best"
    cp "$WORK/$name-$v-$l.json" "policies/$name.json"
    printf '\nChosen: PCA variance %s, L2 %s -> `policies/%s.json`.\n\n' "$v" "$l" "$name" >>"$OUT"
    echo "$name: chose pca $v l2 $l"
}

select_model default_model aligned data/paper data/generated
select_model paper_model paper data/paper
select_model aligned_paperdata_model aligned data/paper
echo "wrote $OUT"
