//! `cosim`: the co-simulation master's command line. The flags are in `cosim/flags.rs`, each
//! command's body in its own module under `cosim/`; this file only dispatches.

mod cosim;

use clap::Parser;
use cosim::flags::{Cli, Command};
use cosim::{check, info, run, single, ssp};
use master::cli_args::{OutputArgs, RunFlags};
use std::process::ExitCode;

fn main() -> ExitCode {
    master::crash::install();
    let cli = Cli::parse();
    cli.log.install();
    let code = match cli.command {
        Command::Run { study, run, trace } => run::run(study, &run, &trace),
        Command::Converge { study, args, jobs, output: OutputArgs { out, force, resume } } => {
            let flags = RunFlags { jobs, out, force, resume, ..RunFlags::default() };
            let tol = args.tolerance();
            run::converge(study, args.steps, tol, flags)
        }
        Command::Merge { dirs } => run::merge(dirs),
        Command::RunCase(args) => run::run_case(&args),
        Command::Check { path } => check::check(path),
        Command::Info { fmu, json } => info::info(fmu, json),
        Command::ExportSsp { study, output, case, ssv } => ssp::export_ssp(&study, &output, case, ssv),
        Command::RunSsp(args) => ssp::run_ssp(args),
        Command::RunSingle(args) => single::run_single(args),
        Command::Test { fmu, cases, trace } => trace.around(|t| single::test(fmu, cases, t)),
    };
    ExitCode::from(code)
}
