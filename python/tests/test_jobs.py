"""Identification, digitizing and the report: the package returns what the command gives."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd

import haltere

ZW, ZPHI = -4.862, -17.1941

STRUCTURE = """
[data]
time = "t_s"
inputs = ["Phi"]
outputs = ["w"]
[band]
min_hz = 0.15
max_hz = 10.0
[windows]
seconds = [20.0, 14.0, 10.0, 7.0, 5.0]
[model]
states = ["w"]
inputs = ["Phi"]
A = [["Zw"]]
B = [["Z_Phi"]]
start = { Zw = -2.0, Z_Phi = -8.0 }
"""


def heave_record() -> pd.DataFrame:
    """5 s quiet, a 50 s log sweep 0.1-12 Hz, 5 s quiet at 100 Hz through
    w' = Zw w + Z_Phi Phi (exact zero-order-hold discretisation), w with noise of 0.02 m/s."""
    fs, f0, f1, T = 100.0, 0.1, 12.0, 50.0
    t = np.arange(int(60 * fs)) / fs
    ts = t - 5.0
    on = (ts >= 0) & (ts <= T)
    k = math.log(f1 / f0) / T
    phase = 2 * math.pi * f0 * (np.exp(k * ts) - 1) / k
    fade = np.clip(np.minimum(ts, T - ts) / 1.0, 0, 1)
    u = np.where(on, 0.1 * fade * np.sin(phase), 0.0)
    dt = 1 / fs
    ad = math.exp(ZW * dt)
    bd = (ad - 1) / ZW * ZPHI
    w = np.zeros_like(u)
    for i in range(1, len(u)):
        w[i] = ad * w[i - 1] + bd * u[i - 1]
    w += np.random.default_rng(17).normal(0, 0.02, len(w))
    return pd.DataFrame({"t_s": t, "Phi": u, "w": w})


def test_identify_returns_the_commands_summary(cli, tmp_path):
    df = heave_record()
    structure = tmp_path / "s.toml"
    structure.write_text(STRUCTURE)
    fit = haltere.identify(df, structure)
    est = fit["summary"]["parameters"]
    assert abs(est["Zw"]["value"] - ZW) < 0.05 * abs(ZW), est
    assert abs(est["Z_Phi"]["value"] - ZPHI) < 0.05 * abs(ZPHI), est
    assert est["Zw"]["cr_percent"] < 20
    m = fit["model"]
    assert m.states == ["w"] and m.inputs == ["Phi"]
    assert m.A[0, 0] == est["Zw"]["value"]
    # the command, from the same record written the same way
    path = tmp_path / "run.csv"
    df.to_csv(path, index=False, float_format="%.17g")
    ref = json.loads(cli("identify", "--data", str(path), "--structure", str(structure), "--json"))
    assert fit["summary"] == ref


def test_digitize_returns_the_commands_angles(cli, tmp_path):
    seq = tmp_path / "seq"
    cli("digitize", "synth", "--frames", "3", "-o", str(seq))
    views = seq  # one folder per camera (and the calibration and truth beside them)
    out = tmp_path / "angles.csv"
    cli(
        "digitize", "--views", str(views), "--calibration", str(seq / "calibration.csv"),
        "-o", str(out),
    )
    ref = pd.read_csv(out)
    df = haltere.digitize(views, seq / "calibration.csv")
    assert list(df.columns) == list(ref.columns)
    assert len(df) == len(ref) == 3 - len(df.attrs["skipped"])
    pd.testing.assert_frame_equal(df, ref)
    assert df.attrs["voxel_m"] > 0
    many = haltere.digitize_many(
        [{"views": views, "calibration": seq / "calibration.csv"}] * 2
    )
    assert len(many) == 2 and all(m.equals(df) for m in many)


def test_reproduce_returns_the_reports_results(cli, tmp_path):
    ref_dir, out = tmp_path / "cli", tmp_path / "py"
    cli("reproduce", "--only", "ch7-reachability", "-o", str(ref_dir))
    results = haltere.reproduce(out, only=["ch7-reachability"])
    assert (out / "index.html").exists()
    # the dict is the results.json written beside the report, and the command's
    assert results == json.loads((out / "results.json").read_text())
    assert results == json.loads((ref_dir / "results.json").read_text())
    assert [s["name"] for s in results["studies"]] == ["ch7-reachability"]
    try:
        haltere.reproduce(out, only=["ch7-reachability"])
    except ValueError as e:
        assert "already exists" in str(e)
    else:
        raise AssertionError("an existing report folder was overwritten without force")


CALIBRATION = """
vehicle = "drosophila-male"
time_steps = 64
blade_elements = 8
[[free]]
key = "wing.r2_hat"
[[target]]
name = "f0"
trim = "f"
value = 230.0
sigma = 2.0
"""


def test_calibrate_returns_the_commands_fit_and_a_vehicle_that_meets_it(cli, tmp_path):
    spec = tmp_path / "f0.toml"
    spec.write_text(CALIBRATION)
    fit = haltere.calibrate(spec)
    ref = json.loads(cli("calibrate", str(spec), "--json"))
    assert fit["summary"] == ref
    (p,) = fit["summary"]["parameters"]
    assert p["identifiable"] and not p["at_bound"]
    v = fit["vehicle"]
    # the returned vehicle carries the fitted key, and trims at the target within its sigma
    # (the fit averaged on 64 steps and 8 elements, the trim on the defaults: their
    # quadratures of one lift differ by far less than the 2 Hz sigma)
    (line,) = [l for l in v.to_toml().splitlines() if l.startswith("r2_hat =")]
    assert float(line.split("=")[1]) == p["value"]
    assert abs(v.trim()["f"] - 230.0) < 2.0
    # a start given as a Vehicle: the same fit from the same values
    again = haltere.calibrate(spec, haltere.Vehicle.load("drosophila-male"))
    assert again["summary"] == fit["summary"]
