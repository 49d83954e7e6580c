//! One module per subcommand.

pub mod dataset;
pub mod schemas;
pub mod sed;

use crate::{bad_input, Failure};
use std::io::Read;
use std::path::Path;

/// Reads a whole file, or standard input for `-`.
pub fn read_input(path: &Path) -> Result<String, Failure> {
    let mut text = String::new();
    if path == Path::new("-") {
        std::io::stdin().read_to_string(&mut text)?;
    } else {
        text = std::fs::read_to_string(path)
            .map_err(|e| bad_input(anyhow::anyhow!("cannot read {}: {e}", path.display())))?;
    }
    Ok(text)
}

/// The name of an input in messages.
pub fn source_name(path: &Path) -> String {
    if path == Path::new("-") {
        "<stdin>".to_string()
    } else {
        path.display().to_string()
    }
}
