"""Calibrated forces from pipette-aspirated membrane force probes (the
biomembrane force probe, BFP): the exact nonlinear model, its tiers,
recordings and bond kinetics, each answer the `bfp` CLI's own (the same
Rust code). SI units throughout (m, Pa, N, N/m, s)."""

from __future__ import annotations

import os
from typing import Any, Dict, List, Mapping, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

__version__: str

_Path = Union[str, "os.PathLike[str]"]
_Key = Union[float, int, str, bool]

class Scene:
    """A scene: the keys of a params file (`bfp --params`), SI units; without
    keys the paper's example cell (R0 3 um, Rp 1.25 um, Rc 0.75 um, Lp0 4 um,
    fixed contact, dp 245.16625 Pa). A bad key or value raises ValueError
    with the CLI's message naming the key. Immutable; threads may share it."""

    def __init__(self, **keys: _Key) -> None: ...
    @staticmethod
    def from_params_file(path: _Path, **keys: _Key) -> Scene:
        """The scene of a ROS 2 params file (its first entry, as `bfp --params
        FILE` reads it), with `keys` set over it."""
    @staticmethod
    def from_recording(path: _Path, **keys: _Key) -> Scene:
        """The scene a recording stored (what `bfp analyze` uses)."""
    def replace(self, **keys: _Key) -> Scene:
        """A new scene: this one with `keys` set."""
    def to_dict(self) -> Dict[str, _Key]:
        """Every key of the scene and its value."""
    def to_yaml(self, node: str = "bfp_force_node") -> str:
        """The scene as a ROS 2 params file."""
    def solve(
        self,
        force: Optional[float] = None,
        deflection: Optional[float] = None,
        tier: Optional[str] = "exact",
        pressure: Optional[float] = None,
    ) -> Dict[str, Any]:
        """`bfp solve --json`: the state for a force (N, exact) or a measured
        deflection (m) through `tier` ("linear", "table", "exact", "auto";
        None: the scene's), at `pressure` (Pa; None: the scene's)."""
    def monte_carlo(
        self,
        deflection: float,
        n: int,
        seed: int = 1,
        tier: Optional[str] = "exact",
        pressure: Optional[float] = None,
    ) -> Dict[str, Any]:
        """`bfp solve --deflection D --monte-carlo N --seed SEED --json`."""
    def stiffness(self, pressure: Optional[float] = None) -> Dict[str, Any]:
        """`bfp stiffness --json`: Eq. 29, Eq. 30, Evans et al. 1995, the
        reference state, the limits."""
    def curve(
        self,
        force_from: Optional[float] = None,
        force_to: Optional[float] = None,
        deflection_to: Optional[float] = None,
        points: int = 50,
        pressure: Optional[float] = None,
    ) -> List[Dict[str, Any]]:
        """`bfp curve --json`: exact states along a force sweep, a sweep of
        the measured deflection from 0, or the scene's default sweep."""
    def forces(
        self,
        deflections: npt.ArrayLike,
        tier: str = "auto",
        pressure: Optional[float] = None,
    ) -> Dict[str, np.ndarray]:
        """Forces for many measured deflections (m) at once, as the node
        answers piezo samples: arrays `force`, `deflection`,
        `contact_radius`, `stiffness`, `tension`, `curvature_radius`,
        `projection_length`, `error_bound` (relative), `force_error` (N),
        `force_uncertainty` (N), `valid` (bool), `status` and `tier` (str).
        A sample past a limit or not finite is NaN with `valid` False and
        its status; nothing raises for it. Releases the GIL."""

def analyze(
    path: _Path,
    tier: Optional[str] = None,
    events: bool = False,
    params: Optional[_Path] = None,
) -> Any:
    """`bfp analyze PATH --json`: the re-analysis's summary (a dict), or with
    `events` the contact events (a list of dicts)."""

def read_recording(path: _Path) -> Dict[str, Dict[str, Any]]:
    """A recording's topics as arrays: topic -> {"type": str, "log_time":
    int64 ns, field: numpy array, ...}."""

def kinetics(
    events: Union[Sequence[Mapping[str, Any]], Any],
    temperature: float = 298.15,
    bootstrap: int = 0,
    min_lifetime: Optional[float] = None,
) -> Dict[str, Any]:
    """`bfp kinetics --json` of events (a list of dicts or a pandas
    DataFrame with the columns of `bfp analyze --events`)."""

def fit_stiffness(
    inputs: Union[_Path, Sequence[_Path]],
    params: Optional[_Path] = None,
    sigmas: Optional[Mapping[str, float]] = None,
    beam_length: Optional[float] = None,
    contact_distance: Optional[float] = None,
    deflection_joint: Optional[str] = None,
    table_target: float = 1e-9,
) -> Dict[str, Any]:
    """`bfp fit-stiffness INPUT... --json`: the cantilever's stiffness from
    push curves (CSV or the node's MCAP recordings)."""
