"""The published JSON documents of a run: every key with its type, unit and meaning, in one declaration.

A run writes its summaries as JSON (``wear_summary.json``, ``gain_summary.json``,
``contact_summary.json``, ``simulate_summary.json``, ``fleet_summary.json``,
``fusion/<log>.json`` and, per fleet machine and log, ``fleet/fusion.json``).  Their keys are an
interface: readers (the report, the fleet, scripts of users) look them up by name, so a key
renamed on one side must not silently become "n/a" on the other.  This module is the one place
that says what each document holds:

* :data:`DOCUMENTS` -- one :class:`Document` per summary, its keys as :class:`Key` rows
  (a dotted path; ``[]`` marks the items of a list, ``<name>`` any key of a mapping);
* :func:`check` -- the problems of a document against its declaration: a key it lacks
  that is always written, a key it has that is not declared;
* :func:`reference` -- docs/outputs.md, generated from the declarations
  (``python -m feedmix.outputs > docs/outputs.md``; a test holds the file to it).

The catalog checks every summary it loads (:mod:`feedmix.pipeline.catalog`), so a document
without a key its readers rely on is refused in one line naming the file and the key;
the tests check every summary the pipeline writes for undeclared keys.

Examples
--------
>>> check("gain_summary", {"n": 1})[:1]
["gain_summary: missing key 'n_failed'"]
"""

from __future__ import annotations

import re
from dataclasses import dataclass

#: Key types: the JSON value each holds (``?``: may be null).
TYPES = {"str", "int", "float", "bool", "list", "object", "map", "str?", "int?", "float?", "bool?", "object?",
         "list?", "any"}


@dataclass(frozen=True)
class Key:
    """One key of a JSON document.

    Attributes
    ----------
    path : str
        Dotted path from the document's root; ``[]`` for a list's items, ``<name>`` for any key
        of a mapping (``laws.<law>.gain``).
    type : str
        One of :data:`TYPES`; ``map`` is a mapping whose keys are data (its values are not checked
        beyond what rows under it declare), ``object`` a fixed record declared row by row, ``any``
        a value of several types (the meaning lists the fields such a row stands for).
    unit : str
        Unit in brackets' notation without brackets (``J``, ``m s^-1``, ``1`` for fractions); "" for text.
    meaning : str
        What the value is.
    when : str
        Empty: always written; else when it is (a key written only sometimes is not required).
    """

    path: str
    type: str
    unit: str
    meaning: str
    when: str = ""

    @property
    def parts(self) -> list[str]:
        return _split(self.path)


@dataclass(frozen=True)
class Document:
    """A JSON document of a run: its catalog name, where it lies, what it is, its keys."""

    name: str
    file: str
    about: str
    keys: tuple

    def key(self, path) -> Key | None:
        """The declaration a concrete path matches (``laws.sine.gain`` matches ``laws.<law>.gain``).

        ``path`` is a dotted string or a list of parts (a key with a dot in it, "0.16", is one part).
        """
        parts = _split(path) if isinstance(path, str) else list(path)
        for k in self.keys:
            kp = k.parts
            if len(kp) == len(parts) and all(a == b or _wild(a) for a, b in zip(kp, parts)):
                return k
        return None


def _split(path: str) -> list[str]:
    return [p for p in re.split(r"\.|(?=\[\])", path) if p]


def _wild(part: str) -> bool:
    return part.startswith("<") and part.endswith(">")


def _rows(text: str) -> tuple:
    """``path | type | unit | meaning [| when]`` lines as :class:`Key` rows (blank and ``#`` lines skipped)."""
    out = []
    for line in text.strip().splitlines():
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        cells = [c.strip() for c in line.split("|")]
        if len(cells) not in (4, 5) or cells[1] not in TYPES:
            raise ValueError(f"outputs: bad declaration line {line!r}")
        out.append(Key(*cells))
    return tuple(out)


_STATS = "median, p05, p95: median and 5-95 % interval"

WEAR = _rows("""
comparison | object | | the paired comparison at the definition's values (feedmix.study.Comparison)
comparison.gain | float | 1 | durability gain G of the improved design on the tyre that wears first
comparison.ratio | float | 1 | slip-work ratio r = improved / baseline on that tyre
comparison.share | float | 1 | mixer's share s of the baseline's tread wear
comparison.k_a_for_claim | map | | abradability that gives each value of the claim, by the value ("0.16")
comparison.k_a_for_claim.<gain> | float | mm^3 J^-1 | k_a at which G equals that value (inf: none can)
comparison.share_for_claim | list | 1 | mixer share s at which G equals each value of the claim, at this r
comparison.claim | list | 1 | the claim checked (the paper's 16-20 %)
comparison.baseline | str | | design the improvement is measured against
comparison.improved | str | | the improved design
comparison.model | str | | model variant
comparison.contact | str | | contact law of the study (feedmix.laws)
comparison.method | str | | day method: fast or transient
comparison.operating_hours_per_day | float | h | operating time a day
comparison.background | str | | background wear per "distance" (wear.L_bg_km) or per "hours" (wear.L_bg)
comparison.km_per_hour | float | km h^-1 | distance driven per operating hour of the day
comparison.L_bg_hours_equivalent | float | h | the background life per operating hour the comparison used
comparison.operating_days_per_year | float | d | operating days a year
comparison.duration_spread | float | 1 | relative spread of the phase durations in the uncertainty study
comparison.angular_frequency | float | rad s^-1 | free angular mode sqrt(C_K / I2) of the paper's model
comparison.radius_ratio | float | 1 | net unbalance radius improved / baseline
calibration | object? | | k_a fitted to tread readings (feedmix.calibration.Calibration.to_dict); null without calibration.tread_csv
calibration.k_a | float | mm^3 J^-1 | fitted abradability | with a calibration
calibration.k_a_std | float | mm^3 J^-1 | its standard error (1 sigma, statistical) | with a calibration
calibration.slope | float | m h^-1 | fitted tread wear rate | with a calibration
calibration.slope_std | float | m h^-1 | its standard error | with a calibration
calibration.intercepts | map | m | fitted new depth per tyre label | with a calibration
calibration.intercepts.<tyre> | float | m | one tyre's | with a calibration
calibration.residual_std | float | m | residual standard deviation of the readings | with a calibration
calibration.dk_a_dL_bg | float | mm^3 J^-1 h^-1 | change of k_a per hour of background life held | with a calibration
calibration.n | int | | readings fitted | with a calibration
calibration.L_bg_hours | float | h | the background life held, per operating hour | with a calibration
calibration.contact | str | | contact law the fit is under | with a calibration
calibration.background | str | | background mode of the fit | with a calibration
calibration.k_a_by_law | map | mm^3 J^-1 | k_a refitted under each compared law | with a calibration
calibration.k_a_by_law.<law> | float | mm^3 J^-1 | under that law | with a calibration
calibration.law_spread | float | mm^3 J^-1 | largest minus smallest of k_a_by_law | with a calibration
calibration.law_spread_exceeds_sigma | bool | | the spread exceeds k_a_std (a warning says so) | with a calibration
calibration.k_a_band | list? | mm^3 J^-1 | the study band of k_a | with a calibration
calibration.outside_band | bool | | the fitted k_a lies outside its study band (a warning says so) | with a calibration
calibration.warnings | list | | the fit's warnings | with a calibration
calibration_design | str? | | design the tread readings were taken on
gain_calibrated | float? | 1 | G with the fitted k_a (null without a calibration, or a negative k_a)
calibration_source | object? | | file (name of the tread CSV) and example (true for an invented example file)
calibration_source.file | str | | name of the tread CSV | with a calibration
calibration_source.example | bool | | the file says it is an invented example | with a calibration
calibration_comparison | object? | | the comparison with the fitted k_a (the keys of comparison)
calibration_comparison.<field> | any | | as comparison | with a calibration
calibration_comparison.k_a_for_claim.<gain> | float | mm^3 J^-1 | as comparison | with a calibration
params | object | | the parameter values used
params.mixer | map | | every mixer parameter by name (feedmix.params.MixerParams, SI units; docs/model.md section 13)
params.wear | map | | every wear parameter by name (feedmix.wear.WearParams; k_a in mm^3 J^-1)
duty_cycle | object | | the working day as resolved (phases with the values they inherit from [mixer])
duty_cycle.name | str | | name of the day
duty_cycle.operating_days_per_year | float | d | operating days a year
duty_cycle.hopper_includes_mixture | bool | | the hopper mass follows the mixture mass
duty_cycle.source | str | | where the day comes from, or "assumed"
duty_cycle.operating_hours_per_day | float | h | operating time a day
duty_cycle.phases | list | | the phases in order
duty_cycle.phases[].<field> | any | | name, duration [s], omega [rad s^-1], mass_start, mass_end [kg], V [m s^-1], f [1], repeats, source
assumptions | object | | every parameter behind the gain (feedmix.study.Study.assumptions)
assumptions.mixer | list | | one row per mixer parameter: name, value, default, unit, description, source, assumed, band
assumptions.wear | list | | one row per wear parameter, as mixer
assumptions.<table>[].<field> | any | | the row's fields
""")

GAIN = _rows(f"""
n | int | | Monte Carlo samples
n_failed | int | | samples without a result
claim | list | 1 | the claim checked
failures | map | | count of the samples without a result, by reason
failures.<reason> | int | | samples that failed for that reason
median | float | 1 | median of G over the samples with a result
p05 | float | 1 | 5 % quantile of G
p95 | float | 1 | 95 % quantile of G
claim_inside_interval | bool | | the whole claim lies inside [p05, p95]
claim_overlaps_interval | bool | | the claim and [p05, p95] overlap
fraction_in_claim | float | 1 | share of the samples with G inside the claim
max | float | 1 | largest G sampled | when a sample has a result
min | float | 1 | smallest G sampled | when a sample has a result
regimes | object | | the friction regimes of the standing tyres (feedmix.study.regimes) | when the samples have standing_demand columns
regimes.p_slide | map | | per design role, share of the samples whose standing tyres break loose | when the samples have standing_demand columns
regimes.p_slide.<role> | float? | 1 | baseline or improved | when the samples have standing_demand columns
regimes.stick | object | | G over the samples where the baseline's standing tyres stick: n, median, p05, p95 | when the samples have standing_demand columns
regimes.stick.<stat> | float? | 1 | one of them (n: a count) | when the samples have standing_demand columns
regimes.slide | object | | G over the samples where they slide: n, median, p05, p95 | when the samples have standing_demand columns
regimes.slide.<stat> | float? | 1 | one of them (n: a count) | when the samples have standing_demand columns
regimes.supported | str | | the regime the friction band supports: stick, slide or undecided | when the samples have standing_demand columns
regimes.basis | str | | what the verdict rests on (friction band) | when the samples have standing_demand columns
regimes.decided_at | float | 1 | the band decides when at most this share of its samples lies in the other regime | when the samples have standing_demand columns
largest_swing | object | | the parameter that moves G most (one-at-a-time sensitivity)
largest_swing.parameter | str | | its key path (mixer.omega, wear.k_a, duration.<phase>)
largest_swing.gain_low | float | 1 | G at the low end of its band
largest_swing.gain_high | float | 1 | G at the high end of its band
largest_swing.swing | float | 1 | abs(gain_high - gain_low)
duration_spread | float | 1 | relative spread of each phase duration
uncertain_parameters | list | | the parameters varied
uncertain_parameters[].name | str | | key path (wear.k_a, duration.loading)
uncertain_parameters[].column | str | | its column in datasets/gain (wear_k_a)
uncertain_parameters[].default | float | | the definition's value (unit: unit)
uncertain_parameters[].low | float | | low end of the band
uncertain_parameters[].high | float | | high end of the band
uncertain_parameters[].distribution | str | | uniform or log-uniform
uncertain_parameters[].unit | str | | the parameter's unit
""")

CONTACT = _rows("""
laws | map | | the study under each compared law, by law name
laws.<law>.study_law | bool | | the study's own law
laws.<law>.gain | float | 1 | G under that law
laws.<law>.share | float | 1 | mixer share s
laws.<law>.ratio | float | 1 | slip-work ratio r
laws.<law>.standstill_share | float | 1 | share of the baseline's first-worn tyre's slip energy made standing
laws.<law> | object | | one law's row
smallest_margin | map | | per design, the phase with the smallest breakaway margin
smallest_margin.<design> | object | | that phase's margin
smallest_margin.<design>.phase | str | | the phase
smallest_margin.<design>.demand | float | N | peak lateral force asked of a standing tyre (tyre law, linearised)
smallest_margin.<design>.mu_N | float | N | friction limit mu N
smallest_margin.<design>.margin_ratio | float | 1 | mu N / demand (> 1: sticks)
smallest_margin.<design>.sticks | bool | | the tyre sticks
smallest_margin.<design>.f_breakaway | float | 1 | friction coefficient below which it slides
compared_laws | list | | the laws of the table, in order
study_contact | str | | the study's law
map_contact | str | | the gain map's law (feedmix.laws.ContactModel.map_as)
map_points | int | | points per axis of the gain map
f_band | list | 1 | friction band of the map
omega_band | list | rad s^-1 | auger-speed band of the map
default_point | object | | the study's own point on the map
default_point.f | float? | 1 | the phases' f (null when the auger-on phases differ)
default_point.omega | float | rad s^-1 | the fastest phase's auger speed
""")

SIMULATE = _rows("""
days | map | | the day of each design, by design name
days.<design> | object | | one design's day
days.<design>.slip_energy_J | list | J | slip energy per day of wheels 1 and 3
days.<design>.wear_work_J | list | J | wear work per day of wheels 1 and 3
reproduction | object | | the paper reproduction's range of deviations
reproduction.window_seconds | float | s | window from rest
reproduction.baseline_deviation_min | float? | 1 | smallest feedmix / paper - 1 of the baseline
reproduction.baseline_deviation_max | float? | 1 | largest
reproduction.improved_ratio_min | float? | 1 | smallest feedmix / paper ratio of the improved design
reproduction.improved_ratio_max | float? | 1 | largest
series | object | | the example series' settings
series.paper_seconds | float | s | length of the paper's run from rest
series.paper_rate | float | Hz | its sample rate
series.window_seconds | float | s | length of each phase's window
series.window_rate | float | Hz | its sample rate
series.window_mass | str | | the mass rule of the windows
series.angular_frequency | float | rad s^-1 | free angular mode sqrt(C_K / I2)
model | str | | model variant
contact | str | | contact law of the day
method | str | | day method
""")

FLEET = _rows(f"""
machines | int | | machines with fused logs used
machines_listed | int | | machines in fleet.machines
background | str | | background wear per distance or hours
L_bg_unit | str | | km or h
k_a_band | list | mm^3 J^-1 | prior band of k_a
L_bg_band | list | | prior band of the background life (L_bg_unit)
variants | list | | model/contact variants every machine's fusion tried
gain_map_variant | str | | variant of the fleet gain map
parameter_rel_std | float | 1 | mean relative std of the fusion's parameters (the factor c's prior)
baseline | str | | baseline design
improved | str | | improved design
drive_speed | float | m s^-1 | forward speed of the measured days' driving
rungs | map | | the answer per rung of evidence (duty_cycles; tread with readings)
rungs.<rung> | object | | one rung
rungs.<rung>.median | float | 1 | fleet gain, {_STATS}
rungs.<rung>.p05 | float | 1 | 5 % quantile
rungs.<rung>.p95 | float | 1 | 95 % quantile
rungs.<rung>.n | int | | samples
rungs.<rung>.what | str | | the evidence of the rung
fit | object? | | the joint fit of k_a and the background on the tread readings (null without readings)
fit.<field> | object? | | readings, tyres, separated, exposure_corr, variant_weights, preferred_variant, residual_std_m [m], degenerate_line, k_a, L_bg ({_STATS}), k_a_posterior, L_bg_posterior, k_a_band, L_bg_band, c_std: docs/fleet.md | with readings
fit.<field>.<part> | object? | | parts of those fields (docs/fleet.md) | with readings
fit.<field>.<part>.<value> | any | | values of those parts | with readings
fit.checks | object | | the fit's assumptions tested on the same readings (feedmix.fleet.checks) | with readings
fit.checks.background_mode | object | | background per km against per operating hour: configured, other, log_bayes_factor_other, residual_std_m, prefers_other | with readings
fit.checks.background_mode.<field> | any | | one of them | with readings
fit.checks.background_mode.residual_std_m.<mode> | float | m | residual of the common law with that background unit | with readings
fit.checks.between_machines | object | | one wear rate per machine against the common law (F test): machines, f_statistic, p_value, extra_parameters, residual_std_m | with readings
fit.checks.between_machines.<field> | any | | one of them | with readings
fit.checks.between_machines.residual_std_m.<fit> | float | m | residual with one law (common) or one slope per machine (per_machine) | with readings
fit.checks.reading_outliers | int | | readings left out of the fit as gross errors | with readings
fit.variant_weights_stable | bool | | the variants' weights are determined by the readings (resamples of the tyres) | with readings
fit.variant_weight_ranges | map | | per variant, the 5-95 % range of its weight over the resamples | with readings
fit.variant_weight_ranges.<variant> | list | 1 | [low, high] | with readings
warnings | list | | named warnings of the fit and the inputs
warning_kinds | list | | their stable kinds, in order (background_mode, k_a_varies_between_machines, reading_outliers, variant_weights_undetermined, k_a_unconstrained, not_separated, machine, ...)
fusion_warnings | list | | the machines' fusion warnings
notes | list | | notes (variants that took another law's ratio ...)
example | bool | | the inputs say they are an invented example
""")

_WHEELS = "{wheel_1, wheel_3}"

FUSION = _rows(f"""
stage | str | | "fusion"
feedmix_version | str | | the version that fused
design | str | | declared design
n_samples | int | | samples fused
rate_hz | float | Hz | sample rate
duration_s | float | s | length of the log
channels | list | | measurement channels
sensor_height_m | float | m | accelerometer height above the centre of mass
model | str | | model the filter linearises
contact | str | | contact law the filter linearises (the study's law unless fusion.contact says otherwise)
measurement_noise_std | map | m s^-2 | noise std per channel
measurement_noise_std.<channel> | float | m s^-2 | that channel's
measurement_noise_source | map | | where each noise level comes from
measurement_noise_source.<channel> | str | | that channel's
process_noise | map | | process-noise densities (docs/fusion.md)
process_noise.<name> | float | | one density
omega | object | | the auger speed track
omega.value_rad_s | float | rad s^-1 | median auger speed
omega.source | str | | how it was found
omega.min | float | rad s^-1 | smallest auger-on speed
omega.max | float | rad s^-1 | largest
omega.windows | map | | the speed track's windows (t [s], omega [rad s^-1])
omega.windows.<name> | list | | one column
omega.in_filter | str | | how the filter uses it
contact_linearisation | object | | the contact law's linearisation
contact_linearisation.slope_N_s_per_m | float | N s m^-1 | mean slope over the auger-on segments
contact_linearisation.slope_at_rest_N_s_per_m | float | N s m^-1 | slope at rest
contact_linearisation.iterates | list | N s m^-1 | the first auger-on segment's fixed-point iterates
contact_linearisation.per_segment | list | N s m^-1 | per segment
slip_energy_J | object | J | slip energy over the log per wheel {_WHEELS}
slip_energy_std_J | object | J | its total std (statistical, model form, parameters) {_WHEELS}
slip_energy_statistical_std_J | object | J | the smoother's std {_WHEELS}
slip_energy_model_form_std_J | object | J | spread over the model variants {_WHEELS}
slip_energy_parameter_std_J | object | J | from the parameters' uncertainty {_WHEELS}
slip_power_mean_W | object | W | mean slip power {_WHEELS}
slip_energy_J.<wheel> | float | J | one wheel's
slip_energy_std_J.<wheel> | float | J | one wheel's
slip_energy_statistical_std_J.<wheel> | float | J | one wheel's
slip_energy_model_form_std_J.<wheel> | float | J | one wheel's
slip_energy_parameter_std_J.<wheel> | float | J | one wheel's
slip_power_mean_W.<wheel> | float | W | one wheel's
slip_energy_corr | float | 1 | correlation of the wheels' slip energies
unbalance_force_N | object | N | fused unbalance force: mean, std, design_nominal
unbalance_force_N.<stat> | float | N | one of them
unbalance_mR_kg_m | object | kg m | the same as m R: estimate, std, design_nominal
unbalance_mR_kg_m.<stat> | float | kg m | one of them
mixture_mass_kg | object | kg | fused mixture mass: mean, declared
mixture_mass_kg.<stat> | float | kg | one of them
accelerometer_bias_m_s2 | object | m s^-2 | fused bias: mean, std
accelerometer_bias_m_s2.<stat> | float | m s^-2 | one of them
segments | list | | the log's segments
segments[].<field> | any | | start_s, end_s [s], kind, auger_on, motion, run, mean_omega_rad_s, mean_mixture_mass_kg, mixture_mass_std_kg, model_mixture_mass_kg [kg], mean_unbalance_force_N [N], contact_slope_N_s_per_m, filter_contact, patch_sliding_fraction (tyre law)
segments[].<energy> | object | J | the segment's slip energy and its stds per wheel (as the log's)
segments[].<energy>.<wheel> | float | J | one wheel's
motion_source | str | | how standing and driving were told apart
diagnostics | object | | filter diagnostics (docs/fusion.md)
diagnostics.<field> | any | | nis_mean_per_dof, nis_band_1dof, nis_fraction_in_band, nis_confidence, nis_mean_band, nis_mean_in_band, samples_updated, diverged
diagnostics.whiteness | map | | innovation whiteness per channel index
diagnostics.whiteness.<channel> | map | | autocorrelation, max_abs, bound_95, fraction_inside
diagnostics.whiteness.<channel>.<field> | any | | one of them
steady_state_steps | object | | steps run at the steady-state gain
steady_state_steps.forward | int | | filter
steady_state_steps.backward | int | | smoother
log_likelihood | float | | the filter's log likelihood
timing_s | object | s | wall time: total, filter_smoother | not in fleet/fusion.json
timing_s.<part> | float | s | one of them | not in fleet/fusion.json
warnings | list | | warnings, one sentence each
warning_kinds | list | | their names, in order (patch_sliding, tyre_driving, variant_fits_design, ...)
checks_failed | list | | the warnings that make feedmix fuse exit 1
tyre_patch | object | | where the tyre law's stuck patch may slide | with the tyre law
tyre_patch.<field> | any | | stuck_time_s [s], sliding_fraction, sliding_stretches_s, n_sliding_stretches, peak_demand_ratio, undetermined_fraction, driving_runs_law, note | with the tyre law
uncertainty | object | | the model-form and parameter uncertainty (docs/fusion.md) | with fusion.model_uncertainty
uncertainty.<field> | any | | variants, unbalance_vs_design, anchored_by_design, consistent_with_declared_unbalance, parameters, window_s, whole_log, preference | with fusion.model_uncertainty
uncertainty.<field>[].<part> | any | | one variant's model, contact, slip_energy_J [J], slip_energy_J_log [J], log_likelihood, unbalance_vs_design, excluded, skipped | with fusion.model_uncertainty
uncertainty.<field>.<part> | any | | parts of those fields | with fusion.model_uncertainty
uncertainty.<field>.<part>.<value> | any | | values of those parts | with fusion.model_uncertainty
calibration | object | | the maximum-likelihood fit of C2 and f | with fusion.calibrate
calibration.<field> | any | | params, std, start, log_likelihood, success, message, identified, not_identified_because, correlation, window_s, fitted_description | with fusion.calibrate
calibration.<field>.<part> | any | | C2 [N m^-1], f [1] | with fusion.calibrate
model_comparison | object | | measured against simulated spectra and slip energy | in fusion/<log>.json
model_comparison.<field> | any | | docs/fusion.md, "Model comparison" | in fusion/<log>.json
model_comparison.<field>.<part> | any | | its parts | in fusion/<log>.json
model_comparison.<field>.<part>.<value> | any | | values of those parts | in fusion/<log>.json
provenance | object | | stage, log, design, definition and its hash, source files | in fusion/<log>.json
provenance.<field> | any | | one of them | in fusion/<log>.json
""")

#: Keys of every document: who wrote it and where its keys are declared (:func:`stamp`).  Not required
#: when read, so the run folders of earlier versions stay readable.
COMMON = _rows("""
feedmix_version | str | | the feedmix version that wrote it | in every document this version writes
schema | str | | where its keys are declared: docs/outputs.md#<catalog name> (`feedmix docs outputs`) | in every document this version writes
""")


def _with_common(keys: tuple) -> tuple:
    have = {k.path for k in keys}
    return tuple(keys) + tuple(k for k in COMMON if k.path not in have)


#: The published JSON documents, by catalog name.
DOCUMENTS = {d.name: Document(d.name, d.file, d.about, _with_common(d.keys)) for d in (
    Document("wear_summary", "wear_summary.json", "the headline: the comparison, calibration, parameters, day", WEAR),
    Document("gain_summary", "gain_summary.json", "the Monte Carlo of G and the largest swing", GAIN),
    Document("contact_summary", "contact_summary.json", "G under each contact law, breakaway margins, gain map",
             CONTACT),
    Document("simulate_summary", "simulate_summary.json", "the days' slip energies, reproduction range, series",
             SIMULATE),
    Document("fleet_summary", "fleet_summary.json", "the fleet's rungs of evidence and its wear-law fit", FLEET),
    Document("fusion", "fusion/<log>.json; fleet/fusion.json: {machine: {log: ...}}",
             "one field log fused with the model", FUSION),
)}


def _walk(value, parts: tuple, out: list) -> None:
    """Every key path of a JSON value, as tuples of parts (a list's items as one ``[]`` part)."""
    if isinstance(value, dict):
        for k, v in value.items():
            p = (*parts, str(k))
            out.append(p)
            _walk(v, p, out)
    elif isinstance(value, list):
        for item in value:
            if isinstance(item, dict):
                _walk(item, (*parts, "[]"), out)


def _shown(parts) -> str:
    return "".join(p if p == "[]" else f".{p}" for p in parts).lstrip(".")


def _opaque(doc: Document, parts: tuple) -> bool:
    """The path lies under a declared ``map`` that declares no rows below it (its values are data)."""
    for i in range(1, len(parts)):
        k = doc.key(parts[:i])
        if k is not None and k.type == "map" and not any(len(x.parts) > i and x.parts[:i] == k.parts
                                                         for x in doc.keys):
            return True
    return False


def check(name: str, data: dict) -> list[str]:
    """Problems of a document against its declaration: always-written keys it lacks, keys not declared.

    Parameters
    ----------
    name : str
        Catalog name (a key of :data:`DOCUMENTS`).
    data : dict
        The document as loaded from JSON.
    """
    doc = DOCUMENTS[name]
    problems = [f"{name}: missing key {k.path!r}" for k in doc.keys
                if not k.when and len(k.parts) == 1 and not _wild(k.parts[0]) and k.path not in data]
    present = []
    _walk(data, (), present)
    for parts in present:
        if doc.key(parts) is None and not _opaque(doc, parts):
            problems.append(f"{name}: key {_shown(parts)!r} is not declared in feedmix.outputs")
    for k in doc.keys:  # an object's always-written keys, at any depth, where the object is there
        parts = k.parts
        if k.when or len(parts) < 2 or any(_wild(p) or p == "[]" for p in parts):
            continue
        parent, parent_key = data, doc.key(parts[:-1])
        for p in parts[:-1]:
            parent = parent.get(p) if isinstance(parent, dict) else None
        if isinstance(parent, dict) and parent_key is not None and parent_key.type.startswith("object") \
                and parts[-1] not in parent:
            problems.append(f"{name}: missing key {k.path!r}")
    return problems


def schema_ref(name: str) -> str:
    """The ``schema`` of a document: its section of docs/outputs.md (``docs/outputs.md#gain_summary``)."""
    return f"docs/outputs.md#{DOCUMENTS[name].name}"


def stamp(name: str, doc: dict) -> dict:
    """``doc`` with :data:`COMMON`'s keys: the writing version (unless it says its own) and its schema reference."""
    from . import __version__

    return {**doc, "feedmix_version": doc.get("feedmix_version") or __version__, "schema": schema_ref(name)}


def _cell(text: str) -> str:
    """Table-cell text for Markdown (a bare <log> would be read as an HTML tag)."""
    return text.replace("|", "/").replace("<", "&lt;").replace(">", "&gt;")


def reference() -> str:
    """docs/outputs.md: every document's keys (generated; ``python -m feedmix.outputs``)."""
    lines = ["# The JSON outputs of a run", "",
             "Generated from `feedmix.outputs` (`python -m feedmix.outputs > docs/outputs.md`); do not edit by "
             "hand. Every key a run writes is here with its type, unit and meaning; a key listed without a "
             "\"when\" is always written. `[]` marks the items of a list, `<name>` any key of a mapping. "
             "The catalog refuses a summary that lacks an always-written key, naming the file and the key; "
             "the tests check every summary the pipeline writes for undeclared keys. Dataset columns and "
             "their units are in each Parquet file's metadata (`feedmix.pipeline.catalog.CATALOG`).", ""]
    for doc in DOCUMENTS.values():
        lines += [f'<a id="{doc.name}"></a>', "", f"## `{doc.file}`", "", doc.about[0].upper() + doc.about[1:] + ".", "",
                  "| key | type | unit | meaning | when |", "|---|---|---|---|---|"]
        for k in doc.keys:
            lines.append(f"| `{k.path}` | {k.type} | {k.unit} | {_cell(k.meaning)} | {_cell(k.when)} |")
        lines.append("")
    return "\n".join(lines)


if __name__ == "__main__":  # pragma: no cover
    print(reference(), end="")
