"""The Ray example on a local Ray instance: its fanned-out results equal serial solves."""

import importlib.util
import os
from pathlib import Path

import numpy as np
import pytest

# Skipped where ray is not installed, except where IRS_UAV_REQUIRE_RAY=1 (CI) makes a
# missing ray a failure.
if os.environ.get("IRS_UAV_REQUIRE_RAY") == "1":
    import ray
else:
    ray = pytest.importorskip("ray", reason="ray is not installed (pip install ray)")

import irs_uav  # noqa: E402

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "ray_monte_carlo.py"


def load_example():
    spec = importlib.util.spec_from_file_location("ray_monte_carlo", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def test_ray_fan_out_equals_serial_solves(local_ray):
    ex = load_example()
    base = irs_uav.preset("paper-a")
    base["slot_s"] = 2
    out = ex.run(powers=(20, 30), count=3, seed=5, max_iterations=3, base=base)
    assert len(out["ee"]) == 2 * 3 * 2
    serial = [ex.solve_point(p, base, 3) for p in out["points"]]
    assert out["ee"] == serial
    # The drops lie in their disc and come from the seed.
    placed = ex.drops(3, 5)
    assert np.all(np.hypot(placed[..., 0] - 200, placed[..., 1] - 100) <= 30)
    np.testing.assert_array_equal(placed, ex.drops(3, 5))
    s = out["stats"][(20, "irs")]
    v = [e for p, e in zip(out["points"], out["ee"]) if p["jammer_power_dbm"] == 20 and p["design"] == "irs"]
    assert s["mean"] == pytest.approx(np.mean(v))
    assert s["p5"] <= s["mean"] <= s["p95"]
    assert out["stats"][(20, "irs")]["mean"] > out["stats"][(20, "no-irs")]["mean"]
