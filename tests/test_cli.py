"""The command line: outputs, refusals with the valid choices, nothing evaluated."""

from __future__ import annotations

import json

import pytest
import xarray as xr
from typer.testing import CliRunner

from fixedtime.cli import app

runner = CliRunner()
SHORT = ["--set", "t_final=0.5", "--set", "output_dt=0.01"]


def invoke(*args: str):
    return runner.invoke(app, list(args))


def test_list_json_shape():
    res = invoke("list", "--json")
    assert res.exit_code == 0, res.output
    rows = json.loads(res.output)
    ids = {r["id"] for r in rows}
    assert {"arm-admittance/fig2", "arm-admittance/fig3-5"} <= ids
    for r in rows:
        assert set(r) == {"id", "paper", "controllers", "default_controller"}
        assert r["default_controller"] in r["controllers"]


def test_params_lists_value_unit_source():
    res = invoke("params", "arm-admittance/fig2", "--controller", "nsft", "--json")
    assert res.exit_code == 0, res.output
    table = json.loads(res.output)
    rule = table["torque_limit"].pop("rule")
    assert table["torque_limit"] == {
        "value": 50.0,
        "unit": "N m",
        "source": "Sec. IV-B",
        "help": "per-joint saturation",
    }
    assert table["nsft.K4"]["value"] == [2.0, 5.0]
    # the rule as data and as JSON Schema: a form built from it admits inf, refuses 0
    assert rule["kind"] == "real" and rule["gt"] == 0 and rule["finite"] is False
    assert rule["json_schema"]["exclusiveMinimum"] == 0
    k4 = table["nsft.K4"]["rule"]["json_schema"]
    assert k4["type"] == "array" and k4["minItems"] == k4["maxItems"] == 2


def test_run_writes_every_output(tmp_path):
    out = tmp_path / "run"
    res = invoke("run", "arm-admittance/fig2", "--controller", "tsm", *SHORT, "--out", str(out))
    assert res.exit_code == 0, res.output
    for name in ("run.json", "timeseries.nc", "metrics.json", "metrics.csv", "e.png", "u.png"):
        assert (out / name).exists(), name
    record = json.loads((out / "run.json").read_text())
    assert record["controller"] == "tsm"
    assert record["exit"]["status"] == "completed"
    assert record["parameters"]["t_final"] == 0.5
    assert record["versions"]["fixedtime"]
    ds = xr.open_dataset(out / "timeseries.nc")
    for var in ("e", "u", "u_applied", "tau", "q", "qdot", "energy"):
        assert var in ds
    assert ds.e.attrs["units"] == "rad"
    assert json.loads(ds.attrs["values"])["t_final"] == 0.5
    assert float(ds.time[-1]) == pytest.approx(0.5)


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (("run", "no-such/scenario"), "valid scenarios: arm-admittance/fig2"),
        (("run", "arm-admittance/fig2", "--controller", "pid"), "valid controllers:"),
        (("run", "arm-admittance/fig2", "--set", "nope=1"), "valid keys:"),
        (("run", "arm-admittance/fig2", "--set", "nsft.theta=0.5"), "theta"),
        (("run", "arm-admittance/fig2", "--set", "dt=-1"), "dt: expected a real > 0 (s), got -1"),
        (("run", "arm-admittance/fig2", "--set", "t_final"), "KEY=VALUE"),
        (("params", "no-such/scenario"), "valid scenarios"),
        (("compare", "arm-admittance/fig2", "--controllers", "nsft,zzz"), "valid controllers"),
        (("reproduce", "no-such-paper"), "valid: all, arm-admittance"),
    ],
)
def test_refusals_name_the_rule(args, needle):
    res = invoke(*args)
    assert res.exit_code != 0
    assert needle in res.output, res.output


def test_values_are_parsed_not_evaluated(tmp_path):
    res = invoke("run", "arm-admittance/fig2", "--set", "disturbance=__import__('os')")
    assert res.exit_code != 0
    assert 'disturbance: expected one of "paper", "none", got "__import__' in res.output


def test_compare_one_table(tmp_path):
    out = tmp_path / "cmp"
    res = invoke(
        "compare", "arm-admittance/fig2", "--controllers", "nsft,passive", *SHORT, "--out", str(out)
    )
    assert res.exit_code == 0, res.output
    for name in ("metrics.csv", "summary.csv", "e.png", "nsft/timeseries.nc"):
        assert (out / name).exists(), name
