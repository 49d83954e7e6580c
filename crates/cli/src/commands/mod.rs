//! One module per subcommand.

pub mod arrange;
#[cfg(feature = "networks")]
pub mod bench;
#[cfg(feature = "networks")]
pub mod bench_serve;
#[cfg(feature = "networks")]
pub mod choices;
#[cfg(feature = "networks")]
pub mod compare;
#[cfg(feature = "networks")]
pub mod dataset;
pub mod draw;
#[cfg(feature = "networks")]
pub mod eval;
#[cfg(feature = "networks")]
pub mod eval_memory;
#[cfg(feature = "networks")]
pub mod fit_evidence;
pub mod home;
pub mod jsonl;
pub mod knowledge;
#[cfg(feature = "networks")]
pub mod methods;
pub mod models;
#[cfg(feature = "networks")]
pub mod report;
pub mod schemas;
pub mod sed;
pub mod serve;
#[cfg(feature = "networks")]
pub mod train;
#[cfg(feature = "networks")]
pub mod train_baseline;
#[cfg(feature = "networks")]
pub mod train_open;

#[cfg(feature = "networks")]
use crate::experiment_failure;
use crate::{bad_input, Failure};
use std::io::Read;
use std::path::Path;

/// Reads a whole file, or standard input for `-`, as UTF-8 text (a byte-order mark
/// skipped; UTF-16, UTF-32 and invalid UTF-8 refused with the position).
pub fn read_input(path: &Path) -> Result<String, Failure> {
    let mut bytes = Vec::new();
    if path == Path::new("-") {
        std::io::stdin().read_to_end(&mut bytes)?;
    } else {
        bytes = std::fs::read(path)
            .map_err(|e| bad_input(anyhow::anyhow!("cannot read {}: {e}", source_name(path))))?;
    }
    consor_scene::decode_text(bytes, &source_name(path)).map_err(bad_input)
}

/// The name of an input in messages.
pub fn source_name(path: &Path) -> String {
    if path == Path::new("-") {
        "<stdin>".to_string()
    } else {
        consor_knowledge::user_message(&path.display().to_string())
    }
}

/// Finds a split's file in a dataset folder, in either format.
#[cfg(feature = "networks")]
pub fn split_file(dir: &Path, split: &str) -> Result<std::path::PathBuf, Failure> {
    consor_experiments::split_file(dir, split).map_err(experiment_failure)
}

/// Loads a dataset file, as bad input on failure.
#[cfg(feature = "networks")]
pub fn load(path: &Path) -> Result<Vec<consor_dataset::Example>, Failure> {
    consor_experiments::load(path).map_err(experiment_failure)
}
