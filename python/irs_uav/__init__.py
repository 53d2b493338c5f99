"""irs_uav: the irs-uav solver (energy-efficient IRS-assisted UAV data collection under
jamming) from Python.

    >>> import irs_uav
    >>> result = irs_uav.solve("paper-a", jammer_power_dbm=25)
    >>> result["metrics"]["energy_efficiency_bits_per_j"]      # bit/J
    >>> result["trajectory"].shape                              # (N + 1, 3), metres

Scenarios are dicts with the keys of the scenario TOML (``irs-uav scenario --fields``);
``preset(name)`` gives one to edit. Every solve runs in Rust with the GIL released, so
threads (or Ray, Dask, ...) can run several at once.
"""

from __future__ import annotations

import json
import os
from typing import Any, Dict, Mapping, Optional, Sequence, Union

import numpy as np

from . import _native

__all__ = ["preset", "scenario", "solve", "evaluate", "sweep", "merge", "PRESETS"]
__version__: str = _native.__version__

#: The built-in scenarios.
PRESETS = ("paper-a", "paper-b")

ScenarioSpec = Union[str, "os.PathLike[str]", Mapping[str, Any]]


def _jsonable(value: Any) -> Any:
    """NumPy arrays and scalars as plain lists and numbers."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Mapping):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    return value


def _source(spec: ScenarioSpec) -> tuple[str, str]:
    """The (kind, text) the native side reads a scenario from."""
    if isinstance(spec, Mapping):
        return "json", json.dumps(_jsonable(spec))
    # A preset name or a TOML path: the native side resolves it as the CLI does.
    return "spec", os.fspath(spec)


def preset(name: str) -> Dict[str, Any]:
    """The preset scenario ``name`` (``paper-a``: remote jammer, ``paper-b``: local
    jammer) as a dict."""
    return json.loads(_native.preset(name))


def _resolve(spec: ScenarioSpec, overrides: Mapping[str, Any]) -> Dict[str, Any]:
    kind, text = _source(spec)
    return json.loads(
        _native.resolve_scenario(kind, text, json.dumps(_jsonable(dict(overrides))))
    )


def scenario(spec: ScenarioSpec, **overrides: Any) -> Dict[str, Any]:
    """The scenario ``spec`` (a preset name, a TOML path or a dict) with ``overrides``
    (scenario keys; dotted keys such as ``"propulsion.air_density"`` through ``**{...}``),
    validated, as a dict."""
    return _resolve(spec, overrides)


def _result(raw: Dict[str, Any]) -> Dict[str, Any]:
    meta = json.loads(raw.pop("meta"))
    raw.update(meta)
    return raw


def solve(
    scenario: ScenarioSpec,
    backend: Optional[str] = None,
    *,
    no_irs: bool = False,
    baseline: Optional[str] = None,
    seed: Optional[int] = None,
    max_iterations: Optional[int] = None,
    tolerance: Optional[float] = None,
    phase_method: Optional[str] = None,
    settings: Optional[Mapping[str, Any]] = None,
    **overrides: Any,
) -> Dict[str, Any]:
    """Optimizes the trajectory, IRS phases, powers and schedule of a scenario.

    ``scenario`` is a dict, a preset name or a TOML path; ``overrides`` set scenario
    keys (``jammer_power_dbm=35``). ``backend`` is ``cpu`` (the default), ``gpu`` or ``auto``;
    ``baseline`` is ``None``, ``"straight"`` or ``"random-phases"`` (seeded by ``seed``);
    ``no_irs`` solves without the IRS. ``phase_method`` is ``"auto"`` (the default:
    plain MM steps while a slot converges, the family search on its slow tail), ``"plain"``
    (the paper's MM step), ``"adaptive"`` or ``"family"`` (Gauss–Newton over the stationary
    family, tens of iterations at any M); every method runs on both backends.
    ``settings`` sets any other solve setting, as a study's ``[solve]`` table does
    (``{"phase": {"max_iterations": 100}, "check_memory": False}``). A setting left out
    (``None``) takes the library's default, the one its ``SolveOptions`` holds.

    Returns a dict: ``trajectory`` (N+1, 3), ``schedule`` (N,), ``power_w`` (K, N),
    ``irs_phases_rad`` (N, M) and ``history_ee`` as NumPy arrays; ``metrics``
    (``energy_efficiency_bits_per_j``, ``throughput_bits``, ``energy_j``), ``status``,
    ``iterations``, ``flight_length_m``, ``wall_time_s``, ``backend``, ``baseline`` and
    the solved ``scenario``.
    """
    resolved = _resolve(scenario, overrides)
    if no_irs:
        resolved["irs_elements_x"] = 0
        resolved["irs_elements_z"] = 0
    given: Dict[str, Any] = dict(settings or {})
    if max_iterations is not None:
        given["max_iterations"] = int(max_iterations)
    if tolerance is not None:
        given["tolerance"] = float(tolerance)
    if phase_method is not None:
        given["phase"] = {**given.get("phase", {}), "method": phase_method}
    raw = _native.solve(
        json.dumps(resolved),
        backend,
        baseline or "none",
        None if seed is None else int(seed),
        json.dumps(_jsonable(given)),
    )
    return _result(raw)


def evaluate(
    design: Union[Mapping[str, Any], str, "os.PathLike[str]"],
    scenario: Optional[ScenarioSpec] = None,
    **overrides: Any,
) -> Dict[str, Any]:
    """Recomputes a design's metrics exactly, without optimizing.

    ``design`` is a result of :func:`solve` (or any dict with ``scenario``,
    ``trajectory``, ``schedule``, ``power_w`` and ``irs_phases_rad``) or the path of a
    ``solution.json``. It is scored under ``scenario`` (default: the design's own
    scenario) with ``overrides``. Returns the same dict as :func:`solve`.
    """
    scenario_json = None
    if scenario is not None:
        scenario_json = json.dumps(_resolve(scenario, {}))
    if isinstance(design, Mapping):
        keys = ("scenario", "trajectory", "schedule", "power_w", "irs_phases_rad")
        payload = {k: _jsonable(design[k]) for k in keys}
        if "baseline" in design:
            payload["baseline"] = design["baseline"]
        raw = _native.evaluate(
            json.dumps(payload), False, scenario_json, json.dumps(_jsonable(overrides))
        )
    else:
        raw = _native.evaluate(
            os.fspath(design), True, scenario_json, json.dumps(_jsonable(overrides))
        )
    return _result(raw)


_NUMERIC = (
    "energy_efficiency_bits_per_j",
    "throughput_bits",
    "energy_j",
    "flight_length_m",
)


def sweep(
    study: Union[Mapping[str, Any], str, "os.PathLike[str]"],
    out: Union[str, "os.PathLike[str]"],
    *,
    shard: Optional[str] = None,
    resume: bool = False,
    backend: Optional[str] = None,
) -> Dict[str, Any]:
    """Runs a study (a study TOML path, or the same as a dict) as ``irs-uav sweep`` does,
    writing its files into ``out``; ``shard="i/n"`` runs share i of n.

    Returns a dict: ``columns`` (one NumPy array per column of ``sweep.csv``: ``point``,
    every swept key, ``design``, ``drop`` (-1 without drops), ``status``, the metrics with
    NaN where a solve failed, ``iterations``, ``exact_ee_bits_per_j`` (the design's EE in
    the exact IRS model) and ``error``), ``keys``, ``designs``,
    ``drops`` (drops × K × 3 positions: every drop of a whole study, a shard's own drops
    with ``shard``), ``drop_indices`` (their indices), ``study_hash``, ``failed`` and ``results`` (the
    raw ``results.json``).
    """
    if isinstance(study, Mapping):
        raw = _native.sweep(
            json.dumps(_jsonable(study)), False, os.fspath(out), shard, resume, backend
        )
    else:
        raw = _native.sweep(os.fspath(study), True, os.fspath(out), shard, resume, backend)
    return _tidy(json.loads(raw))


def merge(
    dirs: Sequence[Union[str, "os.PathLike[str]"]], out: Union[str, "os.PathLike[str]"]
) -> Dict[str, Any]:
    """Merges the shards of one study found in ``dirs`` into ``out``, as ``irs-uav merge``
    does (refusing shards of different studies, missing or duplicate solves); returns the
    same dict as :func:`sweep`."""
    raw = _native.merge([os.fspath(d) for d in dirs], os.fspath(out))
    return _tidy(json.loads(raw))


def _tidy(results: Dict[str, Any]) -> Dict[str, Any]:
    """A results.json as NumPy columns (see :func:`sweep`)."""
    rows = results["rows"]
    columns: Dict[str, np.ndarray] = {
        "point": np.array([r["point"] for r in rows], dtype=np.int64),
    }
    # Point p's value of key k: the grid's points are every combination of the keys'
    # values, the first key varying slowest.
    grid = results["grid"]
    for k, key in enumerate(results["keys"]):
        inner = 1
        for values in grid[k + 1 :]:
            inner *= len(values)
        columns[key] = np.array(
            [grid[k][(r["point"] // inner) % len(grid[k])] for r in rows]
        )
    columns["design"] = np.array([r["design"] for r in rows], dtype=object)
    columns["drop"] = np.array(
        [-1 if r["drop"] is None else r["drop"] for r in rows], dtype=np.int64
    )
    columns["status"] = np.array([r["status"] for r in rows], dtype=object)
    for name in _NUMERIC:
        columns[name] = np.array(
            [np.nan if r[name] is None else r[name] for r in rows], dtype=np.float64
        )
    columns["iterations"] = np.array(
        [-1 if r["iterations"] is None else r["iterations"] for r in rows], dtype=np.int64
    )
    exact = [r.get("exact_ee_bits_per_j") for r in rows]
    columns["exact_ee_bits_per_j"] = np.array(
        [np.nan if v is None else v for v in exact], dtype=np.float64
    )
    columns["error"] = np.array([r["error"] or "" for r in rows], dtype=object)
    return {
        "columns": columns,
        "keys": results["keys"],
        "designs": results["designs"],
        "drops": np.array([d["devices"] for d in results["drops"]], dtype=np.float64),
        "drop_indices": np.array([d["drop"] for d in results["drops"]], dtype=np.int64),
        "study_hash": results["study_hash"],
        "failed": sum(1 for r in rows if r["error"]),
        "results": results,
    }
