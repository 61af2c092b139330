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
//! Owns: the schedule (which start advances on which thread, and when a
//! round is decided). The rule itself is [`drop_rule`]'s.

use std::sync::{Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use super::{drop_rule, Dropped, Lane, Raced, Snap};
use crate::settings::InitialGuess;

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
}

impl Track {
    fn finished(&self) -> bool {
        matches!(self.snaps.last(), Some(Snap::Finished { .. }))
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
struct State<'k> {
    tracks: Vec<Track>,
    kinds: &'k [InitialGuess],
    settle: bool,
    /// Rounds decided so far.
    decided: usize,
    dropped: Vec<Dropped>,
    /// Every start is finished or dropped, in a decided round.
    complete: bool,
}

impl State<'_> {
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
            for (i, why) in drop_rule(&snaps, self.settle) {
                if let Some(Snap::Running { spent, .. }) = snaps[i] {
                    self.tracks[i].dropped = Some(r);
                    self.dropped.push(Dropped {
                        kind: self.kinds[i],
                        iterations: spent,
                        why,
                    });
                }
            }
            self.decided = r;
            self.complete = self
                .tracks
                .iter()
                .all(|t| t.dropped.is_some() || t.finished() && t.snaps.len() <= r);
        }
    }
}

/// Race `lanes` to their ends on up to one thread per start (those of the
/// current rayon pool), dropping by [`drop_rule`].
pub(super) fn run(lanes: Vec<Lane>, settle: bool, started: Instant) -> Raced {
    let kinds: Vec<InitialGuess> = lanes.iter().map(|l| l.kind).collect();
    let tracks = lanes
        .iter()
        .map(|_| Track {
            snaps: Vec::new(),
            busy: false,
            dropped: None,
        })
        .collect();
    let state = Mutex::new(State {
        tracks,
        kinds: &kinds,
        settle,
        decided: 0,
        dropped: Vec::new(),
        complete: lanes.is_empty(),
    });
    let lanes: Vec<Mutex<Lane>> = lanes.into_iter().map(Mutex::new).collect();
    let wake = Condvar::new();
    let threads = rayon::current_num_threads().clamp(1, lanes.len().max(1));
    rayon::scope(|s| {
        for _ in 1..threads {
            s.spawn(|_| work(&lanes, &state, &wake, started));
        }
        work(&lanes, &state, &wake, started);
    });
    let state = state.into_inner().unwrap_or_else(|e| e.into_inner());
    let finished = lanes
        .into_iter()
        .zip(&state.tracks)
        .filter(|(_, t)| t.dropped.is_none())
        .filter_map(|(l, _)| {
            let l = l.into_inner().unwrap_or_else(|e| e.into_inner());
            l.result.map(|r| (l.kind, r))
        })
        .collect();
    Raced {
        finished,
        dropped: state.dropped,
    }
}

/// One thread's share: advance the start [`State::pick`] gives, record
/// its state, decide what can be decided; while every start it could
/// take is busy on another thread, run the pool's other jobs or wait to
/// be woken.
fn work(lanes: &[Mutex<Lane>], state: &Mutex<State>, wake: &Condvar, started: Instant) {
    let _unwinding = Unwinding { state, wake };
    loop {
        let i = {
            let mut st = lock(state);
            loop {
                if st.complete {
                    wake.notify_all();
                    return;
                }
                if let Some(i) = st.pick() {
                    st.tracks[i].busy = true;
                    break i;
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
        let snap = lock(&lanes[i]).advance(started);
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
struct Unwinding<'s, 'k> {
    state: &'s Mutex<State<'k>>,
    wake: &'s Condvar,
}

impl Drop for Unwinding<'_, '_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            lock(self.state).complete = true;
            self.wake.notify_all();
        }
    }
}
