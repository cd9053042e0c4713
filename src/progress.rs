//! [`Progress`]: how long work reports how far it got. The library draws nothing itself:
//! capture, dataset writing, scene generation, map training, evaluation, rollouts and the
//! demo's stages call a `Progress`, and the binary shows it as indicatif bars.

/// Receives the progress of long work; every method defaults to doing nothing. Calls come
/// from one thread at a time per piece of work, but a `Progress` may be shared (`Sync`).
pub trait Progress: Sync {
    /// Work called `label` begins, of `total` steps (`None`: not known yet).
    fn begin(&self, label: &str, total: Option<u64>) {
        let _ = (label, total);
    }

    /// The running work has `total` steps.
    fn set_total(&self, total: u64) {
        let _ = total;
    }

    /// `steps` more steps of the running work are done.
    fn advance(&self, steps: u64) {
        let _ = steps;
    }

    /// `done` steps of the running work are done.
    fn set_done(&self, done: u64) {
        let _ = done;
    }

    /// A short status of the running work (a loss, the file being written).
    fn status(&self, text: &str) {
        let _ = text;
    }

    /// A line worth keeping (a result, a warning).
    fn note(&self, text: &str) {
        let _ = text;
    }

    /// The running work ended.
    fn end(&self) {}
}

/// Reports nothing.
#[derive(Clone, Copy, Debug, Default)]
pub struct Silent;

impl Progress for Silent {}

/// Writes notes and the end of each piece of work to standard error as plain lines, and a
/// line at every tenth of a known total (for logs, and for work started from Python, where
/// no bar is drawn).
#[derive(Debug, Default)]
pub struct LogLines {
    state: std::sync::Mutex<LogState>,
}

#[derive(Debug, Default)]
struct LogState {
    label: String,
    total: Option<u64>,
    done: u64,
    last_tenth: u64,
}

impl LogLines {
    fn update(&self, f: impl FnOnce(&mut LogState)) {
        let mut s = self
            .state
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        f(&mut s);
        if let Some(total) = s.total.filter(|t| *t > 0) {
            let tenth = (s.done.min(total) * 10) / total;
            if tenth > s.last_tenth {
                s.last_tenth = tenth;
                eprintln!("{}: {}/{total}", s.label, s.done.min(total));
            }
        }
    }
}

impl Progress for LogLines {
    fn begin(&self, label: &str, total: Option<u64>) {
        self.update(|s| {
            *s = LogState {
                label: label.to_string(),
                total,
                ..LogState::default()
            };
        });
        eprintln!("{label} ...");
    }

    fn set_total(&self, total: u64) {
        self.update(|s| s.total = Some(total));
    }

    fn advance(&self, steps: u64) {
        self.update(|s| s.done += steps);
    }

    fn set_done(&self, done: u64) {
        self.update(|s| s.done = done);
    }

    fn note(&self, text: &str) {
        eprintln!("{text}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Records every call.
    #[derive(Default)]
    struct Recorder(std::sync::Mutex<Vec<String>>);

    impl Progress for Recorder {
        fn begin(&self, label: &str, total: Option<u64>) {
            self.0
                .lock()
                .unwrap()
                .push(format!("begin {label} {total:?}"));
        }
        fn advance(&self, steps: u64) {
            self.0.lock().unwrap().push(format!("advance {steps}"));
        }
    }

    #[test]
    fn defaults_do_nothing_and_overrides_are_called() {
        let r = Recorder::default();
        let p: &dyn Progress = &r;
        p.begin("work", Some(2));
        p.set_total(3);
        p.advance(1);
        p.status("ignored");
        p.end();
        assert_eq!(
            *r.0.lock().unwrap(),
            vec!["begin work Some(2)", "advance 1"]
        );
        // Silent accepts everything.
        Silent.begin("x", None);
        Silent.advance(5);
    }

    #[test]
    fn log_lines_count_tenths() {
        let l = LogLines::default();
        l.begin("steps", Some(20));
        for _ in 0..20 {
            l.advance(1);
        }
        assert_eq!(l.state.lock().unwrap().last_tenth, 10);
    }
}
