"""Bad input: one-line error, exit 2, nothing written; divergence is reported (issue 5)."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

from feedmix.cli import main
from feedmix.datasets import write_parquet
from feedmix.fusion import FusionInputError, FusionSettings, fuse
from feedmix.fusion.synthetic import synthetic_log


@pytest.fixture(scope="module")
def log(params_):
    log, truth = synthetic_log(params_, "baseline", 60.0, sensor_height=0.5, seed=21)
    return log


@pytest.fixture(scope="module")
def params_():
    from feedmix.params import MixerParams

    return MixerParams()


def _run(tmp_path, df, *args):
    path = tmp_path / "log.parquet"
    write_parquet(df, path, {"t": "s"}, {})
    out = tmp_path / "out"
    # the log is the sine law's (synthetic_log's default), the command's default the study's tyre law
    res = CliRunner().invoke(main, ["fuse", str(path), "--out", str(out), "--contact", "sine", *args])
    return res, out


@pytest.mark.parametrize("case, match", [
    ("short", "samples; the filter needs at least"),
    ("no_lateral", "no lateral acceleration column 'acc_lat'"),
    ("slow_rate", "cannot resolve the auger frequency"),
    ("scaled", "beyond 2000 m/s^2 (about 200 g): a unit or scaling error"),
])
def test_bad_logs_exit_2_and_write_nothing(tmp_path, log, case, match):
    df = log
    if case == "short":
        df = log.iloc[:200]
    elif case == "no_lateral":
        df = log.rename(columns={"acc_lat": "acc_vert"})
    elif case == "slow_rate":
        df = log.iloc[::50].reset_index(drop=True)  # 2 Hz: 4 samples per auger revolution
        df = _repeat(df, 600)
    elif case == "scaled":  # a log written in micro-units: the filter's noise estimate overflowed
        df = log.assign(acc_lat=log["acc_lat"] * 1e12)
    res, out = _run(tmp_path, df, "--design", "baseline")
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and match in lines[0]
    assert not out.exists()


def _repeat(df, n):
    """Extend a log to n samples at its own rate (so only the rate is wrong)."""
    import pandas as pd

    reps = int(np.ceil(n / len(df)))
    out = pd.concat([df] * reps, ignore_index=True).iloc[:n].copy()
    out["t"] = np.arange(n) * (df["t"].iloc[1] - df["t"].iloc[0])
    return out


def test_unknown_design_exit_2(tmp_path, log):
    res, out = _run(tmp_path, log, "--design", "three-way")
    assert res.exit_code == 2
    assert "unknown design 'three-way'" in res.output
    assert not out.exists()


def test_cli_writes_parquet_and_summary(tmp_path, log):
    res, out = _run(tmp_path, log, "--design", "baseline", "--sensor-height", "0.5", "--set", "fusion.torque=3e-4")
    assert res.exit_code == 0, res.output
    import pandas as pd

    df = pd.read_parquet(out / "fusion.parquet")
    for col in ["t", "x1", "x2", "x3", "phi", "v1", "v2", "v3", "dphi", "x1_std", "dphi_std",
                "slip_power_1", "slip_power_3", "unbalance_force", "omega"]:
        assert col in df.columns
    summary = json.loads((out / "fusion.json").read_text())
    assert summary["slip_energy_J"]["wheel_1"] > 0
    assert summary["slip_energy_std_J"]["wheel_1"] > 0
    assert "nis_fraction_in_band" in summary["diagnostics"] and "whiteness" in summary["diagnostics"]


def test_divergence_is_reported(log, params_, capsys):
    # a measurement noise 100x too small: NIS far above its band
    res = fuse(log, params_, "baseline", FusionSettings(sensor_height=0.5, accel_noise=1e-4))
    assert res.diverged
    assert any("filter diverged" in w for w in res.summary["warnings"])


def test_divergence_exit_code_and_message(tmp_path, log):
    res, out = _run(tmp_path, log, "--design", "baseline", "--sensor-height", "0.5", "--set", "fusion.accel_noise=1e-4")
    assert res.exit_code == 1
    assert "warning: filter diverged" in res.output


def test_no_nan_enters_with_valid_mask(log, params_):
    df = log.copy()
    df["valid"] = True
    df.loc[1000:1100, "valid"] = False
    res = fuse(df, params_, "baseline", FusionSettings(sensor_height=0.5))
    assert np.all(np.isfinite(res.x)) and np.all(np.isnan(res.nis[1000:1101]))


def test_omega_channel_is_used(params_):
    log, truth = synthetic_log(params_.replace(omega=3.3), "baseline", 60.0, sensor_height=0.5, seed=8,
                               with_omega=True)
    res = fuse(log, params_, "baseline", FusionSettings(sensor_height=0.5))
    assert res.summary["omega"]["source"] == "channel"
    assert res.summary["omega"]["value_rad_s"] == pytest.approx(3.3, rel=1e-3)


def test_input_not_modified(log, params_):
    before = log.copy()
    fuse(log, params_, "baseline", FusionSettings(sensor_height=0.5))
    assert log.equals(before)


def test_error_class_is_feedmix_error():
    from feedmix.errors import FeedmixError

    assert issubclass(FusionInputError, FeedmixError) and issubclass(FusionInputError, ValueError)


# ------------------------------------------------------------------------- no silent nonsense (issue 13)

def test_missing_sensor_height_is_an_input_error(tmp_path, log):
    res, out = _run(tmp_path, log, "--design", "baseline")
    assert res.exit_code == 2
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and "the sensor height is not set: give --sensor-height H" in lines[0]
    assert not out.exists()


def test_sensor_height_from_config_fusion_table(tmp_path, log):
    cfg = tmp_path / "mixer.toml"
    cfg.write_text("[mixer]\nm = 4000\n\n[fusion]\nsensor_height = 0.5\nmodel_uncertainty = false\n")
    res, out = _run(tmp_path, log, "--design", "baseline", "--config", str(cfg))
    assert res.exit_code == 0, res.output
    assert json.loads((out / "fusion.json").read_text())["sensor_height_m"] == 0.5


def test_wrong_sensor_height_leaves_linearisation_range(log, params_):
    # the log was made at 0.5 m; fused at 0 m (the old default) phi reaches 1.7 rad (the 99 degrees)
    res = fuse(log, params_, "baseline", FusionSettings(sensor_height=0.0, model_uncertainty=False))
    assert "phi_range" in res.summary["checks_failed"]


def test_gravity_in_lateral_channel_is_flagged(tmp_path, log):
    df = log.copy()
    df["acc_lat"] = df["acc_lat"] + 9.80665 * np.sin(np.radians(10))  # a sensor tilted by 10 degrees
    res, out = _run(tmp_path, df, "--design", "baseline", "--sensor-height", "0.5", "--set",
                    "fusion.model_uncertainty=false")
    assert res.exit_code == 1
    assert "gravity sits in the lateral channel" in res.output


def test_unbalance_far_from_declared_design_exits_1(tmp_path, params_):
    log2, _ = synthetic_log(params_, "two-way", 60.0, sensor_height=0.5, seed=22)
    res, out = _run(tmp_path, log2, "--design", "baseline", "--sensor-height", "0.5", "--set",
                    "fusion.model_uncertainty=false")
    assert res.exit_code == 1
    assert "of the declared design 'baseline'" in res.output
    assert (out / "fusion.json").exists()  # the outputs are written, with the warning in them
