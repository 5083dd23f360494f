//! `plugflow sweep`: one case run over a grid of key values, the runs in parallel (one
//! per core, or `--jobs`), each in its own folder, with one table of the figures a
//! designer needs (`sweep.csv`, `sweep.md`).
//!
//! Every run of the grid is checked before any starts, so a bad value writes nothing.
//! A sweep started again in the same folder takes the finished runs of the same case
//! from their `summary.json`, resumes the ones that stopped from their newest
//! checkpoint, and runs the rest: a crash or Ctrl-C loses at most the unfinished part
//! of the runs in flight.
//!
//! A sweep can be spread over a cluster's scheduler: `--shard I/N` runs only the I-th
//! of N fixed shares of the grid ([`Shard::share`]) and writes its table as
//! `sweep-shard-I-of-N.csv`; `--collect` then runs nothing and writes `sweep.csv` from
//! the run folders' summaries ([`collect`]). Shards of one sweep may start at the same
//! moment over one folder because none of them writes or judges anything outside its
//! own share: every shard checks the whole grid (pure, it reads no folder), but looks
//! only at the folders of its own runs (a folder holding another case is refused by the
//! shard it belongs to), and the sweep folder itself holds no record of the sweep, only
//! the run folders and the tables, each table of its own name. The sweep folder is
//! made with `create_dir_all`, which takes a folder made meanwhile by another process
//! as made. Nothing locks: two processes of the same shard, or shards of different `N`
//! or arguments, must not share a folder at one time.

use crate::case::{Case, CaseError};
use crate::output::{checkpoint, write_atomic};
use crate::run::{resume_with_bar, run_with_bar, RunError, RunOptions, Summary};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Why a sweep did not start or did not finish.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// A `--vary` argument that is not `section.key=v1,v2,...`.
    #[error("--vary {argument:?}: {reason}")]
    Vary { argument: String, reason: String },
    /// The base case (file or `--set`).
    #[error(transparent)]
    Case(#[from] CaseError),
    /// One run of the grid is not a valid case.
    #[error("sweep run {label}: {source}")]
    RunCase { label: String, source: CaseError },
    /// One run of the grid cannot start (e.g. its particles do not fit).
    #[error("sweep run {label}: {source}")]
    RunStart {
        label: String,
        source: crate::simulation::SimulationError,
    },
    /// A `--shard` value that is not `I/N` with `1 <= I <= N`.
    #[error("--shard {value:?}: {reason}")]
    Shard { value: String, reason: String },
    /// `--collect` from a folder that does not exist.
    #[error("--collect: {} does not exist (give the --out of the sweep to collect)", dir.display())]
    NothingToCollect { dir: PathBuf },
    /// Runs of the grid whose folders hold no finished run (`--collect`).
    #[error("{} of {total} runs have not finished (no summary.json of their case to the last step; run their shards again, then --collect):{}", missing.len(), list_labels(missing))]
    Missing { total: usize, missing: Vec<String> },
    /// A run folder holds something this sweep must not overwrite.
    #[error("sweep run {label}: {reason}")]
    Occupied { label: String, reason: String },
    /// Some runs failed (the others finished and are in the table).
    #[error("{} of {total} runs failed:{}", failed.len(), list_failures(failed))]
    Failed {
        total: usize,
        failed: Vec<(String, RunError)>,
    },
    /// Stopped on request (Ctrl-C): the runs in flight saved a checkpoint.
    #[error("sweep stopped: {stopped} runs saved a checkpoint, {left} did not start and {} failed; run the same command again to continue{}", failed.len(), list_failures(failed))]
    Stopped {
        stopped: usize,
        left: usize,
        failed: Vec<(String, RunError)>,
    },
    #[error("writing {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

fn list_failures(failed: &[(String, RunError)]) -> String {
    failed.iter().fold(String::new(), |mut s, (label, e)| {
        let _ = write!(s, "\n  {label}: {e}");
        s
    })
}

fn list_labels(labels: &[String]) -> String {
    labels.iter().fold(String::new(), |mut s, label| {
        let _ = write!(s, "\n  {label}");
        s
    })
}

impl SweepError {
    /// Exit status: 2 for bad input, 1 for a failure during a run.
    pub fn exit_status(&self) -> u8 {
        match self {
            SweepError::Vary { .. }
            | SweepError::Case(_)
            | SweepError::RunCase { .. }
            | SweepError::Shard { .. }
            | SweepError::NothingToCollect { .. }
            | SweepError::Occupied { .. } => 2,
            SweepError::RunStart { source, .. } => {
                if source.is_bad_input() {
                    2
                } else {
                    1
                }
            }
            SweepError::Failed { .. } | SweepError::Missing { .. } => 1,
            SweepError::Io { .. } => 1,
            SweepError::Stopped { .. } => 130,
        }
    }
}

/// One varied key and its values, as typed.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// `section.key`.
    pub key: String,
    pub values: Vec<String>,
}

impl Axis {
    /// Reads `section.key=v1,v2,...` (values as `--set` reads them; no value may be
    /// empty or hold a path separator, since values name the run folders).
    pub fn parse(argument: &str) -> Result<Axis, SweepError> {
        let fail = |reason: &str| SweepError::Vary {
            argument: argument.to_string(),
            reason: reason.to_string(),
        };
        let (key, list) = argument
            .split_once('=')
            .ok_or_else(|| fail("expected section.key=v1,v2,..."))?;
        let key = key.trim();
        let well_formed = key
            .split_once('.')
            .is_some_and(|(s, k)| !s.is_empty() && !k.is_empty() && !k.contains('.'));
        if !well_formed {
            return Err(fail(
                "expected section.key=v1,v2,..., e.g. gas.superficial_velocity=2.1,2.9",
            ));
        }
        if key == "output.dir" {
            return Err(fail("the sweep names each run's folder itself (use --out)"));
        }
        let values: Vec<String> = if list.contains(':') {
            decimal_range(list).map_err(|reason| fail(&reason))?
        } else {
            list.split(',').map(|v| v.trim().to_string()).collect()
        };
        if values.iter().any(String::is_empty) {
            return Err(fail(
                "every value must be given (no empty entry in the list)",
            ));
        }
        if let Some(v) = values.iter().find(|v| !names_a_folder(v)) {
            return Err(fail(&format!(
                "value {v:?} cannot name a run folder: no path separators, quotes, \
                 <>|?* or control characters, and no trailing dot or space \
                 (write strings bare: collisions.scheme=simplified,event-driven)"
            )));
        }
        for (i, v) in values.iter().enumerate() {
            if values[..i].contains(v) {
                return Err(fail(&format!("value {v} is listed twice")));
            }
        }
        Ok(Axis {
            key: key.to_string(),
            values,
        })
    }
}

/// Whether a value can be part of a folder name on Linux, macOS and Windows alike.
fn names_a_folder(v: &str) -> bool {
    let forbidden = |c: char| "/\\\":<>|?*".contains(c) || c.is_control();
    !v.contains(forbidden) && !v.ends_with(['.', ' ']) && v != "." && v != ".."
}

/// The values of `start:stop:step` (plain decimals, `step > 0`): `start`, `start + step`,
/// ... up to `stop` inclusive, computed in integers of the finest decimal place given so
/// that `2.0:3.0:0.1` gives `2.0, 2.1, ..., 3.0` exactly, each written with that many
/// decimals.
fn decimal_range(text: &str) -> Result<Vec<String>, String> {
    const MOST: i64 = 1000;
    let parts: Vec<&str> = text.split(':').map(str::trim).collect();
    let [start, stop, step] = parts[..] else {
        return Err("a range is start:stop:step, e.g. 2.1:3.3:0.4".into());
    };
    let decimals = |v: &str| v.split_once('.').map_or(0, |(_, f)| f.len());
    let places = decimals(start).max(decimals(stop)).max(decimals(step));
    let scaled = |v: &str| -> Result<i64, String> {
        let (negative, digits) = v.strip_prefix('-').map_or((false, v), |d| (true, d));
        let (whole, fraction) = digits.split_once('.').unwrap_or((digits, ""));
        let plain = !whole.is_empty()
            && (whole.chars().chain(fraction.chars())).all(|c| c.is_ascii_digit())
            && places <= 12;
        let padded = format!("{whole}{fraction:0<places$}");
        let value: i64 = (padded.parse().ok())
            .filter(|_| plain)
            .ok_or_else(|| format!("{v:?} in a range must be a plain decimal number"))?;
        Ok(if negative { -value } else { value })
    };
    let (first, last, by) = (scaled(start)?, scaled(stop)?, scaled(step)?);
    if by <= 0 || last < first {
        return Err("a range needs step > 0 and stop >= start".into());
    }
    let count = last
        .checked_sub(first)
        .map(|span| span / by + 1)
        .filter(|&count| count <= MOST)
        .ok_or_else(|| format!("a range of more than {MOST} values"))?;
    let scale = 10i64.pow(places as u32);
    Ok((0..count)
        .map(|i| {
            let v = first + i * by;
            let sign = if v < 0 { "-" } else { "" };
            let (whole, fraction) = (v.abs() / scale, v.abs() % scale);
            if places == 0 {
                format!("{sign}{whole}")
            } else {
                format!("{sign}{whole}.{fraction:0places$}")
            }
        })
        .collect())
}

/// Longest run label: a folder name (most file systems allow 255 bytes).
const MAX_LABEL: usize = 255;

/// One run of the grid.
#[derive(Debug, Clone)]
pub struct SweepRun {
    /// `key=value` of each axis, joined by `,`: also the run folder's name.
    pub label: String,
    /// The value of each axis, in axis order.
    pub values: Vec<String>,
    pub case: Case,
}

/// The grid of runs: every combination of the axes' values (the first axis varies
/// slowest), each case `base` with `overrides` and then the axis values applied.
pub fn grid(
    base_text: &str,
    overrides: &[String],
    axes: &[Axis],
) -> Result<Vec<SweepRun>, SweepError> {
    // The base alone is not checked: a key's valid values may depend on a varied one.
    check_axes(overrides, axes)?;
    let combinations = axes.iter().fold(vec![Vec::new()], |done, axis| {
        let mut next = Vec::with_capacity(done.len() * axis.values.len());
        for start in &done {
            for v in &axis.values {
                let mut c: Vec<String> = start.clone();
                c.push(v.clone());
                next.push(c);
            }
        }
        next
    });
    combinations
        .into_iter()
        .map(|values| {
            let settings: Vec<String> = (axes.iter().zip(&values))
                .map(|(a, v)| format!("{}={v}", a.key))
                .collect();
            let label = settings.join(",");
            if label.len() > MAX_LABEL {
                return Err(SweepError::Vary {
                    argument: label,
                    reason: format!(
                        "names a run folder longer than {MAX_LABEL} bytes; vary fewer keys per sweep"
                    ),
                });
            }
            let all: Vec<String> = overrides.iter().cloned().chain(settings).collect();
            let case = Case::from_toml_with_overrides(base_text, &all).map_err(|source| {
                SweepError::RunCase {
                    label: label.clone(),
                    source,
                }
            })?;
            Ok(SweepRun {
                label,
                values,
                case,
            })
        })
        .collect::<Result<Vec<_>, SweepError>>()
        .and_then(check_runs)
}

/// Refuses a grid with two runs of the same case (`3` and `3.0`), two labels that a
/// case-insensitive file system would take for one folder, or a run that cannot start
/// (its initial layout is built, as the run would build it, then dropped).
pub(crate) fn check_runs(runs: Vec<SweepRun>) -> Result<Vec<SweepRun>, SweepError> {
    for (i, run) in runs.iter().enumerate() {
        let twin = runs[..i]
            .iter()
            .find(|r| r.case == run.case || r.label.eq_ignore_ascii_case(&run.label));
        if let Some(twin) = twin {
            return Err(SweepError::Vary {
                argument: run.label.clone(),
                reason: format!("is the same run as {} (one folder, one case)", twin.label),
            });
        }
        if run.case.pipe.shape.solid().is_some() {
            // A 3-D case is checked whole by its validation (the sizes, the count
            // that fits); its start is not built here (a pour would run).
            continue;
        }
        crate::simulation::Simulation::check(&crate::case::build::setup(&run.case)).map_err(
            |source| SweepError::RunStart {
                label: run.label.clone(),
                source,
            },
        )?;
    }
    Ok(runs)
}

/// At least one axis, each key varied once and not also set.
fn check_axes(overrides: &[String], axes: &[Axis]) -> Result<(), SweepError> {
    let fail = |argument: &str, reason: &str| SweepError::Vary {
        argument: argument.to_string(),
        reason: reason.to_string(),
    };
    if axes.is_empty() {
        return Err(fail("", "give at least one --vary section.key=v1,v2,..."));
    }
    for (i, axis) in axes.iter().enumerate() {
        if axes[..i].iter().any(|a| a.key == axis.key) {
            return Err(fail(&axis.key, "this key is varied twice"));
        }
        let set = |o: &String| o.split_once('=').is_some_and(|(k, _)| k.trim() == axis.key);
        if overrides.iter().any(set) {
            return Err(fail(&axis.key, "this key is also given with --set"));
        }
    }
    Ok(())
}

/// One of `count` fixed, disjoint shares of a grid (`--shard index/count`), so that a
/// sweep can be spread over the tasks of a cluster's job array.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// From 1 to `count`.
    pub index: usize,
    pub count: usize,
}

impl Shard {
    /// Reads `I/N`: two whole numbers with `1 <= I <= N`.
    pub fn parse(value: &str) -> Result<Shard, SweepError> {
        const ALLOWED: &str =
            "expected I/N, whole numbers with 1 <= I <= N (shard I of N), e.g. --shard 2/3";
        let fail = |reason: &str| SweepError::Shard {
            value: value.to_string(),
            reason: format!("{reason}; {ALLOWED}"),
        };
        let number = |part: &str| -> Option<usize> {
            let digits = !part.is_empty() && part.chars().all(|c| c.is_ascii_digit());
            part.parse().ok().filter(|_| digits)
        };
        let (i, n) = value
            .split_once('/')
            .ok_or_else(|| fail("no '/' between I and N"))?;
        let (Some(index), Some(count)) = (number(i.trim()), number(n.trim())) else {
            return Err(fail("I and N must be whole numbers"));
        };
        if count == 0 || index == 0 || index > count {
            return Err(fail(&format!("shard {index} of {count} does not exist")));
        }
        Ok(Shard { index, count })
    }

    /// The positions in `runs` of this shard's share, in grid order: the runs, ordered
    /// as the sweep queues them (the dearest first by particle-steps, equal costs by
    /// label), are dealt round-robin, the `j`-th to shard `j mod count + 1`, so the
    /// shares depend on the grid alone (not on which runs are finished, nor on the
    /// machine), are disjoint, cover the grid, differ in size by at most one, and each
    /// gets its part of the dearest runs.
    pub fn share(&self, runs: &[SweepRun]) -> Vec<usize> {
        let mut mine: Vec<usize> = (dearest_order(runs).into_iter().enumerate())
            .filter(|(j, _)| j % self.count + 1 == self.index)
            .map(|(_, i)| i)
            .collect();
        mine.sort_unstable();
        mine
    }

    /// Name of the shard's tables, without extension: `sweep-shard-I-of-N`.
    pub fn table_name(&self) -> String {
        format!("sweep-shard-{}-of-{}", self.index, self.count)
    }
}

/// How a sweep is carried out.
#[derive(Debug, Clone)]
pub struct SweepOptions {
    /// Folder of the sweep: one subfolder per run, and the tables.
    pub dir: PathBuf,
    /// Run again even the finished runs of the same case.
    pub overwrite: bool,
    /// Runs at a time (0: one per core).
    pub jobs: usize,
    pub progress: bool,
}

/// What a run's folder holds when the sweep starts.
#[derive(Debug, Clone, PartialEq)]
enum Start {
    /// Run it from the start, replacing whatever the folder holds (checked to be
    /// nothing, a run of this case without a checkpoint, or `--overwrite`).
    Run,
    /// A run of this case that stopped: go on from its newest checkpoint.
    Resume,
    /// A finished run of this case.
    Done(Box<Summary>),
}

/// How each run of the table came about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    Ran,
    Resumed,
    /// Taken from a finished run in the folder.
    Reused,
    /// Stopped on request, with a checkpoint (resumed next time).
    Stopped,
    /// Not started, a stop having been requested (run next time).
    NotStarted,
    Failed,
    /// No finished run in its folder when the table was collected (`--collect`).
    Missing,
}

impl Status {
    fn name(self) -> &'static str {
        match self {
            Status::Ran => "ran",
            Status::Resumed => "resumed",
            Status::Reused => "reused",
            Status::Stopped => "stopped",
            Status::NotStarted => "not started",
            Status::Failed => "failed",
            Status::Missing => "missing",
        }
    }
}

/// One row of the sweep's table.
#[derive(Debug, Clone)]
pub struct SweepResult {
    pub run: SweepRun,
    pub status: Status,
    pub summary: Option<Summary>,
}

/// Runs the grid into `options.dir`, writes `sweep.csv` and `sweep.md` there (also when
/// some runs failed or were stopped) and returns the rows, or what went wrong.
pub fn run_sweep(
    runs: Vec<SweepRun>,
    axes: &[Axis],
    options: &SweepOptions,
) -> Result<Vec<SweepResult>, SweepError> {
    let done = carry_out_all(runs, options)?;
    write_tables(axes, &done.results, options, "sweep")?;
    done.into_result()
}

/// Runs only `shard`'s share of the grid ([`Shard::share`]; the whole grid was checked
/// when it was built) into `options.dir`, as [`run_sweep`] would, and writes its table
/// as `sweep-shard-I-of-N.csv` and `.md`: shards of one sweep started together never
/// write the same file or folder.
pub fn run_shard(
    runs: Vec<SweepRun>,
    axes: &[Axis],
    shard: Shard,
    options: &SweepOptions,
) -> Result<Vec<SweepResult>, SweepError> {
    let mut mine = vec![false; runs.len()];
    for i in shard.share(&runs) {
        mine[i] = true;
    }
    let runs: Vec<SweepRun> = (runs.into_iter().zip(mine))
        .filter_map(|(run, mine)| mine.then_some(run))
        .collect();
    let done = carry_out_all(runs, options)?;
    write_tables(axes, &done.results, options, &shard.table_name())?;
    done.into_result()
}

/// Runs nothing: reads each run's finished `summary.json` in `options.dir` (status
/// `reused`, as a sweep started again takes it) and writes `sweep.csv` and `sweep.md`
/// as [`run_sweep`] would have, once the shards are done. A run not finished is
/// `missing` (an error, after the tables are written); a folder holding another case is
/// refused, as a sweep refuses it, before anything is written. `options.overwrite` and
/// `options.jobs` are not consulted.
pub fn collect(
    runs: Vec<SweepRun>,
    axes: &[Axis],
    options: &SweepOptions,
) -> Result<Vec<SweepResult>, SweepError> {
    let dir = &options.dir;
    if !dir.is_dir() {
        return Err(SweepError::NothingToCollect { dir: dir.clone() });
    }
    let starts = (runs.iter())
        .map(|r| start_of(r, &dir.join(&r.label), false))
        .collect::<Result<Vec<_>, _>>()?;
    let results: Vec<SweepResult> = (runs.into_iter().zip(starts))
        .map(|(run, start)| match start {
            Start::Done(summary) => SweepResult {
                run,
                status: Status::Reused,
                summary: Some(*summary),
            },
            Start::Run | Start::Resume => SweepResult {
                run,
                status: Status::Missing,
                summary: None,
            },
        })
        .collect();
    write_tables(axes, &results, options, "sweep")?;
    let missing: Vec<String> = (results.iter())
        .filter(|r| r.status == Status::Missing)
        .map(|r| r.run.label.clone())
        .collect();
    if missing.is_empty() {
        Ok(results)
    } else {
        Err(SweepError::Missing {
            total: results.len(),
            missing,
        })
    }
}

/// Writes `name.md` and `name.csv` of `results` in `options.dir` (each atomically) and
/// prints the Markdown table unless `options.progress` is off.
fn write_tables(
    axes: &[Axis],
    results: &[SweepResult],
    options: &SweepOptions,
    name: &str,
) -> Result<(), SweepError> {
    let md = markdown_table(axes, results);
    let csv = csv_table(axes, results);
    for (extension, text) in [("md", &md), ("csv", &csv)] {
        let path = options.dir.join(format!("{name}.{extension}"));
        write_atomic(&path, text.as_bytes()).map_err(|source| SweepError::Io { path, source })?;
    }
    if options.progress {
        print!("{md}");
    }
    Ok(())
}

/// What became of every run of a sweep.
pub struct Carried {
    /// One row per run, in the order given.
    pub results: Vec<SweepResult>,
    failed: Vec<(String, RunError)>,
    stopped: usize,
    left: usize,
}

impl Carried {
    /// The rows if every run finished; otherwise why not.
    pub fn into_result(self) -> Result<Vec<SweepResult>, SweepError> {
        if self.stopped + self.left > 0 {
            Err(SweepError::Stopped {
                stopped: self.stopped,
                left: self.left,
                failed: self.failed,
            })
        } else if self.failed.is_empty() {
            Ok(self.results)
        } else {
            Err(SweepError::Failed {
                total: self.results.len(),
                failed: self.failed,
            })
        }
    }
}

/// Runs, resumes or reuses every run into `options.dir/<label>`, `options.jobs` at a
/// time. Every folder is looked at first: a refusal (a folder holding another case)
/// returns before anything is written.
pub fn carry_out_all(runs: Vec<SweepRun>, options: &SweepOptions) -> Result<Carried, SweepError> {
    let dir = &options.dir;
    let starts = runs
        .iter()
        .map(|r| start_of(r, &dir.join(&r.label), options.overwrite))
        .collect::<Result<Vec<_>, _>>()?;
    std::fs::create_dir_all(dir).map_err(|source| SweepError::Io {
        path: dir.clone(),
        source,
    })?;
    let bars = options.progress.then(indicatif::MultiProgress::new);
    let outcomes = dearest_first(&runs, starts, options.jobs, |run, start| {
        carry_out(run, start, dir, bars.as_ref())
    });
    let mut done = Carried {
        results: Vec::with_capacity(runs.len()),
        failed: Vec::new(),
        stopped: 0,
        left: 0,
    };
    for (run, outcome) in runs.into_iter().zip(outcomes) {
        let (status, summary) = match outcome {
            Outcome::Finished(status, summary) => (status, Some(*summary)),
            Outcome::Stopped => {
                done.stopped += 1;
                (Status::Stopped, None)
            }
            Outcome::NotStarted => {
                done.left += 1;
                (Status::NotStarted, None)
            }
            Outcome::Failed(e) => {
                done.failed.push((run.label.clone(), e));
                (Status::Failed, None)
            }
        };
        done.results.push(SweepResult {
            run,
            status,
            summary,
        });
    }
    Ok(done)
}

/// The cost of a run in particle-steps, by which runs are queued and shards dealt.
fn cost(run: &SweepRun) -> f64 {
    let steps = run.case.time.duration / run.case.time.step;
    // A gas-only run costs about as much as a few hundred particles.
    (run.case.particles.count as f64 + 300.0) * steps
}

/// The positions of `runs`, the dearest first ([`cost`]), runs of equal cost in the
/// order of their labels: a pure function of the grid (labels are distinct), so every
/// process that reads the same arguments orders the runs alike.
fn dearest_order(runs: &[SweepRun]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..runs.len()).collect();
    order.sort_by(|&a, &b| {
        (cost(&runs[b]).total_cmp(&cost(&runs[a]))).then_with(|| runs[a].label.cmp(&runs[b].label))
    });
    order
}

/// `work` on every run, `jobs` at a time (0: one per core), the dearest first by
/// particle-steps ([`dearest_order`]), so that the runs finishing last are short ones
/// and the cores stay busy to the end; the outcomes in the runs' order.
fn dearest_first(
    runs: &[SweepRun],
    starts: Vec<Start>,
    jobs: usize,
    work: impl Fn(&SweepRun, Start) -> Outcome + Sync,
) -> Vec<Outcome> {
    let mut starts: Vec<Option<Start>> = starts.into_iter().map(Some).collect();
    // Popped from the end: the cheapest first in the vector.
    let queue: Vec<(usize, Start)> = (dearest_order(runs).into_iter().rev())
        .map(|i| (i, starts[i].take().expect("each run once")))
        .collect();
    let queue = std::sync::Mutex::new(queue);
    let outcomes = std::sync::Mutex::new((0..runs.len()).map(|_| None).collect::<Vec<_>>());
    let threads = if jobs == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        jobs
    };
    std::thread::scope(|scope| {
        for _ in 0..threads.min(runs.len()) {
            scope.spawn(|| loop {
                let Some((i, start)) = queue.lock().expect("no panic holds it").pop() else {
                    return;
                };
                let outcome = work(&runs[i], start);
                outcomes.lock().expect("no panic holds it")[i] = Some(outcome);
            });
        }
    });
    (outcomes
        .into_inner()
        .expect("no panic holds it")
        .into_iter())
    .map(|o| o.expect("every run taken"))
    .collect()
}

/// What to do with run `run` in `folder`; refuses a folder that holds another case.
fn start_of(run: &SweepRun, folder: &Path, overwrite: bool) -> Result<Start, SweepError> {
    let checkpoints = checkpoint::list(folder).unwrap_or_default();
    let holds_run = ["summary.json", "timeseries.csv", "case.toml"]
        .iter()
        .any(|f| folder.join(f).exists())
        || !checkpoints.is_empty();
    if !holds_run {
        return Ok(Start::Run);
    }
    let same_case = Case::load(Some(&folder.join("case.toml")), &[]).is_ok_and(|c| c == run.case);
    if overwrite {
        return Ok(Start::Run);
    }
    if !same_case {
        return Err(SweepError::Occupied {
            label: run.label.clone(),
            reason: format!(
                "{} holds a run of another case (or none readable); choose another --out, or pass --overwrite",
                folder.display()
            ),
        });
    }
    if let Some(done) = finished_summary(folder, run) {
        return Ok(Start::Done(Box::new(done)));
    }
    // Not finished (or its summary unreadable): from the newest checkpoint, if any.
    Ok(if checkpoints.is_empty() {
        Start::Run
    } else {
        Start::Resume
    })
}

/// The summary of a run of `run`'s case that went to its end, if `folder` holds one.
fn finished_summary(folder: &Path, run: &SweepRun) -> Option<Summary> {
    let text = std::fs::read_to_string(folder.join("summary.json")).ok()?;
    let summary: Summary = serde_json::from_str(&text).ok()?;
    (summary.steps == crate::run::total_steps(&run.case)).then_some(summary)
}

/// What became of one run of the sweep.
enum Outcome {
    Finished(Status, Box<Summary>),
    /// Stopped on request, with a checkpoint.
    Stopped,
    /// Not started: a stop had been requested.
    NotStarted,
    Failed(RunError),
}

/// Runs, resumes or reuses one run (after a stop request, only reuses).
fn carry_out(
    run: &SweepRun,
    start: Start,
    dir: &Path,
    bars: Option<&indicatif::MultiProgress>,
) -> Outcome {
    let folder = dir.join(&run.label);
    let bar = || {
        bars.map_or_else(indicatif::ProgressBar::hidden, |b| {
            b.add(indicatif::ProgressBar::new(0))
        })
    };
    let (status, result) = match start {
        Start::Done(summary) => return Outcome::Finished(Status::Reused, summary),
        _ if crate::run::stop_requested() => return Outcome::NotStarted,
        Start::Run => {
            let options = RunOptions {
                dir: folder.clone(),
                overwrite: true,
                progress: false,
                threads: 1,
            };
            (
                Status::Ran,
                run_with_bar(&run.case, &options, bar(), &run.label),
            )
        }
        Start::Resume => (Status::Resumed, resume_with_bar(&folder, bar(), &run.label)),
    };
    match result {
        Ok(summary) => Outcome::Finished(status, Box::new(summary)),
        Err(RunError::Stopped { .. }) => Outcome::Stopped,
        Err(e) => Outcome::Failed(e),
    }
}

fn fmt(x: Option<f64>, digits: usize) -> String {
    x.map_or("–".to_string(), |v| format!("{v:.digits$}"))
}

/// The sweep as Markdown: one row per run, the axis values first.
pub fn markdown_table(axes: &[Axis], results: &[SweepResult]) -> String {
    let mut s = String::from("|");
    for a in axes {
        let _ = write!(s, " {} |", a.key);
    }
    s.push_str(" U_p (m/s) | U_p particles | U_p 1-D model | U_s (m/s) | plug length (m) | plugs | between plugs | plug voidage | G (Pa/m) | max overlap (d_p) | wall (s) | status |\n|");
    s.push_str(&"---:|".repeat(axes.len() + 11));
    s.push_str("---|\n");
    for r in results {
        s.push('|');
        for v in &r.run.values {
            let _ = write!(s, " {v} |");
        }
        let m = r.summary.as_ref();
        let get = |f: fn(&Summary) -> Option<f64>| m.and_then(f);
        let between = get(|m| m.particles_between_plugs).map(|f| 100.0 * f);
        let _ = writeln!(
            s,
            " {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            fmt(get(|m| m.plug_velocity), 2),
            fmt(get(|m| m.plug_velocity_particles), 2),
            fmt(get(|m| m.plug_velocity_model), 2),
            fmt(get(|m| m.slip_velocity), 2),
            fmt(get(|m| m.plug_length), 3),
            fmt(get(|m| m.plug_count), 2),
            between.map_or("–".into(), |b| format!("{b:.1} %")),
            fmt(get(|m| m.plug_voidage), 3),
            fmt(get(|m| m.pressure_gradient), 0),
            fmt(get(|m| Some(m.max_overlap)), 4),
            fmt(get(|m| Some(m.wall_time)), 1),
            r.status.name(),
        );
    }
    s
}

/// The sweep as CSV: `run`, the axis keys, `status`, then the figures of
/// `summary.json` under its names (empty where a run has none).
pub fn csv_table(axes: &[Axis], results: &[SweepResult]) -> String {
    const FIGURES: [&str; 17] = [
        "particles",
        "superficial_gas_velocity",
        "simulated_time",
        "plug_velocity",
        "plug_velocity_particles",
        "plug_velocity_model",
        "slip_velocity",
        "plug_length",
        "plug_count",
        "particles_between_plugs",
        "plug_voidage",
        "mean_voidage",
        "pressure_gradient",
        "collisions",
        "max_overlap",
        "final_kinetic_energy",
        "wall_time",
    ];
    let mut w = csv::Writer::from_writer(Vec::new());
    let header = ["run"]
        .into_iter()
        .chain(axes.iter().map(|a| a.key.as_str()))
        .chain(["status"])
        .chain(FIGURES);
    w.write_record(header).expect("writes to memory");
    let v = |x: Option<f64>| x.map_or(String::new(), |v| format!("{v:e}"));
    for r in results {
        let figures: Vec<String> = match &r.summary {
            None => vec![String::new(); FIGURES.len()],
            Some(m) => vec![
                m.particles.to_string(),
                v(Some(m.superficial_gas_velocity)),
                v(Some(m.simulated_time)),
                v(m.plug_velocity),
                v(m.plug_velocity_particles),
                v(m.plug_velocity_model),
                v(m.slip_velocity),
                v(m.plug_length),
                v(m.plug_count),
                v(m.particles_between_plugs),
                v(m.plug_voidage),
                v(m.mean_voidage),
                v(m.pressure_gradient),
                m.collisions.to_string(),
                v(Some(m.max_overlap)),
                v(m.final_kinetic_energy),
                v(Some(m.wall_time)),
            ],
        };
        let record = [r.run.label.clone()]
            .into_iter()
            .chain(r.run.values.iter().cloned())
            .chain([r.status.name().to_string()])
            .chain(figures);
        w.write_record(record).expect("writes to memory");
    }
    String::from_utf8(w.into_inner().expect("flushes to memory")).expect("UTF-8 fields")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_axis_is_a_key_and_its_values() {
        let a = Axis::parse("gas.superficial_velocity= 2.1, 2.5 ,2.9").unwrap();
        assert_eq!(a.key, "gas.superficial_velocity");
        assert_eq!(a.values, ["2.1", "2.5", "2.9"]);
        assert_refused(&[
            "gas.superficial_velocity",
            "superficial_velocity=2.1",
            "gas.superficial_velocity=2.1,,2.9",
            "gas.superficial_velocity=",
            "gas.superficial_velocity=2.1,2.1",
            "output.dir=a,b",
            "collisions.scheme=../x",
            "collisions.scheme=\"simplified\"",
            "pipe.height=1.",
            "particles.restitution=-5000000000000000000:5000000000000000000:1",
        ]);
    }

    /// Each of `arguments` is refused as a `--vary` argument.
    fn assert_refused(arguments: &[&str]) {
        for bad in arguments {
            assert!(
                matches!(Axis::parse(bad), Err(SweepError::Vary { .. })),
                "{bad}"
            );
        }
    }

    #[test]
    fn a_range_is_exact_decimal_steps_up_to_its_stop() {
        let values = |a: &str| Axis::parse(a).map(|a| a.values);
        assert_eq!(
            values("gas.superficial_velocity=2.1:3.3:0.4").unwrap(),
            ["2.1", "2.5", "2.9", "3.3"]
        );
        let tenths = values("gas.superficial_velocity=2.0:3.0:0.1").unwrap();
        assert_eq!(tenths.len(), 11);
        assert_eq!((tenths[3].as_str(), tenths[10].as_str()), ("2.3", "3.0"));
        assert_eq!(
            values("particles.count=2700:4500:900").unwrap(),
            ["2700", "3600", "4500"]
        );
        assert_eq!(
            values("pipe.gravity=-1:1:0.75").unwrap(),
            ["-1.00", "-0.25", "0.50"]
        );
        assert_refused(&[
            "gas.superficial_velocity=2.1:3.3",
            "gas.superficial_velocity=3.3:2.1:0.4",
            "gas.superficial_velocity=2.1:3.3:0",
            "gas.superficial_velocity=2.1:3.3:-0.4",
            "gas.superficial_velocity=2e0:3:1",
            "gas.superficial_velocity=a:b:c",
            "particles.count=0:100000:1",
        ]);
    }

    #[test]
    fn the_grid_is_every_combination_first_axis_slowest() {
        let axes = [
            Axis::parse("particles.count=10,20").unwrap(),
            Axis::parse("particles.restitution=0.8,0.9,1.0").unwrap(),
        ];
        let runs = grid("", &["gas.coupling=\"none\"".into()], &axes).unwrap();
        let labels: Vec<&str> = runs.iter().map(|r| r.label.as_str()).collect();
        assert_eq!(labels.len(), 6);
        assert_eq!(labels[0], "particles.count=10,particles.restitution=0.8");
        assert_eq!(labels[2], "particles.count=10,particles.restitution=1.0");
        assert_eq!(labels[3], "particles.count=20,particles.restitution=0.8");
        assert_eq!(runs[4].case.particles.count, 20);
        assert_eq!(runs[4].case.particles.restitution, 0.9);
    }

    #[test]
    fn a_key_varied_twice_or_also_set_is_refused() {
        let axis = Axis::parse("particles.count=10,20").unwrap();
        let twice = grid("", &[], &[axis.clone(), axis.clone()]);
        assert!(matches!(twice, Err(SweepError::Vary { .. })));
        let set = grid("", &["particles.count=30".into()], &[axis]);
        assert!(matches!(set, Err(SweepError::Vary { .. })));
        assert!(matches!(grid("", &[], &[]), Err(SweepError::Vary { .. })));
    }

    #[test]
    fn a_label_too_long_for_a_folder_name_is_refused() {
        let long = "x".repeat(250);
        let axes = [
            Axis::parse("particles.count=10").unwrap(),
            Axis::parse(&format!("output.note={long}")).unwrap(),
        ];
        match grid("", &[], &axes) {
            Err(e @ SweepError::Vary { .. }) => {
                assert!(e.to_string().contains("longer than 255 bytes"), "{e}")
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn runs_are_taken_dearest_first_and_their_outcomes_kept_in_order() {
        let axes = [Axis::parse("particles.count=100,900,300").unwrap()];
        let runs = grid("", &["time.duration=0.5".into()], &axes).unwrap();
        let taken = std::sync::Mutex::new(Vec::new());
        let starts = vec![Start::Run, Start::Run, Start::Run];
        let outcomes = dearest_first(&runs, starts, 1, |run, _| {
            taken.lock().unwrap().push(run.case.particles.count);
            Outcome::Failed(RunError::Analysis {
                reason: run.label.clone(),
            })
        });
        assert_eq!(taken.into_inner().unwrap(), [900, 300, 100]);
        let labels: Vec<String> = outcomes
            .into_iter()
            .map(|o| match o {
                Outcome::Failed(RunError::Analysis { reason }) => reason,
                _ => unreachable!(),
            })
            .collect();
        assert_eq!(
            labels,
            [
                "particles.count=100",
                "particles.count=900",
                "particles.count=300"
            ]
        );
    }

    /// The labels of `shard`'s share of `runs`, in grid order.
    fn share_labels(runs: &[SweepRun], index: usize, count: usize) -> Vec<&str> {
        let shard = Shard { index, count };
        let labels = shard
            .share(runs)
            .into_iter()
            .map(|i| runs[i].label.as_str());
        labels.collect()
    }

    #[test]
    fn shards_deal_the_runs_dearest_first_round_robin() {
        let axes = [
            Axis::parse("particles.count=100,300,200").unwrap(),
            Axis::parse("particles.restitution=0.8,0.9").unwrap(),
        ];
        let runs = grid("", &["gas.coupling=none".into()], &axes).unwrap();
        let label = |n: usize, e: &str| format!("particles.count={n},particles.restitution={e}");
        // Dearest first, equal costs by label: 300/0.8, 300/0.9, 200/0.8, 200/0.9, 100/0.8,
        // 100/0.9; dealt to shards 1, 2, 3, 1, 2, 3; each share listed in grid order.
        assert_eq!(
            share_labels(&runs, 1, 3),
            [label(300, "0.8"), label(200, "0.9")]
        );
        assert_eq!(
            share_labels(&runs, 2, 3),
            [label(100, "0.8"), label(300, "0.9")]
        );
        assert_eq!(
            share_labels(&runs, 3, 3),
            [label(100, "0.9"), label(200, "0.8")]
        );
        // A pure function of the grid: the runs given in another order, the same shares.
        let mut shuffled = runs.clone();
        shuffled.reverse();
        shuffled.swap(0, 3);
        for index in 1..=3 {
            let mut a = share_labels(&runs, index, 3);
            let mut b = share_labels(&shuffled, index, 3);
            a.sort_unstable();
            b.sort_unstable();
            assert_eq!(a, b, "shard {index}");
        }
    }

    #[test]
    fn the_shares_are_disjoint_cover_the_grid_and_differ_in_size_by_at_most_one() {
        for (counts, dropped) in [("1:7:1", 0), ("1:12:1", 1), ("5,40,20,10,30", 2)] {
            let axes = [
                Axis::parse(&format!("particles.count={counts}")).unwrap(),
                Axis::parse("time.duration=0.01,0.02,0.035").unwrap(),
            ];
            let mut runs = grid("", &["gas.coupling=none".into()], &axes).unwrap();
            runs.truncate(runs.len() - dropped); // grids of 21, 35 and 13 runs
            for count in 1..=runs.len() + 2 {
                let shares: Vec<Vec<usize>> = (1..=count)
                    .map(|index| Shard { index, count }.share(&runs))
                    .collect();
                // Each position once over all shares: disjoint, and the whole grid.
                let mut all: Vec<usize> = shares.concat();
                all.sort_unstable();
                assert_eq!(all, (0..runs.len()).collect::<Vec<_>>(), "{count} shards");
                let sizes = shares.iter().map(Vec::len);
                let (least, most) = (sizes.clone().min().unwrap(), sizes.max().unwrap());
                assert!(most - least <= 1, "{count} shards: {least} to {most} runs");
            }
        }
    }

    #[test]
    fn a_shard_is_i_of_n_with_i_from_1_to_n() {
        assert_eq!(Shard::parse("2/3").unwrap(), Shard { index: 2, count: 3 });
        assert_eq!(Shard::parse("1/1").unwrap(), Shard { index: 1, count: 1 });
        assert_eq!(
            Shard::parse("12/12").unwrap().table_name(),
            "sweep-shard-12-of-12"
        );
        for bad in [
            "0/3",
            "4/3",
            "1/0",
            "0/0",
            "x",
            "1/",
            "/3",
            "3",
            "1/3/3",
            "-1/3",
            "+1/3",
            "1.0/3",
            "a/b",
            "",
            "99999999999999999999999/3",
        ] {
            match Shard::parse(bad) {
                Err(e @ SweepError::Shard { .. }) => {
                    let message = e.to_string();
                    assert!(
                        message.starts_with(&format!("--shard {bad:?}")),
                        "{message}"
                    );
                    assert!(message.contains("1 <= I <= N"), "{message}");
                    assert_eq!(e.exit_status(), 2);
                }
                other => panic!("{bad}: {other:?}"),
            }
        }
    }

    #[test]
    fn two_runs_of_one_case_or_a_run_that_cannot_start_are_refused() {
        let same = [Axis::parse("gas.superficial_velocity=3,3.0").unwrap()];
        match grid("", &[], &same) {
            Err(e @ SweepError::Vary { .. }) => assert!(e.to_string().contains("same run")),
            other => panic!("{other:?}"),
        }
        let too_many = [Axis::parse("particles.count=300,6928").unwrap()];
        match grid("", &[], &too_many) {
            Err(e @ SweepError::RunStart { .. }) => {
                assert!(e.to_string().contains("particles.count=6928"), "{e}");
                assert_eq!(e.exit_status(), 2);
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_base_valid_only_with_the_varied_key_is_accepted() {
        let axes = [Axis::parse("gas.coupling=none").unwrap()];
        let runs = grid("", &["pipe.axial=closed".into()], &axes).unwrap();
        assert_eq!(runs.len(), 1);
    }

    #[test]
    fn a_bad_value_names_its_run() {
        let axis = Axis::parse("particles.restitution=0.9,1.5").unwrap();
        match grid("", &[], &[axis]) {
            Err(e @ SweepError::RunCase { .. }) => {
                let message = e.to_string();
                assert!(message.contains("particles.restitution=1.5"), "{message}");
                assert!(message.contains("restitution = 1.5"), "{message}");
                assert_eq!(e.exit_status(), 2);
            }
            other => panic!("{other:?}"),
        }
    }
}
