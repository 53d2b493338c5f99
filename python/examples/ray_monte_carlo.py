"""A Monte Carlo study fanned out with Ray: one ``ray.remote`` task per point
(jammer power × device drop × design), each an ``irs_uav.solve`` with its GIL released,
then the mean and the 5th–95th percentiles of the EE per jammer power and design.

    pip install ./python ray
    python python/examples/ray_monte_carlo.py            # a local Ray instance, 2 CPUs
    python python/examples/ray_monte_carlo.py --address auto   # an existing cluster

The drops are drawn here with NumPy (uniform in a disc, seeded), so the study is
reproducible from ``--seed`` whatever the cluster.
"""

from __future__ import annotations

import argparse
from typing import Any, Dict, List, Optional, Sequence

import numpy as np
import ray

import irs_uav


def drops(count: int, seed: int, center=(200.0, 100.0), radius_m: float = 30.0) -> np.ndarray:
    """``count`` placements of the preset's five devices, uniform in the disc (z = 0)."""
    rng = np.random.default_rng(seed)
    r = radius_m * np.sqrt(rng.uniform(size=(count, 5)))
    a = rng.uniform(0, 2 * np.pi, size=(count, 5))
    return np.stack(
        [center[0] + r * np.cos(a), center[1] + r * np.sin(a), np.zeros_like(r)], axis=-1
    )


def points(
    powers: Sequence[float], placements: np.ndarray, designs: Sequence[str]
) -> List[Dict[str, Any]]:
    """Every (jammer power, drop, design) of the study."""
    return [
        {"jammer_power_dbm": p, "drop": d, "design": design, "devices": placements[d].tolist()}
        for p in powers
        for d in range(len(placements))
        for design in designs
    ]


def solve_point(point: Dict[str, Any], base: Dict[str, Any], max_iterations: int) -> float:
    """The EE of one point, in bit/J (what each Ray task runs)."""
    result = irs_uav.solve(
        base,
        no_irs=point["design"] == "no-irs",
        max_iterations=max_iterations,
        jammer_power_dbm=point["jammer_power_dbm"],
        device_positions=point["devices"],
    )
    return result["metrics"]["energy_efficiency_bits_per_j"]


solve_remote = ray.remote(solve_point)


def run(
    powers: Sequence[float] = (20, 25, 30),
    count: int = 10,
    seed: int = 1,
    designs: Sequence[str] = ("irs", "no-irs"),
    max_iterations: int = 60,
    base: Optional[Dict[str, Any]] = None,
) -> Dict[str, Any]:
    """Runs the study on the Ray instance ``ray.init`` connected to; returns the points,
    their EE and the statistics per (jammer power, design)."""
    base = base or irs_uav.preset("paper-a")
    pts = points(powers, drops(count, seed), designs)
    base_ref = ray.put(base)
    ee = ray.get([solve_remote.remote(p, base_ref, max_iterations) for p in pts])
    stats = {}
    for p in powers:
        for design in designs:
            v = np.array(
                [e for q, e in zip(pts, ee) if q["jammer_power_dbm"] == p and q["design"] == design]
            )
            stats[(p, design)] = {
                "mean": float(v.mean()),
                "p5": float(np.percentile(v, 5)),
                "p95": float(np.percentile(v, 95)),
            }
    return {"points": pts, "ee": ee, "stats": stats}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--address", help="an existing Ray cluster (default: a local one)")
    parser.add_argument("--num-cpus", type=int, default=2, help="CPUs of a local instance")
    parser.add_argument("--drops", type=int, default=10)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    if args.address:
        ray.init(address=args.address)
    else:
        ray.init(num_cpus=args.num_cpus)
    out = run(count=args.drops, seed=args.seed)
    print("jammer power (dBm)  design   EE mean   p5      p95  (kbit/J)")
    for (p, design), s in out["stats"].items():
        print(f"{p:>18}  {design:<7} {s['mean'] / 1e3:8.3f} {s['p5'] / 1e3:7.3f} {s['p95'] / 1e3:7.3f}")
    ray.shutdown()


if __name__ == "__main__":
    main()
