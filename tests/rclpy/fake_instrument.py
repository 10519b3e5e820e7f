#!/usr/bin/env python3
"""A fake pipette-aspiration force-probe rig: publishes what a lab's drivers do.

  piezo/position    sensor_msgs/msg/JointState   the piezo stage, position in m
                                                 (ramp, triangle, sine, steps or
                                                 constant, at a given rate)
  pipette/pressure  sensor_msgs/msg/FluidPressure  the suction in Pa (steps)

Both reliable, keep last 1000 (the node's QoS), header stamps on every
message (the wall clock, or a synthetic clock that advances exactly 1/rate per
sample, so a test can match each output to its input by stamp).

It can also misbehave the way real rigs do (--garbage): NaN or infinite
positions, a JointState without the configured joint, empty arrays, names
without positions, negative, zero or NaN pressures.

BFP cycle mode (--wave bfp): cycles of touch, hold and retract of a
biomembrane force probe, with known truth. The schedule is drawn in force
(baseline 0; approach to a compressive force, hold for the contact time;
retract at a loading rate through 0; with probability --bond-probability a
bond then loads at that rate until it ruptures, or up to a clamp force,
held until it ruptures), then turned into the bead deflection the node's
own model maps to that force: the exact curve from F1 to F2 is computed
once by the `bfp_force` Python package (`Scene.curve`, the rows of `bfp
curve --params FILE --from F1 --to F2 --json`; the scene the node reads, at
the first pressure step) and interpolated, and the position is piezo_zero + piezo_sign x that
deflection (the scene's values), plus Gaussian tracking noise
(--tracking-noise, m). Rupture forces follow the Bell model of a slip
bond, k(f) = k0 exp(f / f_b) (--bell k0,f_b): loaded at rate r from f = 0
the bond breaks at f = f_b ln(1 - (r / (k0 f_b)) ln U); held at a clamp
force F it lives an exponential time of mean 1 / k(F). --rupture-force
MEAN,SD draws ramp ruptures from a normal distribution instead. Forces
below --min-rupture-force and lifetimes outside --lifetime-range are drawn
again (a bond the tests must see). --truth FILE writes the truth of every
cycle as JSON (see bfp_truth_record()).

Cantilever mode (--wave cantilever): a red cell pushed against the flat of
an AFM cantilever (the paper's Fig. 4), with known truth: the cantilever's
stiffness --stiffness k, its deflection published as a second joint of
piezo/position (--deflection-joint, default "deflection", m, away from the
cell), the suction in steps on pipette/pressure (--pressure-steps, each held
for --cycles-per-pressure approach/retract cycles). Each cycle rests at the
start (--rest-time), approaches at --approach-speed until the push force
reaches --max-force, and retracts to the start; the cell touches at
--contacts (m from the start, cycled). The deflection is the exact model's:
`bfp_force`'s `Scene.curve` (`bfp curve --params SCENE --pressure P --from
-F --to 0 --json`) with the scene's series_stiffness set to k (rows of force f and measured
displacement X = dD + f/k, X = -u with u the piezo travel past the contact),
interpolated at X = -u; delta = -f/k, plus Gaussian noise
(--deflection-noise). The piezo position is piezo_zero - piezo_sign x travel
(the scene's values; the default scene launch_config/push_cantilever.yaml
has piezo_sign -1: the position grows towards the cantilever). --csv FILE
writes the approach samples as `bfp fit-stiffness` reads them
(curve,pressure,piezo,deflection); --truth FILE the truth (JSON); with
--no-publish nothing goes to ROS (a data set for the docs).

As a demo, next to a running node:

  cargo run --release --bin bfp_force_node &
  python tests/rclpy/fake_instrument.py --wave triangle --amplitude 2e-7 \\
      --period 2 --rate 100 --duration 30 --pressure-steps 245.16625,300 \\
      --pressure-dwell 5
  ros2 topic echo /force/estimate      # in a ROS 2 shell

As a module (the tests do this):

  from fake_instrument import FakeInstrument, waveform
  inst = FakeInstrument(node, joint="piezo")
  inst.wait_for_subscribers(timeout=10)
  inst.publish_pressure(245.16625)
  stamps = inst.stream(waveform("ramp", rate=1000, duration=1, amplitude=1e-7), rate=1000)

Exit code 0 when everything was published (and, with --wait-subscribers, the
subscribers were there in time); 2 on bad arguments; 3 when nobody subscribed.
The last line on stdout is a JSON summary (counts, first and last stamp).
"""
from __future__ import annotations

import argparse
import json
import math
import signal
import sys
import time
from dataclasses import dataclass, field
from typing import Callable, Iterable, List, Optional, Sequence, Tuple

PIEZO_TOPIC = "piezo/position"
PRESSURE_TOPIC = "pipette/pressure"

# Kinds of garbage, and which stream each one replaces a message of.
PIEZO_GARBAGE = (
    "nan-position",      # the joint's position is NaN
    "inf-position",      # the joint's position is +inf
    "missing-joint",     # the configured joint is not among the names
    "empty",             # name and position both empty
    "no-positions",      # the names are there, the positions array is empty
)
PRESSURE_GARBAGE = (
    "negative-pressure",  # fluid_pressure = -100 Pa
    "zero-pressure",      # fluid_pressure = 0 Pa
    "nan-pressure",       # fluid_pressure = NaN
    "inf-pressure",       # fluid_pressure = +inf
)
GARBAGE = PIEZO_GARBAGE + PRESSURE_GARBAGE
WAVES = ("ramp", "triangle", "sine", "steps", "constant", "bfp", "cantilever")


def reliable_qos(depth: int = 1000):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(
        depth=depth,
        history=HistoryPolicy.KEEP_LAST,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
    )


# ------------------------------------------------------------------ stamps
def to_stamp(ns: int):
    """Integer nanoseconds -> builtin_interfaces/msg/Time."""
    from builtin_interfaces.msg import Time

    return Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def stamp_ns(stamp) -> int:
    """builtin_interfaces/msg/Time (or a header) -> integer nanoseconds."""
    if hasattr(stamp, "stamp"):
        stamp = stamp.stamp
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


class SyntheticClock:
    """Stamps start_ns + i * period_ns: deterministic, unique, easy to match."""

    def __init__(self, start_ns: int = 1_700_000_000 * 1_000_000_000, rate: float = 1000.0):
        self.next_ns = int(start_ns)
        self.period_ns = max(1, int(round(1e9 / rate)))

    def peek(self) -> int:
        """The next stamp, without advancing (pressure messages share it)."""
        return self.next_ns

    def __call__(self) -> int:
        ns = self.next_ns
        self.next_ns += self.period_ns
        return ns


def wall_clock() -> int:
    return time.time_ns()


# ------------------------------------------------------------------ waveforms
def waveform(kind: str, rate: float, duration: float, amplitude: float = 1e-7,
             offset: float = 0.0, period: float = 1.0,
             levels: Optional[Sequence[float]] = None) -> List[float]:
    """Piezo positions (m), one per sample, rate * duration of them.

    ramp: offset -> offset + amplitude over the duration (inclusive ends);
    triangle: offset -> offset + amplitude -> offset, once per period;
    sine: offset + amplitude * sin(2 pi t / period);
    steps: cycles through `levels` (offset + each), one per period;
    constant: offset.
    """
    n = int(round(rate * duration))
    if n <= 0:
        return []
    if kind == "ramp":
        if n == 1:
            return [offset]
        return [offset + amplitude * i / (n - 1) for i in range(n)]
    out = []
    for i in range(n):
        t = i / rate
        if kind == "triangle":
            phase = (t / period) % 1.0
            x = offset + amplitude * (2 * phase if phase < 0.5 else 2 * (1 - phase))
        elif kind == "sine":
            x = offset + amplitude * math.sin(2 * math.pi * t / period)
        elif kind == "steps":
            lv = list(levels) if levels else [0.0, amplitude]
            x = offset + lv[int(t // period) % len(lv)]
        elif kind == "constant":
            x = offset
        else:
            raise ValueError(f"unknown waveform {kind!r} (one of {', '.join(WAVES)})")
        out.append(x)
    return out


# ------------------------------------------------------------------ BFP cycles
@dataclass
class BfpSettings:
    """A BFP run's design (SI units: N, N/s, s)."""

    cycles: int = 36
    rate: float = 1000.0                    # samples per second (stamps)
    bond_probability: float = 0.6
    loading_rates: Sequence[float] = (100e-12, 300e-12, 1000e-12)   # cycled
    clamp_forces: Sequence[float] = (0.0,)  # cycled with the rates; 0 = a ramp to rupture
    compressive_force: float = 20e-12       # impingement, held flat
    contact_times: Sequence[float] = (0.2,)  # cycled
    approach_rate: float = 2000e-12         # N/s into compression
    baseline_time: float = 0.3              # s of f = 0 before each cycle (and at the end)
    lead_time: float = 0.5                  # s of f = 0 at the start (the node's baseline)
    bell: Tuple[float, float] = (0.5, 5e-12)  # k0 (1/s), f_b (N)
    rupture_force: Optional[Tuple[float, float]] = None  # (mean, sd) instead of Bell
    min_rupture_force: float = 0.0
    lifetime_range: Tuple[float, float] = (0.0, math.inf)
    seed: int = 1


@dataclass
class BfpCycle:
    """The truth of one cycle (stamps in s since the epoch, forces in N,
    NaN where not applicable). contact_start/end: when the scheduled force
    leaves 0 and comes back to it (continuous time); rupture_stamp and
    rupture_force: the last loaded sample and its scheduled force; lifetime:
    from reaching the clamp force to that sample."""

    cycle: int
    bond: bool
    kind: str                 # "none", "ramp" or "clamp" (a clamp cycle can rupture in its ramp: "ramp")
    loading_rate: float
    contact_start: float
    contact_end: float
    compressive_force: float
    rupture_stamp: float = math.nan
    rupture_stamp_ns: Optional[int] = None
    rupture_force: float = math.nan
    clamp_force: float = math.nan
    lifetime: float = math.nan
    planned_clamp: float = math.nan


def bfp_truth_record(c: BfpCycle) -> dict:
    return {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in c.__dict__.items()}


def _bell_force(rng, rate: float, k0: float, fb: float) -> float:
    """Rupture force of a Bell slip bond loaded at `rate` from 0."""
    u = 1.0 - rng.random()  # (0, 1]
    return fb * math.log(1.0 - (rate / (k0 * fb)) * math.log(u))


def bfp_schedule(cfg: BfpSettings, start_s: float = 1.7e9) -> Tuple[List[float], List[BfpCycle], List[int]]:
    """Forces (N) of every sample, the truth of every cycle, and the sample
    stamps (ns, exactly start + i / rate). Every phase boundary falls half a
    sample between two stamps, so no sample sits on a corner."""
    import random

    rng = random.Random(cfg.seed)
    dt = 1.0 / cfg.rate
    t0_ns = int(round(start_s * 1e9))
    period_ns = int(round(1e9 / cfg.rate))
    # Pieces of the schedule: (t_begin, t_end, f(t)) in s from the first sample.
    pieces: List[Tuple[float, float, Callable[[float], float]]] = []
    truths: List[BfpCycle] = []
    t = cfg.lead_time - 0.5 * dt
    k0, fb = cfg.bell
    for i in range(cfg.cycles):
        rate = cfg.loading_rates[i % len(cfg.loading_rates)]
        clamp = cfg.clamp_forces[i % len(cfg.clamp_forces)]
        contact_time = cfg.contact_times[i % len(cfg.contact_times)]
        bond = rng.random() < cfg.bond_probability
        fi = cfg.compressive_force
        ta = t                                   # touch
        tp = ta + fi / cfg.approach_rate          # plateau reached
        tr = tp + contact_time                    # retraction starts
        tz = tr + fi / rate                       # back at 0
        pieces.append((ta, tp, lambda x, ta=ta: -cfg.approach_rate * (x - ta)))
        pieces.append((tp, tr, lambda x: -fi))
        pieces.append((tr, tz, lambda x, tr=tr, r=rate: -fi + r * (x - tr)))
        c = BfpCycle(cycle=i + 1, bond=bond, kind="none", loading_rate=rate,
                     contact_start=start_s + ta, contact_end=start_s + tz, compressive_force=-fi,
                     planned_clamp=clamp if clamp > 0 else math.nan)
        end = tz
        c._tz = tz
        if bond:
            while True:
                if cfg.rupture_force is not None:
                    fr = rng.gauss(*cfg.rupture_force)
                else:
                    fr = _bell_force(rng, rate, k0, fb)
                if fr >= cfg.min_rupture_force:
                    break
            if clamp > 0 and fr >= clamp:
                tc = tz + clamp / rate
                while True:
                    tau = rng.expovariate(k0 * math.exp(clamp / fb))
                    if cfg.lifetime_range[0] <= tau <= cfg.lifetime_range[1]:
                        break
                pieces.append((tz, tc, lambda x, tz=tz, r=rate: r * (x - tz)))
                pieces.append((tc, tc + tau, lambda x, f=clamp: f))
                c.kind, c.clamp_force = "clamp", clamp
                end = tc + tau
                c._clamp_reached = tc
            else:
                tb = tz + fr / rate
                pieces.append((tz, tb, lambda x, tz=tz, r=rate: r * (x - tz)))
                c.kind = "ramp"
                end = tb
        truths.append(c)
        # The next cycle's touch, on the half-sample grid.
        t = math.floor((end + cfg.baseline_time) / dt) * dt + 0.5 * dt
    total = t + cfg.baseline_time
    n = int(math.ceil(total / dt))
    forces = [0.0] * n
    for (a, b, f) in pieces:
        i0 = max(0, int(math.ceil(a / dt)))
        i1 = min(n, int(math.ceil(b / dt)))
        for i in range(i0, i1):
            forces[i] = f(i * dt)
    # The truth of the bonds: the last loaded sample before each rupture.
    for c in truths:
        if not c.bond:
            c.__dict__.pop("_tz")
            continue
        # The bond's pieces run on from the zero crossing to the rupture.
        last = _bond_end(pieces, c.__dict__.pop("_tz"))
        i_last = int(math.ceil(last / dt)) - 1
        c.rupture_stamp_ns = t0_ns + i_last * period_ns
        c.rupture_stamp = c.rupture_stamp_ns / 1e9
        c.rupture_force = forces[i_last]
        if c.kind == "clamp":
            c.lifetime = i_last * dt - c.__dict__.pop("_clamp_reached")
    stamps = [t0_ns + i * period_ns for i in range(n)]
    return forces, truths, stamps


def _bond_end(pieces, tz: float) -> float:
    """End (s) of the contiguous tensile pieces that start at tz."""
    end = tz
    for (a, b, _f) in pieces:
        if abs(a - end) < 1e-12:
            end = b
    return end


class ForceToPosition:
    """Scheduled force -> piezo/position of the node's scene: the exact
    curve at `pressure` from f_lo to f_hi (N; `bfp_force`'s `Scene.curve`,
    what `bfp curve --json` prints), linearly interpolated in force (the
    points 0.2 pN apart or closer: the interpolation error is below
    1e-5 pN), then piezo_zero + piezo_sign x displacement."""

    def __init__(self, params: str, f_lo: float, f_hi: float, pressure: Optional[float] = None,
                 points: Optional[int] = None):
        import bfp_force

        scene = bfp_force.Scene.from_params_file(params)
        keys = scene.to_dict()
        self.zero = keys["piezo_zero"]
        self.sign = keys["piezo_sign"]
        n = points or max(50, int(math.ceil((f_hi - f_lo) / 0.2e-12)) + 1)
        try:
            rows = scene.curve(force_from=f_lo, force_to=f_hi, points=n, pressure=pressure)
        except ValueError as e:
            raise RuntimeError(f"{params}: the curve from {f_lo!r} N to {f_hi!r} N: {e} "
                               "(BFP mode needs a scene that pushes and pulls, e.g. a fixed contact)") from e
        self.forces = [row["force"] for row in rows]
        self.displacements = [row["displacement"] for row in rows]

    def displacement(self, f: float) -> float:
        import bisect

        fs, xs = self.forces, self.displacements
        i = min(max(bisect.bisect_left(fs, f), 1), len(fs) - 1)
        u = (f - fs[i - 1]) / (fs[i] - fs[i - 1])
        return xs[i - 1] + u * (xs[i] - xs[i - 1])

    def position(self, f: float) -> float:
        return self.zero + self.sign * self.displacement(f)


def bfp_positions(cfg: BfpSettings, params: str, tracking_noise: float,
                  pressure: Optional[float] = None, start_s: float = 1.7e9):
    """(positions, truths, forces, stamps) of a BFP run: the schedule in
    force, turned into piezo positions by the scene's model, plus Gaussian
    tracking noise (m; its own generator, seeded with cfg.seed + 1)."""
    import random

    forces, truths, stamps = bfp_schedule(cfg, start_s)
    conv = ForceToPosition(params, min(forces) - 2e-12, max(max(forces), 0.0) + 2e-12, pressure)
    noise = random.Random(cfg.seed + 1)
    positions = [conv.position(f) + (noise.gauss(0.0, tracking_noise) if tracking_noise > 0 else 0.0)
                 for f in forces]
    return positions, truths, forces, stamps


# ------------------------------------------------------------------ cantilever pushes
@dataclass
class CantileverSettings:
    """A Fig. 4 run's design (SI units)."""

    stiffness: float = 7.1e-3               # k of the cantilever at the contact (N/m)
    pressures: Sequence[float] = (150.0, 245.16625, 400.0)
    cycles_per_pressure: int = 3
    contacts: Sequence[float] = (0.3e-6, 0.32e-6, 0.29e-6)  # piezo travel from the start to the touch (m), cycled
    max_force: float = 250e-12              # push force where the approach turns (N)
    approach_speed: float = 2e-6            # m/s, approach and retraction
    rest_time: float = 0.3                  # s at the start before each approach (and after the last)
    rate: float = 1000.0
    noise: float = 0.3e-9                   # Gaussian deflection noise (m)
    seed: int = 1


class SeriesCurve:
    """delta(u) of the cell and a cantilever of stiffness k in series at one
    suction, from the exact curve of the scene with series_stiffness = k
    (`bfp_force`'s `Scene.curve`, what `bfp curve --json` prints; a force
    sweep from -1.05 max_force to 0, points 0.2 pN apart or closer): rows of
    force f and X = dD + f/k, interpolated linearly in X at X = -u."""

    def __init__(self, params: str, k: float, pressure: float, max_force: float):
        import bfp_force

        n = max(200, int(math.ceil(1.05 * max_force / 0.2e-12)) + 1)
        try:
            scene = bfp_force.Scene.from_params_file(params, series_stiffness=float(k))
            rows = scene.curve(force_from=-1.05 * max_force, force_to=0.0, points=n, pressure=pressure)
        except ValueError as e:
            raise RuntimeError(f"{params}: the curve with series_stiffness {k!r} N/m at {pressure!r} Pa: {e} "
                               "(cantilever mode needs a scene that pushes: free contact)") from e
        rows = sorted(rows, key=lambda row: row["displacement"])
        self.k = k
        self.xs = [row["displacement"] for row in rows]
        self.fs = [row["force"] for row in rows]

    def travel_at(self, force: float) -> float:
        """u where the push force reaches -force."""
        import bisect

        fs = self.fs  # ascending with X
        i = min(max(bisect.bisect_left(fs, -force), 1), len(fs) - 1)
        t = (-force - fs[i - 1]) / (fs[i] - fs[i - 1])
        return -(self.xs[i - 1] + t * (self.xs[i] - self.xs[i - 1]))

    def deflection(self, u: float) -> float:
        import bisect

        if u <= 0.0:
            return 0.0
        x = -u
        xs, fs = self.xs, self.fs
        if x < xs[0]:
            raise ValueError(f"travel {u} m is past the swept range")
        i = min(max(bisect.bisect_left(xs, x), 1), len(xs) - 1)
        t = (x - xs[i - 1]) / (xs[i] - xs[i - 1])
        return -(fs[i - 1] + t * (fs[i] - fs[i - 1])) / self.k


def cantilever_run(cfg: CantileverSettings, params: str):
    """(travel, deflection, pressure, curve) per sample and the truth of a
    Fig. 4 run: travel z (m from the start, towards the cantilever),
    deflection with noise, suction, and the cycle number of an approach
    sample (0 while resting or retracting)."""
    import random

    curves = {p: SeriesCurve(params, cfg.stiffness, p, cfg.max_force) for p in dict.fromkeys(cfg.pressures)}
    rng = random.Random(cfg.seed)
    dz = cfg.approach_speed / cfg.rate
    rest = max(1, int(round(cfg.rest_time * cfg.rate)))
    z, d, pr, cyc = [], [], [], []
    truth = {"stiffness": cfg.stiffness, "noise": cfg.noise, "cycles": []}
    n_cycles = len(cfg.pressures) * cfg.cycles_per_pressure
    for i in range(n_cycles):
        p = cfg.pressures[i // cfg.cycles_per_pressure]
        contact = cfg.contacts[i % len(cfg.contacts)]
        curve = curves[p]
        top = contact + curve.travel_at(cfg.max_force)
        steps = int(math.floor(top / dz))
        path = [0.0] * rest + [j * dz for j in range(1, steps + 1)] + [j * dz for j in range(steps - 1, 0, -1)]
        marks = [0] * rest + [i + 1] * steps + [0] * (steps - 1)
        for zz, m in zip(path, marks):
            z.append(zz)
            d.append(curve.deflection(zz - contact) + rng.gauss(0.0, cfg.noise))
            pr.append(p)
            cyc.append(m)
        truth["cycles"].append({"cycle": i + 1, "pressure": p, "contact_travel": contact, "turn_travel": top})
    for _ in range(rest):
        z.append(0.0)
        d.append(rng.gauss(0.0, cfg.noise))
        pr.append(cfg.pressures[-1])
        cyc.append(0)
    return z, d, pr, cyc, truth


def write_cantilever_csv(path: str, z, d, pr, cyc):
    """The approach samples as `bfp fit-stiffness` reads them."""
    with open(path, "w") as f:
        f.write("curve,pressure,piezo,deflection\n")
        for zz, dd, p, c in zip(z, d, pr, cyc):
            if c:
                f.write(f"{c},{p!r},{zz!r},{dd!r}\n")


# ------------------------------------------------------------------ the rig
@dataclass
class Published:
    """What went out, for tests to check the node's outputs against."""

    piezo: List[Tuple[int, float]] = field(default_factory=list)       # (stamp ns, position) of good samples
    garbage: List[Tuple[int, str]] = field(default_factory=list)       # (stamp ns, kind)
    pressure: List[Tuple[int, float]] = field(default_factory=list)    # (stamp ns, fluid_pressure)

    @property
    def piezo_total(self) -> int:
        return len(self.piezo) + sum(1 for _, k in self.garbage if k in PIEZO_GARBAGE)

    def summary(self) -> dict:
        stamps = sorted([s for s, _ in self.piezo] + [s for s, k in self.garbage if k in PIEZO_GARBAGE])
        return {
            "piezo": len(self.piezo),
            "piezo_garbage": sum(1 for _, k in self.garbage if k in PIEZO_GARBAGE),
            "piezo_total": self.piezo_total,
            "pressure": len(self.pressure),
            "pressure_garbage": sum(1 for _, k in self.garbage if k in PRESSURE_GARBAGE),
            "first_stamp_ns": stamps[0] if stamps else None,
            "last_stamp_ns": stamps[-1] if stamps else None,
        }


class FakeInstrument:
    """Publishers of a fake rig on an existing rclpy node.

    joint: the name of the piezo's JointState entry; extra_joints: further
    entries (name, position) put after it (before it with extra_first), the way a multi-axis stage
    reports (position of an extra joint: 1 m, which a node reading the wrong
    entry would make obvious).
    """

    def __init__(self, node, joint: str = "piezo", extra_joints: Sequence[str] = (),
                 extra_first: bool = False, depth: int = 1000, frame_id: str = "piezo",
                 pressure_frame_id: str = "pipette", clock: Callable[[], int] = wall_clock,
                 namespace: str = "", qos=None):
        from sensor_msgs.msg import FluidPressure, JointState

        self._JointState, self._FluidPressure = JointState, FluidPressure
        self.node = node
        self.joint = joint
        self.extra_joints = list(extra_joints)
        self.extra_first = extra_first
        self.frame_id = frame_id
        self.pressure_frame_id = pressure_frame_id
        self.clock = clock
        # namespace: where the topics go ("" = relative to the node's own).
        prefix = namespace.rstrip("/") + "/" if namespace else ""
        # qos: the publishers' QoS (default reliable, keep last `depth`; a
        # driver that follows REP 2003 publishes rclpy's qos_profile_sensor_data).
        qos = qos or reliable_qos(depth)
        self.piezo_pub = node.create_publisher(JointState, prefix + PIEZO_TOPIC, qos)
        self.pressure_pub = node.create_publisher(FluidPressure, prefix + PRESSURE_TOPIC, qos)
        self.published = Published()
        self.last_stream_seconds = 0.0  # wall time of the last stream()

    # -- matching
    def wait_for_subscribers(self, count: int = 1, timeout: float = 10.0, pressure: bool = True,
                             spin: Optional[Callable[[float], None]] = None) -> bool:
        """Wait until both publishers match `count` subscriptions (DDS
        matching, not only the graph). spin: how to let callbacks run while
        waiting, if nothing else spins the node."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            ok = self.piezo_pub.get_subscription_count() >= count
            if pressure:
                ok = ok and self.pressure_pub.get_subscription_count() >= count
            if ok:
                return True
            if spin:
                spin(0.02)
            else:
                time.sleep(0.02)
        return False

    # -- messages
    def position_msg(self, x: float, stamp_ns: int, extra: Sequence[Tuple[str, float]] = ()):
        m = self._JointState()
        m.header.stamp = to_stamp(stamp_ns)
        m.header.frame_id = self.frame_id
        names = [self.joint]
        positions = [float(x)]
        if self.extra_joints:
            extra_n = list(self.extra_joints)
            extra_x = [1.0 + i for i in range(len(extra_n))]
            if self.extra_first:
                names, positions = extra_n + names, extra_x + positions
            else:
                names, positions = names + extra_n, positions + extra_x
        for name, value in extra:
            names.append(name)
            positions.append(float(value))
        m.name = names
        m.position = positions
        m.velocity = []
        m.effort = []
        return m

    def garbage_msg(self, kind: str, stamp_ns: int):
        if kind in PRESSURE_GARBAGE:
            value = {"negative-pressure": -100.0, "zero-pressure": 0.0,
                     "nan-pressure": float("nan"), "inf-pressure": float("inf")}[kind]
            return self.pressure_msg(value, stamp_ns)
        m = self._JointState()
        m.header.stamp = to_stamp(stamp_ns)
        m.header.frame_id = self.frame_id
        if kind == "nan-position":
            m.name, m.position = [self.joint], [float("nan")]
        elif kind == "inf-position":
            m.name, m.position = [self.joint], [float("inf")]
        elif kind == "missing-joint":
            m.name, m.position = ["not_" + self.joint], [1.0e-7]
        elif kind == "empty":
            m.name, m.position = [], []
        elif kind == "no-positions":
            m.name, m.position = [self.joint], []
        else:
            raise ValueError(f"unknown garbage {kind!r} (one of {', '.join(GARBAGE)})")
        return m

    def pressure_msg(self, value: float, stamp_ns: int):
        m = self._FluidPressure()
        m.header.stamp = to_stamp(stamp_ns)
        m.header.frame_id = self.pressure_frame_id
        m.fluid_pressure = float(value)
        m.variance = 0.0
        return m

    # -- publishing
    def publish_position(self, x: float, stamp_ns: Optional[int] = None,
                         extra: Sequence[Tuple[str, float]] = ()) -> int:
        ns = self.clock() if stamp_ns is None else stamp_ns
        self.piezo_pub.publish(self.position_msg(x, ns, extra))
        self.published.piezo.append((ns, float(x)))
        return ns

    def _side_stamp(self) -> int:
        """Stamp for a pressure message: the synthetic clock's next tick
        without advancing it, so piezo stamps stay exactly start + i/rate."""
        peek = getattr(self.clock, "peek", None)
        return peek() if peek else self.clock()

    def publish_pressure(self, value: float, stamp_ns: Optional[int] = None) -> int:
        ns = self._side_stamp() if stamp_ns is None else stamp_ns
        self.pressure_pub.publish(self.pressure_msg(value, ns))
        self.published.pressure.append((ns, float(value)))
        return ns

    def publish_garbage(self, kind: str, stamp_ns: Optional[int] = None) -> int:
        if stamp_ns is not None:
            ns = stamp_ns
        elif kind in PRESSURE_GARBAGE:
            ns = self._side_stamp()
        else:
            ns = self.clock()
        msg = self.garbage_msg(kind, ns)
        (self.pressure_pub if kind in PRESSURE_GARBAGE else self.piezo_pub).publish(msg)
        self.published.garbage.append((ns, kind))
        return ns

    def stream(self, positions: Iterable[float], rate: float,
               garbage: Sequence[str] = (), garbage_every: int = 0,
               pressure_at: Optional[Callable[[int], Optional[float]]] = None,
               stop: Optional[Callable[[], bool]] = None,
               max_burst: int = 50,
               extra_at: Optional[Callable[[int], Sequence[Tuple[str, float]]]] = None) -> List[int]:
        """Publish the positions paced at `rate` Hz on an absolute schedule
        (a late sample goes at once; a schedule more than max(max_burst
        samples, 0.1 s) behind is re-anchored, and the rate falls short:
        see last_stream_seconds). Every garbage_every-th sample is replaced
        by the next garbage kind.
        pressure_at(i) may return a pressure to publish before sample i;
        extra_at(i) further (name, position) joints of sample i.
        Returns the stamps of the piezo messages, in order."""
        stamps = []
        period = 1.0 / rate
        t0 = t_start = time.perf_counter()
        g = 0
        for i, x in enumerate(positions):
            if stop is not None and stop():
                break
            due = t0 + i * period
            now = time.perf_counter()
            if due - now > 0.0005:
                # Sleep only when 0.5 ms ahead: no busy wait (at 10 kHz it
                # would eat a core) and no sleep per sample (a sleep costs
                # more than 100 us); the average rate stays exact.
                time.sleep(due - now)
            elif now - due > max(max_burst, 0.1 * rate) * period:
                t0 = now - i * period  # fell too far behind: re-anchor, no endless burst
            if pressure_at is not None:
                p = pressure_at(i)
                if p is not None:
                    if isinstance(p, str):
                        self.publish_garbage(p)
                    else:
                        self.publish_pressure(p)
            if garbage and garbage_every and (i + 1) % garbage_every == 0:
                kind = garbage[g % len(garbage)]
                g += 1
                if kind in PRESSURE_GARBAGE:
                    self.publish_garbage(kind)
                    stamps.append(self.publish_position(x, extra=extra_at(i) if extra_at else ()))
                else:
                    stamps.append(self.publish_garbage(kind))
            else:
                stamps.append(self.publish_position(x, extra=extra_at(i) if extra_at else ()))
        self.last_stream_seconds = time.perf_counter() - t_start
        return stamps


# ------------------------------------------------------------------ CLI
def parse_args(argv=None):
    p = argparse.ArgumentParser(
        prog="fake_instrument.py",
        description="A fake force-probe rig: publishes piezo/position (JointState) and "
                    "pipette/pressure (FluidPressure) the way a lab's drivers do, with "
                    "optional garbage. Topics are relative to --namespace.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    p.add_argument("--namespace", default="/", help="namespace of the rig's node (and topics)")
    p.add_argument("--node-name", default="fake_instrument", help="name of the rig's ROS node")
    p.add_argument("--domain", type=int, default=None, help="ROS domain id (default: ROS_DOMAIN_ID)")
    p.add_argument("--wave", choices=WAVES, default="triangle", help="piezo waveform")
    p.add_argument("--rate", type=float, default=100.0, help="piezo samples per second")
    p.add_argument("--duration", type=float, default=10.0, help="seconds of piezo samples")
    p.add_argument("--count", type=int, default=None, help="number of piezo samples (overrides --duration)")
    p.add_argument("--amplitude", type=float, default=1.0e-7, help="waveform amplitude (m)")
    p.add_argument("--offset", type=float, default=0.0, help="waveform offset (m)")
    p.add_argument("--period", type=float, default=2.0, help="waveform period, or dwell per step (s)")
    p.add_argument("--levels", default=None, help="comma-separated step levels for --wave steps (m)")
    p.add_argument("--joint", default="piezo", help="JointState entry of the piezo")
    p.add_argument("--extra-joints", default="", help="comma-separated further JointState entries")
    p.add_argument("--extra-first", action="store_true", help="put the extra joints before the piezo")
    p.add_argument("--pressure-steps", default="245.16625",
                   help="comma-separated suction pressures (Pa), cycled; empty = publish no pressure")
    p.add_argument("--pressure-dwell", type=float, default=5.0, help="seconds per pressure step")
    p.add_argument("--pressure-rate", type=float, default=10.0, help="pressure messages per second")
    p.add_argument("--pressure-offset", type=float, default=0.0,
                   help="added to every pressure (an absolute sensor: e.g. 101325)")
    p.add_argument("--garbage", default="",
                   help=f"comma-separated garbage kinds mixed in: {', '.join(GARBAGE)}")
    p.add_argument("--garbage-every", type=int, default=0,
                   help="replace every N-th piezo sample (or pressure message) with garbage")
    p.add_argument("--stamp", choices=("wall", "synthetic"), default="wall",
                   help="header stamps: wall clock, or start + i/rate exactly")
    p.add_argument("--stamp-start", type=float, default=1.7e9,
                   help="first synthetic stamp (s since the epoch)")
    p.add_argument("--wait-subscribers", type=int, default=0,
                   help="wait until this many subscribers match both topics before publishing")
    p.add_argument("--wait-timeout", type=float, default=20.0, help="seconds to wait for them")
    p.add_argument("--linger", type=float, default=1.0,
                   help="seconds to keep the publishers up after the last sample (reliable repair)")
    p.add_argument("--log", default=None, help="write a JSON line per published message to this file")
    b = p.add_argument_group("BFP cycle mode (--wave bfp; SI units; lists are cycled)")
    b.add_argument("--cycles", type=int, default=36, help="touch-hold-retract cycles")
    b.add_argument("--bond-probability", type=float, default=0.6, help="chance of a bond per cycle")
    b.add_argument("--loading-rates", default="1e-10,3e-10,1e-9", help="retraction loading rates (N/s)")
    b.add_argument("--clamp-forces", default="0", help="clamp forces (N); 0 = a ramp to rupture")
    b.add_argument("--compressive-force", type=float, default=20e-12, help="impingement force (N, > 0)")
    b.add_argument("--contact-times", default="0.2", help="hold times in contact (s)")
    b.add_argument("--approach-rate", type=float, default=2000e-12, help="loading rate into compression (N/s)")
    b.add_argument("--baseline-time", type=float, default=0.3, help="s at f = 0 between cycles")
    b.add_argument("--bell", default="0.5,5e-12", help="Bell slip bond k0 (1/s), f_b (N)")
    b.add_argument("--rupture-force", default=None, help="MEAN,SD (N): normal ramp ruptures instead of Bell")
    b.add_argument("--min-rupture-force", type=float, default=0.0, help="ruptures below it are drawn again (N)")
    b.add_argument("--lifetime-range", default="0,inf", help="MIN,MAX clamp lifetimes kept (s)")
    b.add_argument("--tracking-noise", type=float, default=1e-9, help="Gaussian noise on the position (m)")
    b.add_argument("--seed", type=int, default=1, help="random seed of the schedule (noise: seed + 1)")
    b.add_argument("--params", default=None, help="the node's params file (default: launch_config/bfp_pull.yaml)")
    b.add_argument("--speed", type=float, default=1.0,
                   help="publish this many times faster than --rate (the stamps stay 1 / rate apart)")
    b.add_argument("--truth", default=None, help="write the truth of every cycle (JSON) to this file")
    c = p.add_argument_group("cantilever mode (--wave cantilever; SI units; --pressure-steps are the suctions, "
                             "--rate the sample rate, --speed and --params as for bfp)")
    c.add_argument("--stiffness", type=float, default=7.1e-3, help="the cantilever's k at the contact (N/m)")
    c.add_argument("--cycles-per-pressure", type=int, default=3, help="approach/retract cycles at each suction")
    c.add_argument("--contacts", default="0.3e-6,0.32e-6,0.29e-6",
                   help="piezo travel from the start to the touch (m), cycled")
    c.add_argument("--max-force", type=float, default=250e-12, help="push force where an approach turns (N)")
    c.add_argument("--approach-speed", type=float, default=2e-6, help="piezo speed (m/s)")
    c.add_argument("--rest-time", type=float, default=0.3, help="s at the start before each approach")
    c.add_argument("--deflection-noise", type=float, default=0.3e-9, help="Gaussian deflection noise (m)")
    c.add_argument("--deflection-joint", default="deflection", help="JointState entry of the deflection")
    c.add_argument("--csv", default=None, help="write the approach samples as CSV for bfp fit-stiffness")
    c.add_argument("--no-publish", action="store_true", help="write --csv/--truth only, no ROS")
    p.add_argument("--quiet", action="store_true", help="print only the JSON summary")
    args = p.parse_args(argv)
    args.garbage = [g for g in args.garbage.split(",") if g]
    for g in args.garbage:
        if g not in GARBAGE:
            p.error(f"unknown garbage kind {g!r}; choose from {', '.join(GARBAGE)}")
    if args.rate <= 0:
        p.error("--rate must be > 0")
    try:
        args.pressure_steps = [float(v) for v in args.pressure_steps.split(",") if v.strip()]
        args.levels = [float(v) for v in args.levels.split(",")] if args.levels else None
    except ValueError as e:
        p.error(str(e))
    args.extra_joints = [j for j in args.extra_joints.split(",") if j]
    try:
        floats = lambda text: [float(v) for v in text.split(",") if v.strip()]  # noqa: E731
        args.loading_rates = floats(args.loading_rates)
        args.clamp_forces = floats(args.clamp_forces)
        args.contact_times = floats(args.contact_times)
        args.bell = tuple(floats(args.bell))
        args.lifetime_range = tuple(floats(args.lifetime_range))
        args.rupture_force = tuple(floats(args.rupture_force)) if args.rupture_force else None
    except ValueError as e:
        p.error(str(e))
    try:
        args.contacts = [float(v) for v in args.contacts.split(",") if v.strip()]
    except ValueError as e:
        p.error(str(e))
    if args.wave == "cantilever":
        if not (args.stiffness > 0 and args.max_force > 0 and args.approach_speed > 0 and args.cycles_per_pressure > 0):
            p.error("--stiffness, --max-force, --approach-speed and --cycles-per-pressure must be > 0")
        if not args.pressure_steps or min(args.pressure_steps) <= 0:
            p.error("--pressure-steps must list suctions > 0")
        if not args.contacts or min(args.contacts) <= 0:
            p.error("--contacts must list travels > 0")
    if args.wave == "bfp":
        if not args.loading_rates or any(r <= 0 for r in args.loading_rates):
            p.error("--loading-rates must be > 0")
        if len(args.bell) != 2 or min(args.bell) <= 0:
            p.error("--bell takes k0,f_b, both > 0")
        if len(args.lifetime_range) != 2 or args.rupture_force is not None and len(args.rupture_force) != 2:
            p.error("--lifetime-range and --rupture-force take two numbers")
        if not 0.0 <= args.bond_probability <= 1.0:
            p.error("--bond-probability must be within 0..1")
        if args.compressive_force <= 0 or args.speed <= 0:
            p.error("--compressive-force and --speed must be > 0")
    return args


def bfp_run(args):
    """The BFP mode's positions and truth (stamps start at --stamp-start)."""
    import os

    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    cfg = BfpSettings(
        cycles=args.cycles, rate=args.rate, bond_probability=args.bond_probability,
        loading_rates=args.loading_rates, clamp_forces=args.clamp_forces or (0.0,),
        compressive_force=args.compressive_force, contact_times=args.contact_times or (0.2,),
        approach_rate=args.approach_rate, baseline_time=args.baseline_time, bell=args.bell,
        rupture_force=args.rupture_force, min_rupture_force=args.min_rupture_force,
        lifetime_range=args.lifetime_range, seed=args.seed)
    params = args.params or os.path.join(root, "launch_config", "bfp_pull.yaml")
    pressure = args.pressure_steps[0] if args.pressure_steps else None
    positions, truths, _forces, _stamps = bfp_positions(cfg, params, args.tracking_noise,
                                                        pressure=pressure, start_s=args.stamp_start)
    return positions, truths


def cantilever_main(args) -> dict:
    """The cantilever mode's samples: positions as the scene's piezo reports
    them, deflections, suctions; --csv and --truth written."""
    import os

    import yaml

    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    params = args.params or os.path.join(root, "launch_config", "push_cantilever.yaml")
    cfg = CantileverSettings(
        stiffness=args.stiffness, pressures=args.pressure_steps, cycles_per_pressure=args.cycles_per_pressure,
        contacts=args.contacts, max_force=args.max_force, approach_speed=args.approach_speed,
        rest_time=args.rest_time, rate=args.rate, noise=args.deflection_noise, seed=args.seed)
    z, d, pr, cyc, truth = cantilever_run(cfg, params)
    rp = list(yaml.safe_load(open(params)).values())[0]["ros__parameters"]
    zero, sign = float(rp.get("piezo_zero", 0.0)), float(rp.get("piezo_sign", 1.0))
    # The node's displacement sign x (position - zero) is -travel (a push).
    positions = [zero - sign * zz for zz in z]
    # Where bfp fit-stiffness puts each contact: its piezo axis is
    # -piezo_sign x position, growing towards the cantilever.
    for c in truth["cycles"]:
        c["piezo_contact"] = -sign * (zero - sign * c["contact_travel"])
    truth["deflection_joint"] = args.deflection_joint
    if args.csv:
        write_cantilever_csv(args.csv, z, d, pr, cyc)
    if args.truth:
        with open(args.truth, "w") as f:
            json.dump(truth, f, indent=1)
    return {"positions": positions, "deflection": d, "pressure": pr, "truth": truth}


def main(argv=None) -> int:
    args = parse_args(argv)
    cantilever = None
    if args.wave == "cantilever":
        try:
            cantilever = cantilever_main(args)
        except (RuntimeError, OSError, ValueError) as e:
            print(f"fake_instrument: {e}", file=sys.stderr)
            return 2
        if args.no_publish:
            print(json.dumps({"samples": len(cantilever["positions"]),
                              "cycles": len(cantilever["truth"]["cycles"])}), flush=True)
            return 0
        args.stamp = "synthetic"
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    stop = {"now": False}

    def on_signal(signum, _frame):
        stop["now"] = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)

    from rclpy.signals import SignalHandlerOptions

    truths = None
    if args.wave == "bfp":
        try:
            bfp_positions_list, truths = bfp_run(args)
        except (RuntimeError, OSError) as e:
            print(f"fake_instrument: {e}", file=sys.stderr)
            return 2
        args.stamp = "synthetic"  # the truth is in stamps
        if args.truth:
            with open(args.truth, "w") as f:
                json.dump([bfp_truth_record(c) for c in truths], f, indent=1)
    rclpy.init(domain_id=args.domain, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(args.node_name, namespace=args.namespace)
    clock = SyntheticClock(int(args.stamp_start * 1e9), args.rate) if args.stamp == "synthetic" else wall_clock
    inst = FakeInstrument(node, joint=args.joint, extra_joints=args.extra_joints,
                          extra_first=args.extra_first, clock=clock)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    say = (lambda *_: None) if args.quiet else (lambda *a: print(*a, file=sys.stderr, flush=True))

    rc = 0
    if args.wait_subscribers > 0:
        if not inst.wait_for_subscribers(args.wait_subscribers, args.wait_timeout,
                                         pressure=bool(args.pressure_steps),
                                         spin=lambda t: executor.spin_once(timeout_sec=t)):
            say(f"fake_instrument: no {args.wait_subscribers} subscriber(s) within {args.wait_timeout} s")
            rc = 3

    if truths is not None:
        positions = bfp_positions_list
        n = len(positions)
    elif cantilever is not None:
        positions = cantilever["positions"]
        n = len(positions)
    else:
        n = args.count if args.count is not None else int(round(args.rate * args.duration))
        positions = waveform(args.wave, args.rate, n / args.rate, args.amplitude, args.offset,
                             args.period, args.levels)
    # Pressure: one message before the first sample, then pressure_rate per s.
    every = max(1, int(round(args.rate / args.pressure_rate))) if args.pressure_steps else 0
    p_garbage = [g for g in args.garbage if g in PRESSURE_GARBAGE]
    j_garbage = [g for g in args.garbage if g in PIEZO_GARBAGE]
    p_count = {"n": 0}

    def pressure_at(i):
        if cantilever is not None:
            # Every `every` samples, and at once where the suction steps.
            pr = cantilever["pressure"]
            if i % every == 0 or (i > 0 and pr[i] != pr[i - 1]):
                return pr[i] + args.pressure_offset
            return None
        if not every or i % every:
            return None
        k = p_count["n"]
        p_count["n"] += 1
        if p_garbage and args.garbage_every and (k + 1) % args.garbage_every == 0:
            return p_garbage[(k // args.garbage_every) % len(p_garbage)]
        step = int((i / args.rate) // args.pressure_dwell) % len(args.pressure_steps)
        return args.pressure_steps[step] + args.pressure_offset

    if rc == 0:
        say(f"fake_instrument: {n} samples of {args.wave} at {args.rate:g} Hz on "
            f"{node.get_namespace().rstrip('/')}/{PIEZO_TOPIC}")
        extra_at = None
        if cantilever is not None:
            defl = cantilever["deflection"]
            extra_at = lambda i: ((args.deflection_joint, defl[i]),)  # noqa: E731
        inst.stream(positions, args.rate * args.speed, garbage=j_garbage, garbage_every=args.garbage_every,
                    pressure_at=pressure_at, stop=lambda: stop["now"], extra_at=extra_at)
        deadline = time.monotonic() + args.linger
        while time.monotonic() < deadline and not stop["now"]:
            executor.spin_once(timeout_sec=0.05)

    if args.log:
        with open(args.log, "w") as f:
            for ns, x in inst.published.piezo:
                f.write(json.dumps({"topic": PIEZO_TOPIC, "stamp_ns": ns, "position": x}) + "\n")
            for ns, v in inst.published.pressure:
                f.write(json.dumps({"topic": PRESSURE_TOPIC, "stamp_ns": ns, "pressure": v}) + "\n")
            for ns, k in inst.published.garbage:
                topic = PRESSURE_TOPIC if k in PRESSURE_GARBAGE else PIEZO_TOPIC
                f.write(json.dumps({"topic": topic, "stamp_ns": ns, "garbage": k}) + "\n")
    summary = inst.published.summary()
    summary["interrupted"] = stop["now"]
    summary["stream_seconds"] = round(inst.last_stream_seconds, 6)
    if truths is not None:
        summary["cycles"] = len(truths)
        summary["bonds"] = sum(1 for c in truths if c.bond)
    print(json.dumps(summary), flush=True)
    executor.shutdown()
    node.destroy_node()
    rclpy.shutdown()
    return rc


if __name__ == "__main__":
    sys.exit(main())
