#!/usr/bin/env bash
# The extremes table of BENCHMARKS.md ("Stability at the extremes"): each scene at a limit of its
# keys, run for a few thousand steps on two threads. Prints one Markdown row a case: the exit code,
# whether metrics.csv holds a NaN, and the first line of the error. A case must run stably (exit 0,
# no NaN), be refused (exit 2, the limit named) or stop (exit 3, the blow-up named).
# Usage: tools/extremes.sh [he4sph binary]   (from the repository root)
set -u
BIN=${1:-target/release/he4sph}
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
SMALL=configs/rotating_cylinder_small.toml
row() {
  local name=$1 steps=$2; shift 2
  local d="$OUT/case"
  rm -rf "$d"
  # the whole run first, for a few seconds: a scene that the checks refuse exits 2 at once
  timeout 5 "$BIN" run "$@" -o "$d" --threads 2 --quiet --set output.frame_every=0 >"$OUT/log" 2>&1
  local code=$?
  if [ $code -ne 2 ]; then
    rm -rf "$d"
    "$BIN" run "$@" -o "$d" --steps "$steps" --threads 2 --quiet --set output.frame_every=0 >"$OUT/log" 2>&1
    code=$?
  else
    steps="(whole run)"
  fi
  local nan=no
  if [ -f "$d/metrics.csv" ] && grep -qi 'nan' "$d/metrics.csv"; then nan=yes; fi
  local msg
  msg=$(grep -m1 '^error' "$OUT/log" | cut -c1-170 | sed 's/|/\\|/g')
  [ -z "$msg" ] && msg=$(grep -m1 'completed\|steady' "$OUT/log" | sed 's/^[^:]*: //' | cut -c1-80)
  echo "| $name | $steps | $code | $nan | $msg |"
}
echo "| case | steps | exit | NaN rows | outcome |"
echo "|---|---|---|---|---|"
for t in 1.2 1.6 2.1; do row "small cylinder, T = $t K" 2000 $SMALL --set cylinder.temperature=$t; done
row "T = 2.17 K (above the table)" 2000 $SMALL --set cylinder.temperature=2.17
row "α = 10 (its limit), L(0) default" 2000 $SMALL --set helium.alpha=10
row "L(0) = 1e9 cm⁻², βv = 0 (friction bound governs)" 2000 $SMALL --set two_fluid.line_density=1e9 --set two_fluid.beta_v=0
row "L(0) = 1e9, βv = 0, run.safety = 2" 2000 $SMALL --set two_fluid.line_density=1e9 --set two_fluid.beta_v=0 --set run.safety=2
row "L(0) = 1e12 (its limit)" 2000 $SMALL --set two_fluid.line_density=1e12
row "α = 10 and L(0) = 1e12" 2000 $SMALL --set helium.alpha=10 --set two_fluid.line_density=1e12
row "Cω = 10 (its limit)" 2000 $SMALL --set spin.c_omega=10
row "η × 100 (viscosity bound governs)" 2000 $SMALL --set two_fluid.eta=1.364e-3
row "η × 100, run.safety = 2.69 (the old 0.125 h²/ν bound)" 2000 $SMALL --set two_fluid.eta=1.364e-3 --set run.safety=2.69
row "η = 1e3 P (its limit)" 2000 $SMALL --set two_fluid.eta=1e3
row "Ω = 0" 2000 $SMALL --set cylinder.omega=0
row "Ω = 50 rad/s" 2000 $SMALL --set cylinder.omega=50
row "Ω = 1e6 rad/s, 1e4 s" 2000 $SMALL --set cylinder.omega=1e6 --set run.end_time=1e4 --set output.interval=100
row "resolution 16 across" 2000 $SMALL --set cylinder.resolution=16
row "resolution 1000 across" 10 $SMALL --set cylinder.resolution=1000
row "run.safety = 1e-12" 2000 $SMALL --set run.safety=1e-12
row "run.safety = 10 (its limit)" 2000 $SMALL --set run.safety=10
row "small vortex scene, Cω = 10" 1000 configs/vortex_lattice_small.toml --set spin.c_omega=10
row "small vortex scene, Ω = 0" 1000 configs/vortex_lattice_small.toml --set cylinder.omega=0
row "cavity, ν = 1e12" 2000 configs/cavity_re100.toml --set fluid.kinematic_viscosity=1e12
row "cavity, ν = 10 (viscosity bound governs)" 2000 configs/cavity_re100.toml --set fluid.kinematic_viscosity=10
row "cavity, output.interval = 1e-300" 2000 configs/cavity_re100.toml --set output.interval=1e-300
row "Taylor–Green, output.interval = 1e-300" 2000 configs/taylor_green.toml --set output.interval=1e-300
row "Taylor–Green, run.safety = 10" 2000 configs/taylor_green.toml --set run.safety=10
