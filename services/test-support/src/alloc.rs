//! The counting global allocator.
//!
//! Counting is per thread and only while a [`CountingAllocator::count`] call is running on that
//! thread, so the test harness's own threads (output capture, the "running for over 60 seconds"
//! notice under load) cannot disturb a count. The bookkeeping lives in const-initialised
//! thread-locals of `Cell`s, which need no allocation and no destructor.
// The one place in the workspace's tests that needs `unsafe`: `GlobalAlloc` is an unsafe trait
// and its methods are unsafe functions. Scoped to this module, which holds nothing else.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::hint::black_box;

thread_local! {
    static ARMED: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<u64> = const { Cell::new(0) };
}

/// Counts one allocation if this thread is armed. `try_with`: the thread-locals may already
/// be gone while a thread shuts down, and an allocator must not panic.
fn note_allocation() {
    if ARMED.try_with(Cell::get).unwrap_or(false) {
        let _ = COUNT.try_with(|c| c.set(c.get() + 1));
    }
}

/// A global allocator that forwards every call to [`System`] and counts, on the calling
/// thread, the allocations (`alloc`, `alloc_zeroed`, `realloc`) made inside
/// [`CountingAllocator::count`]. Install it in a test binary with
/// `#[global_allocator] static ALLOCATOR: CountingAllocator = CountingAllocator::new();`.
#[derive(Debug, Clone, Copy, Default)]
pub struct CountingAllocator;

impl CountingAllocator {
    /// The allocator (a unit value: the counters are thread-locals).
    pub const fn new() -> Self {
        Self
    }

    /// Heap allocations made by `work` on the calling thread (`alloc`, `alloc_zeroed` and
    /// `realloc` each count one; frees are not counted).
    ///
    /// After `work` the count is checked against a control: one `Box` made while armed must
    /// count exactly one, so a zero returned here is a measurement and not a counter that is
    /// not installed. Panics if the control fails (`CountingAllocator` is not the
    /// `#[global_allocator]` of the binary). Calls must not be nested.
    pub fn count(&self, work: impl FnOnce()) -> u64 {
        let allocations = armed(work);
        let control = armed(|| drop(black_box(Box::new(42_u64))));
        assert_eq!(
            control, 1,
            "the counting allocator did not count a control allocation: \
             is `CountingAllocator` the #[global_allocator] of this binary?"
        );
        allocations
    }
}

/// Allocations of `work` on this thread, counted with the thread armed.
fn armed(work: impl FnOnce()) -> u64 {
    let before = COUNT.get();
    ARMED.set(true);
    work();
    ARMED.set(false);
    COUNT.get() - before
}

// SAFETY: every method forwards its arguments unchanged to `System`, which upholds the
// `GlobalAlloc` contract, and returns its result unchanged; the only extra work,
// `note_allocation`, touches const-initialised thread-locals (`Cell<bool>`, `Cell<u64>`),
// which never allocate (so there is no re-entry into the allocator) and never panic.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note_allocation();
        // SAFETY: the caller upholds `GlobalAlloc::alloc`'s contract, passed on unchanged.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note_allocation();
        // SAFETY: the caller upholds `GlobalAlloc::alloc_zeroed`'s contract, passed on unchanged.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note_allocation();
        // SAFETY: the caller upholds `GlobalAlloc::realloc`'s contract (`ptr` was allocated by
        // this allocator, that is by `System`, with `layout`), passed on unchanged.
        unsafe { System.realloc(ptr, layout, new_size) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: the caller upholds `GlobalAlloc::dealloc`'s contract (`ptr` was allocated by
        // this allocator, that is by `System`, with `layout`), passed on unchanged.
        unsafe { System.dealloc(ptr, layout) }
    }
}
