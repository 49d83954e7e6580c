//! How long work looks on a terminal: the experiments' [`Observer`] as indicatif bars
//! and spinners on stderr.

#[cfg(feature = "networks")]
use consor_experiments::Observer;
#[cfg(feature = "networks")]
use consor_model::train::TrainEvent;
#[cfg(feature = "networks")]
use indicatif::{ProgressBar, ProgressStyle};
#[cfg(feature = "networks")]
use std::sync::Mutex;
#[cfg(feature = "networks")]
use std::time::Duration;

/// Bars and spinners for one command; `label` names its example counter.
#[cfg(feature = "networks")]
pub struct Progress {
    label: &'static str,
    bar: Mutex<Option<ProgressBar>>,
}

#[cfg(feature = "networks")]
impl Progress {
    /// A display whose example counter is labelled `label`.
    pub fn new(label: &'static str) -> Progress {
        Progress {
            label,
            bar: Mutex::new(None),
        }
    }

    /// Runs `f` on the bar, made by `make` when none is showing.
    fn with_bar(&self, make: impl FnOnce() -> ProgressBar, f: impl FnOnce(&ProgressBar)) {
        let mut bar = self.bar.lock().unwrap_or_else(|e| e.into_inner());
        f(bar.get_or_insert_with(make));
    }

    fn finish(&self) {
        let mut bar = self.bar.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(bar) = bar.take() {
            bar.finish_and_clear();
        }
    }
}

/// A bar drawn after `template`.
#[cfg(feature = "networks")]
pub fn bar(template: &str) -> ProgressBar {
    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template(template)
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar
}

/// Prints `line` above `bar`, or on stderr when the bar is hidden (stderr is not a
/// terminal), where indicatif would print nothing.
#[cfg(feature = "networks")]
pub fn say(bar: &ProgressBar, line: String) {
    if bar.is_hidden() {
        eprintln!("{line}");
    } else {
        bar.println(line);
    }
}

#[cfg(feature = "networks")]
impl Observer for Progress {
    fn note(&self, message: &str) {
        let bar = self.bar.lock().unwrap_or_else(|e| e.into_inner());
        match &*bar {
            Some(bar) => bar.suspend(|| eprintln!("{message}")),
            None => eprintln!("{message}"),
        }
    }

    fn stage(&self, name: &str) {
        self.finish();
        let spinner = ProgressBar::new_spinner();
        spinner.set_style(
            ProgressStyle::with_template("{spinner} {msg} ({elapsed})").expect("valid template"),
        );
        spinner.set_message(name.to_string());
        spinner.enable_steady_tick(Duration::from_millis(200));
        *self.bar.lock().unwrap_or_else(|e| e.into_inner()) = Some(spinner);
    }

    fn stage_done(&self) {
        self.finish();
    }

    fn training(&self, size: usize, event: &TrainEvent) {
        let template = format!("curve {size:>4} goal scenes/schema, epoch {{prefix}} [{{bar:25}}] {{pos}}/{{len}} {{msg}} ({{elapsed}})");
        self.with_bar(
            || bar(&template),
            |bar| match event {
                TrainEvent::Batch {
                    epoch,
                    done,
                    total,
                    loss,
                    ..
                } => {
                    bar.set_prefix(epoch.to_string());
                    bar.set_length(*total as u64);
                    bar.set_position(*done as u64);
                    bar.set_message(format!("loss {loss:.3}"));
                }
                TrainEvent::Validating { .. } => bar.set_message("validating"),
                TrainEvent::Epoch(_) => {}
            },
        );
    }

    fn training_done(&self) {
        self.finish();
    }

    fn progress(&self, done: usize, total: usize) {
        let template = format!(
            "{} [{{bar:30}}] {{pos}}/{{len}} ({{elapsed}}, eta {{eta}})",
            self.label
        );
        self.with_bar(
            || bar(&template),
            |bar| {
                bar.set_length(total as u64);
                bar.set_position(done as u64);
            },
        );
    }

    fn progress_done(&self) {
        self.finish();
    }
}

/// Says in one line on stderr why names are embedded with all-MiniLM-L6-v2 rather than
/// all-mpnet-base-v2, when the process fell back (no weights, refused weights).
pub fn note_embedding() {
    if let Ok(selected) = consor_knowledge::open::selected_embedding() {
        if let Some(why) = &selected.fallback {
            eprintln!("note: {}", consor_knowledge::terminal_safe(why));
        }
    }
}
