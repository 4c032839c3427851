//! The optimisation's progress on the terminal: one line redrawn in place (a bar, the iteration,
//! the evaluations, the best cost so far and the time left) when stderr is a terminal, one plain
//! line per iteration when it is not (a log file, a pipe), nothing with `--quiet`. A remote run
//! (the node's action, whose feedback carries the best so far but not each population's best
//! and mean) shows the same bar and shorter plain lines.

use re_gait::optim::{IterationReport, Observer};
use std::io::{IsTerminal, Write};
use std::time::Instant;

/// Width of the bar, characters.
const BAR: usize = 24;

/// How progress is shown.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Style {
    /// Nothing.
    Quiet,
    /// One line per iteration.
    Lines,
    /// One line, redrawn.
    Bar,
}

impl Style {
    /// `Quiet` when asked, else `Bar` on a terminal and `Lines` elsewhere.
    pub fn for_stderr(quiet: bool) -> Style {
        if quiet {
            Style::Quiet
        } else if std::io::stderr().is_terminal() {
            Style::Bar
        } else {
            Style::Lines
        }
    }
}

/// Seconds left at a constant time per iteration, once one iteration has been timed.
pub fn time_left_s(done: u32, total: u32, elapsed_s: f64) -> Option<f64> {
    (done > 0 && total >= done).then(|| elapsed_s / f64::from(done) * f64::from(total - done))
}

/// The redrawn line for iteration report `r` of `total`, `elapsed_s` after the start.
pub fn bar_line(r: &IterationReport, total: u32, elapsed_s: f64) -> String {
    let share = if total == 0 {
        1.0
    } else {
        (f64::from(r.iteration) / f64::from(total)).clamp(0.0, 1.0)
    };
    let filled = (share * BAR as f64).round() as usize;
    let left = match time_left_s(r.iteration, total, elapsed_s) {
        Some(s) => format!("{s:.1} s left"),
        None => "time left unknown".into(),
    };
    format!(
        "[{}{}] {:>3.0} % iteration {}/{} evaluations {} best {:.6} ({}) {:.1} s, {}",
        "#".repeat(filled),
        "-".repeat(BAR - filled),
        share * 100.0,
        r.iteration,
        total,
        r.evaluations,
        r.best_so_far,
        if r.feasible { "feasible" } else { "infeasible" },
        elapsed_s,
        left
    )
}

/// The plain line for iteration report `r` of `total`.
pub fn plain_line(r: &IterationReport, total: u32) -> String {
    format!(
        "iteration {:>4}/{} evaluations {:>6} best {:>12.6} mean {:>12.6} best so far {:>12.6}{}",
        r.iteration,
        total,
        r.evaluations,
        r.best,
        r.mean,
        r.best_so_far,
        if r.feasible {
            " feasible"
        } else {
            " infeasible"
        }
    )
}

/// The plain line for a remote run's report `r` of `total` (only its best so far is known).
pub fn remote_line(r: &IterationReport, total: u32) -> String {
    format!(
        "iteration {:>4}/{} evaluations {:>6} best so far {:>12.6}{}",
        r.iteration,
        total,
        r.evaluations,
        r.best_so_far,
        if r.feasible {
            " feasible"
        } else {
            " infeasible"
        }
    )
}

/// An [`Observer`] that shows the progress on stderr in a [`Style`].
pub struct Progress {
    style: Style,
    total: u32,
    started: Instant,
    drawn: bool,
    remote: bool,
}

impl Progress {
    /// Progress of a run of `total` iterations.
    pub fn new(style: Style, total: u32) -> Progress {
        Progress {
            style,
            total,
            started: Instant::now(),
            drawn: false,
            remote: false,
        }
    }

    /// Progress of a remote run: plain lines show the best so far only, and the planned
    /// iterations come with the reports ([`Observer::on_start`]).
    #[cfg(feature = "ros")]
    pub fn remote(style: Style) -> Progress {
        let mut p = Progress::new(style, 0);
        p.remote = true;
        p
    }

    /// End the redrawn line (before anything else is printed).
    pub fn finish(&mut self) {
        if self.drawn {
            eprintln!();
            self.drawn = false;
        }
    }
}

impl Observer for Progress {
    fn on_start(&mut self, planned_iterations: u32) {
        self.total = planned_iterations;
    }

    fn on_iteration(&mut self, r: &IterationReport) {
        match self.style {
            Style::Quiet => {}
            Style::Lines if self.remote => eprintln!("{}", remote_line(r, self.total)),
            Style::Lines => eprintln!("{}", plain_line(r, self.total)),
            Style::Bar => {
                let line = bar_line(r, self.total, self.started.elapsed().as_secs_f64());
                // Carriage return, the line, then clear what a longer line left behind.
                let mut err = std::io::stderr().lock();
                let _ = write!(err, "\r{line}\x1b[K");
                let _ = err.flush();
                self.drawn = true;
            }
        }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.finish();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn report(iteration: u32, feasible: bool) -> IterationReport {
        IterationReport {
            iteration,
            evaluations: 1 + 20 * iteration,
            best: 0.5,
            mean: 0.75,
            best_so_far: 0.25,
            feasible,
            tracked_mean: 0.0,
            tracked_sigma: 0.0,
        }
    }

    #[test]
    fn time_left_scales_the_time_per_iteration_so_far() {
        // 50 of 200 iterations took 10 s: 150 more at 0.2 s each.
        assert_eq!(time_left_s(50, 200, 10.0), Some(30.0));
        assert_eq!(time_left_s(200, 200, 40.0), Some(0.0));
        assert_eq!(time_left_s(0, 200, 1.0), None);
    }

    #[test]
    fn the_bar_fills_with_the_share_of_iterations_done() {
        let half = bar_line(&report(100, true), 200, 5.0);
        let hashes = half.chars().filter(|c| *c == '#').count();
        assert_eq!(hashes, BAR / 2, "{half}");
        assert!(half.contains(" 50 % iteration 100/200 evaluations 2001 best 0.250000 (feasible)"));
        assert!(half.ends_with("5.0 s, 5.0 s left"), "{half}");
        let done = bar_line(&report(200, false), 200, 9.0);
        assert!(
            done.starts_with(&format!("[{}]", "#".repeat(BAR))),
            "{done}"
        );
        assert!(done.contains("(infeasible)"), "{done}");
    }

    #[test]
    fn plain_lines_carry_every_figure() {
        let l = plain_line(&report(3, true), 200);
        for part in [
            "iteration    3/200",
            "evaluations     61",
            "0.500000",
            "0.750000",
            "0.250000",
        ] {
            assert!(l.contains(part), "{part} missing from {l}");
        }
        assert!(l.ends_with(" feasible"));
        let l = remote_line(&report(3, false), 6);
        assert_eq!(
            l,
            "iteration    3/6 evaluations     61 best so far     0.250000 infeasible"
        );
    }
}
