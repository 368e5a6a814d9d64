#!/bin/sh
# Rebuilds SUMO corpora from their seeds and checks every log against the committed SHA256SUMS
# (SUMO is deterministic for a seed: the same seed writes the same bytes). The main corpus
# (validation/sumo) is committed whole; the rest keep only truth.csv and SHA256SUMS in git.
#
#   scripts/sumo/rebuild.sh [NAME ...]     # no NAME: every hold-out set
#
# NAME is a folder of validation/sumo-holdouts/ (extra, fresh … fresh6, ordinary-fresh …
# ordinary-fresh6), or sumo-ordinary or sumo. PYTHON is the interpreter with
# scripts/sumo/requirements.txt installed (default: /work/venv-sumo/bin/python).
# About 5 min per collision set and 8–12 min per 180 ordinary logs on 2 cores.
set -eu
cd "$(dirname "$0")/../.."
PYTHON="${PYTHON:-/work/venv-sumo/bin/python}"
HOLDOUTS="extra fresh fresh2 fresh3 fresh4 fresh5 fresh6 ordinary-fresh ordinary-fresh2
ordinary-fresh3 ordinary-fresh4 ordinary-fresh5 ordinary-fresh6"
[ $# -gt 0 ] || set -- $HOLDOUTS

args() {
  case "$1" in
    sumo) echo "validation/sumo --seed 13" ;;
    sumo-ordinary) echo "validation/sumo-ordinary --seed 31 --ordinary-only 360 --mcap-only" ;;
    extra) echo "validation/sumo-holdouts/extra --seed 29 --all-validation --mcap-only" ;;
    fresh) echo "validation/sumo-holdouts/fresh --seed 41 --all-reported --mcap-only" ;;
    fresh2) echo "validation/sumo-holdouts/fresh2 --seed 43 --all-reported --mcap-only" ;;
    fresh3) echo "validation/sumo-holdouts/fresh3 --seed 53 --all-reported --mcap-only" ;;
    fresh4) echo "validation/sumo-holdouts/fresh4 --seed 61 --all-reported --mcap-only" ;;
    fresh5) echo "validation/sumo-holdouts/fresh5 --seed 71 --all-reported --mcap-only" ;;
    fresh6) echo "validation/sumo-holdouts/fresh6 --seed 79 --all-reported --mcap-only" ;;
    ordinary-fresh) echo "validation/sumo-holdouts/ordinary-fresh --seed 37 --ordinary-only 180 --all-reported --mcap-only" ;;
    ordinary-fresh2) echo "validation/sumo-holdouts/ordinary-fresh2 --seed 47 --ordinary-only 180 --all-reported --mcap-only" ;;
    ordinary-fresh3) echo "validation/sumo-holdouts/ordinary-fresh3 --seed 59 --ordinary-only 180 --all-reported --mcap-only" ;;
    ordinary-fresh4) echo "validation/sumo-holdouts/ordinary-fresh4 --seed 67 --ordinary-only 180 --all-reported --mcap-only" ;;
    ordinary-fresh5) echo "validation/sumo-holdouts/ordinary-fresh5 --seed 73 --ordinary-only 180 --all-reported --mcap-only" ;;
    ordinary-fresh6) echo "validation/sumo-holdouts/ordinary-fresh6 --seed 83 --ordinary-only 180 --all-reported --mcap-only" ;;
    *) echo "unknown SUMO set '$1' (see the list at the top of $0)" >&2; return 1 ;;
  esac
}

for name in "$@"; do
  a=$(args "$name")
  out=${a%% *}
  sums="$out/SHA256SUMS"
  tmp=$(mktemp -d)
  echo "== $name: building into $tmp"
  # shellcheck disable=SC2086
  "$PYTHON" scripts/sumo/build_corpus.py --out "$tmp/set" ${a#* } >"$tmp/build.log" 2>&1 || {
    echo "$name: build_corpus.py failed, log: $tmp/build.log" >&2
    exit 1
  }
  cmp -s "$tmp/set/truth.csv" "$out/truth.csv" || {
    echo "$name: the rebuilt truth.csv differs from $out/truth.csv (kept in $tmp/set)" >&2
    exit 1
  }
  (cd "$tmp/set" && sha256sum --quiet -c "$OLDPWD/$sums") || {
    echo "$name: rebuilt logs differ from $sums (kept in $tmp/set)" >&2
    exit 1
  }
  for part in validation reported; do
    if [ -d "$tmp/set/$part" ]; then
      rm -rf "${out:?}/$part"
      mv "$tmp/set/$part" "$out/$part"
    fi
  done
  rm -rf "$tmp"
  echo "$name: $(wc -l <"$sums") logs match $sums"
done
