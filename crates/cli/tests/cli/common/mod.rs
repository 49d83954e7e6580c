//! Running the `consor` binary from the integration tests.

use std::ffi::OsStr;
use std::io::Write;
use std::path::Path;
use std::process::{Command, Output, Stdio};

/// Runs `consor ARGS` with `stdin` (any bytes), in `dir` when given, and returns what
/// it printed and its exit status.
pub fn run(args: &[impl AsRef<OsStr>], stdin: &[u8], dir: Option<&Path>) -> Output {
    run_with(args, stdin, dir, &[])
}

/// [`run`] with these environment variables set.
pub fn run_with(
    args: &[impl AsRef<OsStr>],
    stdin: &[u8],
    dir: Option<&Path>,
    env: &[(&str, &str)],
) -> Output {
    let mut command = Command::new(env!("CARGO_BIN_EXE_consor"));
    command
        .envs(env.iter().copied())
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    if let Some(dir) = dir {
        command.current_dir(dir);
    }
    let mut child = command.spawn().expect("start consor");
    let mut pipe = child.stdin.take().unwrap();
    let input = stdin.to_vec();
    // a thread, so a large input cannot dead-lock against a full stdout pipe; consor
    // may exit before reading everything (a bad line): EPIPE is ignored
    let writer = std::thread::spawn(move || {
        let _ = pipe.write_all(&input);
    });
    let out = child.wait_with_output().expect("run consor");
    writer.join().unwrap();
    out
}
