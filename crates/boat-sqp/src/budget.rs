//! What one solve may spend: a deadline, a number of subproblems, and a
//! cancellation flag, shared by all its starts, phases and restoration steps.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The threads a pool of solves starts for `requested` (`None`: one per
/// core): never more than the cores. The solves are bound by the
/// processor, and each thread reserves a large stack: `threads=10000` once
/// took minutes to start for two scenarios.
pub fn pool_threads(requested: Option<usize>) -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    pool_threads_on(requested, cores)
}

/// [`pool_threads`] on a machine with `cores` cores.
fn pool_threads_on(requested: Option<usize>, cores: usize) -> usize {
    requested.unwrap_or(cores).clamp(1, cores.max(1))
}

/// A flag that stops a running solve from another thread.
///
/// Clones share the flag. A solve checks it before every subproblem and
/// between the starts of the `auto` guess, so it returns a
/// [`SolveStatus::Cancelled`](crate::SolveStatus::Cancelled) result within
/// one subproblem of [`CancelToken::cancel`].
#[derive(Debug, Clone, Default)]
pub struct CancelToken(Arc<AtomicBool>);

impl CancelToken {
    /// A token that is not cancelled.
    pub fn new() -> CancelToken {
        CancelToken::default()
    }

    /// A token that shares an existing flag (set it to `true` to cancel).
    pub fn from_flag(flag: Arc<AtomicBool>) -> CancelToken {
        CancelToken(flag)
    }

    /// Ask every solve holding this token to stop.
    pub fn cancel(&self) {
        self.0.store(true, Ordering::Relaxed);
    }

    /// Whether [`CancelToken::cancel`] was called.
    pub fn is_cancelled(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

/// Why a budget stops the work, if it does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Stop {
    Cancelled,
    TimeLimit,
    Iterations,
}

/// The part of a solve's limits that a piece of the solve may use.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Budget<'c> {
    /// When the whole solve must end (or this piece, for a phase given part of it).
    pub deadline: Instant,
    /// The user's whole time limit, for messages.
    pub time_limit: f64,
    /// How many subproblems this piece may solve.
    pub iterations: usize,
    pub cancel: &'c CancelToken,
    /// What the solve divided the scenario's cost weights by
    /// (`scp::units`), for messages that state a cost.
    pub cost_unit: f64,
}

impl<'c> Budget<'c> {
    /// The limits of a whole solve started at `started`.
    pub fn new(
        started: Instant,
        time_limit: f64,
        iterations: usize,
        cancel: &'c CancelToken,
    ) -> Budget<'c> {
        Budget {
            deadline: started + Duration::from_secs_f64(time_limit.clamp(0.0, 1e9)),
            time_limit,
            iterations,
            cancel,
            cost_unit: 1.0,
        }
    }

    /// Seconds left before the deadline (0 when it has passed).
    pub fn time_left(&self) -> f64 {
        self.deadline
            .saturating_duration_since(Instant::now())
            .as_secs_f64()
    }

    /// Whether the clock or the flag says stop (iterations are counted by the caller).
    pub fn interrupted(&self) -> Option<Stop> {
        if self.cancel.is_cancelled() {
            Some(Stop::Cancelled)
        } else if Instant::now() >= self.deadline {
            Some(Stop::TimeLimit)
        } else {
            None
        }
    }

    /// Whether this piece must stop after `used` subproblems.
    pub fn stop(&self, used: usize) -> Option<Stop> {
        self.interrupted().or(if used >= self.iterations {
            Some(Stop::Iterations)
        } else {
            None
        })
    }

    /// The same limits for a solve whose cost weights are divided by `unit`.
    pub fn with_cost_unit(self, unit: f64) -> Budget<'c> {
        Budget {
            cost_unit: unit,
            ..self
        }
    }

    /// The same limits with `iterations` subproblems.
    pub fn with_iterations(self, iterations: usize) -> Budget<'c> {
        Budget { iterations, ..self }
    }

    /// The same limits, ending `fraction` of the remaining time from now.
    pub fn with_time_fraction(self, fraction: f64) -> Budget<'c> {
        let left = self.time_left() * fraction.clamp(0.0, 1.0);
        Budget {
            deadline: Instant::now() + Duration::from_secs_f64(left),
            ..self
        }
    }
}

#[cfg(test)]
mod pool_tests {
    use super::pool_threads_on;

    /// At most the cores, at least one; the request where it fits.
    #[test]
    fn a_pool_starts_no_more_threads_than_cores() {
        assert_eq!(pool_threads_on(Some(10000), 2), 2);
        assert_eq!(pool_threads_on(None, 4), 4);
        assert_eq!(pool_threads_on(Some(1), 8), 1);
        assert_eq!(pool_threads_on(Some(3), 8), 3);
        assert_eq!(pool_threads_on(Some(0), 8), 1);
        assert_eq!(pool_threads_on(None, 0), 1);
    }
}
