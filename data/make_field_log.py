"""Write data/field_log_synthetic.csv: a SYNTHETIC accelerometer log in phyphox's CSV format.

Not a measurement: the design of the default study's [sensors] (the baseline), simulated
by feedmix in the physics of that study (pipelines/default.toml: its model, its contact
law -- the tyre law -- and its mixer parameters, from :class:`feedmix.study.Study`) while
mixing at standstill, seen by an accelerometer 0.5 m above the mixer's centre of mass
(the definition's fusion.sensor_height) with MEMS-like errors
(feedmix.fusion.synthetic.AccelNoise: white noise, bias, 16-bit quantisation, 0.2 % lost
samples, which phyphox would simply not write).  The phone lies flat, top forward, so the
lateral axis is -x (phyphox's default mapping).
Run from the repository root:  python data/make_field_log.py
"""

from pathlib import Path

from feedmix.config import load_config
from feedmix.designs import get_design
from feedmix.fusion.synthetic import synthetic_log, write_phyphox_csv
from feedmix.study import Study

DURATION, RATE, SEED = 180.0, 100.0, 2026
root = Path(__file__).resolve().parents[1]


def main() -> Path:
    # sensors.logs=[]: the definition names this very file, which need not exist before it is written
    cfg = load_config(root / "pipelines" / "default.toml", ["sensors.logs=[]"])
    study = Study.from_config(cfg)
    design, height = cfg.sensors["design"], float(cfg.fusion_settings.sensor_height)
    # mixing at standstill: V = 0 (the mixer's V, 1.4 m/s, would roll the tyre law's tyres, which a standing
    # log's fusion, holding the patch stuck, does not see)
    log, truth = synthetic_log(study.params.replace(V=0.0), get_design(design, study.designs),
                               DURATION, RATE, sensor_height=height, seed=SEED, model=study.model,
                               contact=study.contact)
    out = root / "data" / "field_log_synthetic.csv"
    rows = write_phyphox_csv(log, out, seed=SEED + 1)
    print(f"wrote data/field_log_synthetic.csv: {rows} rows ({design}, {study.model} model, contact law "
          f"{study.contact}); true slip energy over the log {truth['slip_energy'][0] / 1e3:.1f} kJ per wheel, "
          f"unbalance force {truth['unbalance_force']:.0f} N")
    return out


if __name__ == "__main__":
    main()
