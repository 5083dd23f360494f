//! The `plugflow` command line.
//!
//! Exit status: 0 success; 1 the simulation failed (e.g. a solver did not converge), or
//! `sweep --collect` found a run not finished; 2 bad input (case file, `--set`, command-line usage, an occupied run folder, a
//! checkpoint that `resume` refuses).

use clap::{Parser, Subcommand};
use plugflow::case::Case;
use plugflow::run::{self, RunError, RunOptions};
use plugflow::sweep::{Axis, Shard, SweepError, SweepOptions};
use std::num::NonZeroUsize;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "plugflow",
    version,
    about = "Hard-sphere CFD-DEM simulation of plug conveying in a vertical pipe"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a case (no file: the paper's case, Ouyang, Sun & Yu 2003).
    Run {
        /// Case file (TOML); absent keys take the paper's values.
        case: Option<PathBuf>,
        /// Override a case key, e.g. --set gas.superficial_velocity=2.1 (repeatable).
        #[arg(long = "set", value_name = "SECTION.KEY=VALUE")]
        overrides: Vec<String>,
        /// Run folder (overrides output.dir).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print the full resolved case as TOML and exit.
        #[arg(long)]
        print_case: bool,
        /// Replace a finished run already in the run folder.
        #[arg(long)]
        overwrite: bool,
        /// Threads for a 3-D case's particle step (default: every core); the results
        /// are the same to the bit on any count. The slice runs on one.
        #[arg(long, value_name = "N")]
        threads: Option<NonZeroUsize>,
        /// No progress bar.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Continue a run that stopped or was killed, from its newest valid checkpoint.
    Resume {
        /// Run folder (holds case.toml, timeseries.csv and checkpoints/).
        dir: PathBuf,
        /// Threads for a 3-D run's particle step (default: every core; any count gives
        /// the same numbers as the run would have had).
        #[arg(long, value_name = "N")]
        threads: Option<NonZeroUsize>,
        /// No progress bar.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Redraw a run's pictures from its newest checkpoint (while it runs, or after).
    Plot {
        /// Run folder.
        dir: PathBuf,
    },
    /// Recompute a run's plug statistics and summary.json from its newest checkpoint.
    Analyze {
        /// Run folder.
        dir: PathBuf,
        /// Analysis window \[s\] (default: the case's `analysis.window_start` to the end).
        #[arg(long, num_args = 2, value_names = ["T0", "T1"])]
        window: Option<Vec<f64>>,
        /// Detect the plugs again at this 2-D solids fraction of a plug bin.
        #[arg(long)]
        threshold: Option<f64>,
    },
    /// Run a case over a grid of key values, in parallel, into one table (sweep.csv, sweep.md).
    ///
    /// Each run goes to OUT/<key>=<value>,...; started again, a sweep reuses the finished
    /// runs of the same case and resumes the stopped ones.
    Sweep {
        /// Base case (TOML); absent keys take the paper's values.
        case: Option<PathBuf>,
        /// A key and its values, e.g. --vary gas.superficial_velocity=2.1,2.5,2.9, or a
        /// range start:stop:step (2.1:3.3:0.4, exact decimal steps, stop included);
        /// repeatable: every combination is run, the first key varying slowest.
        #[arg(long = "vary", value_name = "SECTION.KEY=V1,V2,...", required = true)]
        axes: Vec<String>,
        /// Override a case key for every run (repeatable).
        #[arg(long = "set", value_name = "SECTION.KEY=VALUE")]
        overrides: Vec<String>,
        /// Folder for the runs and the table.
        #[arg(long, default_value = "out/sweep")]
        out: PathBuf,
        /// Runs at a time (default: one per core).
        #[arg(long, default_value_t = 0)]
        jobs: usize,
        /// Run again the finished runs in the folder.
        #[arg(long)]
        overwrite: bool,
        /// Run only the I-th of N fixed shares of the grid (the runs, dearest first, dealt
        /// round-robin) and write its table as sweep-shard-I-of-N.csv, e.g. one task of a
        /// cluster's job array: --shard $SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT.
        #[arg(long, value_name = "I/N")]
        shard: Option<String>,
        /// Run nothing: write sweep.csv and sweep.md from the finished runs in the folder
        /// (after the shards); exit status 1 if some run has not finished.
        #[arg(long, conflicts_with_all = ["shard", "overwrite"])]
        collect: bool,
        /// No progress bars and no table on the terminal.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Run the paper's five cases in parallel and print its Table 2 beside plugflow's.
    Paper {
        /// Base case (TOML); N and U_g are set per case.
        case: Option<PathBuf>,
        /// Override a case key for all five runs (repeatable).
        #[arg(long = "set", value_name = "SECTION.KEY=VALUE")]
        overrides: Vec<String>,
        /// Folder for the five runs and the table.
        #[arg(long, default_value = "out/paper")]
        out: PathBuf,
        /// Replace finished runs in the folder.
        #[arg(long)]
        overwrite: bool,
        /// No progress bars.
        #[arg(long, short)]
        quiet: bool,
    },
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    // Only the commands that step runs stop at a step; the others keep Ctrl-C's default.
    if matches!(
        cli.command,
        Command::Run { .. }
            | Command::Resume { .. }
            | Command::Sweep { collect: false, .. }
            | Command::Paper { .. }
    ) {
        stop_on_ctrl_c();
    }
    match cli.command {
        Command::Run {
            case,
            overrides,
            out,
            print_case,
            overwrite,
            threads,
            quiet,
        } => {
            let case = match Case::load(case.as_deref(), &overrides) {
                Ok(case) => case,
                Err(e) => return fail(&RunError::Case(e)),
            };
            if print_case {
                print!("{}", case.to_toml());
                return ExitCode::SUCCESS;
            }
            let options = RunOptions {
                dir: out.unwrap_or_else(|| PathBuf::from(&case.output.dir)),
                overwrite,
                progress: !quiet,
                threads: threads_or_every_core(threads),
            };
            if case.pipe.shape.solid().is_some() {
                return match run::run3d(&case, &options) {
                    Ok(summary) => {
                        if !quiet {
                            println!("{}", summary.brief());
                        }
                        ExitCode::SUCCESS
                    }
                    Err(e) => fail(&e),
                };
            }
            match run::run(&case, &options) {
                Ok(summary) => {
                    if !quiet {
                        println!("{}", summary.brief());
                    }
                    ExitCode::SUCCESS
                }
                Err(e) => fail(&e),
            }
        }
        Command::Plot { dir } => match run::plot(&dir) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => fail(&e),
        },
        Command::Analyze {
            dir,
            window,
            threshold,
        } => {
            let window = window.map(|w| (w[0], w[1]));
            match run::analyze(&dir, window, threshold) {
                Ok(stats) => {
                    println!(
                        "{}",
                        serde_json::to_string_pretty(&stats).expect("serializes")
                    );
                    ExitCode::SUCCESS
                }
                Err(e) => fail(&e),
            }
        }
        Command::Resume {
            dir,
            threads,
            quiet,
        } => {
            let brief = if run::folder_is_three_d(&dir) {
                let threads = threads_or_every_core(threads);
                run::resume3d(&dir, !quiet, threads).map(|summary| summary.brief())
            } else {
                run::resume(&dir, !quiet).map(|summary| summary.brief())
            };
            match brief {
                Ok(brief) => {
                    if !quiet {
                        println!("{brief}");
                    }
                    ExitCode::SUCCESS
                }
                Err(e) => fail(&e),
            }
        }
        Command::Paper {
            case,
            overrides,
            out,
            overwrite,
            quiet,
        } => paper(case, overrides, out, overwrite, !quiet),
        Command::Sweep {
            case,
            axes,
            overrides,
            out,
            jobs,
            overwrite,
            shard,
            collect,
            quiet,
        } => {
            let options = SweepOptions {
                dir: out,
                overwrite,
                jobs,
                progress: !quiet,
            };
            let share = match shard.as_deref().map(Shard::parse).transpose() {
                Ok(Some(shard)) => Share::Shard(shard),
                Ok(None) if collect => Share::Collect,
                Ok(None) => Share::All,
                Err(e) => return fail_runs(&e),
            };
            match sweep(case, &axes, &overrides, share, &options) {
                Ok(()) => ExitCode::SUCCESS,
                Err(e) => fail_runs(&e),
            }
        }
    }
}

/// `--threads`, or every core the process may use.
fn threads_or_every_core(threads: Option<NonZeroUsize>) -> usize {
    threads
        .or_else(|| std::thread::available_parallelism().ok())
        .map_or(1, NonZeroUsize::get)
}

/// What part of its grid a `plugflow sweep` carries out.
enum Share {
    /// Every run (no `--shard`, no `--collect`).
    All,
    /// `--shard I/N`.
    Shard(Shard),
    /// `--collect`: none; the table of the finished runs.
    Collect,
}

/// Checks the arguments and the whole grid, then carries out `share` of it.
fn sweep(
    case: Option<PathBuf>,
    axes: &[String],
    overrides: &[String],
    share: Share,
    options: &SweepOptions,
) -> Result<(), SweepError> {
    let axes = axes
        .iter()
        .map(|a| Axis::parse(a))
        .collect::<Result<Vec<_>, _>>()?;
    let text = Case::read_text(case.as_deref())?;
    let runs = plugflow::sweep::grid(&text, overrides, &axes)?;
    match share {
        Share::All => plugflow::sweep::run_sweep(runs, &axes, options),
        Share::Shard(shard) => plugflow::sweep::run_shard(runs, &axes, shard, options),
        Share::Collect => plugflow::sweep::collect(runs, &axes, options),
    }
    .map(|_| ())
}

fn paper(
    case: Option<PathBuf>,
    overrides: Vec<String>,
    out: PathBuf,
    overwrite: bool,
    progress: bool,
) -> ExitCode {
    let case = match Case::load(case.as_deref(), &overrides) {
        Ok(case) => case,
        Err(e) => return fail(&RunError::Case(e)),
    };
    match plugflow::paper::run_paper(&case, &out, overwrite, progress) {
        Ok(_) => ExitCode::SUCCESS,
        Err(e) => fail_runs(&e),
    }
}

/// Ctrl-C asks every run to save a checkpoint at its next step and stop (exit status
/// 130); a second Ctrl-C quits at once.
fn stop_on_ctrl_c() {
    let handler = || {
        if run::stop_requested() {
            std::process::exit(130);
        }
        run::request_stop();
        eprintln!(
            "\nplugflow: stopping after this step with a checkpoint (Ctrl-C again to quit at once)"
        );
    };
    if let Err(e) = ctrlc::set_handler(handler) {
        eprintln!("plugflow: warning: Ctrl-C will not save a checkpoint: {e}");
    }
}

/// [`fail`] for the commands that carry out several runs.
fn fail_runs(error: &SweepError) -> ExitCode {
    eprintln!("plugflow: error: {error}");
    ExitCode::from(error.exit_status())
}

fn fail(error: &RunError) -> ExitCode {
    eprintln!("plugflow: error: {error}");
    ExitCode::from(error.exit_status())
}
