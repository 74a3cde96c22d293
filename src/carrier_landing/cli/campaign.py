"""Campaigns: ``campaign`` (Monte Carlo on common random numbers) and ``report``."""

from __future__ import annotations

from pathlib import Path

import typer

from carrier_landing.cli.common import (
    ALL_WINDS,
    ScenarioChoice,
    _fail,
    _guard,
    _scenario,
    app,
    controller_name,
    scenario_option,
)


@app.command("campaign")
@_guard
def campaign_command(
    controllers: str = typer.Option(
        "capf-improved,capf,nmpc-ipopt",
        help="comma-separated controllers: built-in names, installed entry points or your "
        "own as module:Factory (importable on the workers too; docs/api.md)",
    ),
    winds: str = typer.Option(",".join(ALL_WINDS), help="comma-separated wind scales"),
    runs: int = typer.Option(..., help="runs per controller and wind"),
    seed: int = typer.Option(..., help="campaign seed (non-negative integer)"),
    out: Path = typer.Option(..., help="campaign directory (re-run to resume)"),
    workers: int | None = typer.Option(
        None, help="local Dask worker processes (default: the CPU count; 0: serial)"
    ),
    scheduler: str | None = typer.Option(None, help="address of an existing Dask scheduler"),
    config: Path | None = typer.Option(None, help="scenario TOML file"),
    fault_preset: str | None = typer.Option(None, help="comma-separated fault presets"),
    waveoff: bool | None = typer.Option(
        None, "--waveoff/--no-waveoff", help="wave-off monitor (default: the config's)"
    ),
    scenario: ScenarioChoice | None = scenario_option(),
    scenarios: str | None = typer.Option(
        None,
        help="comma-separated named scenarios flown in one campaign, e.g. 'paper,realistic' "
        "(one table each in the report); instead of --scenario",
    ),
) -> None:
    """Monte Carlo landings on common random numbers, resumable, with a Table 4 report."""
    import os

    from carrier_landing.campaign.campaign import WIND_NAMES, parse_list, run_campaign
    from carrier_landing.config.loading import SCENARIOS
    from carrier_landing.simulation.faults import preset_overrides

    extra = preset_overrides(fault_preset) if fault_preset else {}
    if waveoff is not None:
        extra["waveoff.enabled"] = waveoff
    if scenario is not None and scenarios is not None:
        _fail("give --scenario or --scenarios, not both")
    named = [scenario.value if scenario else None]
    if scenarios is not None:
        named = parse_list(scenarios, tuple(SCENARIOS), "--scenarios")
    settings = [_scenario(config, extra, name) for name in named]
    names = [controller_name(n) for n in parse_list(controllers, None, "--controllers")]
    wind_list = parse_list(winds, WIND_NAMES, "--winds")
    k = (os.cpu_count() or 1) if workers is None else workers
    result = run_campaign(settings, names, wind_list, runs, seed, out, k, scheduler, log=typer.echo)
    if result.errors:
        total = len(settings) * len(names) * len(wind_list) * runs
        typer.echo(
            f"error: {result.errors} of {total} runs raised an unexpected error (status "
            f"'error'; the error and traceback columns of {str(Path(out) / 'runs')!r} say "
            "which and why); re-run the same command to fly them again",
            err=True,
        )
        raise typer.Exit(code=1)


@app.command("report")
@_guard
def report_command(directory: Path = typer.Argument(..., help="campaign directory")) -> None:
    """(Re)write table4.csv, table4.md and report.html of a campaign directory."""
    from carrier_landing.campaign.report import write_report
    from carrier_landing.campaign.store import load_spec, open_store

    spec = load_spec(directory)
    store = open_store(directory)  # either layout; a clear error for an unknown one
    frame = store.read_all()
    for path in store.unreadable:
        typer.echo(f"warning: {path} is not a readable run file; left out (resume the campaign "
                   "to fly that run again)", err=True)  # fmt: skip
    if not len(frame):
        _fail(f"{str(directory)!r} has no finished runs yet")
    for path in write_report(directory, frame, spec):
        typer.echo(f"wrote {path}")
