//! The race's rounds on the threads at hand, without a barrier between
//! them.
//!
//! Every start's round `r` is its `r`-th iteration, and the drop rule
//! after round `r` reads every start's state after its round `r` (as the
//! lock-step did), so the result does not depend on which thread runs
//! faster. But a start need not wait at each round for the others: it may
//! run up to [`LOOKAHEAD`] rounds past the last one decided, and the
//! threads take whichever start is furthest behind. With three starts on
//! two threads a barrier idled a thread for one iteration in every round;
//! here a start dropped at round `r` wastes at most the rounds it ran past
//! `r`, whose work is discarded.
//!
//! What a start stopped in round `r` (dropped, or finished) left of its
//! share of the iterations goes to the starts still running (once a plan
//! is verified, to those that have seen a feasible point), in equal
//! parts, from their round `r +` [`LOOKAHEAD`] on: by then every start
//! taking that round knows it, so the grants, like the drops, do not
//! depend on the threads. Without them a start left alone ended at its
//! third of the limit while the others' thirds lay unspent (seed11/
//! harbour_20 of the harbour problems: 188 iterations of 500, `max_iterations`).
//!
//! Owns: the schedule (which start advances on which thread, when a
//! round is decided, and the grants), over anything that can take a
//! round ([`Advance`]). The drop rule itself is [`drop_rule`]'s.

use std::sync::{Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use super::{best_verified, drop_rule, Dropped, Rules, Snap};
use crate::settings::InitialGuess;

/// A start the schedule can advance.
pub(super) trait Advance: Send {
    /// Which start it is (what a drop names).
    fn kind(&self) -> InitialGuess;
    /// One round (an iteration, or nothing once it has ended), with
    /// `grant` more iterations in its budget first: what the drop rule
    /// reads of the start after it.
    fn advance(&mut self, started: Instant, grant: usize) -> Snap;
}

/// The race's end: the starts that were not dropped (in their order) and
/// those that were.
pub(super) struct Scheduled<L> {
    pub kept: Vec<L>,
    pub dropped: Vec<Dropped>,
}

/// Rounds a start may run past the last decided round: 1 is the
/// lock-step's barrier.
const LOOKAHEAD: usize = 2;

/// One start's progress.
struct Track {
    /// Its state after each of its rounds (round `r` at `r - 1`).
    snaps: Vec<Snap>,
    /// A thread is advancing it.
    busy: bool,
    /// The round after which it was dropped.
    dropped: Option<usize>,
    /// Its share of the iterations and every grant decided for it.
    total: usize,
    /// Grants not yet passed on: (the round from which on, iterations).
    pending: Vec<(usize, usize)>,
}

impl Track {
    fn finished(&self) -> bool {
        matches!(self.snaps.last(), Some(Snap::Finished { .. }))
    }

    /// The grants due before its round `q`, taken out of the pending ones.
    fn due(&mut self, q: usize) -> usize {
        let due = self.pending.iter().filter(|g| g.0 <= q).map(|g| g.1).sum();
        self.pending.retain(|g| g.0 > q);
        due
    }

    /// Its state after round `r` (a finished start's stays), if it got
    /// that far.
    fn at(&self, r: usize) -> Option<Snap> {
        match self.snaps.get(r - 1) {
            Some(s) => Some(*s),
            None if self.finished() => self.snaps.last().copied(),
            None => None,
        }
    }
}

/// What the threads share.
struct State {
    tracks: Vec<Track>,
    kinds: Vec<InitialGuess>,
    rules: Rules,
    /// Rounds decided so far.
    decided: usize,
    dropped: Vec<Dropped>,
    /// Every start is finished or dropped, in a decided round.
    complete: bool,
}

impl State {
    /// The start to advance next: the one furthest behind (the first of
    /// those), not busy, still running and within the lookahead.
    fn pick(&self) -> Option<usize> {
        let limit = self.decided + LOOKAHEAD;
        (0..self.tracks.len())
            .filter(|&i| {
                let t = &self.tracks[i];
                !t.busy && t.dropped.is_none() && !t.finished() && t.snaps.len() < limit
            })
            .min_by_key(|&i| self.tracks[i].snaps.len())
    }

    /// Decide every round whose states are all in, in order.
    fn decide(&mut self) {
        while !self.complete {
            let r = self.decided + 1;
            let mut snaps = Vec::with_capacity(self.tracks.len());
            for t in &self.tracks {
                if t.dropped.is_some() {
                    snaps.push(None);
                } else if let Some(s) = t.at(r) {
                    snaps.push(Some(s));
                } else {
                    return;
                }
            }
            let mut unspent = 0;
            for (i, spent, why) in drop_rule(&snaps, self.rules) {
                self.tracks[i].dropped = Some(r);
                unspent += self.tracks[i].total.saturating_sub(spent);
                self.dropped.push(Dropped {
                    kind: self.kinds[i],
                    iterations: spent,
                    why,
                });
            }
            for (t, snap) in self.tracks.iter().zip(&snaps) {
                if let Some(Snap::Finished { spent, .. }) = snap {
                    if t.dropped.is_none() && t.snaps.len() == r {
                        unspent += t.total.saturating_sub(*spent);
                    }
                }
            }
            self.grant(r, unspent, &snaps);
            self.decided = r;
            self.complete = self
                .tracks
                .iter()
                .all(|t| t.dropped.is_some() || t.finished() && t.snaps.len() <= r);
        }
    }

    /// `unspent` iterations, left by the starts stopped in round `r`, in
    /// equal parts (the first ones get the remainder) to the starts still
    /// running after it, from their round `r + LOOKAHEAD` on; once a start
    /// has finished with a verified plan, only to those that have seen a
    /// feasible point (one still looking for one then rarely ends
    /// cheapest, and seed7/harbour_1 of the harbour problems spent 434
    /// iterations so for nothing). `snaps` are the states after `r` that
    /// the drop rule read.
    fn grant(&mut self, r: usize, unspent: usize, snaps: &[Option<Snap>]) {
        let verified = best_verified(snaps).is_some();
        let running: Vec<usize> = (0..self.tracks.len())
            .filter(|&i| {
                self.tracks[i].dropped.is_none()
                    && matches!(snaps[i], Some(Snap::Running { feasible, .. }) if feasible || !verified)
            })
            .collect();
        let n = running.len();
        if n == 0 {
            return;
        }
        for (j, &i) in running.iter().enumerate() {
            let part = unspent / n + usize::from(j < unspent % n);
            if part > 0 {
                self.tracks[i].total += part;
                self.tracks[i].pending.push((r + LOOKAHEAD, part));
            }
        }
    }
}

/// Race `lanes` (each within its share of the iterations, `shares`) to
/// their ends on up to one thread per start (those of the current rayon
/// pool), dropping by [`drop_rule`]. A panic in a start reaches the caller
/// once every thread has left the race.
pub(super) fn run<L: Advance>(
    lanes: Vec<L>,
    shares: Vec<usize>,
    rules: Rules,
    started: Instant,
) -> Scheduled<L> {
    debug_assert_eq!(lanes.len(), shares.len(), "one share per start");
    let kinds = lanes.iter().map(Advance::kind).collect();
    let tracks = shares
        .into_iter()
        .map(|total| Track {
            snaps: Vec::new(),
            busy: false,
            dropped: None,
            total,
            pending: Vec::new(),
        })
        .collect();
    let state = Mutex::new(State {
        tracks,
        kinds,
        rules,
        decided: 0,
        dropped: Vec::new(),
        complete: lanes.is_empty(),
    });
    let lanes: Vec<Mutex<L>> = lanes.into_iter().map(Mutex::new).collect();
    let wake = Condvar::new();
    let threads = rayon::current_num_threads().clamp(1, lanes.len().max(1));
    rayon::scope(|s| {
        for _ in 1..threads {
            s.spawn(|_| work(&lanes, &state, &wake, started));
        }
        work(&lanes, &state, &wake, started);
    });
    let state = state.into_inner().unwrap_or_else(|e| e.into_inner());
    let kept = lanes
        .into_iter()
        .zip(&state.tracks)
        .filter(|(_, t)| t.dropped.is_none())
        .map(|(l, _)| l.into_inner().unwrap_or_else(|e| e.into_inner()))
        .collect();
    Scheduled {
        kept,
        dropped: state.dropped,
    }
}

/// One thread's share: advance the start [`State::pick`] gives, record
/// its state, decide what can be decided; while every start it could
/// take is busy on another thread, run the pool's other jobs or wait to
/// be woken.
fn work<L: Advance>(lanes: &[Mutex<L>], state: &Mutex<State>, wake: &Condvar, started: Instant) {
    let _unwinding = Unwinding { state, wake };
    loop {
        let (i, grant) = {
            let mut st = lock(state);
            loop {
                if st.complete {
                    wake.notify_all();
                    return;
                }
                if let Some(i) = st.pick() {
                    let t = &mut st.tracks[i];
                    t.busy = true;
                    let q = t.snaps.len() + 1;
                    break (i, t.due(q));
                }
                // nothing to take here: let the pool thread run other
                // jobs meanwhile (other solves sharing the pool would
                // otherwise wait for this whole race), then wait briefly
                drop(st);
                let ran = matches!(rayon::yield_now(), Some(rayon::Yield::Executed));
                st = lock(state);
                if !ran && !st.complete && st.pick().is_none() {
                    st = wake
                        .wait_timeout(st, Duration::from_millis(1))
                        .map_or_else(|e| e.into_inner().0, |(g, _)| g);
                }
            }
        };
        let snap = lock(&lanes[i]).advance(started, grant);
        let mut st = lock(state);
        st.tracks[i].snaps.push(snap);
        st.tracks[i].busy = false;
        st.decide();
        wake.notify_all();
    }
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// Ends the race for every thread if this one unwinds (a panic in a
/// start), so that none waits forever for it; the panic then reaches the
/// caller through `rayon::scope`.
struct Unwinding<'s> {
    state: &'s Mutex<State>,
    wake: &'s Condvar,
}

impl Drop for Unwinding<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            lock(self.state).complete = true;
            self.wake.notify_all();
        }
    }
}

#[cfg(test)]
mod tests {
    use std::panic::{catch_unwind, AssertUnwindSafe};
    use std::sync::mpsc;

    use super::*;
    use crate::scp::solver::Standing;

    /// A start that follows a script: after round `r` it stands at
    /// `costs[r - 1]` with `r` optimality steps, it finishes with its last
    /// cost verified (or at its share of the iterations, [`SHARE`], and
    /// the grants it was given), it panics in round `panic_at`, and each
    /// round takes `pause`.
    struct Scripted {
        kind: InitialGuess,
        costs: Vec<f64>,
        round: usize,
        granted: usize,
        /// Whether it reports a feasible point while running.
        feasible: bool,
        panic_at: Option<usize>,
        pause: Duration,
    }

    /// Each scripted start's share of the iterations.
    const SHARE: usize = 30;

    fn scripted(costs: Vec<f64>, pause_ms: u64, panic_at: Option<usize>) -> Scripted {
        Scripted {
            kind: InitialGuess::Auto,
            costs,
            round: 0,
            granted: 0,
            feasible: true,
            panic_at,
            pause: Duration::from_millis(pause_ms),
        }
    }

    impl Advance for Scripted {
        fn kind(&self) -> InitialGuess {
            self.kind
        }

        fn advance(&mut self, _: Instant, grant: usize) -> Snap {
            self.granted += grant;
            self.round += 1;
            if Some(self.round) == self.panic_at {
                panic!("a scripted start fails in round {}", self.round);
            }
            std::thread::sleep(self.pause);
            if self.round >= self.costs.len() || self.round >= SHARE + self.granted {
                return Snap::Finished {
                    verified: self.costs.last().copied(),
                    spent: self.round,
                };
            }
            Snap::Running {
                standing: Some(Standing {
                    cost: self.costs[self.round - 1],
                    steps: self.round,
                    kkt: None,
                    descent: None,
                    left: 0,
                }),
                spent: self.round,
                feasible: self.feasible,
            }
        }
    }

    /// What a race ended with: each kept start's rounds, and each dropped
    /// start's kind, iterations and reason.
    type Outcome = (Vec<usize>, Vec<(InitialGuess, usize, String)>);

    /// `lanes` (the obstacle-aware, straight-line and astern starts)
    /// raced on a pool of `threads` threads, on a thread of its own: the
    /// outcome (or the panic), or `None` if the race has not ended within
    /// 20 s.
    fn race_on(threads: usize, mut lanes: Vec<Scripted>) -> Option<std::thread::Result<Outcome>> {
        let kinds = [
            InitialGuess::ObstacleAware,
            InitialGuess::StraightLine,
            InitialGuess::Astern,
        ];
        for (l, k) in lanes.iter_mut().zip(kinds) {
            l.kind = k;
        }
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("a pool");
            let out = pool.install(|| {
                catch_unwind(AssertUnwindSafe(|| {
                    let shares = vec![SHARE; lanes.len()];
                    let s = run(lanes, shares, Rules::NONE, Instant::now());
                    let kept = s.kept.iter().map(|l| l.round).collect();
                    let dropped = s
                        .dropped
                        .iter()
                        .map(|d| (d.kind, d.iterations, format!("{:?}", d.why)))
                        .collect();
                    (kept, dropped)
                }))
            });
            let _ = tx.send(out);
        });
        rx.recv_timeout(Duration::from_secs(20)).ok()
    }

    /// The race of the scripted starts `costs` ends with `want` on 1, 2
    /// and 3 threads, at each of the rounds' `pauses` (ms per start).
    fn assert_everywhere(costs: &[Vec<f64>; 3], pauses: &[[u64; 3]], want: &Outcome) {
        for p in pauses {
            for threads in [1, 2, 3] {
                let lanes = (0..3)
                    .map(|i| scripted(costs[i].clone(), p[i], None))
                    .collect();
                let got = race_on(threads, lanes)
                    .expect("the race ends")
                    .expect("no start panics");
                assert_eq!(&got, want, "{threads} threads, pauses {p:?} ms");
            }
        }
    }

    #[test]
    fn a_panicking_start_ends_the_race_on_every_thread() {
        for threads in [1, 2, 3] {
            let lanes = vec![
                scripted(vec![10.0; 60], 1, Some(2)),
                scripted(vec![10.0; 60], 1, None),
                scripted(vec![10.0; 60], 1, None),
            ];
            match race_on(threads, lanes) {
                None => panic!("{threads} threads: the race hung after a start panicked"),
                Some(out) => assert!(
                    out.is_err(),
                    "{threads} threads: the panic did not reach the caller"
                ),
            }
        }
    }

    #[test]
    fn the_drops_depend_neither_on_the_threads_nor_on_the_starts_speeds() {
        // start 2 stands far above start 0 once both have taken three
        // optimality steps; start 1 comes within the margin and finishes
        // cheapest
        let costs = [
            vec![10.0; 20],
            (0..30).map(|r| 14.5 - r as f64 * 0.18).collect::<Vec<_>>(),
            vec![100.0; 40],
        ];
        let want: Outcome = (
            vec![20, 30],
            vec![(
                InitialGuess::Astern,
                3,
                "Behind { cost: 100.0, best: 10.0 }".to_string(),
            )],
        );
        assert_everywhere(&costs, &[[0, 0, 0], [2, 0, 1], [0, 2, 0], [1, 1, 3]], &want);
    }

    #[test]
    fn stopped_starts_leave_their_iterations_to_the_others() {
        // start 2 stands far above the others and is dropped after round
        // 3 (27 of its 30 iterations unspent, 14 to start 0 and 13 to
        // start 1); start 0 finishes after round 5 (39 of its 44 unspent,
        // all to start 1), which then runs to round 30 + 13 + 39 = 82
        // instead of stopping at its own share: the 90 iterations of the
        // three shares are spent, whatever the threads and speeds
        let costs = [vec![10.0; 5], vec![10.5; 100], vec![100.0; 100]];
        let want: Outcome = (
            vec![5, 82],
            vec![(
                InitialGuess::Astern,
                3,
                "Behind { cost: 100.0, best: 10.0 }".to_string(),
            )],
        );
        assert_everywhere(&costs, &[[0, 0, 0], [2, 0, 1], [0, 1, 0]], &want);
    }

    #[test]
    fn once_a_plan_is_verified_a_start_without_a_feasible_point_gets_nothing() {
        // as above, but start 1 never reports a feasible point: it gets its
        // part of start 2's 27 (13, decided before any plan was verified),
        // and none of the 39 start 0 leaves once it has finished with one
        let costs = [vec![10.0; 5], vec![10.5; 100], vec![100.0; 100]];
        for threads in [1, 2, 3] {
            let mut lanes: Vec<Scripted> = (0..3)
                .map(|i| scripted(costs[i].clone(), 0, None))
                .collect();
            lanes[1].feasible = false;
            let (kept, _) = race_on(threads, lanes)
                .expect("the race ends")
                .expect("no start panics");
            assert_eq!(kept, vec![5, 43], "{threads} threads");
        }
    }
}
