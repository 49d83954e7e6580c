//! The batch contract of every `--jsonl` command: one JSON value per line on stdin,
//! one answer per line on stdout, in order — the command's own shape, or
//! `{"error": "…", "line": N}` for a bad line — and exit 2 at the end when any line
//! was bad. Blank lines are skipped, not answered.

use crate::{bad_input, Failure};
use consor_scene::{SceneError, TextFault};
use serde_json::{json, Value};
use std::io::{BufRead, Write};

/// Answers each line of stdin with `answer(text, n)` (`n` 1-based), as the module says.
/// Lines are read as bytes, so a line that is not UTF-8 is answered at its bad byte
/// and the others still are; only a UTF-16 or UTF-32 stream, which has no lines to
/// answer, stops at once.
pub fn answer_lines(
    mut answer: impl FnMut(&str, usize) -> Result<Value, String>,
) -> Result<(), Failure> {
    let mut input = std::io::stdin().lock();
    // stdout is line-buffered: a client that waits for each answer gets it.
    let mut out = std::io::stdout().lock();
    let (mut n, mut bad) = (0usize, 0usize);
    let mut bytes = Vec::new();
    loop {
        bytes.clear();
        n += 1;
        let read = input
            .read_until(b'\n', &mut bytes)
            .map_err(|e| bad_input(anyhow::anyhow!("line {n}: cannot read: {e}")))?;
        if read == 0 {
            break;
        }
        while bytes.last().is_some_and(|&b| b == b'\n' || b == b'\r') {
            bytes.pop();
        }
        let text = consor_scene::utf8_text(&bytes);
        if let (1, Err(fault @ TextFault::Foreign(_))) = (n, text) {
            return Err(bad_input(anyhow::anyhow!(
                "<stdin>:1:1: {}",
                fault.message("the input", "send UTF-8, one JSON value a line")
            )));
        }
        let answered = text
            .map_err(|fault| {
                let (_, column) = fault.position();
                let message = fault.message("the line", "send UTF-8");
                format!("line {n}, column {column}: {message}")
            })
            .and_then(|text| match text.trim().is_empty() {
                true => Ok(None),
                false => answer(text, n).map(Some),
            });
        let value = match answered {
            Ok(None) => continue,
            Ok(Some(v)) => v,
            Err(error) => {
                bad += 1;
                json!({"error": error, "line": n})
            }
        };
        writeln!(out, "{value}")?;
    }
    out.flush()?;
    if bad > 0 {
        return Err(bad_input(anyhow::anyhow!(
            "{bad} of the input lines were bad"
        )));
    }
    Ok(())
}

/// A line's fault in a batch answer: `line N, column C: …` for a fault at a position
/// (a line holds one JSON value, so its own line number is always 1), else `line N: …`.
pub fn line_fault(n: usize, e: &SceneError) -> String {
    match e.position() {
        Some((1, column)) => format!("line {n}, column {column}: {}", e.message()),
        _ => format!("line {n}: {e}"),
    }
}
