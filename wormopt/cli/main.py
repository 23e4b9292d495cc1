"""The ``wormopt`` command line. Commands parse their arguments and delegate; heavy imports stay inside them."""

from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path
from typing import Iterator, List, Optional

import typer

from wormopt.cli.overrides_help import PHYSICS, RESUME_HELP, TRAINING, examples_block, reference
from wormopt.errors import WormoptError

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    rich_markup_mode=None,
    help="Reproducible design studies of actuator configurations for a segmented earthworm robot.",
)
config_app = typer.Typer(no_args_is_help=True, help="Inspect the composed configuration.")
mcap_app = typer.Typer(no_args_is_help=True, help="MCAP log utilities.")
app.add_typer(config_app, name="config")
app.add_typer(mcap_app, name="mcap")

OVERRIDES = typer.Argument(
    None, metavar="[OVERRIDES]...", help="Hydra overrides KEY=VALUE, see below.", show_default=False
)
PASSTHROUGH = {"allow_extra_args": False, "ignore_unknown_options": True}
ALIASES = {"objective": "reward.objective"}  # short forms of config keys: objective=cost_of_transport


def hydra_args(overrides: Optional[List[str]]) -> list[str]:
    """The overrides as Hydra reads them, short forms expanded: ``objective=X`` is ``reward.objective=X``."""
    out = []
    for item in overrides or []:
        key, eq, value = item.partition("=")
        out.append(f"{ALIASES[key]}={value}" if eq and key in ALIASES else item)
    return out


@contextmanager
def user_errors() -> Iterator[None]:
    """Bad input: one line on stderr, exit code 2, no traceback."""
    try:
        yield
    except WormoptError as exc:
        typer.echo(f"wormopt: error: {exc}", err=True)
        raise typer.Exit(2) from None
    except KeyboardInterrupt:  # Ctrl-C or SIGTERM outside a run's own handling: its record says interrupted
        typer.echo("wormopt: interrupted; run the same command again to resume", err=True)
        raise typer.Exit(130) from None


@app.command(
    context_settings=PASSTHROUGH,
    epilog=reference(
        [
            "wormopt oracle                  # all 2^N configurations, best per budget",
            "wormopt oracle budget=3         # the C(N,3) configurations with 3 actuators",
            "wormopt oracle mask=center5 dynamics.inactive=passive",
            "wormopt sweep method=exhaustive dynamics.n_segments=22 oracle.shards=4 oracle.shard=0..3",
            "wormopt oracle dynamics.n_segments=22 oracle.shards=4   # merge the 4 stored shards into oracle.csv",
        ],
        sections=(*PHYSICS, "oracle"),
    ),
)
def oracle(overrides: Optional[List[str]] = OVERRIDES) -> None:
    """Simulate every configuration the constraint allows; write oracle.csv and print the best per budget."""
    with user_errors():
        from wormopt.cli import render
        from wormopt.runs import launcher, oracle_task

        render.oracle(launcher.launch("oracle", oracle_task.run, hydra_args(overrides), check=oracle_task.check))


@app.command(
    context_settings=PASSTHROUGH,
    epilog=reference(
        [
            "wormopt simulate config=XXXXXXXXXXX",
            "wormopt simulate config=....XXXXX.. sim.trajectory_hz=200 hydra.run.dir=runs/mine",
        ]
    ),
)
def simulate(
    overrides: Optional[List[str]] = OVERRIDES,
    no_animation: bool = typer.Option(False, "--no-animation", help="Skip trajectory.mp4 and trajectory.gif."),
) -> None:
    """Steady-state velocity of one configuration: trajectory.mcap (Foxglove), kymograph.png, and the worm
    crawling as trajectory.mp4 and trajectory.gif."""
    with user_errors():
        from wormopt.cli import render
        from wormopt.runs import launcher, simulate_task

        args = [*hydra_args(overrides), *(["animation=false"] if no_animation else [])]
        render.simulate(launcher.launch("simulate", simulate_task.run, args, check=simulate_task.check))


@app.command(
    context_settings=PASSTHROUGH,
    epilog=reference(
        [
            "wormopt train                                  # full actuation (paper env)",
            "wormopt train mask=center5                     # segments 4..8 unavailable",
            "wormopt train budget=5 seed=2 ppo.total_timesteps=30000   # exactly 5 actuators (placement env)",
            "wormopt train resume=runs/train/RUN            # continue an interrupted or killed run exactly",
            "wormopt train resume=runs/train/RUN ppo.total_timesteps=80000   # ... and train it longer",
        ],
        sections=TRAINING,
        extra=(RESUME_HELP, "conf/ppo/paper.yaml says why each PPO value is what it is."),
    ),
)
def train(overrides: Optional[List[str]] = OVERRIDES) -> None:
    """One MaskablePPO run under a constraint; reports the learned configuration and its optimality gap."""
    with user_errors():
        from wormopt.cli import render
        from wormopt.record.record import Status
        from wormopt.runs import launcher, train_task

        args = train_task.resume_overrides(hydra_args(overrides))
        record = launcher.launch("train", train_task.run, args, check=train_task.check)
        render.train(record)
        if record.status is Status.interrupted:
            raise typer.Exit(130)  # the shell's code for Ctrl-C; the run can be resumed


@app.command(
    context_settings=PASSTHROUGH,
    epilog=reference(
        [
            "wormopt pretrain                               # the default family (conf/problems/default.yaml)",
            "wormopt pretrain problems=test pretrain.pool=128 ppo.total_timesteps=200000 sim.steady=detect",
            "wormopt pretrain resume=runs/pretrain/RUN      # continue an interrupted or killed run exactly",
            "wormopt search method=policy method.policy=runs/pretrain/RUN budget=5   # design with it",
        ],
        sections=(*TRAINING, "problems", "pretrain"),
        extra=(RESUME_HELP, "docs/design.md: the family, the policy's inputs, the reward's normalisation."),
    ),
)
def pretrain(overrides: Optional[List[str]] = OVERRIDES) -> None:
    """One placement policy across a family of design problems (problems=NAME); writes model.zip for method=policy."""
    with user_errors():
        from wormopt.record.record import Status
        from wormopt.runs import launcher, pretrain_task, train_task

        args = train_task.resume_overrides(hydra_args(overrides))
        record = launcher.launch("pretrain", pretrain_task.run, args, check=pretrain_task.check)
        result = record.to_json()
        typer.echo(
            f"{result['status']}: {result['timesteps']} timesteps on {result.get('problems_met')} of "
            f"{result['pool']} problems of family {result['family']}; {result.get('evaluations')} evaluations, "
            f"{result.get('cycles')} cycles, {result['wall_s']:.1f} s"
        )
        typer.echo(f"run directory: {record.run_dir}")
        if record.status is Status.interrupted:
            raise typer.Exit(130)  # the shell's code for Ctrl-C; the run can be resumed


@app.command(
    context_settings=PASSTHROUGH,
    epilog=reference(
        [
            "wormopt search method=ga budget=5",
            "wormopt search method=anneal dynamics.n_segments=20 budget=10 method.max_evaluations=2000 seed=3",
            "wormopt search method=ppo budget=5            # training, as wormopt train budget=5",
        ],
        extra=(
            "Cost: evaluations = distinct configurations simulated, cycles = the gait cycles behind them; the run "
            "directory gets anytime.csv, search.mcap (/search/anytime, /worm/*) and result.json.",
            "An interrupted search is not resumed: run it again, it starts from zero.",
        ),
        methods=True,
    ),
)
def search(overrides: Optional[List[str]] = OVERRIDES) -> None:
    """One search method (or ppo) under a cap of evaluations; reports its best configuration, cost and gap."""
    with user_errors():
        from wormopt.cli import render
        from wormopt.record.record import Status
        from wormopt.runs import launcher, search_task

        record = launcher.launch("search", search_task.run, hydra_args(overrides), check=search_task.check)
        render.search(record)
        if record.status is Status.interrupted:
            raise typer.Exit(130)


@app.command(
    context_settings=PASSTHROUGH,
    epilog=reference(
        [
            "wormopt sweep budget=1..10                       # ten runs, two at a time on a 2-core machine",
            "wormopt sweep mask=none,center2,center3,center5 seed=0..2",
            "wormopt sweep method=ppo,ga,anneal,greedy,random,tpe dynamics.n_segments=20 budget=10 seed=0..4",
            "wormopt sweep budget=3,5 hydra/launcher=submitit_slurm hydra.launcher.partition=cpu   # a cluster",
            "wormopt sweep --codesign codesign.method=grid budget=null oracle.shards=4 oracle.shard=0..3",
        ],
        sections=TRAINING,
        extra=(
            "a..b is an inclusive integer range; Hydra's range(), choice() and comma lists work too.",
            "Run the same sweep again to continue it: done jobs are kept, interrupted or killed ones resume.",
        ),
        methods=True,
    ),
)
def sweep(
    overrides: Optional[List[str]] = OVERRIDES,
    force: bool = typer.Option(False, "--force", help="Re-run jobs that already have a done run."),
    codesign: bool = typer.Option(
        False, "--codesign", help="Jobs are wormopt codesign runs (the truth grid's shards: oracle.shard=0..n-1)."
    ),
) -> None:
    """A Hydra multirun of training, search or co-design runs; jobs already done are skipped; a summary table."""
    with user_errors():
        from wormopt.cli import render
        from wormopt.runs import sweep as sweeps

        the_plan, rows = sweeps.run(hydra_args(overrides), force=force, codesign=codesign)
        render.sweep(the_plan.sweep_dir, rows)
        if any(r["status"] not in ("done", "skipped", "resumed") for r in rows):
            raise typer.Exit(1)


@app.command(
    context_settings=PASSTHROUGH,
    epilog=reference(
        [
            "wormopt calibrate target=study",
            "wormopt calibrate target=study calibrate.params=[gait.f,gait.a,gait.dphi] "
            "calibrate.options=[dynamics.inactive,dynamics.masked_as]",
            "wormopt calibrate target=my_robot      # ./conf/target/my_robot.yaml: rows of budget|mask|config, "
            "velocity_mps, pattern",
            "wormopt calibrate resume=runs/calibrate/RUN calibrate.max_evals=200   # continue, or go on further",
        ],
        extra=(
            "target=NAME (conf/target/NAME.yaml, or ./conf/target/NAME.yaml); calibrate.{params,options,bounds,"
            "method=scipy|optuna,max_evals}.",
        ),
    ),
)
def calibrate(overrides: Optional[List[str]] = OVERRIDES) -> None:
    """Fit model parameters and options to measured velocities; writes fitted.yaml and the residuals."""
    with user_errors():
        from wormopt.cli import render
        from wormopt.runs import calibrate_task, launcher, train_task

        args = train_task.resume_overrides(hydra_args(overrides))
        render.calibrate(launcher.launch("calibrate", calibrate_task.run, args, check=calibrate_task.check))


@app.command(
    context_settings=PASSTHROUGH,
    epilog=reference(
        [
            "wormopt codesign budget=5                              # CMA-ES over dphi, f, a; the oracle per gait",
            "wormopt codesign budget=5 reward=speed_minus_power codesign.method=joint",
            "wormopt codesign codesign.placement=....XXXXX.. codesign.failed=7   # recovery: re-tune the gait",
        ],
        extra=(
            "codesign.{free,bounds,method=nested|joint|ga|fixed,gaits,sigma0,trials,pop_size,inner,placement,failed}.",
        ),
    ),
)
def codesign(overrides: Optional[List[str]] = OVERRIDES) -> None:
    """Design the placement and the gait together within the actuators' limits; writes design.yaml."""
    with user_errors():
        from wormopt.codesign.outcome import summary
        from wormopt.runs import codesign_task, launcher

        record = launcher.launch("codesign", codesign_task.run, hydra_args(overrides), codesign_task.check)
        typer.echo(summary(record.to_json()))


@app.command()
def report(
    run_dirs: Optional[List[Path]] = typer.Argument(None, help="Run or sweep directories (default: runs/)."),
    out: Optional[Path] = typer.Option(
        None, "--out", "-o", help="Where the tables and figures go (default: report/ in the first run directory)."
    ),
    figures: bool = typer.Option(True, "--figures/--no-figures", help="Draw the PNG figures (the tables either way)."),
) -> None:
    """Tables 3 and 4 (CSV and Markdown) and figures from finished training runs, beside the study's numbers,
    the speed-energy fronts, and the methods comparison of search and training runs (methods.csv/md/png).
    Runs are grouped by constraint and by every setting key in which they differ (a column each)."""
    with user_errors():
        from wormopt.cli import render
        from wormopt.report.build import build_report

        render.report(build_report(run_dirs or [Path("runs")], out, draw=figures))


@app.command(
    epilog=examples_block(
        [
            "wormopt runs                                  # every run under runs/",
            "wormopt runs runs/sweep status=done budget=5",
            "wormopt runs command=train ppo.total_timesteps=30000 --csv",
        ]
    )
    + "\n\nA filter is KEY=VALUE on a result.json field (status, command, constraint, budget, seed, gap, ...) "
    "or a dotted config key; a key no run has is an error."
)
def runs(
    items: Optional[List[str]] = typer.Argument(
        None, metavar="RUN_DIRS_OR_FILTERS", help="Run directories (default: runs/) and KEY=VALUE filters."
    ),
    as_json: bool = typer.Option(False, "--json", help="One JSON list of runs, for scripts."),
    as_csv: bool = typer.Option(False, "--csv", help="CSV, one line per run, for scripts."),
) -> None:
    """List runs (any command) with status, constraint, seed, setting, result and directory."""
    with user_errors():
        from wormopt.cli import render
        from wormopt.report.listing import list_runs

        if as_json and as_csv:
            raise WormoptError("--json and --csv: choose one")
        rows, keys = list_runs(items or [])
        render.runs(rows, keys, "json" if as_json else "csv" if as_csv else "table")


@config_app.command(
    "show", context_settings=PASSTHROUGH, epilog=reference(["wormopt config show mask=center3 budget=2"])
)
def config_show(overrides: Optional[List[str]] = OVERRIDES) -> None:
    """Print the composed configuration as YAML."""
    with user_errors():
        from omegaconf import OmegaConf

        from wormopt.config.compose import compose

        cfg = compose(hydra_args(overrides))
        _check_problem(cfg)
        typer.echo(OmegaConf.to_yaml(cfg), nl=False)


@mcap_app.command("recover")
def mcap_recover(
    file: Path = typer.Argument(..., help="A truncated .mcap or a .mcap.part left by a killed run."),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="Where to write (default: beside it)."),
) -> None:
    """Rewrite the complete records of a truncated MCAP file as a valid one."""
    with user_errors():
        from wormopt.mcap import recover

        if not file.is_file():
            raise WormoptError(f"{file}: no such file")
        try:
            report = recover(file, out)
        except ValueError as exc:
            raise WormoptError(str(exc)) from None
        typer.echo(
            f"recovered {report.messages} messages into {report.path}"
            + (" (input was truncated)" if report.truncated else "")
        )


def _check_problem(cfg) -> None:
    from wormopt.config.resolve import Problem

    Problem.from_cfg(cfg)


def main() -> None:
    import gc

    try:
        app(prog_name="wormopt")
    finally:
        # numba's type system leaves about 100,000 objects; frozen, the interpreter's exit does not walk them
        # in its last collections (about 0.1 s of a quick command). Files, atexit handlers and exit codes are
        # untouched: this is not os._exit.
        gc.freeze()


if __name__ == "__main__":
    main()
