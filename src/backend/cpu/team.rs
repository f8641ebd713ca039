//! The stepping team: a fixed set of threads that run many steps together,
//! meeting at a barrier between passes.
//!
//! A thread pool's parallel loop costs little per call, but a step of the
//! full tongue is about a millisecond and calls two of them. Between two
//! loops an idle pool thread first spins, then yields, then sleeps; the
//! next loop must wake it (a system call for the waker, tens of
//! microseconds before the sleeper takes its share), and the thread that
//! finishes its half first waits on the other's last work item (256
//! elements, about 40 us). On 2 cores that made a 2-thread step only 1.1
//! to 1.5 times faster than a 1-thread step (BENCHMARKS.md), though two
//! 1-thread passes run side by side as fast as one alone.
//!
//! The team keeps its threads busy for a whole [`Simulation::advance_to`]:
//! each pass is cut into small work items that the threads claim from a
//! shared counter (the first free item first, so an interrupted thread
//! costs the other at most one item), and the passes are separated by a
//! spinning barrier, a few hundred nanoseconds when the threads arrive
//! together. Every element and node is computed by the same functions as
//! in the pool's passes ([`super::element_forces::element_forces_range`],
//! [`super::node_update::node_update_range`]), each exactly once, so the
//! results are the same to the bit whatever the number of threads.
//!
//! [`Simulation::advance_to`]: crate::backend::cpu::Simulation::advance_to

use std::cell::UnsafeCell;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// A barrier for a fixed number of threads that spins, then yields: the
/// team's threads are meant to have a core each, and a barrier that
/// sleeps would cost what the team is there to save.
///
/// A thread that panics while the others wait poisons the barrier
/// ([`PoisonOnPanic`]), and the waiting threads then panic too instead of
/// waiting forever.
#[derive(Debug)]
pub struct SpinBarrier {
    threads: usize,
    arrived: AtomicUsize,
    generation: AtomicUsize,
    poisoned: AtomicBool,
}

/// Spins of the wait loop before it starts yielding the core.
const SPINS_BEFORE_YIELD: u32 = 2000;

impl SpinBarrier {
    pub fn new(threads: usize) -> SpinBarrier {
        assert!(threads >= 1);
        SpinBarrier {
            threads,
            arrived: AtomicUsize::new(0),
            generation: AtomicUsize::new(0),
            poisoned: AtomicBool::new(false),
        }
    }

    /// Waits until all the threads have called `wait` (the same number of
    /// times). Everything a thread wrote before its call is visible to
    /// every thread after theirs.
    pub fn wait(&self) {
        let generation = self.generation.load(Ordering::Acquire);
        if self.arrived.fetch_add(1, Ordering::AcqRel) + 1 == self.threads {
            // The last to arrive opens the next round, then releases the
            // others (the reset is ordered before the release).
            self.arrived.store(0, Ordering::Relaxed);
            self.generation.fetch_add(1, Ordering::Release);
            return;
        }
        let mut spins = 0u32;
        while self.generation.load(Ordering::Acquire) == generation {
            if self.poisoned.load(Ordering::Relaxed) {
                panic!("a thread of the stepping team panicked");
            }
            if spins < SPINS_BEFORE_YIELD {
                std::hint::spin_loop();
                spins += 1;
            } else {
                std::thread::yield_now();
            }
        }
    }

    fn poison(&self) {
        self.poisoned.store(true, Ordering::Relaxed);
    }
}

/// Poisons the barrier if the thread holding it unwinds (see [`SpinBarrier`]).
pub struct PoisonOnPanic<'a>(pub &'a SpinBarrier);

impl Drop for PoisonOnPanic<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            self.0.poison();
        }
    }
}

/// The work items of one pass, claimed first come, first served.
#[derive(Debug, Default)]
pub struct WorkItems {
    next: AtomicUsize,
}

impl WorkItems {
    /// The next unclaimed item, or None once `count` have been claimed.
    #[inline]
    pub fn claim(&self, count: usize) -> Option<usize> {
        let i = self.next.fetch_add(1, Ordering::Relaxed);
        (i < count).then_some(i)
    }

    /// Makes every item claimable again. Only while no thread claims
    /// (between two barriers that frame no pass of these items).
    pub fn reset(&self) {
        self.next.store(0, Ordering::Relaxed);
    }
}

/// A slice that the team's threads write in disjoint ranges.
///
/// Safe code cannot lend one `&mut [T]` to several threads at once; the
/// passes' ranges are disjoint by construction (each work item is claimed
/// by one thread only), and the barriers order each pass's writes before
/// the next pass's reads. The methods are `unsafe` because that discipline
/// is the caller's to keep.
pub struct SharedSlice<'a, T> {
    cells: &'a [UnsafeCell<T>],
}

// SAFETY: the slice only hands out references under the discipline its
// methods state: disjoint mutable ranges within a pass, shared reads only
// while nobody writes. With `T: Send + Sync` that is what sharing a
// `&mut [T]` split into pieces across threads allows.
unsafe impl<T: Send + Sync> Sync for SharedSlice<'_, T> {}

impl<'a, T> SharedSlice<'a, T> {
    pub fn new(slice: &'a mut [T]) -> SharedSlice<'a, T> {
        let len = slice.len();
        // SAFETY: UnsafeCell<T> has the same layout as T, and the
        // exclusive borrow of `slice` is held for 'a.
        let cells =
            unsafe { std::slice::from_raw_parts(slice.as_mut_ptr() as *const UnsafeCell<T>, len) };
        SharedSlice { cells }
    }

    /// Elements `lo .. hi`, to write.
    ///
    /// # Safety
    /// No other reference to any of them may be alive while this one is:
    /// no other thread may be given an overlapping range, nor read the
    /// slice, until a barrier that all the threads pass.
    #[allow(clippy::mut_from_ref)]
    #[inline]
    pub unsafe fn range_mut(&self, lo: usize, hi: usize) -> &mut [T] {
        let cells = &self.cells[lo..hi];
        std::slice::from_raw_parts_mut(UnsafeCell::raw_get(cells.as_ptr()), hi - lo)
    }

    /// The whole slice, to read.
    ///
    /// # Safety
    /// No thread may write any of it while this reference is alive.
    #[inline]
    pub unsafe fn get(&self) -> &[T] {
        std::slice::from_raw_parts(UnsafeCell::raw_get(self.cells.as_ptr()), self.cells.len())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn threads_fill_disjoint_ranges_and_see_each_others_writes_after_the_barrier() {
        let threads = 3;
        let mut data = vec![0usize; 1000];
        let shared = SharedSlice::new(&mut data);
        let barrier = SpinBarrier::new(threads);
        let items = WorkItems::default();
        let sums: Vec<usize> = std::thread::scope(|s| {
            let handles: Vec<_> = (0..threads)
                .map(|t| {
                    let (shared, barrier, items) = (&shared, &barrier, &items);
                    s.spawn(move || {
                        let _guard = PoisonOnPanic(barrier);
                        let mut sums = 0;
                        for round in 1..=20 {
                            while let Some(i) = items.claim(100) {
                                // SAFETY: item i is this thread's alone.
                                let out = unsafe { shared.range_mut(10 * i, 10 * i + 10) };
                                for (k, x) in out.iter_mut().enumerate() {
                                    *x = round * (10 * i + k);
                                }
                            }
                            barrier.wait();
                            // SAFETY: nobody writes between these barriers.
                            sums += unsafe { shared.get() }.iter().sum::<usize>();
                            // Thread 0 resets while nobody claims.
                            if t == 0 {
                                items.reset();
                            }
                            barrier.wait();
                        }
                        sums
                    })
                })
                .collect();
            handles.into_iter().map(|h| h.join().unwrap()).collect()
        });
        let per_round = 999 * 1000 / 2;
        let want: usize = (1..=20).map(|r| r * per_round).sum();
        assert!(sums.iter().all(|&s| s == want), "{sums:?} against {want}");
    }

    #[test]
    fn a_panicking_thread_releases_the_others() {
        let barrier = SpinBarrier::new(2);
        let result = std::thread::scope(|s| {
            let a = s.spawn(|| {
                let _guard = PoisonOnPanic(&barrier);
                panic!("first thread fails before the barrier");
            });
            let b = s.spawn(|| {
                let _guard = PoisonOnPanic(&barrier);
                barrier.wait();
            });
            (a.join().is_err(), b.join().is_err())
        });
        assert_eq!(result, (true, true));
    }
}
