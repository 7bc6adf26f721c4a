"""Write data/tread_depths_example.csv: an INVENTED example of tread-depth measurements.

The depths follow the wear model's straight lines for the baseline design with an
abradability of 3e-4 mm^3/J (a number picked for the example, not a measurement),
in the physics of the default study (pipelines/default.toml, the definition whose
``feedmix calibrate`` reads the file): its contact law (the tyre law), its
background wear (per km driven, as hours at the day's km per hour), its wear
parameters and its working day, all taken from :class:`feedmix.study.Study`.
Seeded gauge noise of 0.15 mm is added and the depths are rounded to 0.1 mm as a
tread gauge reads.  Run from the repository root:  python data/make_tread_example.py
"""

from pathlib import Path

import numpy as np

from feedmix.config import load_config
from feedmix.study import Study
from feedmix.wear import HOUR

K_A_EXAMPLE = 3e-4  # [mm^3/J], invented: a round number, deliberately not fitted to anything
DESIGN = "baseline"
root = Path(__file__).resolve().parents[1]


def example_slope(study: Study, k_a: float = K_A_EXAMPLE, design: str = DESIGN) -> float:
    """Tread wear rate of ``design``'s tyres in ``study`` at abradability ``k_a`` [m h^-1].

    The mean over both tyres of the comparison's tread loss per day (background and
    slip wear, :meth:`feedmix.study.Study.compare`) over the operating hours of the
    day: the straight line :func:`feedmix.calibration.fit_k_a` fits.
    """
    days = study.days()
    tyres = study.compare(days, study.wear.replace(k_a=k_a)).tyres
    loss = float(tyres.loc[tyres["design"] == design, "tread_loss_day"].mean())  # [m per day]
    return loss / (study.cycle.operating_seconds_per_day / HOUR)


def main() -> Path:
    cfg = load_config(root / "pipelines" / "default.toml", ["calibration.tread_csv=''", "sensors.logs=[]"])
    study = Study.from_config(cfg)
    slope = example_slope(study)  # [m/h]
    rng = np.random.default_rng(2026)
    lines = ["# INVENTED EXAMPLE - not measured data. Made by data/make_tread_example.py from the wear model",
             f"# ({DESIGN} design, k_a = {K_A_EXAMPLE} mm^3/J, contact law {study.contact}, background wear per "
             f"{study.background}: pipelines/default.toml)",
             "# with seeded 0.15 mm gauge noise, to show the format of `feedmix calibrate` input:",
             "# tyre label, operating hours [h], tread depth [mm].",
             "tyre,hours,depth_mm"]
    for tyre, d0 in (("left", 16.0), ("right", 16.2)):
        prev = None
        for hours in (0, 250, 500, 750, 1000, 1250, 1500):
            depth = round((d0 * 1e-3 - slope * hours) * 1e3 + rng.normal(0, 0.15), 1)
            depth = min(depth, prev) if prev is not None else depth  # a gauge never reads more tread later
            prev = depth
            lines.append(f"{tyre},{hours},{depth:.1f}")
    out = root / "data" / "tread_depths_example.csv"
    out.write_text("\n".join(lines) + "\n")
    print(f"wrote data/tread_depths_example.csv (slope {slope * 1e3:.5f} mm/h, contact law {study.contact}, "
          f"background per {study.background})")
    return out


if __name__ == "__main__":
    main()
