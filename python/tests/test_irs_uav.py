"""The Python package against the solver: solve, evaluate, sweep, the GIL released."""

import csv
import json
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import irs_uav

# Small and quick: N = 10 slots, a few iterations.
QUICK = dict(slot_s=2, max_iterations=4)


def test_preset_is_the_scenario_dict():
    a = irs_uav.preset("paper-a")
    b = irs_uav.preset("paper-b")
    assert a["jammer_position"] == [250.0, 50.0, 0.0]
    assert b["jammer_position"] == [210.0, 100.0, 0.0]
    assert len(a["device_positions"]) == 5
    with pytest.raises(ValueError, match="unknown scenario preset"):
        irs_uav.preset("paper-z")


def test_solve_returns_arrays_and_metrics():
    r = irs_uav.solve("paper-a", **QUICK)
    n, k, m = 10, 5, 150
    assert r["trajectory"].shape == (n + 1, 3)
    assert r["schedule"].shape == (n,) and r["schedule"].dtype == np.int64
    assert r["power_w"].shape == (k, n)
    assert r["irs_phases_rad"].shape == (n, m)
    assert set(r["metrics"]) == {"energy_efficiency_bits_per_j", "throughput_bits", "energy_j"}
    ee = r["metrics"]["energy_efficiency_bits_per_j"]
    assert ee == pytest.approx(r["metrics"]["throughput_bits"] / r["metrics"]["energy_j"])
    assert r["history_ee"][-1] == pytest.approx(ee)
    assert r["scenario"]["slot_s"] == 2
    # The ends are the scenario's, and every step respects the speed limit.
    np.testing.assert_allclose(r["trajectory"][0], [0, 0, 100])
    np.testing.assert_allclose(r["trajectory"][-1], [400, 200, 100])
    steps = np.linalg.norm(np.diff(r["trajectory"], axis=0), axis=1)
    assert steps.max() <= 60 * 2 * (1 + 1e-9)


def test_scenario_dict_path_and_overrides_agree(tmp_path):
    s = irs_uav.preset("paper-b")
    s["slot_s"] = 2
    toml = tmp_path / "b.toml"
    toml.write_text(
        "\n".join(
            f"{k} = {json.dumps(v)}" for k, v in s.items() if not isinstance(v, dict)
        )
        + "\n[propulsion]\n"
        + "\n".join(f"{k} = {v}" for k, v in s["propulsion"].items())
        + "\n"
    )
    by_dict = irs_uav.solve(s, max_iterations=3)
    by_path = irs_uav.solve(str(toml), max_iterations=3)
    by_name = irs_uav.solve(scenario="paper-b", slot_s=2, max_iterations=3)
    for r in (by_path, by_name):
        assert r["metrics"] == by_dict["metrics"]
    dotted = irs_uav.solve("paper-b", max_iterations=3, slot_s=2, **{"propulsion.air_density": 1.0})
    assert dotted["scenario"]["propulsion"]["air_density"] == 1.0
    assert dotted["metrics"] != by_dict["metrics"]


def test_irs_beats_no_irs_and_baselines_run():
    irs = irs_uav.solve("paper-b", **QUICK)
    no_irs = irs_uav.solve("paper-b", no_irs=True, **QUICK)
    straight = irs_uav.solve("paper-b", baseline="straight", **QUICK)
    assert no_irs["irs_phases_rad"].shape == (10, 0)
    ee = lambda r: r["metrics"]["energy_efficiency_bits_per_j"]  # noqa: E731
    assert ee(irs) > 2 * ee(no_irs)
    assert straight["baseline"] == "straight-line"


def test_bad_input_raises_value_error():
    with pytest.raises(ValueError, match="jammer_power_dbm"):
        irs_uav.solve("paper-a", jammer_power_dbm=500)
    with pytest.raises(ValueError, match="unknown scenario key"):
        irs_uav.solve("paper-a", jammer_powr_dbm=20)
    with pytest.raises(ValueError, match="backend"):
        irs_uav.solve("paper-a", backend="tpu")
    with pytest.raises(ValueError, match="a preset"):
        irs_uav.solve("no-such-file.toml")


def test_a_solve_too_large_for_the_memory_raises_memory_error():
    # M = 2^24, N = 256: 2^32 phase values, about 198.5 GiB by the solve's estimate, refused
    # before it starts (CI machines have far less; skipped where there is that much).
    try:
        with open("/proc/meminfo") as f:
            available_kib = next(
                int(line.split()[1]) for line in f if line.startswith("MemAvailable")
            )
    except (OSError, StopIteration):
        pytest.skip("cannot read the available memory")
    if available_kib * 1024 >= 199 * 2**30:
        pytest.skip("this machine has the memory to run it")
    with pytest.raises(MemoryError, match="198.5 GiB"):
        irs_uav.solve("paper-a", irs_elements_x=1 << 20, irs_elements_z=16, slot_s=0.078125)


def test_phase_methods_agree_at_the_papers_scale_and_differ_at_large_m():
    # At M = 150 every method converges to the same phases well inside the solve's 1e-4
    # EE tolerance (the CLI gives 5.7360 kbit/J for all four); the default is auto.
    default = irs_uav.solve("paper-a")["metrics"]["energy_efficiency_bits_per_j"]
    for method in ("auto", "plain", "adaptive", "family"):
        ours = irs_uav.solve("paper-a", phase_method=method)["metrics"]
        assert abs(ours["energy_efficiency_bits_per_j"] / default - 1) < 1e-4
    with pytest.raises(ValueError, match="phase_method"):
        irs_uav.solve("paper-a", phase_method="newton")
    # At M = 2 400 one alternating iteration tells them apart: plain MM's slow tail ends
    # lower (measured with the CLI: 73.02 against 73.53 kbit/J for the family search), and
    # the default, which hands that tail to the family search, ends with it.
    one = {"irs_elements_x": 240, "max_iterations": 1}
    plain = irs_uav.solve("paper-a", phase_method="plain", **one)["metrics"]
    for method in ("family", "auto"):
        ours = irs_uav.solve("paper-a", phase_method=method, **one)["metrics"]
        assert (
            ours["energy_efficiency_bits_per_j"]
            > plain["energy_efficiency_bits_per_j"] * 1.005
        ), method


def test_evaluate_rescores_a_solved_design():
    r = irs_uav.solve("paper-a", **QUICK)
    same = irs_uav.evaluate(r)
    assert same["status"] == "evaluated"
    assert same["metrics"]["energy_efficiency_bits_per_j"] == pytest.approx(
        r["metrics"]["energy_efficiency_bits_per_j"], rel=1e-12
    )
    louder = irs_uav.evaluate(r, jammer_power_dbm=35)
    other = irs_uav.evaluate(r, scenario="paper-a", slot_s=2, jammer_power_dbm=35)
    assert other["metrics"] == louder["metrics"]
    assert (
        louder["metrics"]["energy_efficiency_bits_per_j"]
        < r["metrics"]["energy_efficiency_bits_per_j"]
    )
    with pytest.raises(ValueError, match="design"):
        irs_uav.evaluate(r, irs_elements_x=10)  # M = 100, not the design's 150


def test_the_practical_phase_shift_model_beats_ideal_phases_rescored():
    # The law is a scenario key like any other: a solve under it beats the ideal design
    # scored under it, and re-scores to its own figures.
    ideal = irs_uav.solve("paper-a", **QUICK)
    law = dict(irs_amplitude="practical", irs_amplitude_min=0.2)
    r = irs_uav.solve("paper-a", **QUICK, **law)
    assert r["scenario"]["irs_amplitude"] == "practical"
    rescored = irs_uav.evaluate(ideal, **law)
    ee = r["metrics"]["energy_efficiency_bits_per_j"]
    assert ee > rescored["metrics"]["energy_efficiency_bits_per_j"]
    assert irs_uav.evaluate(r)["metrics"]["energy_efficiency_bits_per_j"] == pytest.approx(
        ee, rel=1e-12
    )
    with pytest.raises(ValueError, match="irs_amplitude_min"):
        irs_uav.solve("paper-a", **QUICK, irs_amplitude_min=0.2)


def test_an_active_irs_is_a_scenario_key_like_any_other():
    # The active record comes back as in solution.json: amplitudes within a_max, every
    # slot's output within the budget, the EE over both energies; evaluate refuses the design.
    r = irs_uav.solve("paper-b", irs_mode="active", irs_power_budget_dbm=10.0)
    active = r["active"]
    assert r["scenario"]["irs_mode"] == "active"
    assert r["scenario"]["irs_noise_dbm"] == -70.0
    a_max = 10 ** (r["scenario"]["irs_gain_max_db"] / 20)
    assert max(max(row) for row in active["irs_amplitudes"]) <= a_max * (1 + 1e-12)
    assert max(active["output_power_w"]) <= 1e-2 * (1 + 1e-9)
    energy = active["propulsion_energy_j"] + active["irs_energy_j"]
    assert r["metrics"]["energy_j"] == pytest.approx(energy, rel=1e-12)
    assert r["metrics"]["energy_efficiency_bits_per_j"] > active["passive_bits_per_j"]
    with pytest.raises(ValueError, match="irs_mode"):
        irs_uav.solve("paper-b", irs_noise_dbm=-70.0)
    with pytest.raises(ValueError, match="active"):
        irs_uav.evaluate(r)


def test_the_gil_is_released_during_a_solve():
    """A Python thread keeps counting while another thread solves."""
    done = threading.Event()
    out = {}

    def work():
        # Several solves, so that even a fast machine spends a measurable time in Rust.
        for _ in range(3):
            out["r"] = irs_uav.solve("paper-a", flight_time_s=40, max_iterations=6)
        done.set()

    t = threading.Thread(target=work)
    started = time.perf_counter()
    t.start()
    ticks = 0
    while not done.is_set():
        ticks += 1
        time.sleep(0.001)
    t.join()
    elapsed = time.perf_counter() - started
    assert out["r"]["metrics"]["energy_efficiency_bits_per_j"] > 0
    # With the GIL held during the solves, the loop would run about once per solve; with
    # it released, about once per millisecond (asked: a twentieth of that).
    assert ticks > 10 and ticks > 0.05 * elapsed / 0.001, (ticks, elapsed)


STUDY = """
scenario = "paper-a"
designs = ["irs", "no-irs"]
drops = 4
seed = 3
[set]
slot_s = 2
[grid]
jammer_power_dbm = [20, 30]
[region]
shape = "rectangle"
min = [180.0, 80.0]
max = [220.0, 120.0]
[solve]
max_iterations = 3
"""


def test_sweep_matches_its_csv_and_numpy_percentiles(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(STUDY)
    res = irs_uav.sweep(path, tmp_path / "out")
    cols = res["columns"]
    assert res["failed"] == 0
    assert len(cols["point"]) == 2 * 2 * 4
    assert list(cols["jammer_power_dbm"][:8]) == [20] * 8
    drops = res["drops"]
    assert drops.shape == (4, 5, 3)
    assert (drops[..., 0] >= 180).all() and (drops[..., 0] <= 220).all()
    with open(tmp_path / "out" / "sweep.csv") as f:
        rows = list(csv.DictReader(f))
    np.testing.assert_array_equal(
        [float(r["energy_efficiency_bits_per_j"]) for r in rows],
        cols["energy_efficiency_bits_per_j"],
    )
    with open(tmp_path / "out" / "summary.csv") as f:
        summary = list(csv.DictReader(f))
    for s in summary:
        sel = (cols["point"] == int(s["point"])) & (cols["design"] == s["design"])
        ee = cols["energy_efficiency_bits_per_j"][sel]
        assert float(s["ee_mean"]) == pytest.approx(ee.mean(), rel=1e-12)
        assert float(s["ee_p5"]) == pytest.approx(np.percentile(ee, 5), rel=1e-12)
        assert float(s["ee_p95"]) == pytest.approx(np.percentile(ee, 95), rel=1e-12)
    # The same study as a dict gives the same rows.
    import tomllib

    again = irs_uav.sweep(tomllib.loads(STUDY), tmp_path / "dict")
    np.testing.assert_array_equal(
        again["columns"]["energy_efficiency_bits_per_j"], cols["energy_efficiency_bits_per_j"]
    )
    assert again["study_hash"] == res["study_hash"]


def test_sweep_shards_cover_the_study(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(STUDY)
    whole = irs_uav.sweep(path, tmp_path / "whole")["columns"]
    parts = [irs_uav.sweep(path, tmp_path / f"s{i}", shard=f"{i}/3")["columns"] for i in (1, 2, 3)]
    assert sum(len(p["point"]) for p in parts) == len(whole["point"])
    ee = np.concatenate([p["energy_efficiency_bits_per_j"] for p in parts])
    np.testing.assert_array_equal(np.sort(ee), np.sort(whole["energy_efficiency_bits_per_j"]))
    with pytest.raises(ValueError, match="shard"):
        irs_uav.sweep(path, tmp_path / "bad", shard="0/3")
    merged = irs_uav.merge([tmp_path / f"s{i}" for i in (1, 2, 3)], tmp_path / "merged")
    assert (tmp_path / "merged" / "sweep.csv").read_text() == (
        tmp_path / "whole" / "sweep.csv"
    ).read_text()
    np.testing.assert_array_equal(
        merged["columns"]["energy_efficiency_bits_per_j"], whole["energy_efficiency_bits_per_j"]
    )
    with pytest.raises(ValueError, match="missing"):
        irs_uav.merge([tmp_path / "s1", tmp_path / "s2"], tmp_path / "m2")


def test_settings_are_refused_as_the_cli_refuses_them():
    # The library validates the solve options, so Python and the CLI refuse the same inputs
    # with the same message.
    with pytest.raises(ValueError, match="`baseline`"):
        irs_uav.solve("paper-a", no_irs=True, baseline="random-phases", **QUICK)
    with pytest.raises(ValueError, match="`tolerance`"):
        irs_uav.solve("paper-a", tolerance=-1.0, **QUICK)
    with pytest.raises(ValueError, match="`phase_method`"):
        irs_uav.solve("paper-a", phase_method="newton", **QUICK)
