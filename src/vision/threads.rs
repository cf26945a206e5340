//! How many threads one picture's work may take: the DataMatrix reader's regions, the sensor
//! noise, the renderer's bands. One a core by default; a process that already runs one mission
//! a core (`errand sim`) sets one. Whatever the number, the results are the same: work is split
//! into parts whose results do not depend on which thread made them.

use std::sync::atomic::{AtomicUsize, Ordering};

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
    static CORES: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    *CORES
        .get_or_init(|| std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get))
}

/// `f(i)` for each `i` in `0..parts`, on up to [`get`] threads (the calling one among them),
/// the results in order of `i`.
pub fn map<T: Send>(parts: usize, f: impl Fn(usize) -> T + Sync) -> Vec<T> {
    map_on(get(), parts, f)
}

/// [`map`] on up to `threads` threads.
pub fn map_on<T: Send>(threads: usize, parts: usize, f: impl Fn(usize) -> T + Sync) -> Vec<T> {
    let threads = threads.min(parts).max(1);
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
    let mut all: Vec<(usize, T)> = std::thread::scope(|scope| {
        let others: Vec<_> = (1..threads).map(|_| scope.spawn(work)).collect();
        let mut all = work();
        for t in others {
            all.extend(t.join().unwrap_or_else(|e| std::panic::resume_unwind(e)));
        }
        all
    });
    all.sort_unstable_by_key(|(i, _)| *i);
    all.into_iter().map(|(_, t)| t).collect()
}

/// `f(i, chunk)` for each `chunk`-long piece of `data` (the last may be shorter), on up to
/// [`get`] threads (the calling one among them).
pub fn for_chunks<T: Send>(data: &mut [T], chunk: usize, f: impl Fn(usize, &mut [T]) + Sync) {
    for_chunks_on(get(), data, chunk, f);
}

/// [`for_chunks`] on up to `threads` threads.
pub fn for_chunks_on<T: Send>(
    threads: usize,
    data: &mut [T],
    chunk: usize,
    f: impl Fn(usize, &mut [T]) + Sync,
) {
    let chunk = chunk.max(1);
    let threads = threads.min(data.len().div_ceil(chunk)).max(1);
    if threads == 1 {
        for (i, c) in data.chunks_mut(chunk).enumerate() {
            f(i, c);
        }
        return;
    }
    // The pieces dealt out in turn: thread t takes pieces t, t + threads, …
    let mut hands: Vec<Vec<(usize, &mut [T])>> = (0..threads).map(|_| Vec::new()).collect();
    for (i, c) in data.chunks_mut(chunk).enumerate() {
        if let Some(hand) = hands.get_mut(i % threads) {
            hand.push((i, c));
        }
    }
    let f = &f;
    std::thread::scope(|scope| {
        let mut hands = hands.into_iter();
        let mine = hands.next();
        let others: Vec<_> = hands
            .map(|hand| {
                scope.spawn(move || {
                    for (i, c) in hand {
                        f(i, c);
                    }
                })
            })
            .collect();
        for (i, c) in mine.into_iter().flatten() {
            f(i, c);
        }
        for t in others {
            t.join().unwrap_or_else(|e| std::panic::resume_unwind(e));
        }
    });
}
