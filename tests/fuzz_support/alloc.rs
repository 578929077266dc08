//! A counting global allocator for the fuzz test binary: bytes in use, the peak since the last
//! reset, and a cap per case.
//!
//! Why a cap inside the allocator and not only a watcher: a case that grows memory at 80 MB/s (a
//! sphere tessellated at `tolerance: 1e-12`) reaches gigabytes between two polls, on a machine
//! shared by others. So an allocation by a *fuzz worker thread* that would take the bytes in use
//! past the armed limit never returns: the thread parks itself (sleeps, which does not allocate),
//! [`over_cap`] turns true, and the supervisor writes the reproducer and ends the process. Other
//! threads (the supervisor, libtest) are only counted.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Duration;

pub struct CountingAlloc;

static IN_USE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);
/// Bytes in use above which a worker's allocation parks; `usize::MAX`: disarmed.
static LIMIT: AtomicUsize = AtomicUsize::new(usize::MAX);
static OVER: AtomicBool = AtomicBool::new(false);
/// Size of the allocation that hit the limit.
static OVER_REQUEST: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    static IS_WORKER: Cell<bool> = const { Cell::new(false) };
}

/// Marks the calling thread as a fuzz worker (its allocations are capped).
pub fn mark_worker() {
    IS_WORKER.with(|w| w.set(true));
}

fn is_worker() -> bool {
    IS_WORKER.try_with(|w| w.get()).unwrap_or(false)
}

fn account(size: usize) {
    let now = IN_USE.fetch_add(size, Ordering::Relaxed) + size;
    PEAK.fetch_max(now, Ordering::Relaxed);
    if now > LIMIT.load(Ordering::Relaxed) && is_worker() {
        OVER_REQUEST.store(size, Ordering::Relaxed);
        OVER.store(true, Ordering::SeqCst);
        // Park for good: the supervisor reports the case and ends the process.
        loop {
            std::thread::sleep(Duration::from_secs(3600));
        }
    }
}

unsafe impl GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        account(layout.size());
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        account(layout.size());
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) };
        IN_USE.fetch_sub(layout.size(), Ordering::Relaxed);
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if new_size > layout.size() {
            account(new_size - layout.size());
        }
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if new_size < layout.size() {
            IN_USE.fetch_sub(layout.size() - new_size, Ordering::Relaxed);
        }
        p
    }
}

/// Bytes allocated and not freed, all threads.
pub fn in_use() -> usize {
    IN_USE.load(Ordering::Relaxed)
}

/// Starts a case: the peak restarts from the bytes in use now, and worker allocations beyond
/// `now + cap` park. Returns the baseline.
pub fn arm(cap: usize) -> usize {
    let base = in_use();
    PEAK.store(base, Ordering::Relaxed);
    LIMIT.store(base.saturating_add(cap), Ordering::Relaxed);
    base
}

/// Ends a case; returns the peak bytes in use since [`arm`].
pub fn disarm() -> usize {
    LIMIT.store(usize::MAX, Ordering::Relaxed);
    PEAK.load(Ordering::Relaxed)
}

/// The peak since [`arm`] so far.
pub fn peak() -> usize {
    PEAK.load(Ordering::Relaxed)
}

/// A worker hit the cap (it is parked); with the size of the allocation that did.
pub fn over_cap() -> Option<usize> {
    OVER.load(Ordering::SeqCst).then(|| OVER_REQUEST.load(Ordering::Relaxed))
}
