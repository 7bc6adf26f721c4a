"""Command-line interface: thin click commands that parse, call and report.

Every error caused by input (:class:`feedmix.errors.FeedmixError`, click's
usage errors) ends as one line on stderr and exit code 2, without a
traceback and without a partial output file.  The exit codes
(:data:`EXIT_CODES`, README "Exit codes"):

0   done
1   done, but the answer needs a look: ``pipeline status`` found a stage out of
    date; ``simulate`` or ``fuse`` finished with warnings on its result
2   bad input: an option, a file, a definition (nothing written)
3   internal error: a bug in feedmix (one line; FEEDMIX_TRACEBACK=1 prints the traceback)
130 interrupted (Ctrl-C)

A full disk, a file-size limit or a quota is one line too, exit code 2
(:data:`_ENVIRONMENT`).
"""

from __future__ import annotations

import errno
import math
import os
import sys
from pathlib import Path

import click

from . import __version__
from .errors import FeedmixError


#: The exit codes of every command (the module docstring says when each occurs).
EXIT_CODES = {"ok": 0, "attention": 1, "bad_input": 2, "internal_error": 3, "interrupted": 130}

#: Commands whose finished stages survive an interruption (the next run resumes after them).
_RESUMABLE = ("pipeline", "wear")

#: Errors of the machine, not of feedmix or its input: a full disk, ``ulimit -f``, a quota, a read-only folder.
_ENVIRONMENT = {errno.ENOSPC: "no space left on the device", errno.EFBIG: "file too large for the file-size limit",
                errno.EDQUOT: "disk quota exceeded", errno.EROFS: "read-only file system",
                errno.ENAMETOOLONG: "file name too long for the file system"}
#: Exit code of an internal error (a bug): neither bad input (2) nor a result with warnings (1).
INTERNAL_ERROR = EXIT_CODES["internal_error"]

#: Click's "no arguments: here is the help" (click >= 8.2), shown as click shows it.
_HELP = getattr(click.exceptions, "NoArgsIsHelpError", ())


def _click_error(exc: click.ClickException) -> None:
    """A click error (bad option, missing argument ...) as one line, with where to find help."""
    ctx = getattr(exc, "ctx", None)
    hint = f" (see '{ctx.command_path} --help')" if isinstance(exc, click.UsageError) and ctx is not None else ""
    click.echo(f"feedmix: error: {' '.join(exc.format_message().split())}{hint}", err=True)


class _Group(click.Group):
    """A click group that turns package errors and click's usage errors into one line and exit code 2."""

    def parse_args(self, ctx, args):
        try:
            return super().parse_args(ctx, args)
        except _HELP:
            raise
        except click.ClickException as exc:  # an option of the group itself
            _click_error(exc)
            raise click.exceptions.Exit(exc.exit_code) from None

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except FeedmixError as exc:
            click.echo(f"feedmix: error: {exc}", err=True)
            ctx.exit(2)
        except _HELP:
            raise
        except click.ClickException as exc:  # a subcommand's usage error: click would print four lines
            _click_error(exc)
            ctx.exit(exc.exit_code)
        except KeyboardInterrupt:
            resumes = ("; the stages that finished are kept and the next run resumes after them"
                       if ctx.invoked_subcommand in _RESUMABLE else "; nothing was written")
            click.echo(f"feedmix: interrupted{resumes}", err=True)
            ctx.exit(EXIT_CODES["interrupted"])
        except (click.exceptions.Exit, click.exceptions.Abort, SystemExit):
            raise
        except BrokenPipeError:  # the reader went away (`feedmix docs model | head`): not an error
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second error at exit
            ctx.exit(0)
        except OSError as exc:
            if exc.errno not in _ENVIRONMENT:
                _internal(ctx, exc)
            where = exc.filename or "feedmix"
            click.echo(f"feedmix: error: {where}: {_ENVIRONMENT[exc.errno]} ({exc.strerror}); nothing half-written "
                       "is kept: free space or raise the limit and run again", err=True)
            ctx.exit(2)
        except Exception as exc:  # noqa: BLE001 - the last line of defence: a bug is said to be one
            _internal(ctx, exc)


def _internal(ctx, exc: BaseException):
    """A bug of feedmix: one line (the exception), the traceback on request, exit code :data:`INTERNAL_ERROR`."""
    if os.environ.get("FEEDMIX_TRACEBACK"):
        import traceback

        traceback.print_exception(exc)
    text = " ".join(str(exc).split())[:300]
    click.echo(f"feedmix: internal error: {type(exc).__name__}: {text} (a bug in feedmix, not in your input; "
               "FEEDMIX_TRACEBACK=1 shows where; please report it with the command line)", err=True)
    ctx.exit(INTERNAL_ERROR)


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="feedmix")
def main():
    """feedmix: tyre wear of mobile feed mixers with single-thread and two-way augers.

    \b
    The main job:       feedmix pipeline run   (bundled definitions: feedmix pipeline list)
    Shell completion:   eval "$(_FEEDMIX_COMPLETE=bash_source feedmix)"   (zsh_source, fish_source)
    Documentation:      feedmix docs            (the pages docs/NAME.md, shipped with the package)
    Exit codes:         0 done, 1 done but needs a look (out of date, warnings), 2 bad input,
                        3 internal error, 130 interrupted
    """


_CONFIG_OPT = click.option("--config", type=click.Path(dir_okay=False, path_type=Path), default=None,
                           metavar="FILE|NAME",
                           help="Pipeline definition: a TOML file, or the name of a bundled one (`feedmix pipeline "
                                "list`) [default: pipelines/default.toml, else the bundled default].")
_SET_OPT = click.option("-S", "--set", "sets", multiple=True, metavar="TABLE.KEY=VALUE",
                        help="Override one value of the definition, e.g. -S mixer.m=3000 or -S wear.k_a=2e-4; "
                             "a bare KEY is mixer.KEY (repeatable).")


_JSON_OPT = click.option("--json", "as_json", is_flag=True,
                         help="Print the result as one JSON object on standard output instead of the text "
                              "(messages stay on standard error).")


def _print_json(obj: dict) -> None:
    """A command's machine-readable result: one JSON object with the feedmix version, on standard output."""
    import json

    from .datasets import jsonable

    click.echo(json.dumps({"feedmix_version": __version__, **obj}, indent=2, default=jsonable, allow_nan=False))

class Quantity(click.ParamType):
    """A number a user types on the command line: finite, in ``[lo, hi]`` (``lo`` open), in the unit it names.

    The one check of every float option, before anything runs: ``nan``, ``inf`` and ``1e308`` are
    usage errors (one line, exit code 2), not a traceback in the middle of a run.  ``lo = None``:
    the option's own check states the lower bound (its message is published).
    """

    name = "number"

    def __init__(self, lo: float, hi: float, unit: str, lo_open: bool = True):
        self.lo, self.hi, self.unit, self.lo_open = lo, hi, unit, lo_open

    def convert(self, value, param, ctx):
        if isinstance(value, float):
            x = value
        else:
            try:
                x = float(value)
            except (TypeError, ValueError):
                self.fail(f"{value!r} is not a number", param, ctx)
        low_ok = self.lo is None or (x > self.lo if self.lo_open else x >= self.lo)
        if not (math.isfinite(x) and low_ok and x <= self.hi):
            low = "" if self.lo is None else f" {'>' if self.lo_open else '>='} {self.lo:g} and"
            self.fail(f"{value!r} must be a finite number{low} <= {self.hi:g} [{self.unit}]", param, ctx)
        return x


def _verbosity(command):
    """-q and -v, the same on every command."""
    command = click.option("-v", "--verbose", is_flag=True,
                           help="Also print details: why stages run, what each step found.")(command)
    return click.option("-q", "--quiet", is_flag=True, help="Print only results, warnings and errors.")(command)


def _echo(quiet: bool, verbose: bool):
    from .terminal import Echo

    return Echo(-1 if quiet else (1 if verbose else 0))


def _definition(config, sets, require_cycle: bool = True):
    """The pipeline definition of every command: --config (or the default) with the -S overrides."""
    from .config import find_definition, load_config

    path = find_definition(config)
    if config is not None and not Path(config).is_file():  # a name: say which file it found
        click.echo(f"feedmix: definition {config} -> {path}", err=True)
    cfg = load_config(path, sets, require_cycle)
    if require_cycle:  # what it says is about the duty cycle, which only these commands use
        _say_notes(cfg)
    return cfg


def _say_notes(cfg) -> None:
    """The definition's notes for the user (an override a phase's own value shadows), one line each."""
    for note in cfg.notes:
        click.echo(f"feedmix: note: {note}", err=True)


_MODEL_CHOICES = ["paper", "coupled", "paper-eq7"]
#: The laws one simulation or fusion runs (feedmix.laws.KERNEL_LAWS; written out so --help needs no import,
#: a test holds them equal).
_CONTACT_CHOICES = ["sine", "rolling", "coulomb", "tyre"]


@main.command(short_help="Simulate one design from rest into a Parquet file.")
@click.option("--design", default="baseline", show_default=True,
              help="Auger design: baseline, two-way, or one defined in --config's [designs] table.")
@click.option("--model", type=click.Choice(_MODEL_CHOICES), default="paper", show_default=True,
              help="Model variant (see README, 'Model variants').")
@click.option("--contact", type=click.Choice(_CONTACT_CHOICES), default=None,
              help="Tyre contact law [default: the definition's study.contact, the tyre law: lateral stiffness "
                   "and damping in series with a brush patch (`feedmix docs contact`); sine: the paper's eq. (5)].")
@click.option("--duration", type=Quantity(None, 1e9, "s"), default=20.0, show_default=True, help="Simulated time [s].")
@click.option("--rate", type=Quantity(None, 1e6, "Hz"), default=100.0, show_default=True,
              help="Output sample rate [Hz].")
@click.option("--method", type=click.Choice(["auto", "transient"]), default="auto", show_default=True,
              help="auto uses the periodic steady state once reached; transient integrates every step.")
@_CONFIG_OPT
@_SET_OPT
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), required=True,
              help="Output Parquet file.")
@_verbosity
def simulate(design, model, contact, duration, rate, method, config, sets, out, quiet, verbose):
    """Simulate one design from rest and write the time series to Parquet.

    A response the contact law does not describe physically (negative slip power, a
    velocity beyond the law's range) is written, reported as a warning and ends with
    exit code 1.
    """
    from .datasets import write_simulation
    from .designs import get_design
    from .simulate import simulate as run

    from .laws import get_law

    cfg = _definition(config, sets, require_cycle=False)
    params = cfg.params
    des = get_design(design, cfg.designs)
    # the study's law unless told otherwise (``physical``: its law at the mixer's own forward speed)
    contact = contact or get_law(cfg.study.contact).at(standing=params.V <= 0)
    from .pipeline.store import refuse_foreign_outputs

    refuse_foreign_outputs(out.parent, [out.name])  # before simulating: a user's file of that name stays
    res = run(params, des, model=model, contact=contact, duration=duration, rate=rate, method=method)
    write_simulation(res, out)
    e1, e3 = res.slip_energy
    echo = _echo(quiet, verbose)
    if not quiet:
        click.echo(f"{des.name}: {len(res.t)} samples over {duration:g} s -> {out}; "
                   f"slip energy wheel 1 {e1 / 1e3:.3f} kJ, wheel 3 {e3 / 1e3:.3f} kJ "
                   f"({res.meta['wall_time']:.2f} s)")
    echo.detail(f"model {res.meta['model']}, contact law {res.meta['contact']}, method {res.meta['method']}, "
                f"step {res.meta['step']:.3g} s")
    for text in res.warnings:
        echo.warn(text)
    if res.warnings:
        click.get_current_context().exit(EXIT_CODES["attention"])


@main.command(short_help="Print the paper reproduction table.")
@click.option("--duration", type=Quantity(0.0, 7 * 86400.0, "s"), default=20.0, show_default=True,
              help="Window from rest over which peak values are taken [s].")
@click.option("--model", type=click.Choice(_MODEL_CHOICES), default="paper", show_default=True,
              help="Model variant (`feedmix docs model`).")
@click.option("--contact", type=click.Choice(_CONTACT_CHOICES), default="sine", show_default=True,
              help="Tyre contact law: the paper's sine law, eq. (5), with which the paper computed the figures "
                   "reproduced (whatever the definition's study.contact); tyre is `feedmix docs contact`'s.")
@_CONFIG_OPT
@_SET_OPT
@click.option("--csv", "csv_out", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Also write the table as CSV.")
@_verbosity
def paper(duration, model, contact, config, sets, csv_out, quiet, verbose):
    """Print the paper reproduction table: paper value, feedmix value, deviation."""
    from .reproduction import reproduction_table

    params = _definition(config, sets, require_cycle=False).params
    table = reproduction_table(params, model=model, contact=contact, duration=duration)
    # the terminal's per cent beside the fraction; the model and law in every row
    out = table.assign(deviation_percent=100 * table["deviation"], model=model, contact=contact)
    if csv_out:  # before anything is printed: a file of the user's of that name stays (feedmix's: its header)
        from .pipeline.store import refuse_foreign_outputs

        refuse_foreign_outputs(csv_out.parent, [csv_out.name], csv_header=",".join(out.columns), option="--csv")
    if not quiet:
        from .laws import PAPER_LAW

        law = "the paper's sine law, eq. (5)" if contact == PAPER_LAW else f"{contact} (not the paper's sine law)"
        click.echo(f"model {model}, contact law {law}, {duration:g} s from rest; deviation = feedmix / paper - 1")
    with_pct = table.assign(deviation=table["deviation"].map(lambda x: f"{x:+.1%}"))
    click.echo(with_pct.to_string(index=False, float_format=lambda x: f"{x:.4g}"))
    if csv_out:
        from .datasets import atomic_path

        with atomic_path(csv_out) as tmp:
            out.to_csv(tmp, index=False)


@main.command(short_help="Read field logger CSVs into normalised logs.")
@click.argument("files", nargs=-1, required=True, type=click.Path(path_type=Path), metavar="CSV...")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), required=True,
              help="Folder for <stem>.parquet and <stem>.ingest.json.")
@click.option("--format", "fmt", default="auto", show_default=True,
              type=click.Choice(["auto", "phyphox", "sensorlogger", "matlab", "xsens", "shimmer", "picoquake",
                                     "physicstoolbox", "arduino", "mapping"]),
              help="Logger format (auto: detected from the file's first lines).")
@click.option("--map", "mapping", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="TOML column mapping for any other CSV (`feedmix docs ingest`).")
@click.option("--axis", "axes", multiple=True, metavar="ROLE=[-]AXIS",
              help="Sensor axis of a vehicle axis, e.g. lateral=-y or lateral=y,vertical=z (repeatable).")
@click.option("--rate", type=Quantity(None, 1e6, "Hz"), default=None,
              help="Output sample rate [Hz] (default: the median input rate); also the rate of logs without a clock.")
@click.option("--max-size", type=Quantity(0.0, 2.0**20, "MiB"), default=1024.0, show_default=True,
              help="Refuse files larger than this [MiB].")
@click.option("--platform", type=click.Choice(["ios", "android"]), default=None,
              help="The phone's platform, when the app's axes depend on it (Sensor Logger) and no Metadata.csv "
                   "lies beside the file.")
@_verbosity
def ingest(files, out, fmt, mapping, axes, rate, max_size, platform, quiet, verbose):
    """Read field sensor logs into uniform Parquet logs with an ingestion report each."""
    from .sensors import ingest_files, summary_line

    def progress(o):
        if o.ok:
            if not quiet:
                click.echo(summary_line(o.report, o.parquet))
        else:
            click.echo(f"feedmix: error: {o.error}", err=True)

    from .pipeline.store import lock_if_run_folder, refuse_foreign_outputs

    with lock_if_run_folder(out):
        refuse_foreign_outputs(out, [f"{Path(f).stem}{ext}" for f in files for ext in (".parquet", ".ingest.json")])
        outcomes = ingest_files(files, out, fmt=fmt, mapping=mapping, axes=axes, rate=rate,
                                max_bytes=int(max_size * 2**20), progress=progress, platform=platform)
    failed = sum(not o.ok for o in outcomes)
    if failed:
        click.echo(f"feedmix: {failed} of {len(outcomes)} file(s) not ingested", err=True)
        click.get_current_context().exit(2)


@main.command(short_help="Tyre wear, life and gain (the study stages).")
@_CONFIG_OPT
@_SET_OPT
@click.option("--samples", type=click.IntRange(min=1), default=None,
              help="Monte Carlo samples [default: study.monte_carlo_samples].")
@click.option("--seed", type=click.IntRange(min=0), default=None, help="Monte Carlo seed [default: study.seed].")
@click.option("--jobs", type=click.IntRange(min=1), default=None,
              help="Worker processes for the Monte Carlo [default: all cores].")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), required=True,
              help="Run folder: the study stages' datasets, wear_summary.json and gain_summary.json "
                   "(the layout of `feedmix pipeline run`; `feedmix report --out DIR` reports on it).")
@_JSON_OPT
@_verbosity
def wear(config, sets, samples, seed, jobs, out, as_json, quiet, verbose):
    """Tyre wear, life and the durability gain with its uncertainty: the pipeline's study stages."""
    from .pipeline import run
    from .pipeline.catalog import CATALOG

    extra = ([f"study.monte_carlo_samples={samples}"] if samples is not None else []) + \
            ([f"study.seed={seed}"] if seed is not None else [])
    run(config, out, [*sets, *extra], jobs=jobs, only=("simulate", "wear", "gain"),
        echo=_echo(quiet or as_json, verbose))
    ws = CATALOG["wear_summary"].load(out)
    gs = CATALOG["gain_summary"].load(out)
    if as_json:  # the run folder's own summaries and the tyre table, as written (docs/outputs.md)
        _print_json({"run_folder": str(out), "tyres": CATALOG["tyres"].load(out).to_dict(orient="records"),
                     "wear_summary": ws, "gain_summary": gs})
        return
    c = ws["comparison"]
    for _, r in CATALOG["tyres"].load(out).iterrows():
        click.echo(f"{r['design']:>9s} tyre {r['tyre']}: slip {r['slip_energy_day'] / 1e6:7.2f} MJ/day, "
                   f"tread {r['tread_loss_day'] * 1e3:.4f} mm/day, life {r['life_hours']:6.0f} h "
                   f"= {r['life_days']:5.0f} days, mixer share {r['mixer_share']:.1%}")
    click.echo(f"durability gain {c['gain']:+.1%} at the defaults (share s = {c['share']:.1%}, "
               f"slip ratio r = {c['ratio']:.3f}); Monte Carlo median {gs['median']:+.1%}, "
               f"5-95 % [{gs['p05']:+.1%}, {gs['p95']:+.1%}] (n = {gs['n']}, {gs['n_failed']} without a result)")
    k16, k20 = (c["k_a_for_claim"][f"{g:.2f}"] for g in c["claim"])
    inside = "inside" if gs["claim_inside_interval"] else "not inside"
    from .verdict import claim_verdict

    v = claim_verdict(CATALOG["gain"].load(out)["gain"], c["claim"])
    click.echo(f"paper's +{c['claim'][0] * 100:.0f}-{c['claim'][1] * 100:.0f} %: needs k_a = {k16:.3g}-{k20:.3g} mm^3/J "
               f"(set {ws['params']['wear']['k_a']:.3g}); the claim lies {inside} the 5-95 % interval; verdict on "
               f"G >= {c['claim'][0] * 100:.0f} %: {v.word}, P = {v.p_at_least * 100:.0f} % (the report's answer)")
    if ws["calibration"]:
        fit = ws["calibration"]
        click.echo(f"calibrated k_a = {fit['k_a']:.3g} +- {fit['k_a_std']:.2g} mm^3/J from {fit['n']} measurements"
                   + (f" -> gain {ws['gain_calibrated']:+.1%}" if ws["gain_calibrated"] is not None
                      else " (negative: slower than background wear)")
                   + (" [example file, not a measurement]" if (ws["calibration_source"] or {}).get("example")
                      else ""))
    click.echo(f"wrote {', '.join(CATALOG[n].path for n in ('wear', 'tyres', 'gain', 'sensitivity'))}, "
               f"{CATALOG['wear_summary'].path} and {CATALOG['gain_summary'].path} in {out}")


@main.command(short_help="Fit k_a to measured tread depths.")
@click.argument("csv_file", type=click.Path(dir_okay=False, path_type=Path))
@_CONFIG_OPT
@_SET_OPT
@click.option("--design", default=None, help="Design the tyres were measured on (default: calibration.design).")
@_JSON_OPT
@_verbosity
def calibrate(csv_file, config, sets, design, as_json, quiet, verbose):
    """Fit the abradability k_a to measured tread depths and re-run the gain with it."""
    from .iotools import read_tread_csv
    from .study import Study

    cfg = _definition(config, [*sets, *([f"calibration.design={_toml_str(design)}"] if design else [])])
    study = Study.from_config(cfg, with_bands=True)  # the definition's [bands]: the band k_a is checked against
    result = study.calibrate(read_tread_csv(csv_file), cfg.calibration["design"], laws=cfg.study["contact_laws"])
    fit, refit = result.fit, result.comparison
    held = (f"{cfg.wear.L_bg_km:g} km (= {fit.L_bg_hours:.4g} h at the day's {study.km_per_hour():.3g} km/h)"
            if study.background == "distance" else f"{fit.L_bg_hours:g} h")
    if as_json:  # the keys of wear_summary.json's calibration and comparison (docs/outputs.md)
        _print_json({"tread_csv": str(csv_file), "design": cfg.calibration["design"], "model": study.model,
                     "calibration": result.to_dict(), "source": result.source,
                     "comparison": refit.summary() if refit else None})
        return
    band = (f" [outside its study band {result.k_a_band[0]:.3g}..{result.k_a_band[1]:.3g} mm^3/J]"
            if result.outside_band else "")
    click.echo(f"k_a = {fit.k_a:.4g} +- {fit.k_a_std:.2g} mm^3/J (1 sigma){band} from {fit.n} measurements on "
               f"{cfg.calibration['design']!r} under the {fit.contact} contact law ({study.model} model), "
               f"background wear per {fit.background}; wear rate {fit.slope * 1e3:.5f} mm/h, residual "
               f"{fit.residual_std * 1e3:.2f} mm; with the background life held at {held} "
               f"(dk_a/dL_bg = {fit.dk_a_dL_bg:.2g} mm^3/J per h)")
    if len(result.k_a_by_law) > 1:
        click.echo("k_a by contact law: " + ", ".join(
            f"{law} {k:.3g}" + (" (the study's)" if law == fit.contact else "") for law, k in result.k_a_by_law.items())
            + f" mm^3/J; spread {result.law_spread:.2g} mm^3/J")
    echo = _echo(quiet, verbose)
    for text in result.warnings:
        echo.warn(text)
    if refit:
        click.echo(f"durability gain with the fitted k_a: {refit.gain:+.1%} (mixer share {refit.share:.1%})")
    else:
        click.echo("the fitted k_a is negative: the tyres wore slower than the background wear alone")


#: The pipeline's stages (feedmix.pipeline.stages.STAGE_NAMES; written out so --help needs no import of the
#: pipeline, a test holds them equal).
_STAGE_CHOICES = ["simulate", "wear", "gain", "contact", "ingest", "fuse", "fleet_fuse", "fleet", "report"]


@main.group(short_help="The staged main job: run, status, list.")
def pipeline():
    """The staged main job: simulate -> wear -> gain -> contact -> ingest -> fuse -> fleet_fuse -> fleet -> report.

    \b
    ingest, fuse:        when field logs are given ([sensors] logs or --sensors)
    fleet_fuse, fleet:   with a [fleet] table (machines, tread readings, logs, usage)
    """


def _pipeline_options(command):
    """--config, --out, --sensors and -S, shared by pipeline run and status."""
    for opt in reversed([
        _CONFIG_OPT,
        click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
                     help="Run folder [default: reports/<config name>]."),
        click.option("--sensors", multiple=True, type=click.Path(dir_okay=False, path_type=Path),
                     help="A field-log CSV to ingest and fuse, besides the config's sensors.logs (repeatable)."),
        _SET_OPT,
    ]):
        command = opt(command)
    return command


@pipeline.command("run", short_help="Run the pipeline; redo only what changed.")
@_pipeline_options
@click.option("--force", is_flag=True, help="Re-run every stage.")
@click.option("--from", "from_stage", type=click.Choice(_STAGE_CHOICES), default=None,
              help="Re-run from this stage on.")
@click.option("--jobs", type=click.IntRange(min=1), default=None, help="Worker processes [default: all cores].")
@click.option("--executor", type=click.Choice(["local", "dask"]), default="local", show_default=True,
              help="Where the Monte Carlo chunks and the per-log ingest and fuse tasks run.")
@click.option("--scheduler", default=None, metavar="ADDRESS",
              help="Dask scheduler address (tcp://host:8786); a LocalCluster when omitted.")
@_verbosity
def pipeline_run(config, out, sensors, sets, force, from_stage, jobs, executor, scheduler, quiet, verbose):
    """Run the pipeline; redo only what changed."""
    from .pipeline import run

    run(config, out, sets, sensors, force, from_stage, jobs, -1 if quiet else (1 if verbose else 0), executor,
        scheduler)


@pipeline.command("list", short_help="List the bundled pipeline definitions.")
def pipeline_list():
    """List the pipeline definitions shipped with feedmix (use one with --config NAME)."""
    import tomllib

    from .config import bundled_definitions

    defs = bundled_definitions()
    width = max((len(n) for n in defs), default=0) + 1
    for name, path in defs.items():
        try:
            desc = tomllib.loads(path.read_text(encoding="utf-8")).get("pipeline", {}).get("description", "")
        except (OSError, tomllib.TOMLDecodeError):
            desc = ""
        click.echo(f"{name:<{width}s} {desc or 'the default study: the paper mixer on a typical feeding day'}")


@pipeline.command("status", short_help="Say which stages are out of date, and why.")
@_pipeline_options
@_JSON_OPT
@_verbosity
def pipeline_status(config, out, sensors, sets, as_json, quiet, verbose):
    """Say for each stage whether it is up to date and, if not, why; exit code 1 when any is out of date."""
    from .config import find_definition
    from .pipeline import status

    root, plans = status(config, out, sets, sensors)
    stale = [p for p in plans if p.enabled and not p.up_to_date]
    if as_json:
        _print_json({"definition": str(find_definition(config)), "run_folder": str(root), "up_to_date": not stale,
                     "stages": [{"name": p.name, "enabled": p.enabled, "up_to_date": bool(p.enabled and p.up_to_date),
                                 "reasons": list(p.reasons)} for p in plans]})
        if stale:
            click.get_current_context().exit(EXIT_CODES["attention"])
        return
    click.echo(f"definition {find_definition(config)}, run folder {root}")
    for p in plans:
        if not p.enabled:
            click.echo(f"  {p.name:<10s} {p.reasons[0] if p.reasons else 'skipped'}")
        elif p.up_to_date:
            click.echo(f"  {p.name:<10s} up to date")
        else:
            click.echo(f"  {p.name:<10s} out of date: {p.reasons[0]}")
            for r in p.reasons[1:]:
                click.echo(f"  {'':<9s}   {r}")
    if stale:  # as `make -q` and `dvc status`: scripts and CI see that something is out of date
        click.get_current_context().exit(EXIT_CODES["attention"])


def _toml_str(value) -> str:
    return '"' + str(value).replace("\\", "\\\\").replace('"', '\\"') + '"'


@main.command(short_help="Kalman fusion of a log with the model.")
@click.argument("log", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--design", required=True, help="Auger design: baseline, two-way, or one defined in --config.")
@click.option("--sensor-height", type=Quantity(-10.0, 10.0, "m", lo_open=False), default=None,
              help="Height of the hopper accelerometer above the mixer's centre of mass [m]; required "
                   "(or fusion.sensor_height in --config/--set): it cannot be estimated from the log.")
@_SET_OPT
@click.option("--config", type=click.Path(dir_okay=False, path_type=Path), default=None, metavar="FILE|NAME",
              help="Pipeline definition whose [mixer], [designs] and [fusion] apply; without it the paper's "
                   "parameters and no default sensor height (a log's height is never guessed).")
@click.option("--calibrate", is_flag=True, help="Fit C2 and f by maximum likelihood first (`feedmix docs fusion`).")
@click.option("--model", type=click.Choice(["paper", "coupled"]), default=None,
              help="Model the filter linearises (default: fusion.model, paper).")
@click.option("--contact", type=click.Choice(_CONTACT_CHOICES), default=None,
              help="Contact law the filter linearises [default: fusion.contact, else the study's law "
                   "(study.contact, the tyre law: its patch held stuck standing, the rolling law driving; "
                   "`feedmix docs fusion`)].")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), required=True,
              help="Output folder for fusion.parquet and fusion.json.")
@_verbosity
def fuse(log, design, sensor_height, sets, config, calibrate, model, contact, out, quiet, verbose):
    """Kalman fusion of an accelerometer log: states, unbalance and slip energy with uncertainties."""
    from .config import find_definition, load_config
    from .designs import get_design
    from .errors import InputFileError
    from .fusion.io import fuse_file, large_allocations_by_mmap
    from .pipeline.store import lock_if_run_folder, refuse_foreign_outputs

    cfg = load_config(find_definition(config) if config else None, sets, require_cycle=False)
    settings = cfg.fusion_settings
    if sensor_height is not None:
        settings = settings.replace(sensor_height=float(sensor_height))
    settings = settings.replace(**{k: v for k, v in (("model", model), ("contact", contact)) if v is not None})
    refuse_foreign_outputs(out, ["fusion.parquet", "fusion.json"])  # about --out, not the log: before the try
    large_allocations_by_mmap()  # process-wide: this process is the command's own (fuse_file leaves it alone)
    try:
        with lock_if_run_folder(out):
            res, paths = fuse_file(log, cfg.params, get_design(design, cfg.designs), settings, out,
                                   calibrate or bool(cfg.fusion["calibrate"]))
    except FeedmixError as exc:
        if str(log) in str(exc) or (config and str(config) in str(exc)) or str(exc).startswith("-S"):
            raise
        raise InputFileError(log, str(exc)) from None  # say which file the complaint is about
    s = res.summary
    e, sd = s["slip_energy_J"], s["slip_energy_std_J"]
    click.echo(f"{s['design']}: {s['n_samples']} samples at {s['rate_hz']:.4g} Hz -> {paths[0].parent}; "
               f"slip energy wheel 1 {e['wheel_1'] / 1e3:.3f} +- {sd['wheel_1'] / 1e3:.3f} kJ, wheel 3 "
               f"{e['wheel_3'] / 1e3:.3f} +- {sd['wheel_3'] / 1e3:.3f} kJ; unbalance "
               f"{s['unbalance_force_N']['mean'] / 1e3:.3f} kN at {s['omega']['value_rad_s']:.4g} rad/s; "
               f"NIS in band {s['diagnostics']['nis_fraction_in_band']:.1%}")
    for w in s["warnings"]:
        click.echo(f"feedmix: warning: {w}", err=True)
    if res.diverged or s.get("checks_failed"):
        # a result that may be wrong beyond its interval: never a silent success
        click.get_current_context().exit(EXIT_CODES["attention"])


@main.command(short_help="Rebuild the report of a run folder.")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), required=True,
              help="An existing run folder (from `feedmix pipeline run --out DIR`); the report is written into it.")
@_verbosity
def report(out, quiet, verbose):
    """Build report.html, report.md and figures/*.png from an existing run folder."""
    from .pipeline.runner import rebuild_report

    echo = _echo(quiet, verbose)
    paths = rebuild_report(out, progress=lambda done, total: echo.progress("report", done, total))
    click.echo(f"wrote {out / 'report.html'}, {out / 'report.md'} and {len(paths) - 2} figures in {out / 'figures'}")


@main.command(short_help="Write a run's tables for a spreadsheet, units in the headers.")
@click.argument("run", type=click.Path(file_okay=False, path_type=Path))
@click.option("--format", "fmt", type=click.Choice(["csv", "xlsx"]), default="csv", show_default=True,
              help='csv: one file per table; xlsx: one workbook, a sheet per table (pip install "feedmix[xlsx]").')
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Folder for the files [default: RUN-export beside the run folder].")
def export(run, fmt, out):
    """Write the tyre table and, for a fleet run, the fleet's machine and tyre tables of RUN with units in the
    headers (life_hours [h]); values as the datasets hold them (SI, dates as dates)."""
    from .export import export_tables

    out = out or run.parent / f"{run.resolve().name}-export"
    paths = export_tables(run, out, fmt)
    click.echo(f"wrote {', '.join(str(p) for p in paths)}")


@main.command(short_help="Two run folders side by side: definition and headline.")
@click.argument("run_a", type=click.Path(file_okay=False, path_type=Path))
@click.argument("run_b", type=click.Path(file_okay=False, path_type=Path))
@_JSON_OPT
def diff(run_a, run_b, as_json):
    """The keys of the two runs' definitions that differ, and their headline numbers side by side."""
    from .export import diff_runs

    d = diff_runs(run_a, run_b)
    if as_json:
        _print_json(d)
        return

    def cell(v):
        return f"{v:+.2%}" if isinstance(v, float) and abs(v) < 10 else ("-" if v is None else str(v))

    rows = [("definition", k, *map(str, v)) for k, v in d["definition"].items()] or [("definition", "(the same)", "", "")]
    rows += [("headline", k, cell(a), cell(b)) for k, (a, b) in d["headline"].items()]
    w = [max(len(r[i]) for r in rows + [("", "", "A", "B")]) for i in range(4)]
    click.echo(f"A = {run_a}\nB = {run_b}")
    for r in rows:
        click.echo(f"{r[0]:<{w[0]}}  {r[1]:<{w[1]}}  {r[2]:>{w[2]}}  {r[3]:>{w[3]}}")


@main.command(short_help="Show a documentation page (model, contact, fusion, ingest, fleet, outputs).")
@click.argument("page", required=False, metavar="[PAGE]")
def docs(page):
    """Print one of the documentation pages shipped with feedmix, or list them without PAGE.

    PAGE is a page's name (contact), its file (contact.md) or the path the messages give
    (docs/contact.md); readme is the README.
    """
    from .config import bundled_dir

    pages = {p.stem: p for p in sorted((bundled_dir() / "docs").glob("*.md"))}
    if page is None:
        for name, path in pages.items():
            title = next((ln.lstrip("# ").strip() for ln in path.read_text(encoding="utf-8").splitlines()
                          if ln.startswith("#")), "")
            click.echo(f"{name:<9s} {title}")
        click.echo(f"{'readme':<9s} the README: set-up, commands, outputs, exit codes")
        return
    name = Path(page).stem.lower()
    if name == "readme":
        from importlib.metadata import PackageNotFoundError, metadata

        try:
            text = metadata("feedmix").get_payload() or metadata("feedmix")["Description"]
        except PackageNotFoundError:  # pragma: no cover - running from a source tree without metadata
            text = None
        click.echo_via_pager(text) if text else click.echo("the README is not in this installation's metadata")
        return
    if name not in pages:
        raise click.BadParameter(f"no page {page!r}; pages: {', '.join([*pages, 'readme'])}", param_hint="PAGE")
    click.echo_via_pager(pages[name].read_text(encoding="utf-8"))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
