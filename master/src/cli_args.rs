//! Command-line flags that `cosim` and `pinstudy` share (flattened into their run commands), so
//! that each is declared and documented once.

use std::path::PathBuf;

/// Where a run writes, and what it does with a folder that already holds results.
#[derive(Debug, Clone, clap::Args)]
pub struct OutputArgs {
    /// Output folder (default: the study's `[output]` dir; `converge`: one folder per step inside).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Replace what an earlier run of cosim wrote in the output folder, instead of refusing it.
    #[arg(long)]
    pub force: bool,
    /// Keep the cases already final in the output folder's table and run the rest.
    #[arg(long)]
    pub resume: bool,
}
