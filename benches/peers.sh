#!/usr/bin/env bash
# Demeter vs LIGGGHTS 3.8 vs LAMMPS on the settled reference bed and on the 30° chute,
# interleaved, in one command.
#
#   benches/peers.sh                      # 10^4, 10^5, 10^6 spheres; 1 thread / 1 rank; 3 rounds
#   SIZES="10000 100000" THREADS="1 2" ROUNDS=5 benches/peers.sh
#   CASES="chute" SIZES="10000 100000" benches/peers.sh
#
# CASES: "bed" (the settled bed at rest) and/or "chute" (the same bed on a floor tilted 30° and
# set sliding down it at 0.5 m/s: `demeter bench --chute`, the peers' bench5.in with
# `-var chute 1`; a rebuild every ~20 steps). Default "bed chute"; the chute runs at the sizes
# of CHUTE_SIZES (default 10^4 and 10^5) that SIZES names.
#
# At t > 1 Demeter runs twice: t threads in one process, and t MPI ranks of one thread each
# (`mpirun -np t demeter bench`, the build with `--features mpi`), as the peers run t ranks.
#
# Needs the peers: `apt-get install -y liggghts lammps openmpi-bin` (Debian 12). The beds are
# built once in target/peers/ (LIGGGHTS pours and settles 10^4 spheres, benches/liggghts/
# settle.in, and tiles it 2 x 5 and 10 x 10; LAMMPS reads the same bed from the data file and
# replicates it; Demeter settles its own bed of the same specification, scenes/reference_bed
# .toml, and tiles it). Each round runs every code once per size and thread count, one after
# the other, so machine noise hits all three alike; each run is itself the median of 5 timed
# blocks after 200 untimed warm-up steps (20 at 10^6). The table gives, per code, the median
# over rounds of particle-steps/s (N × steps / loop time) and the ratio to the better peer.
# Timings are for this machine only: run it on an otherwise idle machine.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
SIZES=${SIZES:-"10000 100000 1000000"}
THREADS=${THREADS:-"1"}
ROUNDS=${ROUNDS:-3}
CASES=${CASES:-"bed chute"}
CHUTE_SIZES=${CHUTE_SIZES:-"10000 100000"}
work=$root/target/peers
mkdir -p "$work"

for tool in liggghts lmp; do
  command -v "$tool" >/dev/null || { echo "needs $tool: apt-get install -y liggghts lammps openmpi-bin" >&2; exit 2; }
done
cargo build --release --locked --quiet --features mpi
demeter=$root/target/release/demeter

steps_for() { case $1 in 10000) echo 2000 ;; 100000) echo 500 ;; *) echo 100 ;; esac; }
warm_for() { if [ "$1" -ge 1000000 ]; then echo 20; else echo 200; fi; }
tiles_for() { case $1 in 10000) echo "1 1" ;; 100000) echo "2 5" ;; 1000000) echo "10 10" ;; *) echo "unsupported size $1 (10000, 100000, 1000000)" >&2; exit 2 ;; esac; }
mpi() { # runs "$@" on $1 ranks
  local np=$1; shift
  if [ "$np" -eq 1 ]; then "$@"; else mpirun --allow-run-as-root --oversubscribe -np "$np" "$@"; fi
}

# the beds (once)
(
  cd "$work"
  [ -f bed10k.restart ] && [ -f bed10k.data ] || liggghts -in "$root/benches/liggghts/settle.in" -log settle.log >/dev/null
  for n in $SIZES; do
    case $n in
      100000) [ -f bed100k.restart ] || liggghts -in "$root/benches/liggghts/make100k.in" -log make100k.log >/dev/null ;;
      1000000) [ -f bed1m.restart ] || liggghts -in "$root/benches/liggghts/make1m.in" -log make1m.log >/dev/null ;;
    esac
  done
)

# median of the numbers on stdin
median() { sort -g | awk '{a[NR]=$1} END {if (NR == 0) print "nan"; else if (NR % 2) print a[(NR+1)/2]; else print (a[NR/2]+a[NR/2+1])/2}'; }
# particle-steps/s of a LIGGGHTS/LAMMPS log: the median over its timed "Loop time" lines (the
# first one is the warm-up)
loop_rate() { awk '/^Loop time of/ {print $12 * $9 / $4}' "$1" | tail -n +2 | median; }

results=$work/results.txt
: >"$results"
# whether case $1 runs at size $2
runs_at() { [ "$1" = bed ] || [[ " $CHUTE_SIZES " == *" $2 "* ]]; }
for round in $(seq 1 "$ROUNDS"); do
  for case in $CASES; do
    if [ "$case" = chute ]; then flag=--chute; chute=1; else flag=; chute=0; fi
    for n in $SIZES; do
      runs_at "$case" "$n" || continue
      steps=$(steps_for "$n"); warm=$(warm_for "$n"); read -r tx ty <<<"$(tiles_for "$n")"
      case $n in 10000) bed=bed10k.restart ;; 100000) bed=bed100k.restart ;; *) bed=bed1m.restart ;; esac
      for t in $THREADS; do
        # shellcheck disable=SC2086 # $flag is empty or one word
        d=$("$demeter" bench --n "$n" --steps "$steps" --threads "$t" $flag --cache "$work/demeter-bed.ckpt" 2>&1 \
          | awk '/^particle-steps\/s:/ {print $2}')
        r=$d
        if [ "$t" -gt 1 ]; then
          # shellcheck disable=SC2086
          r=$(mpi "$t" "$demeter" bench --n "$n" --steps "$steps" --threads 1 $flag --cache "$work/demeter-bed.ckpt" 2>&1 \
            | awk '/^particle-steps\/s:/ {print $2}')
        fi
        (cd "$work" && mpi "$t" liggghts -in "$root/benches/liggghts/bench5.in" -var bed "$bed" \
          -var nsteps "$steps" -var warm "$warm" -var chute "$chute" -log liggghts.log >/dev/null)
        l=$(loop_rate "$work/liggghts.log")
        (cd "$work" && mpi "$t" lmp -in "$root/benches/lammps/bench5.in" -var data bed10k.data \
          -var nx "$tx" -var ny "$ty" -var nsteps "$steps" -var warm "$warm" -var chute "$chute" -log lammps.log >/dev/null)
        m=$(loop_rate "$work/lammps.log")
        echo "$case $n $t $d $l $m $r" | tee -a "$results"
      done
    done
  done
done

echo
printf '%-6s %-9s %-8s %-12s %-12s %-12s %-12s %s\n' case N t "Demeter thr" "Demeter rks" LIGGGHTS LAMMPS "best Demeter / better peer"
for case in $CASES; do
  for n in $SIZES; do
    runs_at "$case" "$n" || continue
    for t in $THREADS; do
      col() { awk -v k="$case" -v n="$n" -v t="$t" -v c="$1" '$1 == k && $2 == n && $3 == t {print $c}' "$results" | median; }
      d=$(col 4); l=$(col 5); m=$(col 6); r=$(col 7)
      ratio=$(awk -v d="$d" -v r="$r" -v l="$l" -v m="$m" 'BEGIN {b = (l > m) ? l : m; e = (d > r) ? d : r; printf "%.2f", e / b}')
      printf '%-6s %-9s %-8s %-12.3e %-12.3e %-12.3e %-12.3e %s\n' "$case" "$n" "$t" "$d" "$r" "$l" "$m" "$ratio"
    done
  done
done
