//! Command-line arguments and dispatch.

mod generate;
mod inspect;
mod merge;
mod mine;
mod progress;
mod proposals;
mod read;
mod report;
mod run;
mod stats;
mod sweep;
mod train;

use std::path::PathBuf;

use clap::{Parser, Subcommand};

/// tipsim: closed-loop evaluation of motion prediction for planning.
#[derive(Debug, Parser)]
#[command(name = "sim", version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Evaluate predictors in the loop: plans, reactive truths, optimal plans, AUC-ROC.
    Run(run::RunArgs),
    /// Merge the shard files of a sharded `sim run --shard I/N` into its results file: the same
    /// bytes as the single run, every metric computed from the merged cases.
    Merge(merge::MergeArgs),
    /// Train TIP (alpha > 0) or TAP (alpha 0) in the loop, checkpointing every epoch.
    Train(train::TrainArgs),
    /// The `pdm` planner's open loop at each case's start: every predictor's AUC-ROC over the
    /// proposals (is it a best one, by its score), mean regret and wrong choices.
    Proposals(proposals::ProposalsArgs),
    /// The paper's studies: train and score TAP and TIP over alpha or K (several seeds, both
    /// reactors) and write the tables (markdown, CSV) and figures (SVG).
    Sweep(sweep::SweepArgs),
    /// One self-contained HTML page (no network) of results files and sweep folders: settings,
    /// class shares, every predictor's metrics, ROC curves, regret histograms, sweep tables and
    /// figures.
    Report(report::ReportArgs),
    /// Work with scenario files (WOMD TFRecords, GPUDrive JSON).
    Scenarios {
        #[command(subcommand)]
        command: ScenariosCommand,
    },
}

#[derive(Debug, Subcommand)]
enum ScenariosCommand {
    /// Summarise each scenario: tracks by type, validity, SDC, interactive objects, map counts.
    Inspect(InspectArgs),
    /// Find interactive pairs (objects of interest, crossing or merging paths) and write one
    /// scenario per pair.
    Mine(mine::MineArgs),
    /// Distributions of the interactive pairs: speed, acceleration, closest approach, relations.
    Stats(stats::StatsArgs),
    /// Generate synthetic interactive pairs as WOMD Scenario TFRecords.
    Generate(generate::GenerateArgs),
}

/// Arguments of `sim scenarios inspect`.
#[derive(Debug, clap::Args)]
pub struct InspectArgs {
    /// Files or folders (folders are walked; files are recognised by content).
    #[arg(required = true)]
    paths: Vec<PathBuf>,
    /// Print one JSON object per scenario (JSON Lines) instead of text.
    #[arg(long)]
    json: bool,
    /// Go on past corrupt records and unreadable files, reporting each and how many were skipped.
    #[arg(long)]
    skip_corrupt: bool,
}

/// Runs a parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Run(args) => run::run(&args),
        Command::Merge(args) => merge::run(&args),
        Command::Train(args) => train::run(&args),
        Command::Sweep(args) => sweep::run(&args),
        Command::Proposals(args) => proposals::run(&args),
        Command::Report(args) => report::run(&args),
        Command::Scenarios {
            command: ScenariosCommand::Generate(args),
        } => generate::run(&args),
        Command::Scenarios {
            command: ScenariosCommand::Inspect(args),
        } => inspect::run(&args),
        Command::Scenarios {
            command: ScenariosCommand::Mine(args),
        } => mine::run(&args),
        Command::Scenarios {
            command: ScenariosCommand::Stats(args),
        } => stats::run(&args),
    }
}
