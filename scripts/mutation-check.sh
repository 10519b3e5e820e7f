#!/usr/bin/env bash
# Small bugs put in by hand, one at a time, each against the tests meant to
# notice it: prints "caught" (the tests fail) or "SURVIVED" per mutation and
# restores every file. Usage: scripts/mutation-check.sh [NAME...] (default:
# all). Release build; each mutation rebuilds the library (a few minutes on
# two cores). docs/testing.md#mutation-checks has the last run's table.
set -euo pipefail
cd "$(dirname "$0")/.."

# name | file | perl regex | replacement | cargo test arguments
mutations=(
  "exact-bound-100x-smaller|src/model/roulette/mod.rs|s\.force\.abs\(\) \* \(relative \+ newton\) \+ k \* \(deflection \+ newton \* self\.length\)|0.01 * (s.force.abs() * (relative + newton) + k * (deflection + newton * self.length))|--test exact_bound"
  "shooting-bound-100x-smaller|src/tiers/mod.rs|let tol = solver\.tolerance\(\);|let tol = 0.01 * solver.tolerance();|--test exact_bound"
  "cross-check-never-refuses|src/tiers/table.rs|if worst_excess > 1\.0 \{|if worst_excess > f64::INFINITY {|--test cross_check"
  "cross-check-not-in-bound|src/tiers/table.rs|node_error: node_error \+ cross_check,|node_error,|--test cross_check"
  "table-nodes-loose-newton|src/tiers/table.rs|let q = &q\.for_tables\(\);|let q = &q.clone();|--test tiers a_tight_table"
  "rupture-error-abs|src/events.rs|end_error \+= w\.abs\(\) \* p\.e;|end_error += w * p.e;|--lib events::"
  "loading-rate-error-abs|src/events.rs|slope_error \+= v\.abs\(\) \* p\.e;|slope_error += v * p.e;|--lib events::"
  "rupture-stamp-late|src/events.rs|ev\.rupture_ns = Some\(pts\[kr\]\.t\);|ev.rupture_ns = Some(pts[(kr + 1).min(pts.len() - 1)].t);|--lib events::"
  "pressure-low-pass-linear|src/ros/pipeline.rs|let w = 1\.0 - \(-\(\(stamp_ns - t\) as f64 \* 1e-9\) / tau\)\.exp\(\);|let w = ((stamp_ns - t) as f64 * 1e-9 / tau).min(1.0);|--lib pipeline::"
  "mean-contact-duration|src/events.rs|self\.duration_sum / self\.cycles as f64|self.duration_sum / (self.cycles + 1) as f64|--lib events::"
  "closure-no-ift|src/model/solver/linear.rs|\(\(fp - fm\) - w\.dot\(&\(rp - rm\)\)\)|(fp - fm)|--test uncertainty derivatives_"
  "closure-step|src/model/solver/linear.rs|\(\(fp - fm\) - w\.dot\(&\(rp - rm\)\)\) / \(2\.0 \* step\)|((fp - fm) - w.dot(&(rp - rm))) / (2.02 * step)|--test uncertainty derivatives_"
  "pipette-radius-moved|src/uncertainty.rs|s\.cell\.pipette_radius \+= h,|s.cell.pipette_radius += 1.01 * h,|--test uncertainty derivatives_"
  "cell-radius-moved|src/uncertainty.rs|s\.cell\.cell_radius \+= h,|s.cell.cell_radius += 1.01 * h,|--test uncertainty derivatives_"
  "contact-radius-moved|src/uncertainty.rs|s\.cell\.contact_radius \+= h,|s.cell.contact_radius += 1.01 * h,|--test uncertainty derivatives_"
  "area-modulus-moved|src/uncertainty.rs|Input::AreaModulus => s\.area_modulus \+= h,|Input::AreaModulus => s.area_modulus += 1.01 * h,|--test uncertainty derivatives_"
  "adhesion-energy-moved|src/uncertainty.rs|Input::AdhesionEnergy => s\.adhesion_energy \+= h,|Input::AdhesionEnergy => s.adhesion_energy += 1.01 * h,|--test uncertainty derivatives_"
  "length-scale-moved|src/uncertainty.rs|let lambda = 1\.0 \+ h;|let lambda = 1.0 + 1.01 * h;|--test uncertainty derivatives_"
  "projection-length-moved|src/uncertainty.rs|projection_length \+= h,|projection_length += 1.01 * h,|--test uncertainty derivatives_"
  "pressure-moved-reference|src/uncertainty.rs|p \+= h;\n            s\.reference_pressure \+= h;|p += h;|--test uncertainty derivatives_"
  "pressure-scaling|src/uncertainty.rs|Route::PressureScaling => force / self\.pressure,|Route::PressureScaling => 1.01 * force / self.pressure,|--test uncertainty derivatives_"
  "length-scaling|src/uncertainty.rs|Route::LengthScaling => 2\.0 \* force - deflection \* stiffness,|Route::LengthScaling => 2.0 * force,|--test uncertainty derivatives_"
  "series-stiffness-sign|src/uncertainty.rs|Input::SeriesStiffness => stiffness \* force / \(k \* k\),|Input::SeriesStiffness => -stiffness * force / (k * k),|--test uncertainty derivatives_"
  "series-share|src/uncertainty.rs|1\.0 / \(1\.0 \+ stiffness / k\)|1.0 / (1.0 + 0.5 * stiffness / k)|--test uncertainty derivatives_"
  "piezo-zero-sign|src/uncertainty.rs|_ => -self\.piezo_sign \* stiffness,|_ => self.piezo_sign * stiffness,|--test uncertainty derivatives_"
  "table-derivative-nearest|src/tiers/table.rs|out\[i\] = \(\(1\.0 - t\) \* a\[i\] \+ t \* b\[i\]\) \* scale;|out[i] = a[i] * scale;|--test uncertainty table_uncertainty"
  "table-derivative-pressure|src/tiers/table.rs|out\[i\] = \(\(1\.0 - t\) \* a\[i\] \+ t \* b\[i\]\) \* scale;|out[i] = (1.0 - t) * a[i] + t * b[i];|--test uncertainty table_uncertainty"
  "k-eq29-pressure-scaling|src/uncertainty.rs|Route::PressureScaling => k_eq29 / self\.pressure,|Route::PressureScaling => 2.0 * k_eq29 / self.pressure,|--test uncertainty k_eq29_budget"
  "k-eq29-length-scaling|src/uncertainty.rs|Route::LengthScaling => k_eq29,|Route::LengthScaling => 2.0 * k_eq29,|--test uncertainty k_eq29_budget"
  "clock-jump-no-restart|src/ros/worker.rs|if self\.sim_timing \{\n                        self\.restart_timing\(\);|if false { self.restart_timing();|--lib worker::tests::sim_time"
  "diagnostics-on-system-clock|src/ros/worker.rs|header: Header::new\(self\.clock\.now\(\), \"\"\),|header: Header::new(Time::now(), \"\"),|--lib worker::tests::sim_time"
  "lifecycle-failure-succeeds|src/ros/lifecycle.rs|Outcome::Failure => 1,|Outcome::Failure => 0,|--lib lifecycle::"
  "piezo-sign-range-no-step|src/ros/params.rs|\"piezo_sign\" => \(-1\.0, 1\.0, 2\.0\),|\"piezo_sign\" => (-1.0, 1.0, 0.0),|--lib params::"
  "quadrature-closure-no-ift|src/model/roulette/linear.rs|Some\(\(\(fp - fm\) - w\[0\] \* dg\[0\] - w\[1\] \* dg\[1\]\) / \(2\.0 \* step\)\)|Some((fp - fm) / (2.0 * step))|--test uncertainty closure_derivatives"
  "table-piece-cubic-term|src/tiers/lookup.rs|-2\.0 \* dy \+ m0 \+ m1\]|-2.0 * dy + m0 + 0.9 * m1]|--test tiers between_two"
  "series-newton-loose|src/tiers/lookup.rs|if left \* piece\.h <= 1e-13 \*|if left * piece.h <= 1e-3 *|--test tiers between_two"
  "mc-projection-length-draw|src/uncertainty.rs|q\.projection_length \+= at\(Input::ProjectionLength\);|q.projection_length += 2.0 * at(Input::ProjectionLength);|--test uncertainty monte_carlo"
)

want=("$@")
# Checked before the trap is set: restoring src/ must never throw away
# work that is not committed.
if ! git diff --quiet -- src; then
  echo "src/ has uncommitted changes; commit or stash them first" >&2
  exit 2
fi
for name in "${want[@]}"; do
  printf '%s\n' "${mutations[@]}" | grep -q "^$name|" ||
    { echo "no mutation named $name" >&2; exit 2; }
done
restore() { git checkout --quiet -- src; }
trap restore EXIT

printf '%-28s %-10s %s\n' mutation result "tests run: failed"
for m in "${mutations[@]}"; do
  IFS='|' read -r name file from to args <<<"$m"
  if ((${#want[@]})) && [[ ! " ${want[*]} " =~ " $name " ]]; then
    continue
  fi
  FROM="$from" TO="$to" perl -0pi -e '$n = s/$ENV{FROM}/$ENV{TO}/g; END { exit($n == 1 ? 0 : 3) }' "$file" ||
    { echo "$name: the pattern does not match exactly once in $file" >&2; exit 2; }
  # shellcheck disable=SC2086
  if out=$(cargo test --release --quiet $args 2>&1); then
    result=SURVIVED
  else
    result=caught
  fi
  summary=$(grep -E '^test result' <<<"$out" | tail -1 | sed -E 's/.*\. ([0-9]+) passed; ([0-9]+) failed.*/\1 passed, \2 failed/')
  if grep -qE '^error(\[E[0-9]+\]|: could not compile)' <<<"$out"; then
    result=NO-BUILD summary="the mutation does not compile"
  fi
  printf '%-28s %-10s %s\n' "$name" "$result" "$summary"
  restore
done
