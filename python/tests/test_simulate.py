"""Simulation: the DataFrame is the command's CSV, with units."""

from __future__ import annotations

import numpy as np
import pandas as pd

import haltere


def test_simulate_has_the_commands_columns_and_values(cli, tmp_path):
    out = tmp_path / "run.csv"
    cli("simulate", "--vehicle", "drosophila-male", "--duration", "0.02", "-o", str(out))
    ref = pd.read_csv(out)
    df = haltere.simulate(haltere.Vehicle.load("drosophila-male"), 0.02)
    assert list(df.columns) == list(ref.columns)
    assert df.shape == ref.shape
    # the CSV has ten significant digits; the DataFrame the unrounded values
    assert np.allclose(df.to_numpy(), ref.to_numpy(), rtol=1e-9, atol=1e-300)
    units = df.attrs["units"]
    assert set(units) == set(df.columns)
    assert units["t_s"] == "s" and units["u_mps"] == "m/s" and units["q_radps"] == "rad/s"
    assert units["theta_rad"] == "rad" and units["z_d_m"] == "m"
    d = df.attrs["description"]
    assert d["complete"] and d["columns"] == list(df.columns)
    assert df.attrs["divergence"] is None


def test_open_loop_record_has_no_input_channels():
    v = haltere.Vehicle.load("drosophila-male")
    closed = haltere.simulate(v, 0.02)
    open_ = haltere.simulate(v, 0.02, haltere=False, hold=False)
    assert open_.attrs["description"]["haltere"] is None
    assert closed.attrs["description"]["haltere"]["axes"]["pitch"] is True
    # with no loop closed and no excitation the record has no input channels: the time
    # and the twelve states alone
    assert list(open_.columns) == list(closed.columns[:13])
    assert open_.attrs["description"]["hold"] is None
    assert len(closed.columns) > 13
