"""Write data/fleet-example/: a SYNTHETIC fleet twin for pipelines/fleet-example.toml (not measured data).

Twelve mixer wagons (baseline and two-way augers alternating), each with a
90 s accelerometer log of its auger at standstill (phyphox CSV) in the physics of
the study the example serves (pipelines/fleet-example.toml, whose base is
pipelines/default.toml: its model, contact law -- the tyre law -- mixer and wear
parameters, from :class:`feedmix.study.Study`), monthly
usage over 18 months and monthly tread readings of both tyres with a depth
gauge's 0.3 mm error, all made by feedmix.fleet.synthetic.fleet_twin from a
known wear law: k_a = 1.2e-4 mm^3/J and a background life of 15 000 km.
Every table's first line says it is synthetic; the logs (phyphox CSV has no
comment lines) say it in their names, and README.md beside them.  Run from the repository root:

    python data/make_fleet_example.py
"""

from pathlib import Path

from feedmix.config import load_config
from feedmix.fleet.synthetic import HEADER, fleet_twin
from feedmix.fusion.synthetic import write_phyphox_csv
from feedmix.study import Study

SEED = 7
README = """# data/fleet-example: a SYNTHETIC fleet twin (not measured data)

Made by `python data/make_fleet_example.py` (feedmix.fleet.synthetic.fleet_twin, seed 7): twelve
mixer wagons, baseline and two-way augers alternating; per machine a 90 s phyphox accelerometer log of the
auger at standstill (simulated by feedmix's {model} model with the {contact} law of the default study, and
MEMS-like sensor errors),
monthly usage over 18 months (machines/usage.csv) and monthly tread readings of both tyres with a 0.3 mm
depth-gauge error (tread.csv), from a known wear law: k_a = 1.2e-4 mm^3/J, background life 15 000 km.
`feedmix pipeline run --config fleet-example` should recover them inside its intervals.
"""


def write_csv(df, path):
    path.write_text(HEADER + "\n" + df.to_csv(index=False, lineterminator="\n"))


def main(root: Path = Path(__file__).resolve().parents[1], n_machines: int = 12) -> Path:
    out = root / "data" / "fleet-example"
    # the fleet example's definition is the default study plus [fleet] (whose files are written here, so it
    # cannot be loaded before them): the twin's physics is that study's
    study = Study.from_config(load_config(root / "pipelines" / "default.toml", ["sensors.logs=[]"]))
    twin = fleet_twin(n_machines, seed=SEED, wear=study.wear, params=study.params, model=study.model,
                      contact=study.contact)
    (out / "logs").mkdir(parents=True, exist_ok=True)
    write_csv(twin.machines, out / "machines.csv")
    write_csv(twin.tread, out / "tread.csv")
    write_csv(twin.usage, out / "usage.csv")
    for i, (name, log) in enumerate(twin.logs.items()):
        folder = out / "logs" / name
        folder.mkdir(exist_ok=True)
        # phyphox CSV has no comment lines: the file name and README.md say it is synthetic
        write_phyphox_csv(log, folder / "synthetic-standstill.csv", seed=SEED * 1000 + i)
    (out / "README.md").write_text(README.format(model=study.model, contact=study.contact))
    print(f"wrote {out}: {n_machines} machines, {len(twin.tread)} tread readings, {len(twin.usage)} usage rows; "
          f"truth k_a = {twin.truth['k_a']:g} mm^3/J, L_bg = {twin.truth['L_bg_km']:g} km, "
          f"{twin.truth['model']} model, contact law {twin.truth['contact']}")
    return out


if __name__ == "__main__":
    main()
