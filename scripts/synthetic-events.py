#!/usr/bin/env python3
"""A synthetic event file with known kinetics, in the CSV columns of
`bfp analyze --events --csv` (NaN as an empty field), for trying
`bfp kinetics` (docs/kinetics.md's example and figure).

Each cycle: a contact duration from 0.1, 0.25, 0.5, 1, 2 s; a contact radius
0.5 um with 10 % scatter; a bond with P = 1 - exp(-pi Rc^2 m_k (1 - exp(-k t)))
(m_k 2 /um^2, k 1 /s). A bond is a ramp (70 %) or a force clamp (30 %). A ramp
ruptures at a loading rate log-normal (sigma 0.3) around 100, 300 or
1000 pN/s, its force from a Bell bond (x_beta 0.5 nm, k_off 0.5 /s) by
inverse transform: F = kT/x ln(1 - x r ln(u) / (k_off kT)). A clamp holds
at 5..40 pN until a catch-slip bond (k_catch 5 /s, x_catch 0.6 nm,
k_slip 0.05 /s, x_slip 0.4 nm) lets go; lifetimes under 0.02 s (the
detector's event_clamp_min_duration) are not clamp events: drawn again.
Standard library only; the same seed gives the same file.

Usage: scripts/synthetic-events.py [--cycles N] [--seed S] > events.csv
"""

import argparse
import math
import random

COLUMNS = [
    "stamp", "cycle", "contact_start", "contact_end", "contact_duration",
    "compressive_force", "compressive_force_error", "compressive_force_uncertainty",
    "contact_radius", "bond", "rupture_stamp", "rupture_force", "rupture_force_error",
    "rupture_force_uncertainty", "loading_rate", "loading_rate_error", "clamp_force",
    "clamp_force_error", "clamp_force_uncertainty", "lifetime", "noise", "baseline",
    "samples", "invalid_samples",
]
KT = 1.380649e-23 * 298.15
PN = 1e-12


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cycles", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    rng = random.Random(a.seed)
    m_k, k_on_off = 2e12, 1.0
    x_b, k_b = 0.5e-9, 0.5
    kc, xc, ks, xs = 5.0, 0.6e-9, 0.05, 0.4e-9
    print(",".join(COLUMNS))
    t = 0.0
    for cycle in range(1, a.cycles + 1):
        tc = [0.1, 0.25, 0.5, 1.0, 2.0][cycle % 5]
        rc = 0.5e-6 * max(0.5, 1.0 + 0.1 * rng.gauss(0.0, 1.0))
        p = 1.0 - math.exp(-math.pi * rc * rc * m_k * (1.0 - math.exp(-k_on_off * tc)))
        bond = rng.random() < p
        row = {c: "" for c in COLUMNS}
        start = t + 0.5
        row.update(
            cycle=cycle, contact_start=f"{start:.6f}", contact_end=f"{start + tc:.6f}",
            contact_duration=f"{tc:e}", compressive_force=f"{-20 * PN:e}",
            contact_radius=f"{rc:e}", bond="true" if bond else "false",
            noise=f"{0.5 * PN:e}", baseline="0e0", samples=int(1000 * (tc + 1)),
            invalid_samples=0,
        )
        end = start + tc + 0.3
        if bond and rng.random() < 0.7:
            r = [100, 300, 1000][rng.randrange(3)] * PN * math.exp(0.3 * rng.gauss(0.0, 1.0))
            u = 1.0 - rng.random()
            f = KT / x_b * math.log(1.0 - x_b * r * math.log(u) / (k_b * KT))
            end += f / r
            row.update(rupture_force=f"{f:e}", loading_rate=f"{r:e}",
                       rupture_stamp=f"{end:.6f}")
        elif bond:
            fc = (5.0 + 35.0 * rng.random()) * PN
            k = kc * math.exp(-fc * xc / KT) + ks * math.exp(fc * xs / KT)
            life = 0.0
            while life < 0.02:
                life = -math.log(1.0 - rng.random()) / k
            end += life
            row.update(rupture_force=f"{fc:e}", loading_rate=f"{300 * PN:e}",
                       clamp_force=f"{fc:e}", lifetime=f"{life:e}",
                       rupture_stamp=f"{end:.6f}")
        row["stamp"] = f"{end:.6f}"
        t = end
        print(",".join(str(row[c]) for c in COLUMNS))


if __name__ == "__main__":
    main()
