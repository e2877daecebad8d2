//! A counting global allocator proves that predict and update do not touch the heap, with a
//! control allocation proving that the counter counts.
#![allow(unsafe_code)] // the GlobalAlloc impl below; it only forwards to the system allocator

use nalgebra::{SMatrix, SVector};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use ukf::{Gate, SigmaPoints, Ukf, UkfError};

thread_local! {
    static ARMED: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

/// Counts the allocations of the current thread while it is armed (the harness's own threads
/// cannot disturb the count). `realloc` and `alloc_zeroed` keep their default methods, which
/// go through `alloc` and so are counted too.
struct Counting;

// SAFETY: every call forwards unchanged to `System`; the bookkeeping touches only
// const-initialised thread-locals, which never allocate.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if ARMED.with(Cell::get) {
            ALLOCATIONS.with(|c| c.set(c.get() + 1));
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Heap allocations made by `work` on this thread.
fn count_allocations(work: impl FnOnce()) -> u64 {
    let before = ALLOCATIONS.with(Cell::get);
    ARMED.with(|a| a.set(true));
    work();
    ARMED.with(|a| a.set(false));
    ALLOCATIONS.with(Cell::get) - before
}

#[test]
fn predict_and_update_do_not_allocate() {
    let points = SigmaPoints::<9, 11>::spherical_simplex(0.1).expect("valid");
    let mut f =
        Ukf::new(points, SVector::<f64, 9>::repeat(0.1), SMatrix::identity()).expect("valid");
    let q = SMatrix::<f64, 9, 9>::identity() * 1e-3;
    let r = SMatrix::<f64, 3, 3>::identity() * 1e-2;
    let gate = Gate::<3>::chi_square(0.999).expect("valid");
    let mut predicted = true;
    let allocations = count_allocations(|| {
        for k in 0..100 {
            predicted &= f
                .predict(
                    &q,
                    |chi: &mut SMatrix<f64, 9, 11>| -> Result<(), UkfError> {
                        chi.apply(|v| *v = 0.99 * *v + 0.01 * v.sin());
                        Ok(())
                    },
                )
                .is_ok();
            let z = SVector::<f64, 3>::new(0.1, 0.1 * (k as f64).sin(), 0.05);
            let _ = f.update(&z, &r, &gate, |x| {
                SVector::<f64, 3>::new(x[0], x[1].sin(), x[2] * x[3])
            });
            let _ = f.update(&SVector::repeat(f64::NAN), &r, &gate, |x| {
                x.fixed_rows::<3>(0).into_owned()
            });
        }
    });
    // Control: one box made while armed is seen, so the zero below is a measurement.
    let control = count_allocations(|| drop(std::hint::black_box(Box::new(42u64))));
    assert_eq!(control, 1, "the counting allocator is not counting");
    assert_eq!(
        allocations, 0,
        "heap allocations in 100 predict + 200 update calls"
    );
    // The counted work ran every path: 100 predictions, 100 finite updates (accepted or
    // gated), 100 NaN measurements rejected.
    let stats = f.stats();
    assert!(predicted);
    assert_eq!(stats.predictions, 100);
    assert_eq!(stats.accepted + stats.rejected_gate, 100);
    assert_eq!(stats.rejected_non_finite, 100);
}
