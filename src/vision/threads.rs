//! How many threads one picture's work may take: the DataMatrix reader's regions, the sensor
//! noise, the renderer's bands. One a core by default; a process that already runs one mission
//! a core (`errand sim`) sets one. Whatever the number, the results are the same: work is split
//! into parts whose results do not depend on which thread made them.
//!
//! The threads beside the calling one are started once and wait, parked, between passes
//! (starting threads for each pass cost ~50 µs a pass, and a dry run makes a few hundred
//! passes). A pass within a pass runs on the thread that asked for it: the outer one already
//! keeps every thread busy.

use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, OnceLock, PoisonError};

/// 0: one a core.
static THREADS: AtomicUsize = AtomicUsize::new(0);

/// Sets how many threads one picture's work may take (0: one a core).
pub fn set(n: usize) {
    THREADS.store(n, Ordering::Relaxed);
}

/// How many threads one picture's work may take.
pub fn get() -> usize {
    match THREADS.load(Ordering::Relaxed) {
        0 => cores(),
        n => n,
    }
}

/// The cores this process may use, asked once (the answer reads cgroup files).
fn cores() -> usize {
    static CORES: OnceLock<usize> = OnceLock::new();
    *CORES
        .get_or_init(|| std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get))
}

/// The threads that take parts of a pass beside the calling one: one less than the cores (at
/// least one), started the first time a pass needs them. None when they could not be started:
/// then each pass starts its own.
fn helpers() -> Option<&'static rayon_core::ThreadPool> {
    static HELPERS: OnceLock<Option<rayon_core::ThreadPool>> = OnceLock::new();
    HELPERS
        .get_or_init(|| {
            rayon_core::ThreadPoolBuilder::new()
                .num_threads(cores().saturating_sub(1).max(1))
                .thread_name(|i| format!("errand-picture-{i}"))
                .build()
                .ok()
        })
        .as_ref()
}

/// Whether a core is spare for work in the background: pictures take more than one thread,
/// and the threads beside the calling one are there.
pub fn spare() -> bool {
    get() > 1 && helpers().is_some()
}

/// Runs `f` on one of the threads beside the calling one, in the background (a pass it asks
/// for runs on that thread alone); on the calling thread, at once, when there are none.
pub fn in_background(f: impl FnOnce() + Send + 'static) {
    match helpers() {
        Some(pool) => pool.spawn(move || as_part(f)),
        None => f(),
    }
}

thread_local! {
    /// Whether this thread is working on a part of a pass (so a pass it asks for runs here).
    static IN_PASS: Cell<bool> = const { Cell::new(false) };
}

/// Runs `f` as a part of a pass: a pass it asks for runs on this thread.
fn as_part<R>(f: impl FnOnce() -> R) -> R {
    /// Puts the thread's mark back as it was, even when `f` panics.
    struct Restore(bool);
    impl Drop for Restore {
        fn drop(&mut self) {
            IN_PASS.with(|p| p.set(self.0));
        }
    }
    let _restore = Restore(IN_PASS.with(|p| p.replace(true)));
    f()
}

/// How many threads a pass of `parts` parts takes when `threads` are asked for.
fn threads_for(threads: usize, parts: usize) -> usize {
    if IN_PASS.with(Cell::get) {
        return 1;
    }
    threads.min(parts).max(1)
}

/// `work` on the calling thread and on `threads − 1` others, each run as a part of a pass;
/// what each returned (the calling thread's first).
fn on_threads<T: Send>(threads: usize, work: impl Fn() -> T + Sync) -> Vec<T> {
    let work = || as_part(&work);
    let Some(pool) = helpers() else {
        return std::thread::scope(|scope| {
            let others: Vec<_> = (1..threads).map(|_| scope.spawn(work)).collect();
            let mut all = vec![work()];
            for t in others {
                all.push(t.join().unwrap_or_else(|e| std::panic::resume_unwind(e)));
            }
            all
        });
    };
    let others = Mutex::new(Vec::with_capacity(threads));
    let mine = pool.in_place_scope(|scope| {
        for _ in 1..threads {
            scope.spawn(|_| {
                let r = work();
                others
                    .lock()
                    .unwrap_or_else(PoisonError::into_inner)
                    .push(r);
            });
        }
        work()
    });
    let mut all = vec![mine];
    all.extend(others.into_inner().unwrap_or_else(PoisonError::into_inner));
    all
}

/// `f(i)` for each `i` in `0..parts`, on up to [`get`] threads (the calling one among them),
/// the results in order of `i`.
pub fn map<T: Send>(parts: usize, f: impl Fn(usize) -> T + Sync) -> Vec<T> {
    map_on(get(), parts, f)
}

/// [`map`] on up to `threads` threads.
pub fn map_on<T: Send>(threads: usize, parts: usize, f: impl Fn(usize) -> T + Sync) -> Vec<T> {
    let threads = threads_for(threads, parts);
    if threads == 1 {
        return (0..parts).map(f).collect();
    }
    let next = AtomicUsize::new(0);
    let work = || {
        let mut mine = Vec::new();
        loop {
            let i = next.fetch_add(1, Ordering::Relaxed);
            if i >= parts {
                return mine;
            }
            mine.push((i, f(i)));
        }
    };
    let mut all: Vec<(usize, T)> = on_threads(threads, work).into_iter().flatten().collect();
    all.sort_unstable_by_key(|(i, _)| *i);
    all.into_iter().map(|(_, t)| t).collect()
}

/// `f(i, chunk)` for each `chunk`-long piece of `data` (the last may be shorter), on up to
/// [`get`] threads (the calling one among them).
pub fn for_chunks<T: Send>(data: &mut [T], chunk: usize, f: impl Fn(usize, &mut [T]) + Sync) {
    for_chunks_on(get(), data, chunk, f);
}

/// The pieces of a pass one thread works on: each with its number.
type Hand<'a, T> = Vec<(usize, &'a mut [T])>;

/// [`for_chunks`] on up to `threads` threads.
pub fn for_chunks_on<T: Send>(
    threads: usize,
    data: &mut [T],
    chunk: usize,
    f: impl Fn(usize, &mut [T]) + Sync,
) {
    let chunk = chunk.max(1);
    let threads = threads_for(threads, data.len().div_ceil(chunk));
    if threads == 1 {
        for (i, c) in data.chunks_mut(chunk).enumerate() {
            f(i, c);
        }
        return;
    }
    // The pieces dealt out in turn: thread t takes pieces t, t + threads, … (each thread
    // takes the next hand).
    let hands: Vec<Mutex<Hand<'_, T>>> = (0..threads).map(|_| Mutex::default()).collect();
    for (i, c) in data.chunks_mut(chunk).enumerate() {
        if let Some(hand) = hands.get(i % threads) {
            hand.lock()
                .unwrap_or_else(PoisonError::into_inner)
                .push((i, c));
        }
    }
    let next = AtomicUsize::new(0);
    on_threads(threads, || {
        let Some(hand) = hands.get(next.fetch_add(1, Ordering::Relaxed)) else {
            return;
        };
        let mut hand = hand.lock().unwrap_or_else(PoisonError::into_inner);
        for (i, c) in hand.iter_mut() {
            f(*i, c);
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parts_come_back_in_order_on_any_number_of_threads() {
        let want: Vec<usize> = (0..100).map(|i| i * i).collect();
        for threads in [1, 2, 3, 16] {
            assert_eq!(map_on(threads, 100, |i| i * i), want, "{threads} threads");
            let mut data: Vec<usize> = vec![0; 1000];
            for_chunks_on(threads, &mut data, 7, |b, c| {
                for (k, v) in c.iter_mut().enumerate() {
                    *v += b * 7 + k;
                }
            });
            assert_eq!(data, (0..1000).collect::<Vec<_>>(), "{threads} threads");
        }
    }

    #[test]
    fn a_pass_within_a_pass_runs_on_the_thread_that_asked_and_gives_the_same() {
        let outer = map_on(2, 8, |i| {
            let inner = map_on(2, 10, |j| (i * 10 + j, IN_PASS.with(Cell::get)));
            let mut data = vec![0usize; 50];
            for_chunks_on(2, &mut data, 5, |b, c| c.fill(b));
            (inner, data)
        });
        for (i, (inner, data)) in outer.into_iter().enumerate() {
            let want: Vec<(usize, bool)> = (0..10).map(|j| (i * 10 + j, true)).collect();
            assert_eq!(inner, want);
            assert_eq!(data, (0..50).map(|k| k / 5).collect::<Vec<_>>());
        }
        assert!(
            !IN_PASS.with(Cell::get),
            "the caller is out of the pass again"
        );
    }

    #[test]
    fn a_part_that_panics_reaches_the_caller_and_the_next_pass_runs_in_parallel_again() {
        let caught = std::panic::catch_unwind(|| {
            map_on(2, 6, |i| {
                assert!(i != 4, "part four fails");
                i
            })
        });
        assert!(caught.is_err());
        assert!(!IN_PASS.with(Cell::get));
        assert_eq!(threads_for(2, 6), 2);
        assert_eq!(map_on(2, 6, |i| i + 1), vec![1, 2, 3, 4, 5, 6]);
    }
}
